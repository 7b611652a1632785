"""Units: what a `[unit]` of a model means, as pint defines it, and the algebra of their dimensions.

A unit text is parsed by pint (https://pint.readthedocs.io), never by pogc:
this module asks pint for the unit's dimension (exponents of the seven SI base
units) and its factor and offset to the coherent SI unit of that dimension,
and keeps the answer.  Importing pint and building its registry costs about
0.5 s, more than the whole of `pogc check`, so the answers are kept in
pogc's private cache (`units.json`, keyed by pint's installed files): a model
whose units were seen before on this machine is checked without importing
pint.  A unit pint does not know is never kept, so its hint (the nearest
names pint knows) always comes from pint itself.

Unit text is model text, so untrusted: it is screened before pint sees it
(a bounded length, the characters of a unit expression, exponents of a few
digits that do not stack), so that a hostile `[9^9^9]` is a positioned
error, not a hang.  Only the standard library here; pint is imported on a
cache miss.
"""

from __future__ import annotations

import contextlib
import os
import re
from collections.abc import Iterable, Mapping
from fractions import Fraction
from typing import NamedTuple

from .cache import private_cache
from .language.diagnostics import Diagnostic, PogError

BASE = ("kg", "m", "s", "A", "K", "mol", "cd")
_PINT_BASE = ("[mass]", "[length]", "[time]", "[current]", "[temperature]", "[substance]", "[luminosity]")

Dimension = tuple[Fraction, ...]  # the exponent of each unit of BASE
DIMENSIONLESS: Dimension = (Fraction(0),) * len(BASE)

MAX_TEXT = 80
_SCREEN = re.compile(r"[A-Za-z_0-9µμΩ°%*/^().\s+-]*")
_NUMBER = re.compile(r"\d+(\.\d*)?|\.\d+")
# `m^2^3`, or an exponent in parentheses that is not a small fraction (`m^(1/2)` is one): pint would compute it
_STACKED_POWER = re.compile(r"\^[^*/()]*\^|\^\s*\((?!\s*-?\d{1,3}(\s*/\s*\d{1,3})?\s*\))")
_CACHE_VERSION = 2
MAX_KEPT = 4096  # distinct unit texts kept in the cache: a hostile model cannot grow it without bound
MAX_SUGGESTED = 20  # unknown units given pint's nearest names (each a search of pint's ~1000 names)


# NamedTuples, not dataclasses: every command imports this module, and a dataclass costs ~0.8 ms to create
class Unit(NamedTuple):
    """A parsed unit: a value `v` in it is `v * factor + offset` in the coherent SI unit of `dimension`."""

    text: str
    dimension: Dimension
    factor: Fraction = Fraction(1)
    offset: Fraction = Fraction(0)

    @property
    def is_coherent(self) -> bool:
        """The SI unit of its dimension itself (`Pa`, `N*m`, `1`): a value in it needs no conversion."""
        return self.factor == 1 and self.offset == 0


class UnitProblem(NamedTuple):
    """Why a unit text is not a unit: the message, and the names pint knows that are nearest to it."""

    message: str
    suggestions: tuple[str, ...] = ()


# ---- the algebra of dimensions -------------------------------------------------------

def multiply(a: Dimension, b: Dimension) -> Dimension:
    return tuple(x + y for x, y in zip(a, b))


def divide(a: Dimension, b: Dimension) -> Dimension:
    return tuple(x - y for x, y in zip(a, b))


def power(a: Dimension, exponent: Fraction) -> Dimension:
    return tuple(x * exponent for x in a)


def dimension_text(dimension: Dimension) -> str:
    """`kg*m^2/s^3`, or `1` for a pure number."""
    def factor(name: str, exponent: Fraction) -> str:
        return name if exponent == 1 else f"{name}^{exponent}" if exponent.denominator == 1 else f"{name}^({exponent})"
    above = [factor(n, e) for n, e in zip(BASE, dimension) if e > 0]
    below = [factor(n, -e) for n, e in zip(BASE, dimension) if e < 0]
    top = "*".join(above) or "1"
    if not below:
        return top
    return f"{top}/{below[0]}" if len(below) == 1 else f"{top}/({'*'.join(below)})"


# ---- parsing, through pint and the cache ----------------------------------------------

def screen(text: str) -> UnitProblem | None:
    """A unit text pint may be asked about: short, made of unit-expression characters, small exponents."""
    if len(text) > MAX_TEXT:
        return UnitProblem(f"a unit of {len(text)} characters (at most {MAX_TEXT})")
    if not _SCREEN.fullmatch(text):
        bad = next(c for c in text if not _SCREEN.fullmatch(c))
        return UnitProblem(f"`{bad}` cannot be part of a unit")
    normal = text.replace("**", "^")
    if _STACKED_POWER.search(normal):
        return UnitProblem("a power of a power, or an exponent that is not a number or a fraction such as "
                           "`(1/2)`")
    if any(len(m.group()) > 6 for m in _NUMBER.finditer(normal)):
        return UnitProblem("a number of more than six characters in a unit")
    return None


def parse(texts: Iterable[str]) -> dict[str, Unit | UnitProblem]:
    """Each distinct unit text, parsed: a `Unit`, or a `UnitProblem` saying why it is not one."""
    wanted = sorted(set(texts))
    found: dict[str, Unit | UnitProblem] = {}
    missing = []
    for text in wanted:
        problem = screen(text)
        if problem is not None:
            found[text] = problem
        elif text == "1":
            found[text] = Unit(text, DIMENSIONLESS)
        else:
            missing.append(text)
    if not missing:
        return found
    store = _Store.open()
    for text in missing:
        kept = store.units.get(text)
        if kept is not None:
            found[text] = kept
    asked = [text for text in missing if text not in found]
    if asked:
        answers = _ask_pint(asked)
        found.update(answers)
        store.keep({text: unit for text, unit in answers.items() if isinstance(unit, Unit)})
    return found


def parse_one(text: str) -> Unit | UnitProblem:
    return parse([text])[text]


def _ask_pint(texts: list[str]) -> dict[str, Unit | UnitProblem]:
    registry = _registry()
    answers: dict[str, Unit | UnitProblem] = {}
    unknown = 0
    for text in texts:
        answers[text] = _from_pint(registry, text, unknown < MAX_SUGGESTED)
        unknown += isinstance(answers[text], UnitProblem)
    return answers


_REGISTRY: list = []


def _registry():
    if not _REGISTRY:
        try:
            import pint
        except ImportError:  # a dependency of pogc: only a broken installation lacks it
            raise PogError([Diagnostic("P701", "pogc's units need pint, which is not installed",
                                       hints=("pip install pint",))]) from None
        # exact arithmetic: `mm^3` is 1/10^9 of m^3, not the float nearest it
        _REGISTRY.append(pint.UnitRegistry(non_int_type=Fraction))
    return _REGISTRY[0]


def _from_pint(registry, text: str, suggest: bool = True) -> Unit | UnitProblem:
    import pint

    try:
        unit = registry.parse_units(text)
    except pint.errors.UndefinedUnitError as error:
        names = error.unit_names if isinstance(error.unit_names, (list, tuple)) else [error.unit_names]
        name = str(names[0]) if names else text
        return UnitProblem(f"unknown unit `{name}`", _nearest(registry, name) if suggest else ())
    except (pint.errors.PintError, ValueError, TypeError, AttributeError, SyntaxError,
            ZeroDivisionError, OverflowError) as error:
        return UnitProblem(f"not a unit expression ({type(error).__name__}: {error})")
    try:
        dimensionality = dict(unit.dimensionality)
        exponents = []
        for key in _PINT_BASE:
            exponents.append(_exact(dimensionality.pop(key, 0)))
        if dimensionality:
            return UnitProblem(f"`{text}` is not a physical unit (its dimension has {', '.join(dimensionality)})")
        zero = registry.Quantity(Fraction(0), unit).to_base_units().magnitude
        one = registry.Quantity(Fraction(1), unit).to_base_units().magnitude
    except (pint.errors.PintError, ValueError, TypeError, OverflowError) as error:
        return UnitProblem(f"`{text}` cannot be converted to SI ({type(error).__name__}: {error})")
    return Unit(text, tuple(exponents), _exact(one - zero), _exact(zero))


def _exact(value) -> Fraction:
    """pint's number as a fraction (a float, which an exact registry should not give, as the decimal it prints)."""
    if isinstance(value, (Fraction, int)):
        return Fraction(value)
    return Fraction(repr(float(value)))


def _nearest(registry, name: str) -> tuple[str, ...]:
    """The unit names pint knows nearest to a misspelt one (case first: `Ohm` is pint's `ohm`)."""
    import difflib

    known = sorted({str(n) for n in registry._units})  # pint keeps no public list of its unit names
    by_case = [n for n in known if n.lower() == name.lower()]
    plural = name[:-1] if name.endswith("s") else name
    by_case += [n for n in known if n.lower() == plural.lower() and n not in by_case]
    lowered = {n.lower(): n for n in known}
    close = [lowered[n] for n in difflib.get_close_matches(name.lower(), list(lowered), n=3, cutoff=0.75)]
    return tuple(dict.fromkeys(by_case + close))[:3]


class _Store:
    """The answers pint gave, kept in pogc's private cache (a miss when anything about it is off)."""

    def __init__(self, path, key: str, units: dict[str, Unit]):
        self.path = path
        self.key = key
        self.units = units

    @classmethod
    def open(cls) -> _Store:
        key = _pint_key()
        try:
            path = private_cache() / "units.json"
        except PogError:  # no usable cache: pint is asked every time
            return cls(None, key, {})
        return cls(path, key, _read(path, key))

    def keep(self, new: Mapping[str, Unit]) -> None:
        import json
        import tempfile

        units = {**self.units, **new}
        if self.path is None or not new or not self.key or len(units) > MAX_KEPT:
            return
        record = {"version": _CACHE_VERSION, "pint": self.key,
                  "units": {t: [[str(e) for e in u.dimension], str(u.factor), str(u.offset)]
                            for t, u in sorted(units.items())}}
        with contextlib.suppress(OSError):
            handle, temporary = tempfile.mkstemp(dir=self.path.parent, prefix=".units-")
            try:
                with os.fdopen(handle, "w", encoding="utf-8") as stream:
                    json.dump(record, stream, sort_keys=True)
                os.replace(temporary, self.path)
            except OSError:
                os.unlink(temporary)


def _read(path, key: str) -> dict[str, Unit]:
    import json

    try:
        if path.stat().st_size > 4_000_000:
            return {}
        record = json.loads(path.read_text(encoding="utf-8"))
        if record.get("version") != _CACHE_VERSION or record.get("pint") != key or not key:
            return {}
        units = {}
        for text, (dimension, factor, offset) in record["units"].items():
            exponents = tuple(Fraction(e) for e in dimension)
            if len(exponents) != len(BASE) or screen(text) is not None:
                return {}
            units[text] = Unit(text, exponents, Fraction(factor), Fraction(offset))
        return units
    except (OSError, ValueError, TypeError, KeyError, AttributeError, ZeroDivisionError):
        return {}


def _pint_key() -> str:
    """Which pint answered: its installed files' sizes and times (found without importing it)."""
    import importlib.util

    try:
        spec = importlib.util.find_spec("pint")
    except (ImportError, ValueError):
        return ""
    if spec is None or not spec.origin:
        return ""
    folder = os.path.dirname(spec.origin)
    parts = []
    for name in ("__init__.py", "default_en.txt", "constants_en.txt"):
        try:
            info = os.stat(os.path.join(folder, name))
        except OSError:
            continue
        parts.append(f"{name}:{info.st_size}:{info.st_mtime_ns}")
    return f"{folder}|" + "|".join(parts)
