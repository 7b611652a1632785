"""The integration methods: one record per method, in one table.

Everything that names a method reads it here: the `--method` choices and their help (every command
that simulates), the C library's method codes (`pogc.running.runtime`) and the docs' list.  Light on purpose
(no NumPy): the command line's options are built from it before anything heavy is imported.  The
generated simulators (templates/python, templates/c) implement each method under the same name.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Method:
    """One integration method: its name, its help, its code in the C library."""

    name: str
    summary: str  # one phrase of `--method` help
    c_code: int   # the `method` argument of the generated C library's run functions
    fixed_step: bool


METHODS: dict[str, Method] = {method.name: method for method in (
    Method("rk4", "fixed step", 0, True),
    Method("midpoint", "fixed step, exact power balance for quadratic energies", 1, True),
    Method("gradient", "fixed step, discrete gradient: exact balance for any stored energy; the midpoint rule on "
                       "a linear model", 3, True),
    Method("adaptive", "Dormand-Prince 5(4)", 2, False),
)}


def method_names() -> tuple[str, ...]:
    return tuple(METHODS)


def method_help() -> str:
    """The methods with what each is, for `--method`'s help."""
    return ", ".join(f"{method.name} ({method.summary})" for method in METHODS.values())


def scheme_for(nonlinear: bool, method: str) -> str:
    """The method the generated simulator runs: for quadratic energies (a linear model) the discrete
    gradient is the midpoint rule itself, which the linear simulators implement directly."""
    return "midpoint" if method == "gradient" and not nonlinear else method
