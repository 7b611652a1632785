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


# The most states (energy and kinematic) whose simulators solve dense N x N systems: the Python target's matrices
# and linear solves, the C target's implicit steps, the RK4 step check's Jacobian.  A dense matrix is 8 N^2 bytes
# (80 GB at 100 000 states) and its LU N^3/3 operations; past this the Python target's matrices are
# scipy.sparse and its midpoint step solves them sparsely, the C target's implicit steps refuse, and the step
# check takes Jacobian-vector products (docs/simulators.md, "Large models").
DENSE_MOST = 1000

# The most states whose C runs fit a thread's usual stack (8 MB): the generated C keeps its work arrays there
# (some 25 arrays of the states on the deepest path, the adaptive method's), so past this `pogc` calls a run on
# a thread of its own with a stack sized to the model.
STACK_MOST = 10_000


def method_names() -> tuple[str, ...]:
    return tuple(METHODS)


def method_help() -> str:
    """The methods with what each is, for `--method`'s help."""
    return ", ".join(f"{method.name} ({method.summary})" for method in METHODS.values())


def scheme_for(nonlinear: bool, method: str) -> str:
    """The method the generated simulator runs: for quadratic energies (a linear model) the discrete
    gradient is the midpoint rule itself, which the linear simulators implement directly."""
    return "midpoint" if method == "gradient" and not nonlinear else method
