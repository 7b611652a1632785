"""Operating points and linearisation (issue #14, its first part): against L^-1 A and L^-1 B, against finite
differences of the generated simulator, against python-control's own step response, and on equilibria."""

from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp
from conftest import MODELS

import pogc
from pogc.analyses.operating import equilibrium, linearize
from pogc.front.cli import main
from pogc.ground.diagnostics import PogError
from pogc.running.simulation import load_simulator

LINEAR = ["rlc", "dc_motor", "drivetrain", "msd", "ladder", "engine"]


def numeric(matrix, model) -> np.ndarray:
    return np.array(model.inline(sp.Matrix(matrix)).xreplace(model.operating_point()).evalf(), dtype=float)


@pytest.mark.parametrize("stem", LINEAR)
def test_the_linearisation_of_a_linear_model_is_L_inverse_A_and_B(stem):
    model = pogc.load(MODELS / f"{stem}.pog")
    result = linearize(model)
    n = len(model.states)
    L, A, B = numeric(model.L, model), numeric(model.A, model), numeric(model.B, model)
    np.testing.assert_allclose(result.A[:n, :n], np.linalg.solve(L, A), rtol=1e-12, atol=1e-12 * np.abs(A).max())
    np.testing.assert_allclose(result.B[:n], np.linalg.solve(L, B), rtol=1e-12, atol=1e-12 * max(np.abs(B).max(), 1))
    assert result.states[:n] == model.states and result.inputs == model.inputs


@pytest.mark.parametrize("stem", ["duffing", "pendulum", "friction_drive", "orifice_eq6"])
def test_the_linearisation_of_a_nonlinear_model_matches_finite_differences_of_its_simulator(stem):
    model = pogc.load(MODELS / f"{stem}.pog")
    result = linearize(model)
    module = load_simulator(model)
    p, u = module.params(), module.inputs()
    z0 = np.asarray(module.initial_state(p), dtype=float)
    A = np.zeros_like(result.A)
    for j in range(len(z0)):
        h = 1e-6 * max(1.0, abs(z0[j]))
        plus, minus = z0.copy(), z0.copy()
        plus[j] += h
        minus[j] -= h
        A[:, j] = (np.array(module.rhs(0.0, plus, u, p)) - np.array(module.rhs(0.0, minus, u, p))) / (2 * h)
    scale = np.abs(result.A).max()
    assert scale > 0
    assert np.max(np.abs(A - result.A)) < 1e-6 * scale


def test_python_controls_step_response_matches_pogcs_simulation():
    control = pytest.importorskip("control")
    model = pogc.load(MODELS / "rlc.pog")  # at rest, with V = 1 from t = 0: a unit step
    system = linearize(model, at={"i": 0.0, "v": 0.0}).to_control()
    assert isinstance(system, control.StateSpace) and system.state_labels == ["i", "v"] and system.name == "rlc"
    run = pogc.simulate(model, "python", 0.05, 1e-6, "rk4", every=500)
    times = run.column("t")
    response = control.forced_response(system, times, np.ones((1, len(times))), X0=[0.0, 0.0],
                                       return_x=True)
    states = np.asarray(response.states).T
    wanted = np.column_stack([run.column("i"), run.column("v")])
    moved = np.ptp(wanted, axis=0)
    assert moved.min() > 0.01
    assert np.max(np.abs(states - wanted) / moved) < 1e-8


def test_a_unique_equilibrium_is_the_hand_solution():
    model = pogc.load(MODELS / "dc_motor.pog")
    point = equilibrium(model, {"V": 12.0})
    R_a, K_m, b = 1.2, 0.05, 1e-4  # models/dc_motor.pog: i = V b / (R_a b + K_m^2), w = K_m i / b
    i = 12.0 * b / (R_a * b + K_m ** 2)
    assert point.states["i"] == pytest.approx(i, rel=1e-12)
    assert point.states["w"] == pytest.approx(K_m * i / b, rel=1e-12)
    assert point.free == ()


FREE_SHAFT = ("model free_shaft\nparam J: positive = 2\ninput tau: through = 0\n"
              "block w: dynamic(J, state = across, init = 3)\nchain { tau -> (1) w (2) <- 0 }\n")


def test_a_line_of_equilibria_names_its_free_states_and_can_be_fixed(compile_text):
    model = compile_text(FREE_SHAFT)
    point = equilibrium(model)
    assert point.free == ("w",) and point.states["w"] == 3.0  # every speed is an equilibrium: kept at init
    assert equilibrium(model, fixed={"w": -1.5}).states["w"] == -1.5
    with pytest.raises(PogError) as raised:
        equilibrium(model, {"tau": 1.0})  # a torque on a free shaft: no equilibrium at all
    assert "no equilibrium" in raised.value.diagnostics[0].message


def test_the_cli_writes_an_equilibrium_and_linearises_there(tmp_path, capsys):
    assert main(["equilibrium", str(MODELS / "dc_motor.pog"), "--input", "V=12", "--format", "json"]) == 0
    point = json.loads(capsys.readouterr().out)
    (tmp_path / "point.json").write_text(json.dumps(point))
    assert main(["linearize", str(MODELS / "dc_motor.pog"), "--at", str(tmp_path / "point.json"),
                 "--inputs", "V", "--outputs", "speed", "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["inputs"] == ["V"] and data["outputs"] == ["speed"] and np.array(data["C"]).tolist() == [[0, 1]]
    assert main(["linearize", str(MODELS / "dc_motor.pog"), "--outputs", "nothing"]) == 2
    assert "no output `nothing`" in capsys.readouterr().err


def test_the_report_gives_dc_gains_and_zeros_of_each_input_output_pair():
    from pogc.report import analyse

    report = analyse(pogc.load(MODELS / "dc_motor.pog"))
    pairs = {(t.input, t.output): t for t in report.io.pairs}
    R_a, L_a, K_m, b = 1.2, 2.5e-3, 0.05, 1e-4
    assert pairs[("V", "speed")].dc_gain == pytest.approx(K_m / (R_a * b + K_m ** 2), rel=1e-9)
    assert pairs[("V", "speed")].zeros == ()
    # the load torque acts on the rotor directly; its zero is the armature's -R_a / L_a
    (zero,) = pairs[("tau_L", "speed")].zeros
    assert zero == pytest.approx(-R_a / L_a, rel=1e-9)
    assert pairs[("tau_L", "speed")].magnitude[0] == pytest.approx(abs(pairs[("tau_L", "speed")].dc_gain),
                                                                    rel=1e-2)


@pytest.mark.parametrize("stem", LINEAR)
def test_the_symbolic_linearisation_of_a_linear_model_is_its_own_A_and_B(stem):
    from pogc.analyses.operating import linearize_symbolic

    model = pogc.load(MODELS / f"{stem}.pog")
    result = linearize_symbolic(model)
    n = len(model.states)
    assert result.L[:n, :n] == sp.Matrix(model.L)
    assert sp.simplify(model.inline(result.A[:n, :n] - sp.Matrix(model.A))) == sp.zeros(n, n)
    assert sp.simplify(model.inline(result.B[:n, :] - sp.Matrix(model.B))) == sp.zeros(*model.B.shape)


@pytest.mark.parametrize("stem", ["duffing", "pendulum", "friction_drive", "orifice_eq6"])
def test_the_symbolic_linearisation_at_the_initial_state_is_the_numeric_one(stem):
    from pogc.analyses.operating import linearize_symbolic

    model = pogc.load(MODELS / f"{stem}.pog")
    symbolic, numeric_ = linearize_symbolic(model), linearize(model)
    point = {**{s: sp.Float(numeric_.point[n]) for s, n in zip(model.z, numeric_.states)},
             **model.operating_point()}
    L = np.array(symbolic.L.xreplace(point).evalf(), dtype=float)
    A = np.linalg.solve(L, np.array(model.inline(symbolic.A).xreplace(point).evalf(), dtype=float))
    assert np.abs(A).max() > 0
    np.testing.assert_allclose(A, numeric_.A, rtol=1e-12, atol=1e-12 * np.abs(A).max())


def test_averaging_a_kinematic_state_gives_the_hand_mean_over_a_turn():
    model = pogc.load(MODELS.parent / "tests" / "models" / "crank.pog")
    averaged = linearize(model, average={"theta": 2 * np.pi})
    assert averaged.states == ("i",) and averaged.averaged == {"theta": 2 * np.pi}
    L, R, K, R_l = 0.01, 1.0, 2.0, 4.0
    assert averaged.A[0, 0] == pytest.approx(-(R + K ** 2 * R_l / 2) / L, rel=1e-12)
    frozen = linearize(model)  # at theta = 0.3: the gain of that angle
    assert frozen.A[0, 0] == pytest.approx(-(R + K ** 2 * R_l * np.cos(0.3) ** 2) / L, rel=1e-12)


def test_the_averaged_engine_is_the_mean_of_the_frozen_ones_and_its_crank_gains_vanish():
    model = pogc.load(MODELS / "engine.pog", n=2)
    averaged = linearize(model, average={"theta": 2 * np.pi})
    start = linearize(model)
    angles = np.arange(360) * (2 * np.pi / 360)
    mean = np.zeros_like(start.A)
    for angle in angles[::15]:  # 24 frozen linearisations, through the point instead of the average's sampling
        mean += linearize(model, {**start.point, "theta": float(angle)}).A / 24
    keep = [k for k, name in enumerate(start.states) if name != "theta"]
    # every crank coupling of the linear skeleton (speed <-> cylinder pressures) is a crank gain phi, whose
    # mean over a turn is zero (the volume returns); the rest does not depend on the angle
    np.testing.assert_allclose(averaged.A, mean[np.ix_(keep, keep)], rtol=1e-9,
                               atol=1e-9 * np.abs(averaged.A).max())
    speed = averaged.states.index("omega_m")
    cylinders = [k for k, name in enumerate(averaged.states) if name.startswith("P_c")]
    frozen = linearize(model, {**start.point, "theta": 1.0})
    coupling = np.abs(frozen.A[np.ix_([frozen.states.index("omega_m")], cylinders)]).max()
    assert coupling > 0
    assert np.abs(averaged.A[np.ix_([speed], cylinders)]).max() < 1e-9 * coupling


def test_the_cli_prints_the_symbolic_and_the_averaged_linearisation(capsys):
    assert main(["linearize", "models/pendulum.pog", "--symbolic"]) == 0
    out = capsys.readouterr().out
    assert "A[w, theta] = -g*l*m*cos(theta)" in out
    assert main(["linearize", str(MODELS.parent / "tests" / "models" / "crank.pog"), "--average", "theta=2*pi",
                 "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["A"] == [[pytest.approx(-900.0)]] and data["averaged"] == {"theta": pytest.approx(2 * np.pi)}
    assert main(["linearize", "models/engine.pog", "--average", "omega_m"]) == 2
    assert main(["linearize", "models/engine.pog", "--average", "theta=-1"]) == 2


def test_an_init_that_calls_a_fn_linearizes_and_finds_its_equilibrium():
    """`init = start(0.4)` ended linearize and equilibrium in `TypeError: Cannot convert expression to float`
    (as the full engine's initial crank angles did, #31): the function's body is put in first."""
    model = pogc.load(MODELS.parent / "tests" / "models" / "init_fn.pog")
    lin = linearize(model, "initial", None, None, ())
    theta0 = 0.4 / 2 + np.sin(0.4) / 10
    assert lin.A[0, 1] == pytest.approx(-(9.81 / 0.8) * np.cos(theta0), rel=1e-12)
    assert lin.A[1, 0] == pytest.approx(1.0)
    found = equilibrium(model)
    assert abs(found.states["theta"]) < 1e-9 and abs(found.states["w"]) < 1e-9


def _pendulum_roots(sign: float) -> np.ndarray:
    """m l^2 s^2 + d s + sign m g l = 0: the pendulum linearised hanging (+) and upright (-), by hand."""
    mass, length, g, d = 0.5, 0.8, 9.81, 0.01
    return np.sort_complex(np.roots([mass * length ** 2, d, sign * mass * g * length]))


def test_an_equilibrium_says_whether_it_is_stable():
    model = pogc.load(MODELS / "pendulum.pog")
    upright = pogc.equilibrium(model)  # Newton from theta = 2.5 goes up
    hanging = pogc.equilibrium(model, guess={"theta": 0.3})
    assert abs(upright.states["theta"] - np.pi) < 1e-12 and abs(hanging.states["theta"]) < 1e-12
    assert upright.stability.startswith("unstable") and hanging.stability.startswith("stable")
    for point, sign in ((hanging, 1.0), (upright, -1.0)):
        found = np.sort_complex(np.array(point.eigenvalues))
        assert np.allclose(found, _pendulum_roots(sign), rtol=1e-9, atol=0), (found, _pendulum_roots(sign))


def test_a_guess_starts_newton_elsewhere_from_the_command_line(capsys):
    assert main(["equilibrium", str(MODELS / "pendulum.pog"), "--guess", "theta=0.3"]) == 0
    out = capsys.readouterr().out
    assert "stability: stable" in out and "eigenvalues: -0.01563 + 3.502j" in out
    assert main(["equilibrium", str(MODELS / "pendulum.pog"), "--guess", "phi=1"]) == 2
    assert "error[P503]: the model has no state `phi` to guess" in capsys.readouterr().err


def test_a_kinematic_state_makes_the_verdict_marginal():
    point = pogc.equilibrium(pogc.load(MODELS / "engine.pog"))
    assert point.stability.startswith("marginal") or point.stability.startswith("not determined"), point.stability
