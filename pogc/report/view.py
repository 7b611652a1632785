"""The report in text, Markdown (with LaTeX math) and self-contained HTML (plots as inline SVG, from `plots`).

`view` turns a `Report` into plain strings and tables; the templates in
`templates/report/` lay them out.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import sympy as sp

from pogc.report.analysis import DEFAULTS, NOT, PROVEN, Report, energy_units, tidy
from pogc.report.plots import bode_figure, report_figures
from pogc.targets import render
from pogc.targets.printers import OWN_SETTINGS, readable
from pogc.targets.registry import visible
from pogc.targets.scheme import draw_scheme
from pogc.targets.state_space import to_latex
from pogc.targets.templates import environment, escaper

if TYPE_CHECKING:
    from pogc.running.signals import Signal

VERDICTS = {PROVEN: "passive (proven under the parameter assumptions)",
            DEFAULTS: "passive at the defaults (not proven)",
            NOT: "not passive"}
SIGNS = {PROVEN: "≥ 0 proven", DEFAULTS: "≥ 0 at the defaults only", NOT: "negative at the defaults"}


# Model text in the reports: inert on a terminal (text), and neither HTML nor Markdown markup in the
# Markdown report, where a renderer would otherwise act on a doc string's `<script>` or `![](...)`.
_MARKDOWN_PUNCTUATION = frozenset("`*_[]!#|~")


@escaper("plain")
def plain(text: str) -> str:
    return visible(str(text), keep_newlines=True)


@escaper("md_text")
def md_text(text: str) -> str:
    out = []
    for character in visible(str(text), keep_newlines=True):
        if character in _MARKDOWN_PUNCTUATION:
            out.append("\\" + character)
        else:
            out.append(html.escape(character, quote=False))
    return "".join(out)


@escaper("md_cell")
def md_cell(text: str) -> str:
    return md_text(str(text).replace("\n", " "))


@escaper("md_pipe")
def md_pipe(text: str) -> str:
    """A table cell's math or figures: a `|` of its own (`\\right|_{...}`, `|Δ|`) would end the cell."""
    return str(text).replace("|", "\\|")


@escaper("md_code")
def md_code(text: str) -> str:
    """A code span: nothing in it is markup, and a backtick (which would end it) becomes a quote."""
    return "`" + visible(str(text)).replace("`", "'") + "`"


@escaper("md_comment")
def md_comment(text: str) -> str:
    """Text inside `<!-- -->`: it cannot close the comment (`-->`, `--!>`) or open another."""
    return visible(str(text)).replace("<", "&lt;").replace(">", "&gt;")


# The power balance and the name of the power dissipated, per style; with feedthrough (a static
# block at a source) the sources' power u'y exceeds what reaches the stores, x'Bu.
_BALANCE: dict[str, dict[bool | str, str]] = {
    "text": {False: "dE/dt = x' A_s x + x' B u",
             True: "u' y = dE/dt + P_d,  P_d = -x' A_s x + u' (C - B') x + u' D_s u,  y = C x + D u"},
    "html": {False: "dE/dt = x' A_s x + x' B u",
             True: "u' y = dE/dt + P_d,  P_d = −x' A_s x + u' (C − B') x + u' D_s u,  y = C x + D u"},
    "md": {False: r"\frac{dE}{dt} = x^T A_s x + x^T B u",
           True: r"u^T y = \frac{dE}{dt} + P_d, \quad P_d = -x^T A_s x + u^T (C - B^T) x + u^T D_s u, "
                 r"\quad y = C x + D u"},
}
_DISSIPATED: dict[str, dict[bool | str, str]] = {"text": {False: "-x' A_s x", True: "P_d", "nonlinear": "P_d"},
               "html": {False: "−x' A_s x", True: "P_d", "nonlinear": "P_d"},
               "md": {False: "$-x^T A_s x$", True: "$P_d$", "nonlinear": "$P_d$"}}
# A nonlinear model: x is the vector of power variables (dE/dq for a store with `energy`).
_NONLINEAR_BALANCE = {
    "text": "dE/dt = x' (L x') = P_in - P_d,  P_in = u' y + the sources' x' s,  P_d = the sum of the blocks' powers",
    "html": "dE/dt = x' (L x') = P_in − P_d,  P_in = u' y + the sources' x' s,  P_d = the sum of the blocks' powers",
    "md": r"\frac{dE}{dt} = x^T L \dot{x} = P_{in} - P_d, \quad P_{in} = u^T y + x^T s, "
          r"\quad P_d = \textstyle\sum \text{block powers}"}


def markdown_math(latex: str) -> str:
    """LaTeX of the state space as display math that GitHub and Jupyter render: `$$ ... $$` blocks.

    The `%` comment lines go (Markdown would show them as text), an `equation`
    is a `$$` block and a `gather` a `gathered` inside one.  A matrix row that starts with a minus starts
    with `{-}` instead: a renderer that knows no math (GitHub's Markdown before its math support, a plain
    CommonMark one) would take `  - R_f ...` for a list item and break the block.
    """
    replacements = {"\\begin{equation}": "$$", "\\end{equation}": "$$\n",
                    "\\begin{gather}": "$$\n\\begin{gathered}", "\\end{gather}": "\\end{gathered}\n$$\n"}
    lines = [replacements.get(line, line) for line in latex.splitlines() if not line.startswith("%")]
    return "\n".join(_no_list_marker(line) for line in lines) + "\n"


def _no_list_marker(line: str) -> str:
    stripped = line.lstrip(" ")
    if stripped[:2] in ("- ", "+ ", "* "):
        return line[:len(line) - len(stripped)] + "{" + stripped[0] + "}" + stripped[1:]
    return line


def _number(value: float | None, unit: str = "") -> str:
    if value is None:
        return "—"
    text = f"{value + 0.0:.4g}"  # no "-0"
    return f"{text} {unit}".strip()


def _complex(value: complex) -> str:
    if abs(value.imag) < 1e-12 * max(abs(value), 1.0):
        return f"{value.real:.4g}"
    return f"{value.real:.4g} ± {abs(value.imag):.4g}j"


def _sections(labels) -> str:
    return "–".join(f"({label})" for label in labels)


def _expr(expr, style: str) -> str:
    if style == "md":
        return f"${sp.latex(expr, **OWN_SETTINGS)}$"
    text = readable(expr)
    return html.escape(text) if style == "html" else text


# a matrix with more rows or columns than this is listed by its nonzero entries: N x N cells would be
# quadratic in the states, to print and to read
MAX_TABLE = 40


def _matrix_html(matrix, rows, cols) -> str:
    """A `Sparse` matrix as an HTML table, or, larger than `MAX_TABLE`, as the list of its nonzero entries."""
    if len(rows) > MAX_TABLE or len(cols) > MAX_TABLE:
        listed = "".join(f"<tr><td>{html.escape(rows[i])}</td><td>{html.escape(cols[j])}</td>"
                         f"<td>{html.escape(readable(value))}</td></tr>" for i, j, value in matrix.nonzeros)
        return (f'<table class="matrix"><tr><th>row</th><th>column</th><th>entry</th></tr>{listed}</table>'
                f"<p>{matrix.nnz()} nonzero entries of {len(rows)} x {len(cols)}</p>")
    head = "".join(f"<th>{html.escape(c)}</th>" for c in cols)
    body = []
    for i, name in enumerate(rows):
        cells = "".join(f"<td>{html.escape(readable(matrix.entries[(i, j)])) if (i, j) in matrix.entries else ''}"
                        "</td>" for j in range(len(cols)))
        body.append(f"<tr><th>{html.escape(name)}</th>{cells}</tr>")
    return f'<table class="matrix"><tr><th></th>{head}</tr>{"".join(body)}</table>'


def _shared_denominators(report: Report, style: str) -> dict[sp.Expr, sp.Symbol]:
    """A name (Δ1, Δ2, ...) for each denominator that is a sum, in the order the report first meets them.

    After static blocks are eliminated the same long denominator (the
    determinant of the eliminated system) appears in almost every term;
    written once under "where", the terms become readable.
    """
    expressions = ([s.expression for s in report.stored] + [d.expression for d in report.dissipations]
                   + [d.coefficient for d in report.dissipations] + [p for _, p in report.sources]
                   + [s.expression for s in report.sections] + [v for s in report.sections for v in s.upper + s.lower]
                   + [r.coefficient for r in report.redistribution] + [report.model.dissipated])
    found: dict[sp.Expr, None] = {}
    for expression in expressions:
        powers = sorted(sp.sympify(expression).atoms(sp.Pow), key=sp.default_sort_key)
        for power in powers:
            if power.exp.is_negative and power.base.is_Add:
                found.setdefault(power.base, None)
    template = "\\Delta_{{{k}}}" if style == "md" else "Δ{k}"
    return {base: sp.Symbol(template.format(k=k), positive=True) for k, base in enumerate(found, 1)}


def _readable_form(expression: sp.Expr) -> sp.Expr:
    """One fraction for each sum, inside powers and at the top, with the named denominators as symbols.

    A ladder's shunt term comes out as `R_2*(G_1*V + G_3*v)**2/Δ1**2` instead of
    a sum of four fractions squared.  Only for printing: the report's
    identities are checked on the forms as derived.
    """
    expression = expression.replace(lambda e: e.is_Pow and e.base.is_Add, lambda e: sp.Pow(sp.cancel(e.base), e.exp))
    return sp.cancel(expression) if expression.is_Add else expression


# A total longer than this, as printed, is not written out: it would be a page of one formula (the full
# engine's is 14 000 characters of LaTeX); the table below lists its terms.
TOTAL_CHARACTERS = 1500


def _total(expression, show) -> str:
    shown = show(tidy(expression))
    return shown if len(shown) <= TOTAL_CHARACTERS else "the sum of the element terms below"


def view(report: Report, style: str) -> dict[str, Any]:
    model = report.model
    units = {b.name: b.unit for b in model.blocks}
    named = _shared_denominators(report, style)
    e = lambda expr: _expr(_readable_form(sp.sympify(expr).xreplace(named)) if named else expr, style)
    data: dict[str, Any] = {
        "name": model.name, "doc": model.doc, "file": model.file,
        "states": ", ".join(model.states), "inputs": ", ".join(model.inputs),
        "stored": [dict(block=s.block, doc=s.doc, unit=s.unit, coefficient=e(s.coefficient),
                        sections=_sections(s.sections), expression=e(s.expression),
                        elements=[dict(state=name, expression=e(term)) for name, term in zip(s.states, s.per_element)]
                        if len(s.states) > 1 else []) for s in report.stored],
        "stored_total": e(model.space.closed(model.energy)),
        "nonlinear": model.is_nonlinear_model,
        "dissipations": [dict(element=d.element, kind=d.kind, coefficient=e(d.coefficient), expression=e(d.expression),
                              sections=_sections(d.sections), sign=SIGNS[d.sign] + (f" ({d.note})" if d.note else ""))
                         for d in report.dissipations],
        "covers": report.dissipation_covers_A_s,
        "dissipation_total": _total(model.space.closed(model.dissipated), e),
        "balance": _NONLINEAR_BALANCE[style] if model.is_nonlinear_model else _BALANCE[style][model.has_feedthrough],
        "dissipated": _DISSIPATED[style]["nonlinear" if model.is_nonlinear_model else model.has_feedthrough],
        "redistribution": [dict(pair=f"{r.state_i} ↔ {r.state_j}", coefficient=e(r.coefficient),
                                via=", ".join(r.via) if r.via else "direct chain link",
                                sections=_sections(r.sections)) for r in report.redistribution],
        "skew_vanishes": report.skew_vanishes,
        "sources": [dict(name=name, power=e(power)) for name, power in report.sources],
        "verdict": VERDICTS[report.passivity.verdict],
        "verdict_key": report.passivity.verdict,
        "energy_matrix": report.passivity.energy_matrix,
        "dissipation_check": report.passivity.dissipation,
        "offenders": ", ".join(report.passivity.offenders),
        "modal_point": report.modal.point,
        "modes": [dict(eigenvalue=_complex(m.eigenvalue), time_constant=_number(m.time_constant, "s"),
                       frequency=_number(m.natural_frequency, "Hz"), damping=_number(m.damping))
                  for m in report.modal.modes],
        "stiffness": _number(report.modal.stiffness_ratio),
        "rk4_step": _number(report.modal.rk4_step, "s"),
        "sections": [dict(label=f"({s.label})", doc=s.doc, upper=", ".join(e(v) for v in s.upper),
                          lower=", ".join(e(v) for v in s.lower), power=e(s.expression)) for s in report.sections],
        "groups": [dict(name=g.name, subsystem=g.subsystem, kind=kind, count=len(g.instances),
                        stored=e(g.stored), dissipated=e(g.dissipated), stores=", ".join(g.stores) or "—",
                        dissipators=", ".join(g.dissipators) or "—", final="")
                   for kind, groups in (("instance", report.instances), ("subsystem", report.subsystems))
                   for g in groups],
        "io": None if report.io is None else dict(
            point=report.io.point,
            pairs=[dict(input=t.input, output=t.output, dc=_number(t.dc_gain) if t.dc_gain is not None else
                        "unbounded (a pole at 0)", zeros=", ".join(_complex(z) for z in t.zeros) or "none")
                   for t in report.io.pairs],
            plot=bode_figure(report) if style == "html" else None),
        "simulation": None,
        "transfer": _transfer(report.transfer, style),
        "units": units,
        "where": [dict(name=_expr(symbol, style), value=_expr(base, style)) for base, symbol in named.items()],
    }
    if style == "html":
        scheme = draw_scheme(model)
        data["scheme"] = scheme[scheme.index("<svg"):]
        data["matrices"] = [(name, _matrix_html(model.sparse(name), model.states, columns))
                            for name, columns in (("L", model.states), ("A", model.states), ("B", model.inputs))]
    if style == "md":
        data["latex"] = markdown_math(to_latex(model))
    if report.simulation is not None:
        _add_simulation(data, report, style)
    return data


def _transfer(matrix, style: str) -> dict[str, Any] | None:
    """H(s) entry by entry, as `pogc transfer` prints it (LaTeX for Markdown), with its poles at the defaults."""
    if matrix is None:
        return None
    show = (lambda expr: sp.latex(expr, **OWN_SETTINGS)) if style == "md" else (lambda expr: readable(expr))
    entries = [dict(input=e.input, output=e.output, numerator=show(e.numerator), denominator=show(e.denominator),
                    poles=", ".join(_complex(p) for p in e.poles if p.imag >= 0 or  # a pair once, as ±
                                    abs(p.imag) < 1e-12 * max(abs(p), 1.0)) or "none",
                    dc=_number(e.dc_gain)) for e in matrix.entries]
    return dict(point=matrix.point, symbolic=matrix.symbolic, determinant=show(matrix.determinant), entries=entries)


def _rankings(report: Report, simulation) -> list[tuple[str, list[dict[str, str]]]]:
    """The elements by dissipated energy, one list per unit of their books ("" for joules, or no units)."""
    joules = "J" if report.model.unit_table.units else ""
    groups: dict[str, list[dict[str, str]]] = {}
    for name, value, share, unit in simulation.ranking(energy_units(report.model, report.dissipations)):
        groups.setdefault(unit, []).append(dict(element=name, energy=_number(value, unit or joules),
                                                share=f"{100 * share:.1f} %" + (f" of [{unit}]" if unit else "")))
    return sorted(groups.items(), key=lambda item: item[0] != "")


def _add_simulation(data: dict[str, Any], report: Report, style: str) -> None:
    """The energy books of the report's run: its table, the mean power of each section, each group's total."""
    simulation = report.simulation
    assert simulation is not None
    # energies in J and powers in W where the model writes units and every chain carries watts
    joule, watt = ("J", "W") if report.model.unit_table.energies_in_joules else ("", "")
    means = dict(simulation.section_mean)
    for row, section in zip(data["sections"], report.sections):
        row["mean"] = _number(means[section.label], watt)
    rankings = _rankings(report, simulation)
    data["simulation"] = dict(
        target=simulation.target, method=simulation.method, t_end=_number(simulation.t_end, "s"),
        dt=_number(simulation.dt, "s"), rows=len(simulation.times),
        residual=_number(float(simulation.residual[-1]), joule), relative=f"{simulation.relative_residual:.2e}",
        scale=_number(simulation.energy_scale, joule),
        stored=[dict(block=n, start=_number(float(v[0]), joule), end=_number(float(v[-1]), joule),
                     change=_number(float(v[-1] - v[0]), joule)) for n, v in simulation.stored],
        # an element on a chain of watts books joules where the model writes units; a gas path's Pa*kg, which is
        # no energy, are a table of their own (`apart`)
        ranking=[row for unit, rows in rankings for row in rows if not unit],
        apart=[dict(unit=unit, rows=rows) for unit, rows in rankings if unit],
        supplied=[dict(name=n, energy=_number(float(v[-1]), joule)) for n, v in simulation.supplied],
        works=[dict(name=n, energy=_number(float(v[-1]), "J")) for n, v in simulation.works],
        plots=report_figures(report) if style == "html" else [],
    )
    stored_end = {n: float(v[-1]) for n, v in simulation.stored}
    dissipated_end = {n: float(v[-1]) for n, v in simulation.dissipated}
    for row, group in zip(data["groups"], report.instances + report.subsystems):
        row["final"] = (f"stored {_number(sum(stored_end[n] for n in group.stores), joule)}, dissipated "
                        f"{_number(sum(dissipated_end[n] for n in group.dissipators), joule)}")


EXTENSIONS = {"text": "txt", "md": "md", "html": "html"}


INTERACTIVE_ROWS = 2000  # rows the page's run keeps, whatever its step: a plot has no use for more


def script_json(value) -> str:
    """JSON for the inside of a `<script type="application/json">`: no `<`, `>` or `&` that could end it."""
    return json.dumps(value, ensure_ascii=True).replace("<", "\\u003c").replace(">", "\\u003e").replace(
        "&", "\\u0026")


def _interactive_run(report: Report) -> dict[str, Any]:
    """The run the page starts from: the report's own when it simulated, else five of the slowest mode's time
    constants (1 s without one) by the adaptive method."""
    simulation = report.simulation
    if simulation is not None:
        steps = round(simulation.t_end / simulation.dt)
        every = max(1, round(steps / max(len(simulation.times) - 1, 1)))
        return {"tEnd": simulation.t_end, "dt": simulation.dt, "method": simulation.method,
                "every": max(every, math.ceil(steps / INTERACTIVE_ROWS))}
    constants = [m.time_constant for m in report.modal.modes if m.time_constant and math.isfinite(m.time_constant)]
    t_end = float(f"{5 * max(constants):.2g}") if constants else 1.0
    return {"tEnd": t_end, "dt": t_end / INTERACTIVE_ROWS, "method": "adaptive", "every": 1}


def interactive_view(report: Report, signals: Mapping[str, Signal] | None = None) -> dict[str, str]:
    """What `--interactive` embeds: the `js` target's module, the run to start from and the signals that drove
    the report's run (in the model's units, as the simulators take them), each as script-safe JSON."""
    model = report.model
    module = render(model, "js")[f"{model.name}.mjs"]
    driven = {name: {"times": list(s.times), "values": list(s.values)} for name, s in (signals or {}).items()}
    return {"module": script_json(module), "run": script_json(_interactive_run(report)),
            "signals": script_json(driven)}


def render_report(report: Report, style: str, command: str, interactive: dict[str, str] | None = None) -> str:
    """The report in `style`; `interactive` (html only, from `interactive_view`) adds the page's own simulator."""
    template = environment().get_template(f"report/report.{EXTENSIONS[style]}.j2")
    data = view(report, style)
    data["interactive"] = interactive if style == "html" else None
    return template.render(r=data, command=command)
