"""Overrides: `--set NAME=VALUE` and the `NAME = VALUE` files `--set-file` reads (what `pogc fit -o` writes).

Read by splitting, never by evaluating: a value is a number literal (`pogc.language.numbers`), so no
override from the command line or from a file ever reaches sympy's parser (docs/trust.md).  Light (no
NumPy): `pogc check` reads them.
"""

from __future__ import annotations

import re
from fractions import Fraction

from .language.diagnostics import Diagnostic, PogError, Span
from .language.numbers import number_from_text


def parse_setting(text: str) -> tuple[str, Fraction]:
    """`NAME=VALUE` of `--set` (an instance's parameter by its dotted name, `c1.C_c`)."""
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or not _SETTING_NAME.fullmatch(name):
        raise PogError([Diagnostic("P502", f"`--set {text}` is not of the form NAME=VALUE", None,
                                   hints=("for example `--set n=6` or `--set R_t=250`",))])
    try:
        return name, number_from_text(value)
    except (ValueError, ZeroDivisionError) as why:
        raise PogError([Diagnostic("P502", f"{why} (in `--set {text}`)", None,
                                   hints=("values are finite numbers such as `6`, `0.25` or `4.5e-4`",))]) from None


def settings(items) -> dict[str, Fraction]:
    """Each `NAME=VALUE`, the last one of a name winning."""
    return dict(parse_setting(text) for text in items or ())


def values(items) -> dict[str, float]:
    """`NAME=VALUE` items as floats (`--input` and `--fix` of equilibrium and linearize)."""
    return {name: float(value) for name, value in settings(items).items()}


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
        try:
            number_from_text(value)
        except (ValueError, ZeroDivisionError) as why:
            short = value if len(value) <= 40 else value[:40] + "…"
            raise error(str(why).replace(value, short), number, start, start + len(value), "not a number",
                        "values are finite numbers such as `6`, `0.25` or `4.5e-4`") from None
        found[name] = value
    return found
