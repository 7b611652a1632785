"""Numerics that do not depend on the units a model is written in (#32).

A model rewritten in other units (each state and each parameter multiplied by a power of ten, the
equations the same) must give the same operating point, the same trajectory and the same balance, scaled:
the solvers' tolerances, step tests and rank cuts are relative to each quantity's own size.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import ROOT
from hypothesis import given, settings
from hypothesis import strategies as st

import pogc

PIPE_TANK = ROOT / "tests" / "models" / "pipe_tank.pog"
SI = {"L": 1e8, "R_p": 3.75e9, "C": 5e-13, "k": 1.352e-7}
SUPPLY = 2e6


def _closed_form(supply: float, resistance: float, k: float) -> tuple[float, float]:
    """q = k sqrt(p) and supply = resistance q + p: sqrt(p) solves s^2 + resistance k s - supply = 0."""
    b = resistance * k
    root = (-b + math.sqrt(b * b + 4 * supply)) / 2
    return root * root, k * root


def _in_units(a: float, b: float, p0: float = 0.0) -> dict[str, float]:
    """The pipe and tank with pressures multiplied by `a` (Pa -> MPa: 1e-6) and flows by `b` (m^3/s -> L/s:
    1e3): L q' = P_s - R q - p and C p' = q - k sqrt(p) keep their form with these parameters."""
    return {"L": SI["L"] * a / b, "R_p": SI["R_p"] * a / b, "C": SI["C"] * b / a, "k": SI["k"] * b / math.sqrt(a),
            "p0": p0 * a}


def test_the_si_pipe_and_tank_is_solved_from_an_empty_tank_and_from_a_full_one():
    """Both were wrong: from p = 0 (where sqrt has no derivative) P507, and from p = 1e6 Pa a `line of
    equilibria` with the flow balance off by three times the true flow (the rank cut mixed Pa and m^3/s)."""
    p, q = _closed_form(SUPPLY, SI["R_p"], SI["k"])
    for p0 in (0.0, 1e6, 3e6):
        point = pogc.equilibrium(pogc.load(PIPE_TANK, p0=p0))
        assert point.free == ()
        assert point.states["tank"] == pytest.approx(p, rel=1e-10)
        assert point.states["pipe"] == pytest.approx(q, rel=1e-10)
        assert point.residual <= 1e-12


@settings(max_examples=12, deadline=None, derandomize=True)
@given(st.integers(-9, 9), st.integers(-9, 9), st.sampled_from([0.0, 1e6]))
def test_the_operating_point_is_the_same_in_any_units(pressure_exponent, flow_exponent, p0):
    a, b = 10.0 ** pressure_exponent, 10.0 ** flow_exponent
    p, q = _closed_form(SUPPLY, SI["R_p"], SI["k"])
    model = pogc.load(PIPE_TANK, **_in_units(a, b, p0))
    point = pogc.equilibrium(model, {"P_s": SUPPLY * a})
    assert point.free == ()
    assert point.states["tank"] == pytest.approx(p * a, rel=1e-9)
    assert point.states["pipe"] == pytest.approx(q * b, rel=1e-9)


def test_a_point_that_is_not_an_equilibrium_is_never_reported_as_one():
    """The residual is checked scaled: the flow row's |F| of 4.7e-4 m^3/s is three times the flow, whatever
    the pressures' size; fixing the tank where it cannot balance is refused, not reported."""
    model = pogc.load(PIPE_TANK)
    with pytest.raises(pogc.PogError) as raised:
        pogc.equilibrium(model, fixed={"tank": 1e6, "pipe": 1e-3})
    assert raised.value.diagnostics[0].code == "P507"
    linear = pogc.linearize(model, "equilibrium")  # and the linearisation is at the true point
    assert linear.point["tank"] == pytest.approx(_closed_form(SUPPLY, SI["R_p"], SI["k"])[0], rel=1e-10)
    assert np.all(np.linalg.eigvals(linear.A).real < 0)  # the pipe and the orifice damp it: a stable point


def test_the_gradient_method_runs_the_pendulum_at_every_step_size():
    """At dt 5e-4 it stopped at t = 9.149 (Python and C) while 1e-3 and 2.5e-4 ran: the convergence test was
    relative to the speed near its zero, and a difference quotient's rounding never met it.  Now relative
    to each state's size over the run, and content with the floor of rounding."""
    model = pogc.load(ROOT / "models" / "pendulum.pog")
    for dt in (1e-3, 5e-4, 2.5e-4, 1e-4):
        run = pogc.simulate(model, "c", 10.0, dt, "gradient")
        energy, w_in, w_diss = (run.column(name) for name in ("E", "W_in", "W_diss"))
        moved = float(np.ptp(energy))
        assert moved > 0.1  # the pivot's damping took energy: something moved
        assert abs(energy[-1] - energy[0] - w_in[-1] + w_diss[-1]) <= 1e-12 * moved


def _duffing_in_units(s: float):
    """The undamped hardening spring with its elongation in units of s metres (the velocity too)."""
    return pogc.load(ROOT / "tests" / "models" / "undamped_duffing.pog", m=1 / s**2, k1=1 / s**2,
                     k3=0.5 / s**4, q0=1.5 * s)


@pytest.mark.parametrize("s", [1.0, 1e-2, 1e-4, 1e-6, 1e3])
def test_the_discrete_gradient_keeps_the_energy_in_any_units(s):
    """The switch to the midpoint rule was `|dq| <= 1e-7 (1 + |q0| + |q1|)`: absolute for a small quantity, so
    in units of 1e-4 and 1e-6 the energy drifted by 9e-9 and 1.6e-7, as much as the plain midpoint rule's.
    Now relative to the quantity's size over the run: a drift at rounding in every unit."""
    model = _duffing_in_units(s)
    gradient = pogc.simulate(model, "c", 5.0, 1e-3, "gradient").column("E")
    midpoint = pogc.simulate(model, "c", 5.0, 1e-3, "midpoint").column("E")
    assert np.max(np.abs(gradient - gradient[0])) <= 1e-13 * gradient[0]
    assert np.max(np.abs(midpoint - midpoint[0])) >= 1e-8 * midpoint[0]  # the test can tell the two apart


def test_the_python_simulator_takes_the_same_implicit_steps_as_the_c_one():
    model = _duffing_in_units(1e-6)
    python, c = (pogc.simulate(model, target, 1.0, 1e-3, "gradient") for target in ("python", "c"))
    q = c.column("spring")
    assert np.ptp(q) > 1e-7 and np.max(np.abs(python.column("spring") - q)) <= 1e-12 * np.ptp(q)


@pytest.mark.parametrize("spec", ["pwl(0:0, 0.3:1.2, 0.31:-0.8, 0.7:0.4, 1.5:0.4)", "step(0.4,1,-1)"])
def test_an_adaptive_run_ends_a_step_at_each_point_of_a_signal(spec):
    """Steps that straddled a pwl kink or a step missed solve_ivp's run (between the points, at rtol 1e-12) by
    1.9e-7 and 9.6e-8 of the range, and let the C and Python targets differ (6.7e-13 here, 4e-7 on the
    issue's input; `python bench/numerics.py --tree` of the code before); a step now ends at each point,
    sees the signal's value before it, and the next one starts from z' after it."""
    from scipy.integrate import solve_ivp

    from pogc.running.signals import parse_signal

    signal = parse_signal(spec, "--input")
    model = pogc.load(ROOT / "models" / "friction_drive.pog")
    c, python = (pogc.simulate(model, target, 2.0, 1e-3, "adaptive", {"tau": signal}) for target in ("c", "python"))
    speed = c.column("w")
    span = float(np.ptp(speed))
    assert span > 1.0 and np.max(np.abs(python.column("w") - speed)) <= 1e-12 * span
    inertia, coulomb, smooth, viscous = 0.01, 0.5, 0.05, 0.02
    times = c.data[:, 0]
    reference = np.empty_like(times)
    points = sorted({0.0, 2.0, *(float(t) for t in signal.times if 0 < t < 2)})
    start = 0.0
    for a, b in zip(points, points[1:]):
        inside = (times >= a) & (times <= b)
        middle = (a + b) / 2  # between two points a step signal is one value, a pwl one a line

        def value_at(t, a=a, b=b, middle=middle):
            if signal.times[0] == signal.times[-1]:
                return float(signal.values[0] if middle < signal.times[0] else signal.values[-1])
            return float(np.interp(min(max(t, a), b), signal.times, signal.values))

        def rate(t, w, value_at=value_at):
            return [(value_at(t) - coulomb * np.tanh(w[0] / smooth) - viscous * w[0]) / inertia]

        piece = solve_ivp(rate, (a, b), [start], t_eval=times[inside], rtol=1e-12, atol=1e-14, method="DOP853")
        reference[inside] = piece.y[0]
        start = solve_ivp(rate, (a, b), [start], rtol=1e-12, atol=1e-14, method="DOP853").y[0, -1]
    assert np.max(np.abs(speed - reference)) <= 1e-8 * span  # the tolerance's order (rtol 1e-8), not 2e-7


@pytest.mark.parametrize("start", [(0.0, 0.0), (5000.0, 5000.0), (100.0, 3000.0)])
def test_two_tanks_in_series_find_their_equilibrium_from_empty(start):
    """From one pressure in both tanks the orifice between them is at the kink of its square root, and the
    Jacobian taken beside the point moved every state by the same amount, which left it there: no
    equilibrium (P507, as the issue found with p_1 = 2020.7, p_2 = 1399.0).  Each state now moves by its own
    fraction.  Against the closed form and a long run of the C simulator."""
    model = pogc.load(ROOT / "tests" / "models" / "two_tanks.pog", p_10=start[0], p_20=start[1])
    q, k_1, k_2 = 1e-3, 4.0106e-5, 2.6736e-5
    p_2 = (q / k_2) ** 2
    p_1 = p_2 + (q / k_1) ** 2
    point = pogc.equilibrium(model)
    assert abs(point.states["p_1"] - p_1) <= 1e-9 * p_1 and abs(point.states["p_2"] - p_2) <= 1e-9 * p_2
    assert point.stability.startswith("stable")
    run = pogc.simulate(model, "c", 20000.0, 10.0, "adaptive", every=100)
    assert np.ptp(run.column("p_1")) > 100  # it moved
    assert abs(run.column("p_1")[-1] - p_1) <= 1e-6 * p_1 and abs(run.column("p_2")[-1] - p_2) <= 1e-6 * p_2
