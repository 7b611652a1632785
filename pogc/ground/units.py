"""Units: what a `[unit]` of a model means, as pint defines it, and the algebra of their dimensions.

A unit text is parsed by pint (https://pint.readthedocs.io), never by pogc:
this module asks pint for the unit's dimension (exponents of the seven SI base
units) and its factor and offset to the coherent SI unit of that dimension,
and keeps the answer.  Importing pint and building its registry costs about
0.5 s, more than the whole of `pogc check`, so the answers are kept in
pogc's private cache (`units-DIGEST.json`, one per pint and pogc install): a model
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
from functools import lru_cache
from typing import NamedTuple

from pogc.ground.cache import private_cache
from pogc.ground.diagnostics import Diagnostic, PogError

BASE = ("kg", "m", "s", "A", "K", "mol", "cd")
_PINT_BASE = ("[mass]", "[length]", "[time]", "[current]", "[temperature]", "[substance]", "[luminosity]")

Dimension = tuple[int | Fraction, ...]  # the exponent of each unit of BASE (an int where whole)
DIMENSIONLESS: Dimension = (0,) * len(BASE)

MAX_TEXT = 80
_SCREEN = re.compile(r"[A-Za-z_0-9µμΩ°%*/^().\s+-]*")
_NUMBER = re.compile(r"\d+(\.\d*)?|\.\d+")
# `m^2^3`, or an exponent in parentheses that is not a small fraction (`m^(1/2)` is one): pint would compute it
_STACKED_POWER = re.compile(r"\^[^*/()]*\^|\^\s*\((?!\s*-?\d{1,3}(\s*/\s*\d{1,3})?\s*\))")
_CACHE_VERSION = 3  # 3: each unit's radians
MAX_KEPT = 4096  # distinct unit texts kept in the cache: a hostile model cannot grow it without bound
MAX_SUGGESTED = 20  # unknown units given pint's nearest names (each a search of pint's ~1000 names)


# NamedTuples, not dataclasses: every command imports this module, and a dataclass costs ~0.8 ms to create
class Unit(NamedTuple):
    """A parsed unit: a value `v` in it is `v * factor + offset` in the coherent SI unit of `dimension`."""

    text: str
    dimension: Dimension
    factor: Fraction = Fraction(1)
    offset: Fraction = Fraction(0)
    radians: Fraction = Fraction(0)  # the exponent of rad in its SI form (1 for `deg`, `rpm`): FMI counts rad

    @property
    def is_coherent(self) -> bool:
        """The SI unit of its dimension itself (`Pa`, `N*m`, `1`): a value in it needs no conversion."""
        return self.factor == 1 and self.offset == 0


class UnitProblem(NamedTuple):
    """Why a unit text is not a unit: the message, and the names pint knows that are nearest to it."""

    message: str
    suggestions: tuple[str, ...] = ()


# ---- the algebra of dimensions -------------------------------------------------------

def exponent(value) -> int | Fraction:
    """An exponent as an int where it is whole: the check adds thousands of them (a 1000-state ladder ~10^5),
    and int arithmetic and hashing cost a tenth of Fraction's."""
    return _whole(Fraction(value))


def _whole(value):
    return value.numerator if type(value) is Fraction and value.denominator == 1 else value


def multiply(a: Dimension, b: Dimension) -> Dimension:
    if b == DIMENSIONLESS or a == DIMENSIONLESS:  # most links of the check's union-find are
        return a if b == DIMENSIONLESS else b
    return tuple(_whole(x + y) for x, y in zip(a, b))


def divide(a: Dimension, b: Dimension) -> Dimension:
    if b == DIMENSIONLESS:
        return a
    return tuple(_whole(x - y) for x, y in zip(a, b))


def power(a: Dimension, by: int | Fraction) -> Dimension:
    return tuple(_whole(x * by) for x in a)


@lru_cache(maxsize=1024)
def dimension_text(dimension: Dimension) -> str:
    """`kg*m^2/s^3`, or `1` for a pure number."""
    def factor(name: str, by: int | Fraction) -> str:
        return name if by == 1 else f"{name}^{by}" if by.denominator == 1 else f"{name}^({by})"
    above = [factor(n, e) for n, e in zip(BASE, dimension) if e > 0]
    below = [factor(n, -e) for n, e in zip(BASE, dimension) if e < 0]
    top = "*".join(above) or "1"
    if not below:
        return top
    return f"{top}/{below[0]}" if len(below) == 1 else f"{top}/({'*'.join(below)})"


def _dim(kg: int = 0, m: int = 0, s: int = 0, a: int = 0) -> Dimension:
    return (kg, m, s, a, 0, 0, 0)


# the SI units with names, as a reader says them (a torque and an energy share a dimension)
_NAMED: dict[Dimension, str] = {
    _dim(1, 1, -2): "N", _dim(1, 2, -2): "N*m or J", _dim(1, 2, -3): "W", _dim(1, -1, -2): "Pa",
    _dim(1, 2, -3, -1): "V", _dim(0, 0, 1, 1): "C", _dim(1, 2, -3, -2): "ohm", _dim(-1, -2, 3, 2): "S",
    _dim(1, 2, -2, -2): "H", _dim(-1, -2, 4, 2): "F", _dim(1, 2, -2, -1): "Wb", _dim(1, 0, -2, -1): "T",
}
# a named unit over or times one of these reads as a reader writes it: N*s/m, N*m*s/rad, Pa*s, m^3/Pa
_FACTORS = (("s", _dim(s=1)), ("m", _dim(m=1)), ("m^2", _dim(m=2)), ("m^3", _dim(m=3)))


def spelled(dimension: Dimension) -> str:
    """A unit a model may be written in, for a hint: its named SI unit where there is one (`ohm`, `N*m`)."""
    text = named_text(dimension)
    return text.split()[0] if text.endswith(")") else text


def named_text(dimension: Dimension) -> str:
    """`kg*m^2/s^2`, with the named SI unit it is where there is one: `N*m or J (kg*m^2/s^2)`, `Pa*s (kg/(m*s))`."""
    base = dimension_text(dimension)
    name = _NAMED.get(dimension)
    plain = base in BASE  # `A`, `m`: nothing reads better than the base unit itself
    for factor, by in () if name is not None or plain else _FACTORS:
        over, times, under = (_NAMED.get(multiply(dimension, by)), _NAMED.get(divide(dimension, by)),
                              _NAMED.get(divide(by, dimension)))
        # in a product the torque's name reads better than the energy's: N*m*s, not J*s
        if over is not None:
            name = f"{over.split()[0]}/{factor}"
        elif times is not None and not times.split()[0].endswith(factor[0]):  # N*m^2, not N*m*m
            name = f"{times.split()[0]}*{factor}"
        elif under is not None and " " not in under:
            name = f"{factor}/{under}"
        if name is not None:
            break
    return base if name is None else f"{name} ({base})"


# ---- parsing, through pint and the cache ----------------------------------------------

_DANGLING = re.compile(r"[-+*/^]\s*(\)|$)")


def screen(text: str) -> UnitProblem | None:
    """A unit text pint may be asked about: short, made of unit-expression characters, small exponents."""
    if len(text) > MAX_TEXT:
        return UnitProblem(f"a unit of {len(text)} characters (at most {MAX_TEXT})")
    if not _SCREEN.fullmatch(text):
        bad = next(c for c in text if not _SCREEN.fullmatch(c))
        return UnitProblem(f"`{bad}` cannot be part of a unit")
    depth = 0
    for character in text:  # pint's tokenizer raises its own error on an unclosed parenthesis
        depth += {"(": 1, ")": -1}.get(character, 0)
        if depth < 0:
            break
    if depth != 0:
        return UnitProblem("unbalanced parentheses")
    normal = text.replace("**", "^")
    if _DANGLING.search(normal):  # pint's evaluator asserts (a traceback) on `kg/m^`, `kg*`, `m/(s*)`
        return UnitProblem("an operator with nothing after it")
    if _STACKED_POWER.search(normal):
        return UnitProblem("a power of a power, or an exponent that is not a number or a fraction such as "
                           "`(1/2)`")
    if any(len(m.group()) > 6 for m in _NUMBER.finditer(normal)):
        return UnitProblem("a number of more than six characters in a unit")
    if _LONG_EXPONENT.search(normal):  # `ohm^1e400`: pint would raise to a power of 400 digits
        return UnitProblem("a number in exponent notation beyond e99 in a unit")
    if _BIG_POWER.search(normal):
        return UnitProblem("a power above 99 in a unit")
    if _ZERO_POWER.search(normal):  # pint drops the unit and then looks it up (a KeyError)
        return UnitProblem("a power of zero in a unit: leave the unit out")
    if _NOT_A_NUMBER.search(normal):  # pint reads these as floats, which no unit converts
        return UnitProblem("`nan` and `inf` are not units")
    return None


_LONG_EXPONENT = re.compile(r"[0-9.][eE][+-]?\d{3}")
_BIG_POWER = re.compile(r"\^\s*\(?\s*[+-]?\s*(\d{3}|[0-9.]*[eE])")  # `^100`, `^1e31`: a power above 99
_ZERO_POWER = re.compile(r"\^\s*\(?\s*[+-]?\s*0+(\.0*)?\s*\)?(?![\d.])")
_NOT_A_NUMBER = re.compile(r"(?<![A-Za-z_])(nan|inf|infinity)(?![A-Za-z_0-9])", re.IGNORECASE)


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


# Modelica's (and FMI's) unit strings, the field's convention: factors joined by `.`, integer exponents after the
# name (`N.m`, `m/s2`, `kg.m2`, `s-1`), `Ohm` for the ohm.  Read as pint's spelling when pint's own fails.
_MODELICA = re.compile(r"[A-Za-z_°%]+(?:-?[0-9]+)?(?:[./][A-Za-z_°%]+(?:-?[0-9]+)?)*|1/[A-Za-z_°%]+(?:-?[0-9]+)?")
_MODELICA_FACTOR = re.compile(r"([A-Za-z_°%]+)(-?[0-9]+)?")


def modelica_spelling(text: str) -> str | None:
    """pint's spelling of a Modelica unit string (`N.m` -> `N*m`, `m/s2` -> `m/s^2`, `kOhm` -> `kohm`), or None
    when the text is not one or reads the same."""
    if not _MODELICA.fullmatch(text):
        return None

    def factor(found: re.Match) -> str:
        name = re.sub(r"Ohm$", "ohm", found.group(1))
        return name + (f"^{found.group(2)}" if found.group(2) else "")
    spelled = _MODELICA_FACTOR.sub(factor, text).replace(".", "*")
    return spelled if spelled != text else None


_PINT_PRODUCT = re.compile(r"(?:1|[A-Za-z_][A-Za-z0-9_]*(?:\^-?[0-9]+)?)(?:[*/][A-Za-z_][A-Za-z0-9_]*(?:\^-?[0-9]+)?)*")
_PINT_FACTOR = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?:\^(-?[0-9]+))?")
_MODELICA_NAMES = {"ohm": "Ohm", "kohm": "kOhm", "Mohm": "MOhm", "mohm": "mOhm"}


def in_modelica_spelling(text: str) -> str:
    """A unit as Modelica, and so FMI's importers, write it (`N*m` -> `N.m`, `m^3/s` -> `m3/s`, `ohm` ->
    `Ohm`); a unit that spelling cannot say (parentheses, a fractional power) as it is.  `modelica_spelling`
    reads it back."""
    if _MODELICA.fullmatch(text) and modelica_spelling(text) is None and "*" not in text and "^" not in text:
        return _MODELICA_NAMES.get(text, text)  # `V`, `rad/s`: the same in both
    if not _PINT_PRODUCT.fullmatch(text):
        return text

    def factor(found: re.Match) -> str:
        return _MODELICA_NAMES.get(found.group(1), found.group(1)) + (found.group(2) or "")
    return _PINT_FACTOR.sub(factor, text).replace("*", ".")


def _from_pint(registry, text: str, suggest: bool = True) -> Unit | UnitProblem:
    found = _from_pint_spelling(registry, text, suggest)
    alternative = modelica_spelling(text) if isinstance(found, UnitProblem) else None
    if alternative is not None:
        unit = _from_pint_spelling(registry, alternative, False)
        if isinstance(unit, Unit):
            return unit._replace(text=text)
    return found


def _from_pint_spelling(registry, text: str, suggest: bool = True) -> Unit | UnitProblem:
    import tokenize

    import pint

    try:
        unit = registry.parse_units(text)
    except pint.errors.UndefinedUnitError as error:
        names = error.unit_names if isinstance(error.unit_names, (list, tuple)) else [error.unit_names]
        name = str(names[0]) if names else text
        nearest = _nearest(registry, name) if suggest else ()
        # each suggestion as the whole unit it makes: `kN/mm` for `kN/mmm`, not `mm`
        within = re.compile(rf"(?<![A-Za-z_]){re.escape(name)}(?![A-Za-z_0-9])")
        whole = tuple(within.sub(near.replace("\\", "\\\\"), text, count=1) for near in nearest)
        return UnitProblem(f"unknown unit `{name}`", whole)
    except (pint.errors.PintError, ValueError, TypeError, AttributeError, SyntaxError, tokenize.TokenError,
            ZeroDivisionError, OverflowError, MemoryError, AssertionError, IndexError, KeyError) as error:
        # pint's parser asserts and indexes where an expression is malformed: any of these is its "no"
        return UnitProblem(f"not a unit expression{_why(error)}")
    try:
        dimensionality = dict(unit.dimensionality)
        exponents = []
        for key in _PINT_BASE:
            exponents.append(exponent(_exact(dimensionality.pop(key, 0))))
        if dimensionality:
            return UnitProblem(f"`{text}` is not a physical unit (its dimension has {', '.join(dimensionality)})")
        zero = registry.Quantity(Fraction(0), unit).to_base_units().magnitude
        base = registry.Quantity(Fraction(1), unit).to_base_units()
        one, radians = base.magnitude, _exact(dict(base.units._units).get("radian", 0))
    except (pint.errors.PintError, ValueError, TypeError, OverflowError, ZeroDivisionError, MemoryError) as error:
        return UnitProblem(f"`{text}` cannot be converted to SI{_why(error)}")
    return Unit(text, tuple(exponents), _exact(one - zero), _exact(zero), radians)


def _why(error: BaseException) -> str:
    """What pint's exception means, in pogc's words (its own text names Python's internals)."""
    if isinstance(error, ZeroDivisionError):
        return ": it divides by zero"
    if isinstance(error, (OverflowError, MemoryError)):
        return ": its numbers are too large"
    return ""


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
    # a prefix before a name in the wrong case: `kOhm` is pint's `kohm`, `mBar` its `mbar`
    prefixed = [name[:i] + lowered[name[i:].lower()] for i in range(1, min(len(name), 6))
                if name[i:].lower() in lowered and _is_unit(registry, name[:i] + lowered[name[i:].lower()])]
    close = [lowered[n] for n in difflib.get_close_matches(name.lower(), list(lowered), n=3, cutoff=0.75)]
    # a letter typed twice or one too many, a prefix before it included: `mmm` is `mm`, `kgg` is `kg`
    shorter = [name[:k] + name[k + 1:] for k in range(len(name))] if len(name) <= 12 else []
    shorter = [n for n in dict.fromkeys(shorter) if n and _is_unit(registry, n)]
    return tuple(dict.fromkeys(by_case + prefixed + close + shorter))[:3]


def _is_unit(registry, text: str) -> bool:
    try:
        registry.parse_units(text)
    except Exception:  # noqa: BLE001 - pint raises several kinds; any of them means "not a unit"
        return False
    return True


_OPENED: dict[tuple[str, str], _Store] = {}  # each store this process read, by its file and pint (`_Store.open`)


class _Store:
    """The answers pint gave, kept in pogc's private cache (a miss when anything about it is off)."""

    def __init__(self, path, key: str, units: dict[str, Unit]):
        self.path = path
        self.key = key
        self.units = units

    @classmethod
    def open(cls) -> _Store:
        """The store, read from its file once per process (a language server parses units at every keystroke):
        what this process adds is kept in it as it is written."""
        key = _pint_key()
        try:
            path = store_path(key)
        except PogError:  # no usable cache: pint is asked every time
            return cls(None, key, {})
        if (str(path), key) not in _OPENED:
            _OPENED[(str(path), key)] = cls(path, key, _read(path, key))
        return _OPENED[(str(path), key)]

    def keep(self, new: Mapping[str, Unit]) -> None:
        import json
        import tempfile

        units = {**self.units, **new}
        if self.path is None or not new or not self.key or len(units) > MAX_KEPT:
            return
        self.units = units
        record = {"version": _CACHE_VERSION, "pint": self.key,
                  "units": {t: [[str(e) for e in u.dimension], str(u.factor), str(u.offset), str(u.radians)]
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
        for text, (dimension, factor, offset, radians) in record["units"].items():
            exponents = tuple(exponent(e) for e in dimension)
            if len(exponents) != len(BASE) or screen(text) is not None:
                return {}
            units[text] = Unit(text, exponents, Fraction(factor), Fraction(offset), Fraction(radians))
        return units
    except (OSError, ValueError, TypeError, KeyError, AttributeError, ZeroDivisionError):
        return {}


def store_path(key: str | None = None):
    """The store of this install: one file per pint install and pogc install (`units-DIGEST.json`), so that
    two virtual environments on one machine, which share the private cache, never read each other's store
    as a miss and rewrite it in turn (#48: a `pogc check` then imported pint)."""
    import hashlib

    digest = hashlib.sha256((key if key is not None else _pint_key()).encode("utf-8", "surrogatepass")).hexdigest()
    return private_cache() / f"units-{digest[:24]}.json"


def _pint_key() -> str:
    """Which pint answered, for which pogc: pint's installed files' sizes and times (found without importing
    it) and pogc's own folder."""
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
    return f"{folder}|" + "|".join(parts) + f"|pogc:{os.path.dirname(os.path.dirname(os.path.abspath(__file__)))}"


# ---- a model's units: the table every later stage reads -----------------------------------

# pint's `pi` (its constants_en.txt): pint writes `deg` as pi/180 and `rpm` as pi/30 with this 50-digit pi, so a
# factor that is a small fraction of it is that fraction of the true pi
_PINT_PI = Fraction("3.1415926535897932384626433832795028841971693993751")


def pi_multiple(factor: Fraction) -> tuple[Fraction, int]:
    """`factor` as `r * pi^k`, k in (-1, 0, 1), with r a fraction of small terms where one exists."""
    for power_of_pi in (0, 1, -1):
        ratio = factor / _PINT_PI ** power_of_pi
        if ratio.denominator <= 1_000_000 and abs(ratio.numerator) <= 10 ** 15:
            return ratio, power_of_pi
    return factor, 0


WATT: Dimension = (1, 2, -3, 0, 0, 0, 0)


class UnitTable(NamedTuple):
    """Every unit a model writes, parsed, and its analogy (a base unit's index -> the dimension it stands for)."""

    units: Mapping[str, Unit]
    analogy: tuple[tuple[int, Dimension], ...] = ()
    analogy_texts: tuple[tuple[str, str], ...] = ()  # (`A`, `m^3/s`) as written
    pseudo_power: bool = False  # a chain carries a power that is not W (`chain gas [Pa*kg/s]`)

    @property
    def energies_in_joules(self) -> bool:
        """Whether the energy books are in J and W: the model writes units, and every chain carries watts."""
        return bool(self.units) and not self.pseudo_power

    def get(self, text: str) -> Unit | None:
        return self.units.get(text) if text else None

    def dimension(self, unit: Unit) -> Dimension:
        """A unit's dimension in the model's analogy (`[A] = [m^3/s]`: an ampere's exponent becomes m^3/s's)."""
        dimension = unit.dimension
        for index, meaning in self.analogy:
            exponent = dimension[index]
            if exponent:
                base = tuple(0 if k == index else e for k, e in enumerate(dimension))
                dimension = multiply(base, power(meaning, exponent))
        return dimension

    def conversion(self, given: Unit, declared: Unit) -> tuple[Fraction, Fraction] | None:
        """(a, b) such that a value v in `given` is `a v + b` in `declared`; None when their dimensions differ."""
        if self.dimension(given) != self.dimension(declared):
            return None
        return given.factor / declared.factor, (given.offset - declared.offset) / declared.factor


NO_UNITS = UnitTable({})


def conversion_into(table: UnitTable, declared_text: str, given_text: str, name: str) -> tuple[Fraction, Fraction]:
    """(a, b): a value v given in `given_text` (a command line's `250 kohm`) is `a v + b` in the unit `name` is
    declared in; ValueError naming both units when it is not a unit, `name` has none, or the dimensions differ."""
    given = parse_one(given_text)
    if isinstance(given, UnitProblem):
        close = f"; did you mean {', '.join(f'`{s}`' for s in given.suggestions)}?" if given.suggestions else ""
        raise ValueError(f"`{given_text}` is not a unit ({given.message}{close})")
    declared = table.get(declared_text)
    if declared is None:
        raise ValueError(f"`{name}` is declared without a unit, so its value is a plain number (give it without "
                         f"`{given_text}`, or declare the unit of `{name}`)")
    found = table.conversion(given, declared)
    if found is None:
        raise ValueError(f"`{given_text}` is in {dimension_text(table.dimension(given))}, but `{name}` is declared "
                         f"in [{declared.text}] ({dimension_text(table.dimension(declared))})")
    return found


def split_quantity(text: str) -> tuple[str, str]:
    """`250 kohm` or `250 [kohm]` -> (`250`, `kohm`); `2.5e-3` -> (`2.5e-3`, ``): a number, then an optional unit
    after a space (in brackets, as a model writes it, or bare)."""
    number, _, unit = text.strip().partition(" ")
    unit = unit.strip()
    if unit.startswith("[") and unit.endswith("]"):
        unit = unit[1:-1].strip()
    return number, unit
