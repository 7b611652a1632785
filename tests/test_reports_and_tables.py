"""#49 items 8-10: the report's Markdown tables keep their cells, the report's run is simulate's run, the N
vector stays on the page, and sweep tables name their units (tests/test_studies.py reads them)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import MODELS

import pogc
from pogc.front.cli import build_parser, main
from pogc.front.commands import COMMANDS, load
from pogc.report.view import render_report
from pogc.targets.state_space import to_latex


def _cells(row: str) -> int:
    return len(re.findall(r"(?<!\\)\|", row))


def test_every_markdown_table_row_has_its_headers_cells():
    """`\\right|_{...}` in the power balance and `|Δ|` in the dissipation signs cut their rows (item 8)."""
    text = render_report(pogc.analyse(pogc.load(MODELS / "engine_full.pog")), "md", "pogc report")
    rows = checked = 0
    header = None
    for line in text.splitlines():
        if not line.startswith("|"):
            header = None
            continue
        rows += 1
        if header is None:
            header = _cells(line)
        else:
            assert _cells(line) == header, line[:120]
            checked += 1
    assert checked > 40 and "\\|Δ\\|" in text and "\\right\\|" in text


def test_the_report_runs_as_simulate_runs():
    """One default method (item 9): a report's run is the run `pogc simulate` makes with the same options."""
    def parsed(name: str, *argv: str):
        info = COMMANDS[name]
        return build_parser(info, load(info.module)).parse_args([name, "m.pog", *argv])
    report = parsed("report", "--simulate", "--t-end", "1", "--dt", "0.1")
    simulate = parsed("simulate", "--t-end", "1", "--dt", "0.1")
    assert report.method == simulate.method == "rk4"


def test_the_n_vector_is_a_column(capsys):
    latex = to_latex(pogc.load(MODELS / "friction_drive.pog"))
    assert "\\mathbf{N} = \\begin{bmatrix}\n  " in latex and "^{T}" not in latex.split("\\mathbf{N}")[1]
    assert main(["report", str(MODELS / "engine_full.pog"), "--format", "html"]) == 0
    html = capsys.readouterr().out
    assert ".expr { overflow-wrap: anywhere; }" in html and '<div class="wide"><table class="matrix">' in html


def test_a_large_matrix_is_listed_by_its_nonzero_entries_and_a_linear_model_linearises_sparsely():
    """#50: the report's N x N tables and the linearisation's dense symbolic matrices were quadratic in the
    states (tests/test_scaling.py counts sympy's work); a matrix past 40 rows is its nonzero entries, and a
    linear model's linearisation is read from them, equal to the dense route's."""
    from pogc.analyses.operating import linearize
    from pogc.report.view import MAX_TABLE

    ladder = MODELS / "ladder.pog"
    model = pogc.load(ladder, N=30)  # 60 states
    assert len(model.states) > MAX_TABLE
    html = render_report(pogc.analyse(model), "html", "pogc report")
    assert f"nonzero entries of {len(model.states)} x {len(model.states)}" in html
    small = pogc.load(ladder, N=3)
    assert "nonzero entries of" not in render_report(pogc.analyse(small), "html", "pogc report")
    lin = linearize(small, "initial")
    defaults = dict(small.numeric_defaults)
    L = np.array(small.L.xreplace(defaults).evalf(), dtype=float)
    A = np.array(small.A.xreplace(defaults).evalf(), dtype=float)
    assert np.allclose(lin.A, np.linalg.solve(L, A), rtol=1e-13, atol=0) and np.ptp(lin.A) > 0


def test_the_gas_paths_books_keep_their_unit_apart_from_the_joules():
    """#49 item 7, in part: the full engine's ranking added the gas path's Pa*kg (`chain gas [Pa*kg/s]`) to the
    friction's joules in one share column; each unit is now its own total, and says its unit."""
    from pogc.report.analysis import energy_units, with_trajectory

    model = pogc.load(MODELS / "engine_full.pog")
    report = with_trajectory(pogc.analyse(model), pogc.simulate(model, "c", 0.02, 1e-5, "rk4"), {})
    units = energy_units(model, report.dissipations)
    assert units and set(units.values()) == {"Pa*kg"} and "friction" not in units
    ranking = report.simulation.ranking(units)
    for unit in {"", "Pa*kg"}:
        shares = [share for _, _, share, of in ranking if of == unit]
        assert shares and sum(shares) == pytest.approx(1.0)
    text = render_report(report, "text", "pogc report")
    assert "of [Pa*kg]" in text and "Pa*kg" in text
