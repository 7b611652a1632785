"""The energy-dissipation report: its terms against hand derivations, its verdicts, its formats."""

import json
import shlex
import shutil
import subprocess
import warnings

import numpy as np
import pytest
import sympy as sp
from conftest import MODELS, ROOT

import pogc
from pogc.front.api import simulate
from pogc.front.cli import main
from pogc.report import DEFAULTS, NOT, PROVEN, analyse, with_trajectory
from pogc.report.view import render_report
from pogc.running.signals import Signal

P, R = dict(positive=True), dict(real=True)
STEMS = [p.stem for p in sorted(MODELS.glob("*.pog"))]


def with_simulation(report, target, t_end, dt, method, signals):
    """The report with the energy books of a run (as `pogc report --simulate` makes it)."""
    return with_trajectory(report, simulate(report.model, target, t_end, dt, method, signals), signals)


@pytest.fixture(scope="module")
def reports():
    return {stem: analyse(pogc.load(MODELS / f"{stem}.pog")) for stem in STEMS}


def test_rlc_terms_are_the_hand_derived_ones(reports):
    report = reports["rlc"]
    Rr, L, C = sp.symbols("R L C", **P)
    i, v = sp.symbols("i v", **R)
    assert [(s.block, s.expression) for s in report.stored] == [("i", L * i**2 / 2), ("v", C * v**2 / 2)]
    assert [(d.element, d.kind, d.expression) for d in report.dissipations] == [("i", "resistance", Rr * i**2)]
    assert [(r.state_i, r.state_j, r.coefficient, r.sections)
            for r in report.redistribution] == [("i", "v", -1, ("2",))]


def test_drivetrain_damper_dissipates_on_the_twist_rate(reports):
    report = reports["drivetrain"]
    d_s = sp.Symbol("d_s", **P)
    w_1, w_2 = sp.symbols("w_1 w_2", **R)
    damper = next(d for d in report.dissipations if d.element == "damping")
    assert damper.kind == "static block" and damper.sections == ("2", "3")
    assert sp.expand(damper.expression - d_s * (w_1 - w_2)**2) == 0


def test_engine_crank_coupling_is_redistribution_through_piston_and_crank(reports):
    report = reports["engine"]
    crank = [r for r in report.redistribution if r.state_j == "omega_m"]
    assert [r.state_i for r in crank] == [f"P_c[{k}]" for k in range(4)]
    assert all(r.via == ("piston", "crank") and r.sections == ("6", "11", "12") for r in crank)
    assert report.skew_vanishes


@pytest.mark.parametrize("stem", STEMS)
def test_terms_add_up_to_the_quadratic_forms(reports, stem):
    report = reports[stem]
    model = report.model
    assert sp.expand(sp.Add(*[s.expression for s in report.stored]) - model.energy) == 0
    assert report.dissipation_covers_A_s
    # a nonlinear model's dissipation is not a quadratic form: the blocks' powers, in the states
    dissipated = model.space.closed(model.dissipated) if model.is_nonlinear_model else -model.dissipation
    assert sp.expand(sp.Add(*[d.expression for d in report.dissipations]) - dissipated) == 0
    # the orifice's law reads both pressures besides delta: its sign is sampled, not proven; the full
    # engine burns fuel (its combustion source and crank torque supply energy): not passive, and named
    expected = {"orifice_eq6": DEFAULTS, "engine_full": NOT}.get(stem, PROVEN)
    assert report.passivity.verdict == expected
    if stem == "engine_full":
        assert "P_c" in report.passivity.offenders


def test_negative_resistance_is_not_passive_and_is_named(compile_text):
    model = compile_text("model bad\nparam R_neg: real = -2\nparam L: positive = 1\ninput V = 1\n"
                         "block i: dynamic(L, R_neg)\nblock v: dynamic(1, 0.5)\nchain { V -> (1) i (2) v (3) <- 0 }\n")
    report = analyse(model)
    assert report.passivity.verdict == NOT
    assert report.passivity.offenders == ("i",)
    text = render_report(report, "text", "pogc report bad.pog")
    assert "VERDICT: not passive" in text and "`i` supplies energy" in text


def test_parameter_of_unknown_sign_is_passive_at_the_defaults_only(compile_text):
    model = compile_text("model maybe\nparam R: real = 2\ninput V = 1\nblock i: dynamic(1, R)\n"
                         "chain { V -> (1) i (2) <- 0 }\n")
    report = analyse(model)
    assert report.passivity.verdict == DEFAULTS
    assert "`i`" in report.passivity.dissipation and "not proven" in report.passivity.dissipation


def test_modes_of_the_rlc_are_its_analytic_ones(reports):
    (mode,) = reports["rlc"].modal.modes  # R = 10, L = 0.1, C = 1e-3
    assert mode.eigenvalue == pytest.approx(complex(-50, np.sqrt(10000 - 2500)))
    assert mode.time_constant == pytest.approx(0.02)
    assert mode.natural_frequency == pytest.approx(100 / (2 * np.pi))
    assert mode.damping == pytest.approx(0.5)


def test_midpoint_balances_the_books_and_rk4_shows_its_residual(reports):
    report = reports["drivetrain"]
    signals = {"tau_m": Signal((0.0, 0.1, 0.1), (0.0, 0.0, 1.0))}
    midpoint = with_simulation(report, "python", 1.0, 1e-3, "midpoint", signals).simulation
    rk4 = with_simulation(report, "python", 1.0, 1e-3, "rk4", signals).simulation
    assert midpoint.relative_residual < 1e-10
    assert rk4.relative_residual > 10 * midpoint.relative_residual
    ranking = midpoint.ranking()
    assert {name for name, _, _, _ in ranking} == {"w_1", "w_2", "damping"}
    assert ranking[0][1] >= ranking[-1][1] > 0
    supplied = dict(midpoint.supplied)["tau_m"][-1]
    dissipated = sum(values[-1] for _, values in midpoint.dissipated)
    stored = sum(values[-1] - values[0] for _, values in midpoint.stored)
    assert stored == pytest.approx(supplied - dissipated, rel=1e-3)  # per-element trapezoid sums


@pytest.mark.parametrize("style", ["text", "md", "html"])
def test_every_format_renders(reports, style):
    report = with_simulation(reports["rlc"], "python", 0.05, 1e-4, "midpoint", {})
    out = render_report(report, style, "pogc report models/rlc.pog")
    assert "generated by pogc: pogc report models/rlc.pog" in out.splitlines()[0] + out.splitlines()[1]
    assert "passive (proven" in out
    if style == "md":
        assert "$\\frac{L i^{2}}{2}$" in out
    if style == "html":
        # the scheme, the run, four plots of its energy books and the frequency response
        assert out.count("<svg") == 7 and "<script" not in out and "http" not in out.split("<svg")[0]
        assert "POG scheme of rlc" in out


def test_generated_engine_report_is_current(tmp_path):
    """Rerun the command in the banner of generated/engine_report.md and compare both files."""
    banner = (ROOT / "generated" / "engine_report.md").read_text().splitlines()[0]
    command = shlex.split(banner.removeprefix("<!-- generated by pogc: ").removesuffix(" -->"))
    assert command[:2] == ["pogc", "report"]
    args, outputs = [], []
    iterator = iter(command[2:])
    for item in iterator:
        if item == "-o":
            target = next(iterator)
            outputs.append(target)
            args += ["-o", str(tmp_path / target.split("/")[-1])]
        else:
            args.append(item)
    if "--target" in args and args[args.index("--target") + 1] == "c" and not shutil.which("cc"):
        pytest.skip("no C compiler")
    assert main(["report", *args]) == 0
    for target in outputs:
        produced = (tmp_path / target.split("/")[-1]).read_text()
        expected = (ROOT / target).read_text()
        assert produced.replace(str(tmp_path) + "/", "generated/") == expected, target


@pytest.mark.parametrize("args,fragment", [
    (["--simulate", "--t-end", "1"], "`--simulate` needs `--t-end` and `--dt`"),
    (["-o", "report.pdf"], "cannot tell the format of `report.pdf`"),
])
def test_report_option_errors(args, fragment, capsys):
    assert main(["report", "models/rlc.pog", *args]) == 2
    assert fragment in capsys.readouterr().err


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        if shutil.which(name):
            return shutil.which(name)
    return None


@pytest.mark.skipif(_chromium() is None, reason="no Chromium: `apt-get install chromium` to run the screenshot test")
def test_html_report_renders_in_headless_chromium(tmp_path, reports):
    report = with_simulation(reports["drivetrain"], "python", 0.5, 1e-3, "midpoint", {})
    page = tmp_path / "report.html"
    page.write_text(render_report(report, "html", "pogc report models/drivetrain.pog"))
    shot = tmp_path / "shot.png"
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / 'profile'}", "--window-size=1200,3000", f"--screenshot={shot}"]
    run = subprocess.run([_chromium(), *flags, page.as_uri()], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20000  # a rendered page, not a blank one
    dumped = subprocess.run([_chromium(), *flags[:-1], "--dump-dom", page.as_uri()], capture_output=True, text=True,
                            timeout=120)
    assert dumped.stdout.count("<svg") == 7 and 'id="verdict"' in dumped.stdout  # with the Bode plot


def _rendered_outside_math(markdown: str) -> tuple[list[str], str]:
    """Math blocks and everything else of a Markdown text, as a CommonMark renderer with dollar math sees it."""
    from markdown_it import MarkdownIt
    from mdit_py_plugins.dollarmath import dollarmath_plugin

    parser = MarkdownIt("commonmark").enable("table").use(dollarmath_plugin)
    math, text = [], []

    def walk(tokens):
        for token in tokens:
            if token.type in ("math_block", "math_inline", "math_block_eqno"):
                math.append(token.content)
            elif token.children:
                walk(token.children)
            elif token.content:
                text.append(token.content)
    walk(parser.parse(markdown))
    return math, "\n".join(text)


@pytest.mark.parametrize("path", ["models/engine.pog", "models/rlc.pog", "tests/models/bridge.pog"])
def test_markdown_math_is_all_inside_math_blocks(path):
    from pogc.report.view import render_report

    markdown = render_report(pogc.analyse(pogc.load(path)), "md", "pogc report x")
    math, text = _rendered_outside_math(markdown)
    assert len([m for m in math if "bmatrix" in m]) >= 2  # the state space, as display math
    for stray in ("\\begin{", "\\end{", "\\frac", "\\mathbf", "^{T}", "\\qquad"):
        assert stray not in text, stray
    assert not [line for line in markdown.splitlines() if line.startswith("%")]


def test_a_shared_denominator_is_named_once_and_the_terms_shrink():
    from pogc.report.view import render_report

    report = pogc.analyse(pogc.load("tests/models/bridge.pog"))
    text = render_report(report, "text", "pogc report bridge")
    assert "where (denominators shared by the terms below)\n  Δ1 = " in text
    assert text.count("Δ1") > 10 and len(text) < 100_000  # 240 kB when every term spelled it out
    math, rest = _rendered_outside_math(render_report(report, "md", "pogc report bridge"))
    assert any(m.startswith("\\begin{aligned}\\Delta_{1}") for m in math)


def test_coinciding_traces_are_drawn_once_with_both_names():
    from pogc.report.plots import _merged

    t = np.linspace(0, 1, 50)
    merged = _merged([("(3)", np.sin(t)), ("(4)", np.sin(t)), ("(5)", np.cos(t))])
    assert [name for name, _ in merged] == ["(3) = (4)", "(5)"]


def test_poles_past_the_double_range_leave_the_frequency_response_out_without_a_warning(capsys):
    # R/L = 1e308: the modes are finite, ten times the fastest is not (the fuzzer's long run printed NumPy's
    # warnings from the frequency axis and the solves)
    model = pogc.load(ROOT / "models/rlc.pog", R=1e300, L=1e-8)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        report = pogc.analyse(model)
    assert report.io is None and report.modal.modes  # the modes are still there


def test_a_simulated_report_shows_the_run_and_what_drove_it():
    """The engine's report had no trace of its tip-in: the energy figures, not the manoeuvre.  The run's first
    figure now draws each signal that drove it, then the main states."""
    from pogc.report.plots import report_figures
    from pogc.running.signals import parse_signal

    model = pogc.load(ROOT / "models" / "rlc.pog")
    signals = {"V": parse_signal("step(0.01, 0, 2)", "--input")}
    run = pogc.simulate(model, "python", 0.05, 1e-4, "midpoint", signals)
    report = pogc.analyse(model, run, signals)
    (name, values), = report.simulation.driven
    times = report.simulation.times
    assert name == "V" and values[times < 0.01].max() == 0 and values[times > 0.01].min() == 2
    states = dict(report.simulation.states)
    assert np.ptp(states["v"]) > 0.5  # the capacitor charged: something moved
    assert [title for title, _ in report_figures(report)][0] == "The run"


def test_the_markdown_report_survives_a_renderer_without_math():
    """#27 item 8: a display matrix's row that began with `- ` was a list item to a CommonMark renderer that
    knows no `$$`, and the Dissipation heading carried the whole sum."""
    text = (ROOT / "generated" / "engine_report.md").read_text()
    headings = [line for line in text.splitlines() if line.startswith("#")]
    assert headings and max(len(line) for line in headings) < 80
    inside = False
    for line in text.splitlines():
        if line.strip() == "$$" or line.startswith("$$") and not line.rstrip().endswith("$$"):
            inside = not inside
        elif inside:
            assert line.lstrip()[:2] not in ("- ", "+ ", "* "), line
    assert "{-} R_{f} - R_{t}" in text  # the row that was a list item


def _script_blocks(page: str) -> list[str]:
    """The text of every <script> element, as an HTML parser splits it (a `</script` ends one)."""
    import re

    return re.findall(r"<script[^>]*>(.*?)</script", page, flags=re.S | re.I)


def test_the_interactive_report_embeds_the_js_simulator_and_the_reports_run(tmp_path):
    from pogc.report.view import interactive_view

    page = tmp_path / "rlc.html"
    assert main(["report", "models/rlc.pog", "--simulate", "--t-end", "0.2", "--dt", "1e-4", "--every", "4",
                 "--input", "V=pwl(0:0, 0.1:1)", "--interactive", "-o", str(page)]) == 0
    text = page.read_text()
    assert "--interactive" in text.splitlines()[1]  # the banner's command regenerates this page
    blocks = _script_blocks(text)
    module, run, signals = (json.loads(b) for b in blocks[:3])
    model = pogc.load("models/rlc.pog")
    assert module == pogc.generate(model, ["js"])["rlc.mjs"]
    assert run == {"tEnd": 0.2, "dt": 1e-4, "method": "rk4", "every": 4}
    assert signals == {"V": {"times": [0.0, 0.1], "values": [0.0, 1.0]}}
    # without a run of its own, the page starts from five of the slowest mode's time constants
    started = json.loads(interactive_view(analyse(model))["run"])
    assert started["method"] == "adaptive" and 0 < started["tEnd"] < 10


def test_interactive_needs_an_html_report(capsys):
    assert main(["report", "models/rlc.pog", "--interactive"]) == 2
    assert "`--interactive` makes an HTML page" in capsys.readouterr().err
    assert main(["report", "models/rlc.pog", "--interactive", "-o", "x.md"]) == 2


def test_model_text_cannot_close_the_interactive_reports_scripts(tmp_path):
    from test_injection import hostile_model

    source = tmp_path / "hostile.pog"
    source.write_text(hostile_model("</script><script>alert(1)</script><!--", "ohm"))
    page = tmp_path / "hostile.html"
    assert main(["report", str(source), "--interactive", "-o", str(page)]) == 0
    blocks = _script_blocks(page.read_text())
    assert len(blocks) == 4  # the module, the run, the signals and the page's own script: no fifth
    assert "alert(1)" in json.loads(blocks[0])  # the doc is in the module, as data
