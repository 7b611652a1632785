"""Nonlinear POG (issue #12): the example models against solutions written here, the energy books of the
discrete gradient, the passivity verdicts, and the errors of the nonlinear path."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from conftest import MODELS
from scipy.integrate import solve_ivp
from test_simulators import needs_cc, relative_difference

import pogc
from pogc.front.cli import main
from pogc.ground.diagnostics import PogError
from pogc.report import DEFAULTS, NOT, PROVEN, analyse
from pogc.running.signals import Signal

TARGETS = ["python", pytest.param("c", marks=needs_cc)]


def load(stem: str, **overrides):
    return pogc.load(MODELS / f"{stem}.pog", **overrides)


def reference(rhs, z0, times):
    """An independent solution: the right-hand side written out here, scipy's DOP853 at 1e-12."""
    solution = solve_ivp(rhs, (times[0], times[-1]), z0, method="DOP853", t_eval=times, rtol=1e-12, atol=1e-12)
    assert solution.success
    return solution.y.T


# ---- the examples against their own solutions ------------------------------------------------------

TANK = dict(A_t=0.5, rho=1000.0, g=9.81, k=2e-4, p_0=2e4)


def torricelli(t):
    """sqrt(p) falls linearly: C sqrt(p)' = -k / 2, until the tank is empty."""
    C = TANK["A_t"] / (TANK["rho"] * TANK["g"])
    return np.maximum(math.sqrt(TANK["p_0"]) - TANK["k"] * t / (2 * C), 0.0) ** 2


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("method,tolerance", [("rk4", 1e-9), ("adaptive", 1e-8), ("gradient", 1e-6)])
def test_tank_drains_as_torricelli_says(target, method, tolerance):
    run = pogc.simulate(load("tank_orifice"), target, 40.0, 1e-2, method, every=100)
    t, p = run.column("t"), run.column("p")
    exact = torricelli(t)
    assert np.ptp(exact) > 0.5 * TANK["p_0"]  # it drains: more than half the pressure goes
    assert np.max(np.abs(p - exact)) < tolerance * np.ptp(exact)


def duffing_rhs(t, z, m=1.0, b=0.1, k1=1.0, k3=0.5):
    v, q = z
    return [(-b * v - (k1 * q + k3 * q ** 3)) / m, v]


def pendulum_rhs(t, z, m=0.5, length=0.8, g=9.81, d=0.01):
    w, theta = z
    return [(-d * w - m * g * length * math.sin(theta)) / (m * length ** 2), w]


def friction_rhs(t, z, J=0.01, F_c=0.5, v_s=0.05, b=0.02, tau=1.0):
    return [(tau - F_c * math.tanh(z[0] / v_s) - b * z[0]) / J]


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("stem,rhs,z0,t_end", [
    ("duffing", duffing_rhs, [0.0, 1.5], 10.0),
    ("pendulum", pendulum_rhs, [0.0, 2.5], 5.0),
    ("friction_drive", friction_rhs, [0.0], 0.5),
])
def test_example_follows_the_equations_written_out_by_hand(target, stem, rhs, z0, t_end):
    model = load(stem)
    run = pogc.simulate(model, target, t_end, t_end / 10000, "rk4", every=100)
    got = np.column_stack([run.column(name) for name in model.states])
    wanted = reference(rhs, z0, run.column("t"))
    assert np.min(np.ptp(wanted, axis=0)) > 0.1  # every state moves
    assert relative_difference(got, wanted) < 1e-8


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("stem", ["duffing", "pendulum", "tank_orifice", "friction_drive", "orifice_eq6"])
def test_discrete_gradient_closes_the_energy_balance_to_rounding(target, stem):
    model = load(stem)
    t_end = {"orifice_eq6": 0.05, "friction_drive": 0.5}.get(stem, 10.0)
    run = pogc.simulate(model, target, t_end, t_end / 1000, "gradient", every=10)
    energy = run.column("E")
    residual = energy - energy[0] - run.column("W_in") + run.column("W_diss")
    scale = max(np.max(np.abs(energy)), np.max(np.abs(run.column("W_diss"))))
    assert np.ptp(energy) > 1e-3 * scale  # energy moved: the balance is not trivially zero
    assert np.max(np.abs(residual)) < 1e-12 * scale
    # the midpoint rule on a non-quadratic energy does not close it (the spring's, the pendulum's)
    if stem in ("duffing", "pendulum"):
        midpoint = pogc.simulate(model, target, t_end, t_end / 1000, "midpoint", every=10)
        energy = midpoint.column("E")
        off = energy - energy[0] - midpoint.column("W_in") + midpoint.column("W_diss")
        assert np.max(np.abs(off)) > 1e3 * np.max(np.abs(residual))


@needs_cc
@pytest.mark.parametrize("method", ["rk4", "adaptive", "midpoint", "gradient"])
@pytest.mark.parametrize("stem", ["duffing", "pendulum", "tank_orifice", "friction_drive", "orifice_eq6"])
def test_python_and_c_agree_on_every_example(stem, method):
    model = load(stem)
    t_end = {"orifice_eq6": 0.05, "friction_drive": 0.5}.get(stem, 5.0)
    python = pogc.simulate(model, "python", t_end, t_end / 1000, method, every=10)
    c = pogc.simulate(model, "c", t_end, t_end / 1000, method, every=10)
    assert python.columns == c.columns
    assert relative_difference(c.data, python.data) < 1e-12


VARIABLE_CAPACITY = """model varcap "A capacitor whose plates move with a kinematic angle: C(theta)"
param C0: positive = 1e-3
param w0: positive = 20
input I: through = 0
block theta: kinematic(w0)
block v: dynamic(energy = q^2 / (2 * C0 * (2 + sin(theta))), R = 2e-3, state = across, init = 2e-3)
chain { I -> (1) v (2) <- 0 }
"""


@pytest.mark.parametrize("target", TARGETS)
def test_a_moving_energy_coefficient_books_the_power_of_the_motion(compile_text, target):
    model = compile_text(VARIABLE_CAPACITY)
    (store,) = model.space.nonlinear.stores
    assert store.modulation != 0
    run = pogc.simulate(model, target, 1.0, 1e-4, "rk4", every=100)
    energy, supplied = run.column("E"), run.column("W_in")
    residual = energy - energy[0] - supplied + run.column("W_diss")
    scale = np.max(np.abs(energy))
    assert np.ptp(supplied) > 0.1 * scale  # no input: what is supplied is the motion's work on the charge
    # RK4's books are the trapezoid rule on the power, second order: 5e-7 of the energy here, a hundred
    # thousand times less than the motion's work that a missing modulation term would leave out
    assert np.max(np.abs(residual)) < 2e-6 * scale
    # the charge leaks through R as q' = -R x, with x = q / C(theta)
    times = run.column("t")
    wanted = reference(lambda t, z: [-2e-3 * z[0] / (1e-3 * (2 + math.sin(20 * t)))], [2e-3], times)
    assert relative_difference(run.column("v")[:, None], wanted) < 1e-8


VECTOR_LAW = """model vector_law "Two capacitors, each discharged through its own piecewise law"
dim n = 2
param C: positive = 1
input I[n]: through = 0
block v[n]: dynamic(C, state = across, init = [1; -2])
block r[n]: static(law = sat(delta, -0.5, 0.5) + if(delta > 0, delta, 0.1 * delta))
chain { I -> (1) v (2) r (3) <- 0 }
"""


@pytest.mark.parametrize("target", TARGETS)
def test_a_vector_law_applies_to_each_element(compile_text, target):
    model = compile_text(VECTOR_LAW)
    (resistor,) = model.space.nonlinear.resistors
    assert len(resistor.values) == 2
    run = pogc.simulate(model, target, 3.0, 1e-4, "rk4", every=100)

    def law(x):
        return min(max(x, -0.5), 0.5) + (x if x > 0 else 0.1 * x)
    wanted = reference(lambda t, z: [-law(z[0]), -law(z[1])], [1.0, -2.0], run.column("t"))
    got = np.column_stack([run.column("v[0]"), run.column("v[1]")])
    assert np.min(np.ptp(wanted, axis=0)) > 0.5
    assert relative_difference(got, wanted) < 1e-6  # the kinks cost RK4 an order at each crossing


# ---- the paper's eq. (6), pointwise ------------------------------------------------------------------

ORIFICE = dict(gamma=1.4, R_air=287.0, T=298.0, C_D=0.8, Pi_lin=0.97, A=2e-5)


def eq6(p_1, p_2):
    """The corrected eq. (6) (docs/engine-data.md, "Gas path"), written out independently:
    the choked branch as its own constant, the unchoked one with its square root, linear above Pi_lin."""
    g, Pi_lin = ORIFICE["gamma"], ORIFICE["Pi_lin"]
    p_us, p_ds = max(p_1, p_2), min(p_1, p_2)
    Pi, Pi_c = p_ds / p_us, (2 / (g + 1)) ** (g / (g - 1))

    def unchoked(P):
        return P ** (1 / g) * math.sqrt(2 * g / (g - 1) * (1 - P ** ((g - 1) / g)))
    if Pi <= Pi_c:
        Psi = math.sqrt(g) * (2 / (g + 1)) ** ((g + 1) / (2 * (g - 1)))
    elif Pi <= Pi_lin:
        Psi = unchoked(Pi)
    else:
        Psi = unchoked(Pi_lin) * (1 - Pi) / (1 - Pi_lin)
    flow = ORIFICE["C_D"] * ORIFICE["A"] * p_us / math.sqrt(ORIFICE["R_air"] * ORIFICE["T"]) * Psi
    return math.copysign(flow, p_1 - p_2) if p_1 != p_2 else 0.0


def test_orifice_law_is_eq6_pointwise_and_continuous_at_the_choke():
    model = load("orifice_eq6")
    (resistor,) = model.space.nonlinear.resistors
    p_1, p_2 = (next(s for s in model.space.states if s.name == name) for name in ("p_1", "p_2"))
    A = model.space.inputs[0]
    law = sp.lambdify([p_1, p_2], model.inline(resistor.values[0]).xreplace(model.defaults).xreplace(
        {A: ORIFICE["A"]}), "math")
    ratios = np.concatenate([np.linspace(0.05, 0.999, 80), [0.5282817877171742, 0.97]])
    checked = 0
    for ratio in ratios:
        for upstream in (5e4, 1e5, 2.5e5):
            for forward in (True, False):
                a, b = (upstream, ratio * upstream) if forward else (ratio * upstream, upstream)
                assert law(a, b) == pytest.approx(eq6(a, b), rel=1e-12, abs=0.0)
                checked += 1
    assert checked == 3 * 2 * len(ratios)
    # both branches meet at the critical ratio, and the flow changes sign with the pressure drop
    Pi_c = (2 / 2.4) ** (1.4 / 0.4)
    assert law(1e5, Pi_c * 1e5 * (1 - 1e-9)) == pytest.approx(law(1e5, Pi_c * 1e5 * (1 + 1e-9)), rel=1e-8)
    assert law(1e5, 2e5) < 0 < law(2e5, 1e5)


@pytest.mark.parametrize("target", TARGETS)
def test_orifice_conserves_mass_and_equalises_the_pressures(target):
    run = pogc.simulate(load("orifice_eq6"), target, 0.3, 6e-5, "gradient", every=125)
    p_1, p_2 = run.column("p_1"), run.column("p_2")
    mass = 2e-3 * p_1 + 1e-3 * p_2  # V p / (R T), times R T
    assert np.max(np.abs(mass - mass[0])) < 1e-12 * mass[0]
    mean = mass[0] / 3e-3
    assert abs(p_1[-1] - mean) < 1e-3 * (2e5 - mean) and abs(p_2[-1] - mean) < 1e-3 * (mean - 1e5)
    assert np.ptp(p_1) > 0.3e5


# ---- the report --------------------------------------------------------------------------------------

def test_friction_drive_and_tank_are_proven_passive():
    for stem, block in (("friction_drive", "friction"), ("tank_orifice", "orifice")):
        report = analyse(load(stem))
        assert report.passivity.verdict == PROVEN, stem
        law = next(d for d in report.dissipations if d.element == block)
        assert law.sign == PROVEN and "proven for Δ > 0 and Δ < 0" in law.note


def test_energy_of_a_store_is_E_of_q_not_a_quadratic_form():
    model = load("duffing")
    q = next(s for s in model.space.states if s.name == "spring")
    stored = {s.block: s.expression for s in analyse(model).stored}
    k1, k3 = sp.Symbol("k1", positive=True), sp.Symbol("k3", positive=True)
    assert sp.expand(stored["spring"] - (k1 * q ** 2 / 2 + k3 * q ** 4 / 4)) == 0


def test_a_law_leaving_the_first_and_third_quadrants_is_not_passive_and_named(compile_text):
    model = compile_text("model diode\nparam C: positive = 1\ninput I: through = 0\n"
                         "block v: dynamic(C, state = across, init = 0.5)\n"
                         "block tunnel: static(law = delta^3 - delta)\n"
                         "chain { I -> (1) v (2) tunnel (3) <- 0 }\n")
    report = analyse(model)
    assert report.passivity.verdict == NOT and report.passivity.offenders == ("tunnel",)
    law = next(d for d in report.dissipations if d.element == "tunnel")
    assert law.sign == NOT and "Δ = " in law.note and "< 0" in law.note
    assert "`tunnel`" in report.passivity.dissipation


def test_a_law_of_the_states_is_sampled_and_says_so():
    report = analyse(load("orifice_eq6"))
    throttle = next(d for d in report.dissipations if d.element == "throttle")
    assert throttle.sign == DEFAULTS and throttle.note.startswith("sampled")
    assert report.passivity.verdict == DEFAULTS


def test_a_source_of_the_states_supplies_energy_and_the_model_is_not_passive(compile_text):
    model = compile_text("model pumped\nparam C: positive = 1\ninput I: through = 0\n"
                         "block v: dynamic(C, 1, state = across, source = sin(t) * v, init = 1)\n"
                         "chain { I -> (1) v (2) <- 0 }\n")
    report = analyse(model)
    assert report.passivity.verdict == NOT and report.passivity.offenders == ("v",)
    supplied = dict(report.sources)
    assert "v (source)" in supplied
    run = pogc.simulate(model, "python", 2.0, 1e-3, "gradient", every=100)
    energy = run.column("E")
    residual = energy - energy[0] - run.column("W_in") + run.column("W_diss")
    assert np.max(np.abs(residual)) < 1e-12 * np.max(np.abs(energy))
    assert np.ptp(run.column("W_in")) > 0  # the source's power is booked as supplied


# ---- errors ------------------------------------------------------------------------------------------

COULOMB = """model coulomb "a mass held by Coulomb friction below its breakaway force"
param m: positive = 1
param F_c: positive = 2
input F: through = 1
block v: dynamic(m, state = across, init = 0.5)
block friction: static(law = F_c * sign(delta))
chain { F -> (1) v (2) friction (3) <- 0 }
"""


@pytest.mark.parametrize("target", TARGETS)
def test_newton_that_does_not_converge_is_an_error_naming_the_time_and_the_state(target):
    """The mass stops at t = 0.5 s and stays: the midpoint equations have no root across the jump of sign(v)
    (the halving of a step that undoes the last one does not make a point look converged there)."""
    model = pogc.compile_source(COULOMB, "coulomb.pog")
    with pytest.raises(PogError) as raised:
        pogc.simulate(model, target, 2.0, 1e-2, "midpoint")
    message = raised.value.diagnostics[0].message
    assert "did not converge" in message and "t = 0.5 " in message and "state `v`" in message


@pytest.mark.parametrize("target", TARGETS)
def test_a_throttle_opened_at_once_is_stepped_through(target):
    """A throttle opened to a square metre within one step of 1e-4 s was P507 (Newton oscillated across the
    square root's kink as the pressures met); it is now a root of the midpoint equations: the books close."""
    model = load("orifice_eq6")
    signals = {"A": Signal((0.0, 0.002, 0.002), (2e-5, 2e-5, 1.0))}
    run = pogc.simulate(model, target, 0.01, 1e-4, "midpoint", signals)
    energy, w_in, w_diss = (run.column(name) for name in ("E", "W_in", "W_diss"))
    assert np.ptp(run.column("p_1")) > 1e4  # the pressures met
    assert abs(energy[-1] - energy[0] - w_in[-1] + w_diss[-1]) <= 1e-12 * np.ptp(energy)


def test_cli_simulates_with_the_discrete_gradient(capsys, tmp_path):
    out = tmp_path / "duffing.csv"
    code = main(["simulate", str(MODELS / "duffing.pog"), "--t-end", "2", "--dt", "1e-3", "--method", "gradient",
                 "--every", "100", "--csv", str(out)])
    assert code == 0
    captured = capsys.readouterr()
    summary = captured.out + captured.err
    assert "with gradient" in summary
    residual = float(summary.split("energy balance residual")[1].split()[0])
    assert abs(residual) < 1e-12  # the stored energy is about 1.8: the books close to rounding
    rows = np.loadtxt(out, delimiter=",", skiprows=1)
    assert rows.shape[0] == 21


def test_gradient_on_a_linear_model_is_the_midpoint_rule():
    model = load("rlc")
    a = pogc.simulate(model, "python", 0.01, 1e-5, "gradient", every=100)
    b = pogc.simulate(model, "python", 0.01, 1e-5, "midpoint", every=100)
    assert np.array_equal(a.data, b.data)


def test_the_scheme_marks_nonlinear_blocks_with_a_double_border():
    from pogc.targets.scheme import draw_scheme

    tank, rlc = draw_scheme(load("tank_orifice")), draw_scheme(load("rlc"))
    assert "f(Δ)" in tank and "f(Δ)" not in rlc
    # one box per elaboration block, and one more inside each nonlinear one
    assert tank.count('class="box"') == 3 and rlc.count('class="box"') == 2
    assert "∂E/∂q" in draw_scheme(load("duffing"))


@pytest.mark.parametrize("target", ["c", "python"])
@pytest.mark.parametrize("method,dt", [("midpoint", 0.5), ("midpoint", 0.05), ("gradient", 0.01)])
def test_the_implicit_steps_drain_the_tank_to_empty(target, method, dt):
    """Midpoint at 0.5 s stopped at t = 116.5 s (gradient at 0.01 s at 72.8 s) as the tank emptied: there the
    step's root sits on the kink of sgn(p) sqrt|p|, where Newton maps p to -p and back.  A step that undoes
    the last one at its size is halved.  Against sqrt(p) falling linearly (C sqrt(p)' = -k/2) to empty at
    72 s, and staying there, to the methods' second order."""
    model = pogc.load(MODELS / "tank_orifice.pog")
    run = pogc.simulate(model, target, 200.0, dt, method, every=int(round(0.5 / dt)))
    t, p = run.column("t"), run.column("p")
    capacity, k, p0 = 0.5 / (1000 * 9.81), 2e-4, 2e4
    exact = np.maximum(np.sqrt(p0) - k * t / (2 * capacity), 0.0) ** 2
    assert exact[-1] == 0 and np.ptp(p) > 0.99 * p0  # it emptied
    assert np.max(np.abs(p - exact)) <= 5e-5 * (dt / 0.5) ** 2 * p0


def test_an_inertia_that_depends_on_an_angle_is_refused_with_the_energy_form_as_the_way():
    """A cart-pendulum's mass matrix depends on its angle: `L(q) v' = ...` leaves out the force dM/dq v^2 / 2
    (8 % off a reference in the angle), so pogc refuses it at the coefficient, pointing at the stored-energy
    form, instead of compiling wrong physics."""
    text = ('model inertia "an inertia that depends on the angle"\n'
            "param m: positive = 0.5\nparam l: positive = 0.8\nparam g: positive = 9.81\ninput tau: through = 0\n"
            "block w: dynamic(m * l^2 * (2 + cos(theta)), 0.01, state = across, init = 0)\n"
            "block theta: dynamic(energy = m * g * l * (1 - cos(q)), state = through, init = 2.5)\n"
            "chain { tau -> (1) w (2) theta (3) <- 0 }\n")
    with pytest.raises(PogError) as raised:
        pogc.compile_source(text, "inertia.pog")
    (diagnostic,) = raised.value.diagnostics
    assert diagnostic.code == "P408" and "depends on `theta`" in diagnostic.message
    assert (diagnostic.span.line, diagnostic.span.column) == (6, 18) and "energy = " in diagnostic.hints[0]


def test_the_orifice_models_mass_flow_output_has_the_sign_of_the_flow():
    """#27 item 8: `mass_flow` was the flow's size whichever way the gas went; it is positive from volume 1 to 2."""
    text = (MODELS / "orifice_eq6.pog").read_text()
    forward = pogc.simulate(pogc.compile_source(text, "orifice_eq6.pog"), "python", 1e-4, 1e-5)
    swapped = text.replace("init = 2e5", "init = TWO").replace("init = 1e5", "init = 2e5").replace("TWO", "1e5")
    assert swapped != text
    backward = pogc.simulate(pogc.compile_source(swapped, "orifice_eq6.pog"), "python", 1e-4, 1e-5)
    flow_forward, flow_backward = forward.column("mass_flow")[0], backward.column("mass_flow")[0]
    assert flow_forward > 0 > flow_backward
    # the same pressure drop the other way: the same size (the volumes differ, the orifice does not)
    assert flow_backward == pytest.approx(-flow_forward, rel=1e-12)
