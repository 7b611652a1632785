"""A model and a run shown in a notebook: the HTML and LaTeX IPython's display asks for."""

import xml.etree.ElementTree as ET
from pathlib import Path

import pogc
from pogc.notebook import model_html, model_latex, trajectory_html

ROOT = Path(__file__).resolve().parent.parent


class _Formatter:
    def __init__(self):
        self.by_name = {}

    def for_type_by_name(self, module, name, function):
        self.by_name[(module, name)] = function


class _Shell:
    """The part of IPython's shell pogc registers with."""

    def __init__(self):
        self.display_formatter = type("Display", (), {})()
        self.display_formatter.formatters = {"text/html": _Formatter(), "text/latex": _Formatter()}


def test_a_model_shows_its_scheme_equations_and_parameters():
    model = pogc.load(ROOT / "models" / "rlc.pog")
    page = model_html(model)
    assert "<svg" in page and "Series RLC circuit" in page
    assert "<td>R</td><td>10</td><td>ohm</td><td>series resistance</td>" in page
    assert model_latex(model) == ("$$\n\\begin{aligned}\nL \\dot{i} &= - R i + V - v \\\\\n"
                                  "C \\dot{v} &= i\n\\end{aligned}\n$$")
    pendulum = model_latex(pogc.load(ROOT / "models" / "pendulum.pog"))
    assert "\\sin" in pendulum and "\\dot{\\theta} &= w" in pendulum  # a nonlinear law, a kinematic state
    named = model_latex(pogc.load(ROOT / "models" / "engine_full.pog"))
    assert named.startswith("$\\text{7 state equations of") and len(named) < 200  # too long to typeset


def test_model_text_is_escaped_for_html():
    text = (ROOT / "models" / "rlc.pog").read_text().replace(
        '"series resistance"', '"</td><script>alert(1)</script>"')
    page = model_html(pogc.compile_source(text, "rlc.pog"))
    assert "<script>" not in page and "&lt;script&gt;" in page


def test_a_run_shows_its_columns_with_units_and_its_ends():
    run = pogc.simulate(pogc.load(ROOT / "models" / "rlc.pog"), "python", 0.05, 1e-4, "rk4")
    page = trajectory_html(run)
    ET.fromstring(page)  # well-formed
    assert "<th>i [A]</th>" in page and "501 rows" in page and page.count("<tr>") == 1 + 10 + 1


def test_the_display_is_registered_in_ipython_by_type_name():
    shell = _Shell()
    pogc.register_notebook_display(shell)
    html = shell.display_formatter.formatters["text/html"].by_name
    assert set(html) == {("pogc.model", "Model"), ("pogc.runtime", "Trajectory")}
    model = pogc.load(ROOT / "models" / "rlc.pog")
    assert html[("pogc.model", "Model")](model) == model_html(model)
    latex = shell.display_formatter.formatters["text/latex"].by_name[("pogc.model", "Model")]
    assert latex(model) == model_latex(model)
