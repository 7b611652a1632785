"""Operating points and linearisation: `Model` -> `Equilibrium`, `Model` (+ a point) -> `Linearization`.

The state equations are `L x' = F(x, u, t)` (for a linear model `F = A x + B u`)
with the kinematic states beside them, `theta' = rate(x, u)`.  An equilibrium
solves `F = 0` and `rate = 0` for the states, at given inputs and parameters:
exactly, by a linear solve, when `F` is linear in the states; otherwise by
Newton's method from the initial state.  Where the Jacobian is singular (a
free shaft with no friction has a line of equilibria) the states it leaves
free are named, and fixing them (`fixed=`, `--fix NAME=VALUE`) removes them
from the unknowns.  The linearisation at a point is
`dz' = A dz + B du`, `dy = C dz + D du` with `A = L^-1 dF/dz`, `B = L^-1 dF/du`,
differentiated symbolically and evaluated at the point; for a linear model
without kinematic states it is `L^-1 A`, `L^-1 B` exactly.  A kinematic state
is kept as a state of the linearisation, or averaged out over its period (the
engine's crank angle: see docs/control.md).  `linearize_symbolic` gives the
Jacobians before a point is put in.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import sympy as sp

from pogc.compiler.model import Model
from pogc.ground.diagnostics import Diagnostic, PogError
from pogc.semantics.expressions import TIME, is_matrix


@dataclass(frozen=True)
class Equilibrium:
    states: Mapping[str, float]  # every simulation state (energy and kinematic) at the operating point
    free: tuple[str, ...]  # states the equations leave undetermined (fixed at their initial value)
    inputs: Mapping[str, float]
    residual: float  # the largest |F| left, relative to the size of F's terms
    eigenvalues: tuple[complex, ...] = ()  # of the linearisation there, the largest real part first
    stability: str = ""  # "stable", "unstable", "marginal" or "not determined", with why (`classify`)


@dataclass(frozen=True)
class Linearization:
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    point: Mapping[str, float]
    averaged: Mapping[str, float] = field(default_factory=dict)  # kinematic states averaged out, with their period
    name: str = ""  # the model's

    def to_control(self):
        """The linearisation as a `control.StateSpace` (python-control), named after the model, with named
        states, inputs and outputs (so that `control.interconnect` finds its signals)."""
        import control

        named = {"name": self.name} if self.name else {}
        return control.ss(self.A, self.B, self.C, self.D, states=list(self.states), inputs=list(self.inputs),
                          outputs=list(self.outputs), **named)


def _fail(message: str, hint: str, code: str = "P507") -> PogError:
    return PogError([Diagnostic(code, message, None, hints=(hint,))])


def _rows(model: Model) -> list[sp.Expr]:
    """F of `L x' = F`, then the kinematic rates: in the states, inputs, parameters and time."""
    space = model.space
    return [model.inline(space.closed(r)) for r in space.rows] + [model.inline(r) for _, r in space.kinematic]


def jacobian(rows: Sequence[sp.Expr], symbols: Sequence[sp.Symbol]) -> sp.Matrix:
    """d rows / d symbols, each row by the symbols it reads (the entries that can be nonzero, not N x N),
    where the derivatives exist (sign(x)' is 0 away from 0, which sympy writes 2 DiracDelta(x))."""
    column = {symbol: k for k, symbol in enumerate(symbols)}
    found = sp.zeros(len(rows), len(symbols))
    for i, row in enumerate(rows):
        for symbol in sp.sympify(row).free_symbols & set(column):
            found[i, column[symbol]] = sp.diff(row, symbol)
    return found.replace(sp.DiracDelta, lambda *args: sp.Integer(0))


def _input_values(model: Model, inputs: Mapping[str, float] | None) -> dict[sp.Symbol, float]:
    given = dict(inputs or {})
    unknown = sorted(set(given) - set(model.inputs))
    if unknown:
        raise _fail(f"the model has no input `{unknown[0]}`", f"its inputs are {', '.join(model.inputs)}", "P503")
    values = {}
    for symbol, name in zip(model.space.inputs, model.inputs):
        values[symbol] = float(given[name]) if name in given else float(model.numeric_input_defaults[symbol])
    return values


def initial_values(model: Model) -> list[float]:
    """Every state's and kinematic state's initial value at the defaults."""
    numbers = {**model.numeric_input_defaults, **model.numeric_defaults}
    return [float(model.inline(sp.sympify(v)).xreplace(numbers)) for v in model.z_initial]  # an init may call a fn


def equilibrium(model: Model, inputs: Mapping[str, float] | None = None,
                fixed: Mapping[str, float] | None = None, iterations: int = 50,
                guess: Mapping[str, float] | None = None, classify: bool = True) -> Equilibrium:
    """The states where `L x' = 0` and the kinematic rates vanish, at the given inputs (else their defaults).

    Newton starts from the initial state, or from `guess` for the states it names; `classify` adds the
    eigenvalues of the linearisation at the point and what they say of its stability."""
    names = model.states + model.kinematic_states
    fixed = dict(fixed or {})
    start = dict(guess or {})
    for given, verb in ((fixed, "fix"), (start, "guess")):
        unknown = sorted(set(given) - set(names))
        if unknown:
            raise _fail(f"the model has no state `{unknown[0]}` to {verb}", f"its states are {', '.join(names)}",
                        "P503")
    u = _input_values(model, inputs)
    point = {**model.numeric_defaults, TIME: sp.Integer(0)}
    as_numbers = {symbol: sp.Float(value) for symbol, value in u.items()}  # sympy values: a row may be `u` itself
    rows = [sp.sympify(r).xreplace(point).xreplace(as_numbers) for r in _rows(model)]
    z = list(model.z)
    values = dict(zip(names, initial_values(model)))
    values.update({k: float(v) for k, v in start.items()})
    values.update({k: float(v) for k, v in fixed.items()})
    free_names = [n for n in names if n not in fixed]
    unknowns = [z[names.index(n)] for n in free_names]
    known = {z[names.index(n)]: sp.Float(values[n]) for n in names if n in fixed}
    rows = [r.xreplace(known) for r in rows]
    evaluate = sp.lambdify([unknowns], [rows, jacobian(rows, unknowns)], "numpy")
    solution = np.array([values[n] for n in free_names], dtype=float)
    system = _System(evaluate, len(rows), len(free_names))
    with np.errstate(all="ignore"):  # a law without a derivative at a point is caught below as not finite
        if not np.isfinite(system.residual(solution)).all():
            origin = "the guess" if start else "the initial state"
            raise _fail(f"the equations of `{model.name}` are not finite at {origin}: a law or an energy is not "
                        "defined there (a log or a division at zero)", "start elsewhere with --guess NAME=VALUE",
                        "P510")
        solution, free, residual = _newton(system, solution, free_names, iterations)
    if not np.isfinite(residual) or residual > 1e-9:
        origin = "the guess" if start else "the initial state"
        raise _fail(f"no equilibrium of `{model.name}` found from {origin}: |F| is still {residual:.3g} of the size "
                    "of its terms", "start elsewhere with --guess NAME=VALUE (a state's value near the point), give "
                    "other input values, or hold some states with --fix NAME=VALUE")
    # on a line of equilibria the point found is one of them: the least-squares steps do not move along the
    # free directions of a linear model (they keep their initial values); fix them to choose another
    values.update(zip(free_names, (float(v) for v in solution)))
    used = {n: u[s] for n, s in zip(model.inputs, model.space.inputs)}
    found = Equilibrium(values, free, used, residual)
    return replace(found, **_stability(model, values, used)) if classify else found


def _stability(model: Model, values: Mapping[str, float], inputs: Mapping[str, float]) -> dict:
    """The eigenvalues of A at the point and their verdict (Lyapunov's indirect method)."""
    try:
        A = linearize(model, values, inputs).A
    except PogError as error:
        return {"stability": f"not determined: {error.diagnostics[0].message}"}
    eigenvalues = sorted(np.linalg.eigvals(A).tolist(), key=lambda value: -value.real) if A.size else []
    if not eigenvalues:
        return {"stability": "not determined: no state"}
    largest = eigenvalues[0].real
    tolerance = 1e-9 * max(1.0, max(abs(value) for value in eigenvalues))
    if largest > tolerance:
        verdict = f"unstable: an eigenvalue of the linearisation has the real part {largest:.4g} > 0"
    elif largest < -tolerance:
        verdict = (f"stable: every eigenvalue of the linearisation has a negative real part (the slowest "
                   f"{largest:.4g})")
    else:
        verdict = ("marginal: an eigenvalue of the linearisation is on the imaginary axis (a kinematic state, "
                   "an undamped mode); the linearisation cannot tell")
    return {"eigenvalues": tuple(complex(v) for v in eigenvalues), "stability": verdict}


@dataclass(frozen=True)
class _System:
    """F(z) = 0 and its Jacobian, in the model's own units; the solver works in scaled ones."""

    evaluate: Callable[[np.ndarray], Any]  # z -> [F, J], lambdified
    rows: int
    unknowns: int

    def residual(self, z: np.ndarray) -> np.ndarray:
        return np.asarray(self.evaluate(z)[0], dtype=float).reshape(-1)

    def jacobian(self, z: np.ndarray, scale: np.ndarray) -> np.ndarray:
        """dF/dz at z; where a law has no derivative there (sqrt|p| at p = 0) at a point a little beside it, a
        millionth of each state's scale away: the equations' slope near the point, which Newton needs.  Each
        state moves by its own fraction of that (1 to 2 times it), so that a law of a difference (an orifice
        between two tanks at one pressure) is moved off its kink too."""
        spread = 1.0 + np.modf(0.6180339887498949 * np.arange(z.size))[0]
        for nudge in (0.0, 1e-6, 1e-3):
            at = z + nudge * scale * spread
            J = np.asarray(self.evaluate(at)[1], dtype=float).reshape(self.rows, self.unknowns)
            if np.isfinite(J).all():
                return J
        return J


def _column_scales(F: np.ndarray, J: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Each unknown's size, in its own units: its value where it has one, else what the equations say it must
    be to balance their other terms (|F_i| / |dF_i/dz_j|: a tank's pressure from the supply's, a pipe's flow
    from the pressure across its resistance), then, along equations that hold at the start, what balances
    the terms of unknowns already sized (a ladder's second cell from its first), else 1.  Only the last
    depends on the units the model is written in."""
    scale = np.abs(z).astype(float)
    magnitude = np.where(np.isfinite(J), np.abs(J), 0.0)
    # Residuals and derivatives at the rounding of their equation's terms are zeros: their ratio would be
    # noise (1e14 rad for a crank angle), and which of them round to exact zeros depends on the units.  So a
    # row counts for an unknown where the unknown weighs in it (its derivative over the row's size) within
    # 1e-8 of the row where it weighs most, a ratio the units do not change.
    size = np.maximum(np.max(magnitude * scale[None, :], axis=1, initial=0.0), np.abs(np.where(np.isfinite(F), F, 0)))
    significant = np.isfinite(F) & (np.abs(F) > 1e-12 * size)
    for j in np.flatnonzero(scale == 0):
        weight = np.where(size > 0, magnitude[:, j] / np.where(size > 0, size, 1.0), 0.0)
        column = np.where(weight >= 1e-8 * np.max(weight, initial=0.0), magnitude[:, j], 0.0)
        usable = (column > 0) & (np.abs(F) > 0) & significant
        if usable.any():
            scale[j] = float(np.max(np.abs(F[usable]) / column[usable]))
    for _ in range(len(scale)):  # one more unknown sized per pass at least, or none is left to size
        unsized = scale == 0
        if not unsized.any():
            break
        terms = magnitude * np.where(unsized, 0.0, scale)[None, :]  # each row's terms of the sized unknowns
        largest = np.max(terms, axis=1, initial=0.0)
        found = False
        for j in np.flatnonzero(unsized):
            usable = (magnitude[:, j] > 0) & (largest > 0)
            if usable.any():
                scale[j] = float(np.max(largest[usable] / magnitude[usable, j]))
                found = True
        if not found:
            break
    return np.where(scale > 0, scale, 1.0)


def _row_scales(F: np.ndarray, J: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Each equation's size: its largest term at the unknowns' scales (or its value), so that rows in Pa and
    rows in m^3/s weigh alike."""
    terms = np.where(np.isfinite(J), np.abs(J), 0.0) * scale[None, :]
    size = np.maximum(np.max(terms, axis=1, initial=0.0), np.abs(np.where(np.isfinite(F), F, 0.0)))
    return np.where(size > 0, size, 1.0)


def _newton(system: _System, guess: np.ndarray, names: Sequence[str], iterations: int):
    """Newton's method on the scaled equations (rows by their size, unknowns by theirs: nothing depends on the
    units the model is written in), with least-squares steps (a singular Jacobian names the free states)
    and halving.  Returns the point, the free states and the scaled residual there."""
    F = system.residual(guess)
    start_scale = _column_scales(F, system.jacobian(guess, np.ones_like(guess)), guess)
    rows = _row_scales(F, system.jacobian(guess, start_scale), start_scale)
    free: tuple[str, ...] = ()
    for _ in range(iterations):
        scale = np.maximum(start_scale, np.abs(guess))
        F = system.residual(guess)
        J = system.jacobian(guess, scale)
        if not (np.isfinite(F).all() and np.isfinite(J).all()):
            break
        rows = np.maximum(rows, _row_scales(F, J, scale))
        scaled = J * scale[None, :] / rows[:, None]
        if not (np.isfinite(scaled).all() and np.isfinite(F / rows).all()):
            break  # a point far out (a guess of 1e308): LAPACK would print and fail on what overflowed
        step, _, rank, _ = np.linalg.lstsq(scaled, -F / rows, rcond=None)
        if rank < len(names):
            free = _free_states(scaled, names)
        step = step * scale
        # halve the step until |F| decreases: Newton alone cycles on laws like sqrt|p| at their root
        size = np.max(np.abs(F / rows), initial=0.0)
        for _ in range(60):
            trial = system.residual(guess + step) / rows
            if np.all(np.isfinite(trial)) and np.max(np.abs(trial), initial=0.0) < size:
                break
            step = step / 2
        guess = guess + step
        if np.max(np.abs(step) / scale, initial=0.0) <= 1e-15 or size <= 1e-16:
            break
    F = system.residual(guess)
    scale = np.maximum(start_scale, np.abs(guess))
    rows = np.maximum(rows, _row_scales(F, system.jacobian(guess, scale), scale))
    return guess, free, float(np.max(np.abs(F) / rows, initial=0.0))


def _free_states(J: np.ndarray, names: Sequence[str]) -> tuple[str, ...]:
    """The states along the null space of the (scaled) Jacobian: what the equations leave undetermined."""
    _, singular, vt = np.linalg.svd(J)
    rank = int(np.sum(singular > 1e-10 * max(1.0, float(singular[0]) if singular.size else 1.0)))
    null = vt[rank:]
    return tuple(n for k, n in enumerate(names) if np.any(np.abs(null[:, k]) > 1e-8)) if null.size else ()


def _chosen(model: Model, input_names: Sequence[str] | None, output_names: Sequence[str] | None
            ) -> tuple[list[str], list[str], dict[str, sp.Expr]]:
    chosen_inputs = list(input_names) if input_names is not None else list(model.inputs)
    for name in chosen_inputs:
        if name not in model.inputs:
            raise _fail(f"the model has no input `{name}`", f"its inputs are {', '.join(model.inputs)}", "P503")
    known_outputs = dict(_outputs(model))
    chosen_outputs = list(output_names) if output_names is not None else list(known_outputs)
    for name in chosen_outputs:
        if name not in known_outputs:
            raise _fail(f"the model has no output `{name}`", f"its outputs are {', '.join(known_outputs)}", "P503")
    return chosen_inputs, chosen_outputs, known_outputs


def _averaged(model: Model, average: Mapping[str, float] | None) -> dict[str, float]:
    chosen = dict(average or {})
    for name, period in chosen.items():
        if name not in model.kinematic_states:
            raise _fail(f"`{name}` is not a kinematic state of `{model.name}`", "only a kinematic state (a crank "
                        "angle) can be averaged out: " + (", ".join(model.kinematic_states) or "this model has none"),
                        "P503")
        if not (np.isfinite(period) and period > 0):
            raise _fail(f"the period of `{name}` must be a positive number, not {period:g}", "for example "
                        f"--average {name}=12.566370614359172 (4 pi)", "P502")
    if len(chosen) > 1:
        raise _fail("only one kinematic state can be averaged out at a time", "average the fastest one", "P502")
    return chosen


AVERAGE_SAMPLES = 360  # equally spaced angles: the trapezoid rule, spectrally accurate for a smooth periodic A


def linearize(model: Model, at: Mapping[str, float] | str = "initial", inputs: Mapping[str, float] | None = None,
              input_names: Sequence[str] | None = None, output_names: Sequence[str] | None = None,
              average: Mapping[str, float] | None = None) -> Linearization:
    """`dz' = A dz + B du, dy = C dz + D du` at a point: "initial", "equilibrium" or a mapping of the states.

    `average={"theta": period}` averages A, B, C, D over one period of that kinematic state (the mean over
    `AVERAGE_SAMPLES` equally spaced values, the other states at the point) and leaves it out of the states:
    a mean-value model, for a controller slower than one cycle.
    """
    names = model.states + model.kinematic_states
    u = _input_values(model, inputs)
    averaged = _averaged(model, average)
    if at == "equilibrium":
        point_values = dict(equilibrium(model, inputs, classify=False).states)
    elif at == "initial":
        point_values = dict(zip(names, initial_values(model)))
    elif isinstance(at, Mapping):
        missing = [n for n in names if n not in at and n not in averaged]
        if missing:
            raise _fail(f"the point does not give the state `{missing[0]}`", "give every state, or use "
                        "`initial` or `equilibrium`", "P502")
        point_values = {n: float(at.get(n, 0.0)) for n in names}
    else:
        raise _fail(f"unknown point `{at}`", "use initial, equilibrium or a state file", "P502")
    z = list(model.z)
    point = {**{s: sp.Float(point_values[n]) for s, n in zip(z, names) if n not in averaged},
             **{k: sp.Float(v) for k, v in u.items()}, **model.numeric_defaults,
             TIME: sp.Integer(0)}
    if model.space.nonlinear is None and not model.kinematic_states:
        return _linear_linearization(model, point, point_values, input_names, output_names)
    general = linearize_symbolic(model, input_names, output_names)
    scale = general.L.xreplace(point).inv()  # L is constant (P408), the kinematic rows have 1
    symbolic = [scale * general.A.xreplace(point), scale * general.B.xreplace(point), general.C.xreplace(point),
                general.D.xreplace(point)]
    shapes = [m.shape for m in symbolic]
    if averaged:
        ((name, period),) = averaged.items()
        symbolic, keep = _average(symbolic, shapes, z[names.index(name)], period), \
            [k for k, other in enumerate(names) if other != name]
    else:
        symbolic = [_real_array(m, shape) for m, shape in zip(symbolic, shapes)]
        keep = list(range(len(names)))
    A, B, C, D = symbolic
    A, B, C = A[np.ix_(keep, keep)], B[keep, :], C[:, keep]
    _refuse_not_finite({"A": A, "B": B, "C": C, "D": D}, "a law or an energy is not differentiable there (a sign "
                       "or an absolute value at zero): choose another point")
    kept = tuple(names[k] for k in keep)
    return Linearization(kept, general.inputs, general.outputs, A, B, C, D,
                         {k: v for k, v in point_values.items() if k in kept}, averaged, model.name)


def _linear_linearization(model: Model, point: Mapping, point_values: Mapping[str, float],
                          input_names: Sequence[str] | None, output_names: Sequence[str] | None) -> Linearization:
    """A linear model's linearisation, `L^-1 A`, `L^-1 B` and its outputs' C, D, from the nonzero entries of its
    matrices: no dense symbolic matrix of N x N zeros is built (quadratic in the states, #50)."""
    chosen_inputs, chosen_outputs, known_outputs = _chosen(model, input_names, output_names)
    columns = [model.inputs.index(n) for n in chosen_inputs]
    L, A, B_all = (sparse_numbers(model, name, point) for name in ("L", "A", "B"))
    B = B_all[:, columns]
    z = list(model.z)
    u_symbols = [model.space.inputs[k] for k in columns]
    y = [model.inline(known_outputs[name]) for name in chosen_outputs]
    C = _real_array(jacobian(y, z).xreplace(point), (len(y), len(z)))
    D = _real_array(jacobian(y, u_symbols).xreplace(point), (len(y), len(u_symbols)))
    _refuse_not_finite({"L": L, "A": A, "B": B, "C": C, "D": D}, "a parameter's value is not a finite real there (it "
                       "overflows a double, or a root or a logarithm of a negative value): rescale the units")
    try:
        A, B = np.linalg.solve(L, A), np.linalg.solve(L, B)
    except np.linalg.LinAlgError:
        raise _fail("the energy matrix L is singular at this point", "check the energy coefficients' values",
                    "P510") from None
    _refuse_not_finite({"A": A, "B": B}, "a parameter's value overflows a double there: rescale the units")
    names = model.states
    return Linearization(names, tuple(chosen_inputs), tuple(chosen_outputs), A, B, C, D,
                         {k: v for k, v in point_values.items() if k in names}, {}, model.name)


def _refuse_not_finite(matrices: Mapping[str, np.ndarray], hint: str) -> None:
    """P510 for the first of the named matrices with an entry that is not finite."""
    for what, matrix in matrices.items():
        if not np.isfinite(matrix).all():
            raise _fail(f"the linearisation's {what} is not finite at this point", hint, "P510")


def sparse_numbers(model: Model, name: str, point: Mapping) -> np.ndarray:
    """One of the model's matrices at a point as doubles, from its nonzero entries only (a dense matrix of
    sympy zeros is quadratic in the states to build and to substitute); nan where an entry is not a finite
    real there, for the caller to refuse."""
    sparse = model.sparse(name)
    numeric = np.zeros(sparse.shape)
    for i, j, value in sparse.nonzeros:
        try:
            numeric[i, j] = _real(model.inline(sp.sympify(value)).xreplace(point))
        except (TypeError, ValueError):  # a min or max of a value that is not real there
            numeric[i, j] = float("nan")
    return numeric


def _real(entry: sp.Expr) -> float:
    value = entry.evalf()
    return float(value) if value.is_real and value.is_finite else float("nan")


def _real_array(matrix: sp.MatrixBase, shape) -> np.ndarray:
    """A matrix of numbers as floats; an entry that is not a real number (`log(0)`, `1/0`, a complex value)
    is nan, which the caller refuses as not finite."""
    return np.array([_real(entry) for entry in matrix], dtype=float).reshape(shape)


def _average(matrices: list[sp.Matrix], shapes, angle: sp.Symbol, period: float) -> list[np.ndarray]:
    """Each matrix, a function of `angle` alone, averaged over [0, period)."""
    evaluate = sp.lambdify([angle], [sp.Matrix(m) for m in matrices], "numpy")
    totals = [np.zeros(shape) for shape in shapes]
    with np.errstate(all="ignore"):  # caught as not finite by the caller
        for value in np.arange(AVERAGE_SAMPLES) * (period / AVERAGE_SAMPLES):
            for total, sample, shape in zip(totals, evaluate(float(value)), shapes):
                total += np.asarray(sample, dtype=float).reshape(shape)
    return [total / AVERAGE_SAMPLES for total in totals]


@dataclass(frozen=True)
class SymbolicLinearization:
    """`L dx' = A dz + B du`, `dy = C dz + D du` with the entries in the states, inputs and parameters: the
    Jacobians at a general point (L is not inverted: an inverse of a full L blows up symbolically)."""

    states: tuple[str, ...]
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    L: sp.ImmutableMatrix  # the energy matrix, with 1 on the diagonal for the kinematic states
    A: sp.ImmutableMatrix
    B: sp.ImmutableMatrix
    C: sp.ImmutableMatrix
    D: sp.ImmutableMatrix


def linearize_symbolic(model: Model, input_names: Sequence[str] | None = None,
                       output_names: Sequence[str] | None = None) -> SymbolicLinearization:
    """The linearisation before any point is put in; for a linear model A and B are the model's own."""
    chosen_inputs, chosen_outputs, known_outputs = _chosen(model, input_names, output_names)
    z = list(model.z)
    u_symbols = [model.space.inputs[model.inputs.index(n)] for n in chosen_inputs]
    rows = _rows(model)
    n = len(model.states)
    L = sp.Matrix(model.L)
    L = sp.diag(L, sp.eye(len(z) - n)) if len(z) > n else L
    y = [model.inline(known_outputs[name]) for name in chosen_outputs]
    return SymbolicLinearization(model.states + model.kinematic_states, tuple(chosen_inputs), tuple(chosen_outputs),
                                 sp.ImmutableMatrix(L), sp.ImmutableMatrix(jacobian(rows, z)),
                                 sp.ImmutableMatrix(jacobian(rows, u_symbols)).reshape(len(z), len(u_symbols)),
                                 sp.ImmutableMatrix(jacobian(y, z)).reshape(len(y), len(z)),
                                 sp.ImmutableMatrix(jacobian(y, u_symbols)).reshape(len(y), len(u_symbols)))


def _outputs(model: Model) -> list[tuple[str, sp.Expr]]:
    """y_<input> (what each source sees), then the named outputs, in the states, inputs and parameters."""
    found = [(f"y_{name}", model.space.closed(v)) for name, v in zip(model.inputs, model.y)]
    for output in model.outputs:
        values = list(output.value) if is_matrix(output.value) else [output.value]
        found += [(output.name if len(values) == 1 else f"{output.name}[{k}]", v) for k, v in enumerate(values)]
    return found
