"""What a new user hits first, round four (#48), the rest of its items: each as the user met it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT
from support.fuzzing import same_state_space

import pogc
from pogc.front.cli import main
from pogc.source.formatter import WIDTH, format_source

DC_MOTOR = (ROOT / "models" / "dc_motor.pog").read_text()


def _check(tmp_path: Path, capsys, text: str, name: str = "model.pog") -> str:
    path = tmp_path / name
    path.write_text(text)
    assert main(["check", str(path)]) == 2
    return capsys.readouterr().err


# ---- item 16: the derived text, a misspelt kind, the formatter's width -----------------------------------------

TWO_LOADS = """model two "an inertia against two nonlinear loads and a damper"
param J: positive = 0.01 [kg*m^2]
param c: positive = 0.5 [N*m]
param b: positive = 0.5 [N*m*s]
input tau: through = 1 [N*m]
block w: dynamic(J, b, state = across, init = 0) [rad/s]
block load: static(law = c * tanh(delta)) [N*m]
block brake: static(law = c * delta^3) [N*m]
chain { tau -> (1) w (2) load (3) <- 0 }
chain { (2) brake (3) }
"""


def test_a_state_equation_with_two_nonlinear_terms_reads_as_a_sum(tmp_path, capsys):
    path = tmp_path / "two.pog"
    path.write_text(TWO_LOADS)
    assert main(["derive", str(path)]) == 0
    out = capsys.readouterr().out
    assert "J*w' = -b*w + tau - y_{brake} - y_{load}" in out
    assert "+ -" not in out


@pytest.mark.parametrize("old, new", [("dynamic(J, b, state = across)", "dinamic(J, b, state = across)"),
                                      ("dynamic(L_a, R_a, state = through)", "dynamc(L_a, R_a, state = through)"),
                                      ("connection(K_m)", "conection(K_m)")])
def test_a_misspelt_kind_is_one_error_not_a_cascade(tmp_path, capsys, old, new):
    """`output speed = w` used to add "`w` is a dinamic block and has no value" to the unknown kind."""
    assert old in DC_MOTOR
    err = _check(tmp_path, capsys, DC_MOTOR.replace(old, new))
    assert "error[P206]" in err and err.count("error[") == 1, err


def _code_width(line: str) -> int:
    """A line's width before its doc string (the author's text, which the formatter never breaks)."""
    return len(line.split(' "')[0]) if '"' in line else len(line)


LONG = """model long
param k1: positive = 1 [N/m]
param k3: positive = 1 [N/m^3]
fn lift(x, open, close, L) = if(x > open and x < close, L / 2 * (1 - cos(2 * pi * (x - open) / (close - open))), 0)
block spring: dynamic(energy = k1 * q^2 / 2 + k3 * q^4 / 4 + k1 * q^6 / 6 + k3 * q^8 / 8, state = through, init = 0) [N]
param a: positive = 1 [m] "short"
param very_long_name_for_a_parameter_that_goes_on_and_on: positive = 1234567890.123456789 [kg*m^2/s^2] "long"
param c: positive = 3 [m] "c"
chain { 0 -> (1) spring (2) <- 0 }
"""


def test_the_formatter_keeps_its_layout_within_its_width():
    out = format_source(LONG)
    assert max(_code_width(line) for line in out.splitlines() if "very_long" not in line) <= WIDTH
    assert format_source(out) == out
    # the widest argument list that brings every line within the width is broken, each argument under its bracket
    assert "fn lift(x, open, close, L) = if(x > open and x < close,\n" in out
    assert "\n" + " " * (out.splitlines()[3].index("if(") + 3) + "L / 2 *" in out
    assert "block spring: dynamic(energy = k1 * q^2 / 2 + k3 * q^4 / 4 + k1 * q^6 / 6 + k3 * q^8 / 8,\n" in out
    # a declaration the columns cannot hold within the width is set alone; the rest of its run in columns
    lines = out.splitlines()
    assert 'param a: positive = 1 [m]  "short"' in lines and 'param c: positive = 3 [m]  "c"' in lines
    assert same_state_space(pogc.compile_source(out, "long.pog"), pogc.compile_source(LONG, "long.pog"))


def test_a_line_no_argument_list_can_bring_within_the_width_is_left_alone():
    text = ("model m\nparam p_1 = 1\nparam p_2 = 2\nlet y = sin(p_1 - p_2) * p_1 * p_2 / sqrt(p_1 * p_2) * "
            "exp(min(p_1, p_2) / max(p_1, p_2)) * cos(p_1 * p_2 * p_1 * p_2 * p_1)\n")
    assert format_source(text) == text


# ---- item 9: a unit error names the parameter and the unit ---------------------------------------------------------

def test_a_wrong_unit_is_one_error_that_labels_the_parameters_and_names_the_units(tmp_path, capsys):
    old = "2e-4   [kg*m^2]"
    assert old in DC_MOTOR
    err = _check(tmp_path, capsys, DC_MOTOR.replace(old, "2e-4   [kg*m]"))
    assert err.count("error[") == 1, err  # not the four that follow from it
    assert "R = `b` times the state gives the through signal of section (3) N*m or J (kg*m^2/s^2)" in err
    assert "but it is N (kg*m/s^2)" in err
    assert "`J` is declared in [kg*m]" in err and "`b` is declared in [N*m*s/rad]" in err
    assert err.count("`w` is declared in [rad/s]") == 1


def test_the_hint_gives_the_unit_the_argument_would_need(tmp_path, capsys):
    old = "1.2    [ohm]"
    assert old in DC_MOTOR
    err = _check(tmp_path, capsys, DC_MOTOR.replace(old, "1.2    [H]"))
    assert "`R_a` is declared in [H]" in err
    assert "with the other units as they are, R = `R_a` would be in [ohm]" in err
    assert "Wb (kg*m^2/(s^2*A)), but it is V (kg*m^2/(s^3*A))" in err


@pytest.mark.parametrize("dimension, text", [((1, 2, -2), "N*m or J (kg*m^2/s^2)"), ((1, 2, -3), "W (kg*m^2/s^3)"),
                                             ((1, 1, -2), "N (kg*m/s^2)"), ((1, -1, -2), "Pa (kg/(m*s^2))"),
                                             ((1, 2, -1), "N*m*s (kg*m^2/s)"), ((1, 0, -2), "N/m (kg/s^2)"),
                                             ((1, 3, -2), "N*m^2 (kg*m^3/s^2)"), ((-1, 4, 2), "m^3/Pa (m^4*s^2/kg)"),
                                             ((0, 3, -1), "m^3/s"), ((0, 0, 0, 1), "A"), ((0, 1), "m")])
def test_units_are_said_by_their_names(dimension, text):
    from pogc.ground.units import named_text
    assert named_text(tuple(dimension) + (0,) * (7 - len(dimension))) == text


# ---- item 5: a run that starts at an equilibrium, a file's point or a given state --------------------------------

QUARTER = """model quarter "a quarter car in g, kN/mm and N*s/mm, resting under gravity"
param m_s: positive = 400000 [g]    "sprung mass"
param k_s: positive = 0.02 [kN/mm]  "suspension spring"
param d_s: positive = 1.5 [N*s/mm]  "suspension damper"
param g: positive = 9.81 [m/s^2]
input F: through = -m_s * g [N]  "weight"
block v: dynamic(m_s, state = across, init = 0) [m/s]  "body speed"
block spring: dynamic(1 / k_s, state = through, init = 0) [N]  "spring force"
block damper: static(G = d_s) [N]
chain { F -> (1) v (2) spring (3) <- 0 }
chain { (2) damper (3) }
"""


@pytest.fixture(scope="module")
def quarter(tmp_path_factory):
    path = tmp_path_factory.mktemp("quarter") / "quarter.pog"
    path.write_text(QUARTER)
    return path


@pytest.mark.parametrize("target", ["c", "python"])
def test_a_run_from_the_equilibrium_rests_where_the_default_start_sags(quarter, target):
    model = pogc.load(quarter)
    sags = pogc.simulate(model, target, 1.0, 1e-3)
    rests = pogc.simulate(model, target, 1.0, 1e-3, initial="equilibrium")
    weight = 400 * 9.81
    assert np.ptp(sags.column("spring")) > 0.1 * weight  # it moved: the spring takes up the weight
    assert rests.column("spring")[0] == pytest.approx(-weight, rel=1e-12)
    assert np.ptp(rests.column("spring")) <= 1e-9 * weight and np.ptp(rests.column("v")) <= 1e-9


def test_the_command_line_starts_at_an_equilibrium_a_file_and_a_state(quarter, tmp_path, capsys):
    assert main(["equilibrium", str(quarter), "--format", "json"]) == 0
    point = tmp_path / "point.json"
    point.write_text(capsys.readouterr().out)
    out = tmp_path / "run.csv"
    common = ["simulate", str(quarter), "--t-end", "0.5", "--dt", "1e-3", "--csv", str(out)]
    assert main([*common, "--init", "equilibrium"]) == 0
    assert "warning" not in capsys.readouterr().err  # a run at rest closes its books to rounding
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    assert rows[0, 2] == pytest.approx(-3924.0) and np.ptp(rows[:, 2]) < 1e-6
    # a file's point, then one state overriding it, with a unit converted into the state's
    assert main([*common, "--init", str(point), "--init", "v=36 km/h", "--target", "python"]) == 0
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    assert rows[0, 1] == pytest.approx(10.0) and rows[0, 2] == pytest.approx(-3924.0)
    assert np.ptp(rows[:, 1]) > 1.0


@pytest.mark.parametrize("init, code, said", [
    ("x=1", "P503", "`x` is not a state of `quarter`"),
    ("nothing", "P502", "is neither `equilibrium`, a .json file nor NAME=VALUE"),
    ("bad.json", "P501", "is not JSON"),
    ("inf.json", "P502", "the initial value of `v` in"),
    ("deep.json", "P501", "nests or spells its values past what is read"),
    ("missing.json", "P501", "cannot read"),
])
def test_a_bad_initial_state_is_one_error(quarter, tmp_path, capsys, monkeypatch, init, code, said):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.json").write_text('{"states": {"v": 1,}}')
    (tmp_path / "inf.json").write_text('{"states": {"v": 1e999}}')
    (tmp_path / "deep.json").write_text("[" * 100_000)
    assert main(["simulate", str(quarter), "--t-end", "0.1", "--dt", "1e-3", "--init", init]) == 2
    err = capsys.readouterr().err
    assert f"error[{code}]" in err and said in err and "Traceback" not in err
    if init == "bad.json":
        assert "bad.json:1:20" in err


# ---- item 6: the discrete gradient's balance does not depend on a state's unit ------------------------------------

def _loop_in_units(scale: float) -> str:
    """An undamped inductor and nonlinear capacitor, the charge counted in units of `scale` coulomb (the
    current into the capacitor through a gain 1 / scale)."""
    return f"""model loop "a lossless loop, the charge in units of {scale!r} C"
param L: positive = 0.5
param C: positive = 0.1
param k: positive = 2
param s: positive = {scale!r}
block i: dynamic(L, state = through, init = 0)
block scale: connection(1 / s)
block q: dynamic(energy = (s * q)^2 / (2 * C) + k * (s * q)^4 / 4, state = across, init = 1.5 / s)
chain {{ 0 -> (1) i (2) scale (3) q (4) <- 0 }}
"""


@pytest.mark.parametrize("target", ["c", "python"])
def test_the_discrete_gradient_keeps_the_energy_in_any_unit_of_the_state(target):
    drift = {}
    for scale in (1.0, 1e-2, 1e-4):
        model = pogc.compile_source(_loop_in_units(scale), "loop.pog")
        run = pogc.simulate(model, target, 20.0, 0.01, "gradient")
        energy = run.column("E")
        assert np.ptp(run.column("q")) * scale == pytest.approx(3.0, rel=1e-5)  # the same swing of charge
        drift[scale] = float(np.max(np.abs(energy - energy[0])) / energy[0])
    assert max(drift.values()) <= 1e-13, drift  # the midpoint rule drifts 1.2e-4 here, in every unit


def test_setting_a_state_points_at_init(quarter, capsys):
    assert main(["simulate", str(quarter), "--t-end", "0.1", "--dt", "1e-3", "--set", "v=1"]) == 2
    assert "pogc simulate --init v=VALUE" in capsys.readouterr().err


# ---- item 7: the last copy of a repetition, named whatever N is ---------------------------------------------------

LADDER = ((ROOT / "models" / "ladder.pog").read_text()
          + "output v_end = cell_last.v [V]\noutput i_in = cell_first.i [A]\n")


@pytest.mark.parametrize("count", [3, 8, 20])
def test_the_last_and_first_copies_are_named_whatever_n_is(count):
    model = pogc.compile_source(LADDER, str(ROOT / "models" / "ladder_end.pog"), {"N": count})
    outputs = {o.name: str(o.value) for o in model.outputs}
    assert outputs["v_end"] == f"cell_{count}.v" and outputs["i_in"] == "cell_1.i"
    run = pogc.simulate(model, "c", 0.01, 1e-5)
    assert np.array_equal(run.column("v_end"), run.column(f"cell_{count}.v"))
    assert np.ptp(run.column("v_end")) > 0.01  # the line's end moved


def test_a_block_declared_with_a_copys_name_keeps_it(tmp_path):
    text = (ROOT / "models" / "ladder.pog").read_text()
    text = text.replace("block load:", "block cell_last: fluid.restriction(R = R_load)\nblock load:")
    model = pogc.compile_source(text.replace("(2) load (3)", "(2) load (3) cell_last (4)"),
                                str(ROOT / "models" / "x.pog"))
    assert "cell_last" in {b.name for b in model.blocks}


# ---- item 8: the did-you-mean of an instance's state -----------------------------------------------------------

def test_a_member_of_an_instance_that_is_its_own_state_suggests_the_instance(tmp_path, capsys):
    """The library's one-block elements are named `self`: a shaft instance's state is `st_4`, not `st_4.w`."""
    text = ('model st "a library shaft repeated"\nimport "lib/mechanical.pog" as mech\ndim N = 4\n'
            "input tau: through = 1 [N*m]\nblock st: mech.shaft(J = 0.1, b = 0.01)\n"
            "block load: static(G = 1) [N*m]\nchain { tau -> (1) st * N (2) load (3) <- 0 }\n"
            "output w_end = st_4.w [rad/s]\n")
    err = _check(tmp_path, capsys, text)
    assert "unknown name `st_4.w`" in err and "did you mean `st_4`?" in err and "st_4.b" not in err


def test_a_long_matrix_is_broken_a_row_to_a_line():
    text = ("model m\nlet K = [1.0000001, 2.0000002, 3.0000003, 4.0000004, 5.0000005; "
            "6.0000006, 7.0000007, 8.0000008, 9.0000009, 10.000001]\n")
    out = format_source(text)
    assert out == ("model m\nlet K = [1.0000001, 2.0000002, 3.0000003, 4.0000004, 5.0000005;\n"
                   "         6.0000006, 7.0000007, 8.0000008, 9.0000009, 10.000001]\n")
    assert format_source(out) == out


def test_the_api_takes_z_itself_and_refuses_what_is_no_initial_state(quarter):
    model = pogc.load(quarter)
    run = pogc.simulate(model, "c", 0.01, 1e-3, initial=[0.5, -3924.0])
    assert run.column("v")[0] == 0.5 and run.column("spring")[0] == -3924.0
    for bad in ([0.5], 3.0, {"v": "fast"}, [0.5, object()]):
        with pytest.raises(pogc.PogError) as raised:
            pogc.simulate(model, "c", 0.01, 1e-3, initial=bad)
        assert raised.value.diagnostics[0].code == "P502", bad
