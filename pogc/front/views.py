"""How the results of `pogc.front.api` print: an operating point, a linearisation (numeric or symbolic), a fit.

One function per result and format, text in and text out, so that the command line only chooses one
(`EQUILIBRIUM_FORMATS[...]`, ...) and a notebook can print the same.  The state space's own formats are
the `state-space` target's (`pogc.targets.state_space.FORMATS`); the report's are `pogc.report.view`.
"""

from __future__ import annotations

import json
from collections.abc import Callable

import sympy as sp

from pogc.analyses.operating import AVERAGE_SAMPLES, Equilibrium, Linearization, SymbolicLinearization
from pogc.analyses.studies import FitResult
from pogc.compiler.model import Model
from pogc.targets.printers import expr_text, readable


def equilibrium_json(model: Model, point: Equilibrium) -> str:
    return json.dumps({"model": model.name, "states": point.states, "inputs": point.inputs,
                       "free": list(point.free), "residual": point.residual, "stability": point.stability,
                       "eigenvalues": [[value.real, value.imag] for value in point.eigenvalues]}, indent=2) + "\n"


def _eigenvalue(value: complex) -> str:
    return f"{value.real:.4g}" if value.imag == 0 else f"{value.real:.4g} {'+-'[value.imag < 0]} {abs(value.imag):.4g}j"


def equilibrium_text(model: Model, point: Equilibrium) -> str:
    lines = [f"equilibrium of `{model.name}` at "
             + (", ".join(f"{k} = {v:.6g}" for k, v in point.inputs.items()) or "no inputs")]
    lines += [f"  {name} = {value:.12g}" for name, value in point.states.items()]
    if point.free:
        lines.append("a line (or more) of equilibria: " + ", ".join(point.free) + " are not determined by the "
                     "equations; they are shown at one point of it; hold them with --fix NAME=VALUE")
    if point.stability:
        lines.append(f"stability: {point.stability}")
    if point.eigenvalues:
        shown = ", ".join(_eigenvalue(v) for v in point.eigenvalues[:8])
        lines.append(f"  eigenvalues: {shown}" + (f" (and {len(point.eigenvalues) - 8} more)"
                                                   if len(point.eigenvalues) > 8 else ""))
    return "\n".join(lines) + "\n"


EQUILIBRIUM_FORMATS: dict[str, Callable[[Model, Equilibrium], str]] = {
    "text": equilibrium_text, "json": equilibrium_json}


def _matrices(result: Linearization) -> dict:
    return {"A": result.A, "B": result.B, "C": result.C, "D": result.D}


def _names(result: Linearization | SymbolicLinearization) -> str:
    return (f"  z = [{', '.join(result.states)}]\n  u = [{', '.join(result.inputs)}]\n"
            f"  y = [{', '.join(result.outputs)}]\n")


def linearization_json(model: Model, result: Linearization) -> str:
    return json.dumps({"model": model.name, "states": result.states, "inputs": result.inputs,
                       "outputs": result.outputs, "point": result.point, "averaged": dict(result.averaged),
                       **{k: v.tolist() for k, v in _matrices(result).items()}}, indent=2) + "\n"


def linearization_latex(model: Model, result: Linearization) -> str:
    lines = []
    for name, value in _matrices(result).items():
        rows = " \\\\ ".join(" & ".join(f"{x:.6g}" for x in row) for row in value)
        lines.append(f"{name} = \\begin{{bmatrix}} {rows} \\end{{bmatrix}}")
    return "\n".join(lines) + "\n"


def linearization_text(model: Model, result: Linearization) -> str:
    text = f"linearisation of `{model.name}`: dz' = A dz + B du, dy = C dz + D du\n" + _names(result)
    for name, period in result.averaged.items():
        text += f"  averaged over {name} in [0, {period:.12g}) ({AVERAGE_SAMPLES} points)\n"
    for name, value in _matrices(result).items():
        text += f"{name} =\n" + "".join("  " + "  ".join(f"{x:12.6g}" for x in row) + "\n" for row in value)
    return text


LINEARIZATION_FORMATS: dict[str, Callable[[Model, Linearization], str]] = {
    "text": linearization_text, "json": linearization_json, "latex": linearization_latex}


def _symbolic_matrices(result: SymbolicLinearization) -> dict:
    return {"L": result.L, "A": result.A, "B": result.B, "C": result.C, "D": result.D}


def _entries(result: SymbolicLinearization) -> dict:
    return {name: [(i, j, value) for (i, j), value in sorted(matrix.todok().items())]
            for name, matrix in _symbolic_matrices(result).items()}


def symbolic_json(model: Model, result: SymbolicLinearization) -> str:
    matrices = _symbolic_matrices(result)
    return json.dumps({"model": model.name, "states": result.states, "inputs": result.inputs,
                       "outputs": result.outputs, **{name: {
                           "shape": list(matrices[name].shape),
                           "entries": [[i, j, expr_text(v)] for i, j, v in found]}
                           for name, found in _entries(result).items()}}, indent=2) + "\n"


def symbolic_latex(model: Model, result: SymbolicLinearization) -> str:
    return "".join(f"{name} = {sp.latex(matrix)}\n" for name, matrix in _symbolic_matrices(result).items())


def symbolic_text(model: Model, result: SymbolicLinearization) -> str:
    text = (f"symbolic linearisation of `{model.name}`: L dx' = A dz + B du, dy = C dz + D du (at a point z, u)\n"
            + _names(result))
    names = {"L": (result.states, result.states), "A": (result.states, result.states),
             "B": (result.states, result.inputs), "C": (result.outputs, result.states),
             "D": (result.outputs, result.inputs)}
    for name, found in _entries(result).items():
        rows, cols = names[name]
        text += f"{name} (nonzero entries)" + ("" if found else ": none") + "\n"
        text += "".join(f"  {name}[{rows[i]}, {cols[j]}] = {readable(value)}\n" for i, j, value in found)
    return text


SYMBOLIC_FORMATS: dict[str, Callable[[Model, SymbolicLinearization], str]] = {
    "text": symbolic_text, "json": symbolic_json, "latex": symbolic_latex}


def fit_text(result: FitResult, measured: tuple[str, ...]) -> str:
    lines = [f"fit of {', '.join(result.names)} to {result.points} measured values of {', '.join(measured)} "
             f"({result.evaluations} batch runs): {result.message}",
             f"  residual rms {result.residual_rms:.4g} of each column's range"]
    for name, value, spread, lo, hi in zip(result.names, result.estimates, result.standard_errors, result.lower,
                                           result.upper):
        lines.append(f"  {name} = {value:.8g}  (standard error {spread:.3g}; 95 % interval [{lo:.6g}, {hi:.6g}])")
    return "\n".join(lines) + "\n"
