"""Overrides: `--set NAME=VALUE` and the `NAME = VALUE` files `--set-file` reads (what `pogc fit -o` writes).

Read by splitting, never by evaluating: a value is a number literal (`pogc.ground.numbers`), so no
override from the command line or from a file ever reaches sympy's parser (docs/trust.md).  Light (no
NumPy): `pogc check` reads them.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from fractions import Fraction

from pogc.ground.diagnostics import Diagnostic, PogError, Span
from pogc.ground.numbers import number_from_text
from pogc.ground.units import UnitProblem, parse_one, screen, split_quantity

_VALUES = ("values are finite numbers such as `6`, `0.25` or `4.5e-4`, in the declared unit, or with a unit after "
           "a space: `250 kohm`, `2.5 l`, `1500 rpm`")


def parse_setting(text: str, option: str = "--set") -> tuple[str, Fraction | str]:
    """`NAME=VALUE` of `--set` (an instance's parameter by its dotted name, `c1.C_c`).  A value with a unit,
    `R_t=250 kohm`, stays text (`250 kohm`): `check`, which knows the declared unit, converts it."""
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or not _SETTING_NAME.fullmatch(name):
        raise PogError([Diagnostic("P502", f"`{option} {text}` is not of the form NAME=VALUE", None,
                                   hints=("for example `--set n=6`, `--set R_t=250` or `--set R_t=250 kohm`",))])
    number, unit = split_quantity(value)
    try:
        exact = number_from_text(number)
    except (ValueError, ZeroDivisionError) as why:
        raise PogError([Diagnostic("P502", f"{why} (in `{option} {text}`)", None, hints=(_VALUES,))]) from None
    if not unit:
        return name, exact
    problem = screen(unit)
    if problem is not None:
        raise PogError([Diagnostic("P502", f"`{unit[:40]}` is not a unit: {problem.message} (in `{option} {text}`)",
                                   None, hints=(_VALUES,))])
    return name, f"{number} {unit}"


def settings(items, option: str = "--set") -> dict[str, Fraction | str]:
    """Each `NAME=VALUE`, the last one of a name winning."""
    return dict(parse_setting(text, option) for text in items or ())


def values(items, unit_of: Callable[[str, str], tuple[Fraction, Fraction]] | None = None,
           option: str = "--input") -> dict[str, float]:
    """`NAME=VALUE` items as floats (`--input`, `--fix` and `--guess` of equilibrium and linearize).  A value with
    a unit is converted into the name's declared unit by `unit_of(name, unit)` (`Model.conversion`)."""
    found = {}
    for name, value in settings(items, option).items():
        if isinstance(value, str):
            number, unit = split_quantity(value)
            if unit_of is None:
                raise PogError([Diagnostic("P502", f"`{option} {name}={value}`: a unit is not taken here", None,
                                           hints=("give the number in the declared unit",))])
            a, b = unit_of(name, unit)
            found[name] = float(number_from_text(number) * a + b)
        else:
            found[name] = float(value)
    return found


def override_lines(names, estimates, lower, upper, banner: str, summary: str) -> str:
    """Values as the `NAME = VALUE` lines `--set-file` reads, with their intervals as comments."""
    lines = [f"# {banner}", f"# {summary}"]
    for name, value, low, high in zip(names, estimates, lower, upper):
        lines.append(f"{name} = {float(value)!r}  # [{low:.6g}, {high:.6g}]")
    return "\n".join(lines) + "\n"


_SETTING_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*")  # `c1.C_c`, as `--set` takes


def read_overrides(text: str, path: str) -> dict[str, str]:
    """`NAME = VALUE` lines (comments after `#`); a bad line, name or value is an error at its line and column.
    Read by splitting, not by a pattern: the work is linear in the line, whatever it holds."""
    def error(message: str, number: int, start: int, end: int, label: str, hint: str) -> PogError:
        return PogError([Diagnostic("P502", message, Span(path, number, start, number, end), label, (hint,))],
                        {path: text})

    found: dict[str, str] = {}
    for number, line in enumerate(text.split("\n"), 1):
        content = line.partition("#")[0].rstrip()
        if not content.strip():
            continue
        column = len(content) - len(content.lstrip()) + 1
        name, sep, value = content.partition("=")
        name, value = name.strip(), value.strip()
        if not sep or not value:
            raise error("an override is `NAME = VALUE`", number, column, len(content) + 1, "not NAME = VALUE",
                        "for example `R_t = 123.4`")
        if not _SETTING_NAME.fullmatch(name):
            raise error(f"`{name[:40]}` is not a name", number, column, column + len(name), "not a name",
                        "a parameter's name, an instance's with dots: `R_t`, `c1.C_c`")
        if name in found:
            raise error(f"`{name}` is set twice", number, column, column + len(name), "set again here",
                        "keep one line per name")
        after = content[content.index("=") + 1:]
        start = content.index("=") + 2 + len(after) - len(after.lstrip())  # the value's column
        number_text, unit = split_quantity(value)
        try:
            number_from_text(number_text)
        except (ValueError, ZeroDivisionError) as why:
            short = value if len(value) <= 40 else value[:40] + "…"
            raise error(str(why).replace(value, short), number, start, start + len(value), "not a number",
                        _VALUES) from None
        if unit:
            problem = screen(unit) or parse_one(unit)
            if isinstance(problem, UnitProblem):
                at = content.rindex(unit) + 1
                raise error(f"`{unit[:40]}` is not a unit: {problem.message}", number, at, at + len(unit),
                            "not a unit", _VALUES)
        found[name] = value
    return found
