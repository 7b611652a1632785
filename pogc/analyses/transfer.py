"""Transfer functions: `H(s) = C (s L - A)⁻¹ B + D` between chosen inputs and outputs (docs/control.md).

For a linear model the matrices are the model's own, with the parameters as symbols; for a nonlinear one,
those of its linearisation at a point (numbers).  No symbolic inverse is formed: each entry is a ratio of
two determinants over the polynomial ring in `s` and the parameters,

    H_ij(s) = det([s L - A, B_j; -C_i, D_ij]) / det(s L - A),

each row first freed of its denominators (a conductance `1/R` makes the row's entries polynomials), and
each determinant taken fraction-free (sympy's `DomainMatrix`, Bareiss), so the work stays in polynomials;
the ratio is then reduced by its common factors.  At the parameters' defaults the poles, zeros and DC gain
follow numerically, and the frequency response for a Bode plot.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import mpmath
import numpy as np
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from pogc.analyses.operating import linearize, linearize_symbolic
from pogc.compiler.model import Model
from pogc.ground.diagnostics import Diagnostic, PogError

S = sp.Symbol("s")


@dataclass(frozen=True)
class TransferFunction:
    """One entry: its input and output, `numerator / denominator` in `s`, and at the defaults its
    coefficients (highest power first), poles, zeros and DC gain."""

    input: str
    output: str
    numerator: sp.Expr
    denominator: sp.Expr
    numeric_numerator: tuple[float, ...]
    numeric_denominator: tuple[float, ...]
    poles: tuple[complex, ...]
    zeros: tuple[complex, ...]
    dc_gain: float
    exact_numerator: tuple[sp.Rational, ...] = ()  # the coefficients at the defaults, exactly (highest first)
    exact_denominator: tuple[sp.Rational, ...] = ()

    @property
    def expression(self) -> sp.Expr:
        return self.numerator / self.denominator

    def response(self, omega: Sequence[float] | np.ndarray) -> np.ndarray:
        """H(jω) at the defaults.  A ladder's degree-40 polynomials span a hundred decades of coefficients,
        where a float Horner sum cancels to nothing: they are summed at 60 digits from their exact values."""
        with mpmath.workdps(60):
            top = [mpmath.mpf(c.p) / c.q for c in self.exact_numerator] or [mpmath.mpf(c) for c in
                                                                            self.numeric_numerator]
            bottom = [mpmath.mpf(c.p) / c.q for c in self.exact_denominator] or [mpmath.mpf(c) for c in
                                                                                 self.numeric_denominator]
            values = [complex(mpmath.polyval(top, 1j * mpmath.mpf(float(w)))
                              / mpmath.polyval(bottom, 1j * mpmath.mpf(float(w)))) for w in np.ravel(omega)]
        return np.array(values, dtype=complex)


@dataclass(frozen=True)
class TransferMatrix:
    """H(s) of a model between its chosen inputs and outputs, with the characteristic polynomial."""

    model: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    determinant: sp.Expr  # det(s L - A)
    entries: tuple[TransferFunction, ...]  # by output, then input
    symbolic: bool  # the parameters are symbols (a linear model); else the numbers of a linearisation
    point: str  # "" for a linear model, else where it was linearised

    def entry(self, input_name: str, output_name: str) -> TransferFunction:
        return next(e for e in self.entries if e.input == input_name and e.output == output_name)

    def to_control(self):
        """The numeric transfer functions as a python-control `TransferFunction` (outputs × inputs)."""
        import control

        rows = [[list(self.entry(i, o).numeric_numerator) for i in self.inputs] for o in self.outputs]
        dens = [[list(self.entry(i, o).numeric_denominator) for i in self.inputs] for o in self.outputs]
        return control.tf(rows, dens, inputs=list(self.inputs), outputs=list(self.outputs), name=self.model)


def _fail(message: str, hint: str, code: str = "P503") -> PogError:
    return PogError([Diagnostic(code, message, None, hints=(hint,))])


def _exact(matrix: sp.Matrix) -> sp.Matrix:
    """Floats as the exact decimals they print as, so that the determinants stay over the rationals."""
    floats = {f: sp.Rational(repr(float(f))) for f in matrix.atoms(sp.Float)}
    return matrix.xreplace(floats) if floats else matrix


def _polynomial_rows(rows: list[list[sp.Expr]]) -> tuple[list[list[sp.Expr]], sp.Expr]:
    """Each row times the least common multiple of its entries' denominators, and the product of those."""
    scaled, scale = [], sp.Integer(1)
    for row in rows:
        parts = [sp.fraction(sp.together(entry)) for entry in row]
        common = sp.lcm([den for _, den in parts]) if parts else sp.Integer(1)
        scaled.append([sp.expand(sp.cancel(num * common / den)) for num, den in parts])
        scale *= common
    return scaled, scale


def _determinant(rows: list[list[sp.Expr]]) -> sp.Expr:
    if not rows:
        return sp.Integer(1)
    matrix = DomainMatrix.from_list_sympy(len(rows), len(rows), rows)
    return matrix.domain.to_sympy(matrix.det())


def _exact_coefficients(poly: sp.Expr, defaults: Mapping[sp.Symbol, sp.Expr]) -> tuple[sp.Rational, ...]:
    exact = {k: sp.Rational(repr(float(v))) if isinstance(v, sp.Float) else v for k, v in defaults.items()}
    value = sp.expand(poly.xreplace(exact))
    coefficients = sp.Poly(value, S).all_coeffs() if value.has(S) else [value]
    return tuple(sp.Rational(c) for c in coefficients)


def _roots(coefficients: tuple[sp.Rational, ...]) -> tuple[complex, ...]:
    """The roots, found on the polynomial in `s / σ` (σ the geometric mean of their sizes, from the first and
    last coefficients) whose coefficients are of one size: np.roots on the raw ones loses a ladder's poles."""
    values = list(coefficients)
    while values and values[0] == 0:
        values.pop(0)
    trailing = 0
    while values and values[-1] == 0:
        values.pop()
        trailing += 1
    zeros_at_origin = [0j] * trailing
    degree = len(values) - 1
    if degree < 1:
        return tuple(zeros_at_origin)
    sigma = sp.Abs(values[-1] / values[0]) ** sp.Rational(1, degree)
    sigma_value = float(sigma.evalf(30))
    balanced = [float((c * sp.Float(sigma_value, 30) ** (degree - k)) / values[0]) for k, c in enumerate(values)]
    found = [complex(r) * sigma_value for r in np.roots(balanced)] + zeros_at_origin
    return tuple(sorted(found, key=lambda r: (r.real, r.imag)))


def _matrices(model: Model, inputs: Sequence[str] | None, outputs: Sequence[str] | None,
              at: Mapping[str, float] | str | None):
    """L, A, B, C, D (sympy) and the chosen names; an output may also be a state (C a unit row)."""
    states = list(model.states + model.kinematic_states)
    wanted_outputs = list(outputs) if outputs is not None else None
    state_outputs = [o for o in wanted_outputs or () if o in states]
    other_outputs = [o for o in wanted_outputs or () if o not in states] if wanted_outputs is not None else None
    moving = set(model.z) & (sp.Matrix(model.A).free_symbols | sp.Matrix(model.B).free_symbols)
    if at is None and not model.is_nonlinear_model and not moving:  # (a gain of a kinematic state moves too)
        general = linearize_symbolic(model, inputs, other_outputs)
        L, A, B = sp.Matrix(general.L), sp.Matrix(general.A), sp.Matrix(general.B)
        C, D = sp.Matrix(general.C), sp.Matrix(general.D)
        chosen_inputs, chosen_outputs = list(general.inputs), list(general.outputs)
        point = ""
    else:
        where: Mapping[str, float] | str = "initial" if at is None else at
        lin = linearize(model, where, input_names=inputs, output_names=other_outputs)
        states = list(lin.states)
        L = sp.eye(len(states))
        A, B, C, D = (sp.Matrix(np.asarray(m, dtype=float).tolist()) if np.size(m) else sp.zeros(*np.shape(m))
                      for m in (lin.A, lin.B, lin.C, lin.D))
        A, B = A.reshape(len(states), len(states)), B.reshape(len(states), len(lin.inputs))
        C, D = C.reshape(len(lin.outputs), len(states)), D.reshape(len(lin.outputs), len(lin.inputs))
        chosen_inputs, chosen_outputs = list(lin.inputs), list(lin.outputs)
        point = where if isinstance(where, str) else "the given point"
    if wanted_outputs is not None:  # the states asked for, in the order asked
        rows_C, rows_D, names = [], [], []
        for name in wanted_outputs:
            if name in state_outputs:
                unit = sp.zeros(1, len(states))
                unit[states.index(name)] = 1
                rows_C.append(unit)
                rows_D.append(sp.zeros(1, B.shape[1]))
            else:
                k = chosen_outputs.index(name)
                rows_C.append(C[k, :])
                rows_D.append(D[k, :])
            names.append(name)
        C = sp.Matrix.vstack(*rows_C) if rows_C else sp.zeros(0, len(states))
        D = sp.Matrix.vstack(*rows_D) if rows_D else sp.zeros(0, B.shape[1])
        chosen_outputs = names
    return L, A, B, C, D, chosen_inputs, chosen_outputs, point


def transfer(model: Model, inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None,
             at: Mapping[str, float] | str | None = None, numeric: bool = False) -> TransferMatrix:
    """H(s) from each of `inputs` (default: all) to each of `outputs` (default: what each source sees and
    the named outputs; a state's name is an output too).  `at`: linearise there first ("initial",
    "equilibrium", a point) — a nonlinear model is linearised at its initial state when `at` is not given.
    `numeric`: the parameters take their defaults first (exact where they are), so that a model of many
    parameters (the engine's) gives its polynomials in `s` alone, quickly."""
    if outputs is not None:
        known = set(model.states + model.kinematic_states) | {f"y_{u}" for u in model.inputs} | \
            {o.name for o in model.outputs}
        for name in outputs:
            if name not in known and not any(name.startswith(f"{o.name}[") for o in model.outputs):
                raise _fail(f"the model has no output or state `{name}`",
                            "an output is a state, `y_INPUT` (what a source sees) or a named output: "
                            + ", ".join(sorted(known)[:12]))
    L, A, B, C, D, chosen_inputs, chosen_outputs, point = _matrices(model, inputs, outputs, at)
    if numeric:
        defaults = {k: sp.Rational(repr(float(v))) if isinstance(v, sp.Float) else v
                    for k, v in model.numeric_defaults.items()}
        L, A, B, C, D = (m.xreplace(defaults) for m in (L, A, B, C, D))
    L, A, B, C, D = (_exact(m) for m in (L, A, B, C, D))
    n = A.shape[0]
    M = (S * L - A).as_mutable()
    base = [[M[i, j] for j in range(n)] for i in range(n)]
    scaled, scale = _polynomial_rows(base)
    determinant = sp.cancel(_determinant(scaled) / scale)
    defaults = dict(model.numeric_defaults)
    entries: list[TransferFunction] = []
    for i, output in enumerate(chosen_outputs):
        for j, input_name in enumerate(chosen_inputs):
            bordered = [row + [B[k, j]] for k, row in enumerate(base)] + [[-C[i, k] for k in range(n)] + [D[i, j]]]
            rows, bordered_scale = _polynomial_rows(bordered)
            ratio = sp.cancel(_determinant(rows) / bordered_scale / determinant)
            numerator, denominator = sp.fraction(ratio)
            numerator, denominator = sp.collect(sp.expand(numerator), S), sp.collect(sp.expand(denominator), S)
            top, bottom = _exact_coefficients(numerator, defaults), _exact_coefficients(denominator, defaults)
            gain = float(top[-1] / bottom[-1]) if bottom[-1] != 0 else float("inf")
            entries.append(TransferFunction(input_name, output, numerator, denominator,
                                            tuple(float(c) for c in top), tuple(float(c) for c in bottom),
                                            _roots(bottom), _roots(top), gain, top, bottom))
    return TransferMatrix(model.name, tuple(chosen_inputs), tuple(chosen_outputs), sp.collect(sp.expand(
        sp.fraction(determinant)[0]), S) if sp.fraction(determinant)[1] == 1 else determinant, tuple(entries),
        point == "" and not numeric, point)
