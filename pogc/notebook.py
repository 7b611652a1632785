"""How a model and a run show themselves in a notebook (Jupyter's rich display, registered in pogc/__init__.py).

HTML for a `Model` (its name and doc, the POG scheme as SVG, its state equations as MathJax-ready LaTeX,
its parameters with their units) and for a `Trajectory` (its columns with their units, its first and last
rows); LaTeX for a `Model` alone.  Every text of the model is escaped for HTML: a doc string cannot close a
tag or open a script.
"""

from __future__ import annotations

import html

import sympy as sp

from .model import Model
from .runtime import Trajectory
from .targets.scheme import draw_scheme
from .targets.state_space import _latex, to_latex

ROWS_SHOWN = 5  # of a trajectory's head and of its tail


def _state_equations(model: Model) -> str:
    """`L_i x_i' = f_i` per state where L is diagonal (the closed rows: nonlinear laws substituted), else the
    matrices of `pogc derive --format latex`."""
    L = model.sparse("L")
    diagonal = all(i == j for i, j in L.entries)
    if not diagonal:
        return "\n".join(line for line in to_latex(model).splitlines() if not line.startswith("%"))
    coefficient = {i: value for (i, _), value in L.entries.items()}
    lines = []
    for k, (symbol, row) in enumerate(zip(model.space.states, model.space.rows)):
        factor = coefficient.get(k, sp.Integer(1))
        lhs = ("" if factor == 1 else f"{_latex(factor)} ") + f"\\dot{{{_latex(symbol)}}}"
        lines.append(f"{lhs} &= {_latex(model.inline(model.space.closed(row)))}")
    for symbol, rate in model.space.kinematic:
        lines.append(f"\\dot{{{_latex(symbol)}}} &= {_latex(model.inline(rate))}")
    return "\\begin{aligned}\n" + " \\\\\n".join(lines) + "\n\\end{aligned}"


LONGEST = 20_000  # characters of LaTeX shown; a longer set of equations is named, not typeset


def model_latex(model: Model) -> str:
    equations = _state_equations(model)
    if len(equations) > LONGEST:
        return (f"$\\text{{{len(model.states)} state equations of {len(equations):,} characters: "
                f"pogc derive --format latex}}$")
    return f"$$\n{equations}\n$$"


def _cell(text) -> str:
    return f"<td>{html.escape(str(text))}</td>"


def model_html(model: Model) -> str:
    rows = "".join(f"<tr>{_cell(p.name)}{_cell(p.default)}{_cell(p.unit)}{_cell(p.doc)}</tr>"
                   for p in model.param_records)
    return (f"<div class=\"pogc-model\"><h3>{html.escape(model.name)}</h3><p>{html.escape(model.doc)}</p>"
            f"<p>{len(model.states)} states, {len(model.inputs)} inputs</p>"
            f"<div>{draw_scheme(model)}</div>"
            f"<div>{html.escape(model_latex(model))}</div>"
            f"<table><thead><tr><th>parameter</th><th>default</th><th>unit</th><th>doc</th></tr></thead>"
            f"<tbody>{rows}</tbody></table></div>")


def trajectory_html(run: Trajectory) -> str:
    units = run.units or ("",) * len(run.columns)
    header = "".join(f"<th>{html.escape(c)}" + (f" [{html.escape(u)}]" if u else "") + "</th>"
                     for c, u in zip(run.columns, units))
    count = len(run.data)
    shown = list(range(count)) if count <= 2 * ROWS_SHOWN else \
        list(range(ROWS_SHOWN)) + list(range(count - ROWS_SHOWN, count))
    body, previous = [], -1
    for k in shown:
        if previous >= 0 and k != previous + 1:
            body.append(f"<tr><td colspan=\"{len(run.columns)}\">…</td></tr>")
        body.append("<tr>" + "".join(f"<td>{value:.6g}</td>" for value in run.data[k]) + "</tr>")
        previous = k
    what = html.escape(f"{run.target} {run.method}, t_end {run.t_end:g}, dt {run.dt:g}, {len(run.data)} rows")
    return (f"<div class=\"pogc-trajectory\"><p>{what}</p><table><thead><tr>{header}</tr></thead>"
            f"<tbody>{''.join(body)}</tbody></table></div>")
