"""Transfer functions against referees no one here wrote: python-control's frequency response of
`linearize(...).to_control()` and lcapy's symbolic transfer functions of circuits; and by hand."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp
from conftest import MODELS
from support.networks_random import draw, lcapy_text, pog_text

import pogc
from pogc.analyses.transfer import S

OMEGA = np.logspace(-1, 5, 20)


@pytest.mark.parametrize(("name", "settings"), [("rlc", {}), ("msd", {}), ("dc_motor", {}), ("drivetrain", {}),
                                                ("ladder", {"N": 4}), ("engine", {"n": 4})])
def test_every_entry_is_python_controls_frequency_response(name, settings):
    model = pogc.load(MODELS / f"{name}.pog", **settings)
    matrix = pogc.transfer(model)
    linear = pogc.linearize(model)
    system = linear.to_control()
    if name == "ladder":
        assert len(model.states) == 8
    assert matrix.symbolic == (name != "engine")  # the engine's crank gain moves with theta: a linearisation
    checked = 0
    for entry in matrix.entries:
        i, o = linear.inputs.index(entry.input), linear.outputs.index(entry.output)
        theirs = np.array([np.asarray(system(1j * w)).reshape(system.noutputs, system.ninputs)[o, i] for w in OMEGA])
        ours = entry.response(OMEGA)
        scale = float(np.max(np.abs(theirs)))
        if scale == 0:  # no path from this input to this output: ours is zero as well
            assert np.max(np.abs(ours)) == 0 and entry.numerator == 0
            continue
        assert np.max(np.abs(ours - theirs)) <= 1e-9 * scale, (entry.input, entry.output)
        checked += 1
    assert checked >= 1


def test_the_rlc_by_hand_with_its_parameters_as_symbols():
    model = pogc.load(MODELS / "rlc.pog")
    entry = pogc.transfer(model, ["V"], ["v"]).entries[0]
    R, L, C = (next(s for s in sp.Matrix(model.L).free_symbols | sp.Matrix(model.A).free_symbols if s.name == n)
               for n in ("R", "L", "C"))
    assert sp.simplify(entry.expression - 1 / (L * C * S**2 + R * C * S + 1)) == 0
    assert entry.dc_gain == pytest.approx(1.0)
    current = pogc.transfer(model, ["V"], ["i"]).entries[0]  # the admittance C s / (L C s^2 + R C s + 1)
    assert sp.simplify(current.expression - C * S / (L * C * S**2 + R * C * S + 1)) == 0
    assert current.zeros == (0j,) and current.dc_gain == 0


@pytest.mark.filterwarnings("ignore:Removing voltage source:UserWarning")  # lcapy's: the source is the input
@pytest.mark.parametrize("seed", [2, 5, 7])  # draws whose capacitors the source reaches, which lcapy solves in < 1 s
def test_circuits_have_the_transfer_functions_lcapy_gives(seed):
    lcapy = pytest.importorskip("lcapy", reason="lcapy is not installed (pip install lcapy; the test extra has it)")
    elements = draw(np.random.default_rng(seed), 4, 3, False)
    model = pogc.compile_source(pog_text(elements), "random.pog")
    circuit = lcapy.Circuit(lcapy_text(elements))
    source = next(e for e in elements if e.name == "V1")
    capacitors = [e for e in elements if e.kind == "C" and e.name in model.states]
    matrix = pogc.transfer(model, ["V1"], [c.name for c in capacitors])
    compared = 0
    for element, entry in zip(capacitors, matrix.entries):
        expression = circuit.transfer(source.p, source.q, element.p, element.q).sympy
        theirs = sp.lambdify(S, expression.subs({x: S for x in expression.free_symbols if x.name == "s"}), "numpy")
        values = [(complex(v), complex(theirs(1j * w))) for v, w in zip(entry.response(OMEGA), OMEGA)]
        scale = max(abs(b) for _, b in values)
        if scale == 0:  # a capacitor the source does not reach: ours is zero too
            assert all(a == 0 for a, _ in values) and entry.numerator == 0
            continue
        assert all(abs(a - b) <= 1e-9 * scale for a, b in values), element.name
        compared += 1
    assert compared >= 1


def test_a_40_state_ladder_is_symbolic_and_matches_its_numbers():
    model = pogc.load(MODELS / "ladder.pog", N=20)
    assert len(model.states) == 40
    entry = pogc.transfer(model, ["V"], [model.states[-1]]).entries[0]
    assert sp.Poly(entry.denominator, S).degree() == 40 and not entry.numerator.has(S)
    L, A, B = (np.array(sp.Matrix(m).subs(model.numeric_defaults).evalf(), dtype=float) for m in (model.L, model.A,
                                                                                                  model.B))
    for w in (10.0, 300.0, 3000.0):
        direct = np.linalg.solve(1j * w * L - A, B[:, 0])[-1]
        assert abs(entry.response([w])[0] - direct) <= 1e-9 * abs(direct)


def test_the_command_prints_text_json_and_latex_and_draws_the_bode_plot(tmp_path, capsys):
    from pogc.front.cli import main
    assert main(["transfer", str(MODELS / "dc_motor.pog"), "--input", "V", "--output", "speed", "--format", "json",
                 "--plot", str(tmp_path / "bode.png")]) == 0
    record = json.loads(capsys.readouterr().out)
    (entry,) = record["entries"]
    assert entry["input"] == "V" and len(entry["poles"]) == 2 and (tmp_path / "bode.png").read_bytes()[:4] == \
        b"\x89PNG"
    assert main(["transfer", str(MODELS / "rlc.pog"), "--output", "v", "--format", "latex"]) == 0
    assert r"\frac{1}{C L s^{2} + C R s + 1}" in capsys.readouterr().out
    assert main(["transfer", str(MODELS / "rlc.pog"), "--output", "nothere"]) == 2
    assert "no output or state `nothere`" in capsys.readouterr().err
    (tmp_path / "mine.png").write_text("mine")
    assert main(["transfer", str(MODELS / "rlc.pog"), "--plot", str(tmp_path / "mine.png")]) == 2
    assert (tmp_path / "mine.png").read_text() == "mine"


def test_a_nonlinear_model_is_the_transfer_function_of_its_linearisation():
    model = pogc.load(MODELS / "duffing.pog")
    assert model.is_nonlinear_model
    matrix = pogc.transfer(model)
    assert not matrix.symbolic and matrix.point == "initial"
    linear = pogc.linearize(model, "initial")
    system = linear.to_control()
    for entry in matrix.entries:
        i, o = linear.inputs.index(entry.input), linear.outputs.index(entry.output)
        theirs = np.array([np.asarray(system(1j * w)).reshape(system.noutputs, system.ninputs)[o, i] for w in OMEGA])
        scale = float(np.max(np.abs(theirs))) or 1.0
        assert np.max(np.abs(entry.response(OMEGA) - theirs)) <= 1e-9 * scale


def test_the_report_has_a_transfer_section_when_asked(tmp_path):
    plain = subprocess.run([sys.executable, "-m", "pogc", "report", str(MODELS / "dc_motor.pog")],
                           capture_output=True, text=True)
    assert plain.returncode == 0 and "transfer functions" not in plain.stdout
    asked = subprocess.run([sys.executable, "-m", "pogc", "report", str(MODELS / "dc_motor.pog"), "--transfer",
                            "-o", str(tmp_path / "r.txt"), "-o", str(tmp_path / "r.md")],
                           capture_output=True, text=True)
    assert asked.returncode == 0, asked.stderr
    text, markdown = (tmp_path / "r.txt").read_text(), (tmp_path / "r.md").read_text()
    assert "det(s L - A) = J*L_a*s**2" in text
    assert "V -> speed: (K_m) / (J*L_a*s**2" in text and "poles -469.3, -11.16" in text
    assert "## Transfer functions" in markdown and r"\frac{K_{m}}" in markdown
    assert text.startswith("# generated by pogc: pogc report") and "--transfer" in text.splitlines()[0]
