"""Numbers written as text (a literal of the language, a command-line value): checked, then made exact.

Light on purpose (no sympy, no lark): the command line and a warm run read numbers before the compiler
is imported.
"""

from __future__ import annotations

import math
import re
import sys
from fractions import Fraction
from typing import NamedTuple

from pogc.ground.limits import DEFAULT_LIMITS, Limits

_LITERAL = re.compile(r"(?P<whole>[0-9]*)(?:\.(?P<fraction>[0-9]*))?(?:[eE](?P<exponent>[+-]?[0-9]+))?")


def number_problem(text: str, limits: Limits) -> tuple[str, str, str, str] | None:
    """Why a number literal is refused (code, message, label, limit), or None.

    Checked on the text, before any conversion: `Fraction("1e999999999")`
    would build a billion-digit integer.
    """
    parts = _LITERAL.fullmatch(text)
    if parts is None:
        return None  # not a decimal literal: left to the grammar
    whole, fraction = parts["whole"] or "", parts["fraction"] or ""
    exponent_text = parts["exponent"] or "0"
    if len(whole) + len(fraction) > limits.number_digits:
        return ("P605", f"number literal with {len(whole) + len(fraction):_} digits", "too many digits",
                "number_digits")
    if len(exponent_text.lstrip("+-").lstrip("0")) > 6:
        return "P606", "number literal far beyond the double range", "exponent too large", "number_exponent"
    significant = (whole + fraction).lstrip("0")
    if not significant:
        return None  # zero, however written
    leading = len(whole.lstrip("0")) - 1 if whole.lstrip("0") else -(len(fraction) - len(fraction.lstrip("0")) + 1)
    magnitude = int(exponent_text) + leading
    if magnitude < -limits.number_exponent:
        if float(text) != 0.0:
            return None  # a subnormal double (down to 4.9e-324): small, but a double
        return ("P606", f"number literal of magnitude 1e{magnitude} is below the smallest double: it would be 0",
                "too small for a double", "number_exponent")
    if magnitude > limits.number_exponent:
        return ("P606", f"number literal of magnitude 1e{magnitude} is beyond the double range",
                "cannot be a double", "number_exponent")
    return None


_DECIMAL = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
_RATIO = re.compile(r"([+-]?[0-9]+)\s*/\s*([0-9]+)")


def number_from_text(text: str, limits: Limits = DEFAULT_LIMITS) -> Fraction:
    """A number written on the command line (`250`, `-4.5e-4`, `1/3`) as an exact, finite fraction.

    The text is checked before it is converted (`1e999999999` would take
    forever to build) and the value must be a finite double; `ValueError` says why not.
    """
    text = text.strip()
    ratio = _RATIO.fullmatch(text)
    if ratio is not None:
        top, bottom = ratio.groups()
        if max(len(top), len(bottom)) > limits.number_digits:
            raise ValueError(f"`{text}` has more than {limits.number_digits} digits")
        if int(bottom) == 0:
            raise ValueError(f"`{text}` divides by zero")
        value = Fraction(int(top), int(bottom))
    elif _DECIMAL.fullmatch(text):
        problem = number_problem(text.lstrip("+-"), limits)
        if problem is not None:
            raise ValueError(f"`{text}`: {problem[1]}")
        value = Fraction(text)
    else:
        raise ValueError(f"`{text}` is not a number")
    return finite(value, text)


def finite(value: Fraction, text: str = "") -> Fraction:
    if abs(value) > Fraction(sys.float_info.max):
        raise ValueError(f"`{text or value}` is beyond the double range")
    return value


class Bound(NamedTuple):
    """What a parameter's (or an input's) value may be: its declared sign (`positive`, `nonnegative`, `real`),
    and `factor`, `offset` that take a value in its declared unit into SI, where it must still be a double."""

    sign: str = "real"
    factor: float = 1.0
    offset: float = 0.0

    def problem(self, value: float) -> str | None:
        """Why `value` (in the declared unit) is refused, or None."""
        if not math.isfinite(value):
            return f"{value:g} is not a finite number"
        if not math.isfinite(value * self.factor + self.offset):
            return f"{value:g} is beyond the double range once in SI units"
        if self.sign == "positive" and not value > 0:  # the sign of the value as declared, as `--set` checks it
            return f"it is declared `positive`, and {value:g} is not"
        if self.sign == "nonnegative" and value < 0:
            return f"it is declared `nonnegative`, and {value:g} is negative"
        return None
