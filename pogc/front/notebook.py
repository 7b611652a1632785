"""How a model and a run show themselves in a notebook (Jupyter's rich display, registered in pogc/__init__.py).

HTML for a `Model` (its name and doc, the POG scheme as SVG, its state equations as MathJax-ready LaTeX,
its parameters with their units), for a `Trajectory` (its columns with their units, its first and last
rows, a plot of its first columns drawn as SVG here) and for a `Report` (the page `pogc report` writes, with
its figures); LaTeX for a `Model`, Markdown for a `Report`.  Every text of the model is escaped for HTML: a
doc string cannot close a tag or open a script.
"""

from __future__ import annotations

import html

import numpy as np
import sympy as sp

from pogc.compiler.model import Model
from pogc.report.analysis import Report
from pogc.report.view import render_report
from pogc.running.runtime import BOOKS, Trajectory
from pogc.targets.scheme import draw_scheme
from pogc.targets.state_space import _latex, to_latex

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
            f"<tbody>{''.join(body)}</tbody></table>{trajectory_svg(run)}</div>")


PLOTTED = 6  # columns of a run drawn under its table (the states and outputs first; the energy books last)
_POINTS = 600  # points of each drawn line at most (a long run is thinned, its extremes kept)


def _thinned(values: np.ndarray) -> np.ndarray:
    """Indices of at most _POINTS samples: evenly spaced, each slice's lowest and highest kept, so a spike shows."""
    count = len(values)
    if count <= _POINTS:
        return np.arange(count)
    edges = np.linspace(0, count, _POINTS // 2 + 1).astype(int)
    kept: set[int] = set()
    for start, stop in zip(edges[:-1], edges[1:]):
        piece = values[start:stop]
        kept.update((start + int(np.argmin(piece)), start + int(np.argmax(piece))))
    return np.array(sorted(kept))


def trajectory_svg(run: Trajectory) -> str:
    """A small plot of each of a run's first columns against time, as SVG (no plotting library needed)."""
    if "t" not in run.columns or len(run.data) < 2:
        return ""
    t = run.column("t")
    names = [c for c in run.columns if c != "t" and c not in BOOKS] + [c for c in BOOKS if c in run.columns]
    names = names[:PLOTTED]
    width, height, left, gap = 640, 64, 150, 10
    span = float(t[-1] - t[0]) or 1.0
    panels = []
    for k, name in enumerate(names):
        values = np.asarray(run.column(name), dtype=float)
        finite = np.isfinite(values)
        top = k * (height + gap)
        unit = run.unit(name)
        label = html.escape(name + (f" [{unit}]" if unit else ""))
        panels.append(f'<text x="0" y="{top + 14}" font-size="12">{label}</text>')
        if not finite.any():
            panels.append(f'<text x="0" y="{top + 30}" font-size="11">no finite value</text>')
            continue
        low, high = float(values[finite].min()), float(values[finite].max())
        panels.append(f'<text x="0" y="{top + 30}" font-size="10" fill="#666">max {high:.4g}</text>'
                      f'<text x="0" y="{top + height - 4}" font-size="10" fill="#666">min {low:.4g}</text>')
        scale = (high - low) or 1.0
        points = " ".join(f"{left + (t[i] - t[0]) / span * (width - left):.1f},"
                          f"{top + height - 2 - (values[i] - low) / scale * (height - 4):.1f}"
                          for i in _thinned(np.where(finite, values, low)) if finite[i])
        panels.append(f'<rect x="{left}" y="{top}" width="{width - left}" height="{height}" fill="none" '
                      f'stroke="#ddd"/><polyline fill="none" stroke="#1f77b4" stroke-width="1" points="{points}"/>')
    total = len(names) * (height + gap) + 14
    axis = (f'<text x="{left}" y="{total - 2}" font-size="10" fill="#666">t = {t[0]:.4g} s</text>'
            f'<text x="{width}" y="{total - 2}" font-size="10" fill="#666" text-anchor="end">{t[-1]:.4g} s</text>')
    return (f'<svg xmlns="http://www.w3.org/2000/svg" class="pogc-plot" width="{width}" height="{total}" '
            f'viewBox="0 0 {width} {total}" font-family="sans-serif">{"".join(panels)}{axis}</svg>')


def report_html(report: Report) -> str:
    """The energy report as the HTML `pogc report` writes, its page's body only (Jupyter has its own page)."""
    page = render_report(report, "html", f"pogc.analyse({report.model.name})")
    return f'<div class="pogc-report">{page[page.index("<body>") + len("<body>"):page.rindex("</body>")]}</div>'


def report_markdown(report: Report) -> str:
    return render_report(report, "md", f"pogc.analyse({report.model.name})")
