"""The full engine (models/engine_full.pog): a tip-in / tip-out as the paper ran it, in Python and C."""

import numpy as np
import pytest
from conftest import MODELS

import pogc
from pogc.running.signals import parse_signal

T_END, DT = 2.0, 2e-5
TIP_IN, TIP_OUT = 0.3, 1.0
MANOEUVRE = f"pwl(0:7, {TIP_IN}:7, {TIP_IN + 0.05}:30, {TIP_OUT}:30, {TIP_OUT + 0.05}:7)"
CYCLE = 4 * np.pi  # one four-stroke cycle of crank angle


@pytest.fixture(scope="module")
def model():
    return pogc.load(MODELS / "engine_full.pog")


@pytest.fixture(scope="module")
def runs(model):
    signals = {"alpha": parse_signal(MANOEUVRE, "--input")}
    return {target: pogc.simulate(model, target, T_END, DT, "rk4", signals, every=50) for target in ("c", "python")}


def _cycle_mean(run, column: str, end: float) -> float:
    """The mean of a column over the engine cycle (4 pi of crank angle) that ends at time `end`."""
    t, theta, values = run.column("t"), run.column("theta"), run.column(column)
    at_end = np.interp(end, t, theta)
    inside = (theta > at_end - CYCLE) & (t <= end)
    assert inside.sum() > 20
    return float(np.mean(values[inside]))


def test_python_and_c_run_the_manoeuvre_alike(runs):
    c, python = runs["c"], runs["python"]
    assert c.columns == python.columns
    for column in ("P_i", "P_c[0]", "P_e", "omega_m", "theta", "air_flow", "torque", "E", "W_in"):
        spread = np.ptp(c.column(column))
        assert spread > 0, column
        assert np.max(np.abs(c.column(column) - python.column(column))) <= 1e-9 * spread, column


def test_the_tip_in_raises_air_flow_and_speed_and_the_tip_out_lowers_both(runs):
    run = runs["c"]
    before = _cycle_mean(run, "air_flow", TIP_IN)
    during = _cycle_mean(run, "air_flow", TIP_OUT)
    after = _cycle_mean(run, "air_flow", T_END)
    assert during >= 1.5 * before and after < during
    speed = lambda time: float(np.interp(time, run.column("t"), run.column("speed_rpm")))  # noqa: E731
    assert speed(TIP_OUT) > speed(TIP_IN) and speed(T_END) < speed(TIP_OUT + 0.05)
    # magnitudes of a real 1.8 l engine (docs/engine-data.md, "Magnitudes"): tens of g/s of air at part load, an
    # idle of about 1.5 g/s, hundreds of rpm of speed change
    assert 0.5e-3 < before < 4e-3 and 10e-3 < during < 60e-3
    assert speed(TIP_OUT) - speed(TIP_IN) > 300 and speed(TIP_OUT + 0.05) - speed(T_END) > 50


def test_the_energy_balance_closes(runs):
    run = runs["c"]
    supplied = run.column("W_in")
    residual = run.column("E") - run.column("E")[0] - supplied + run.column("W_diss")
    assert supplied[-1] > 0
    assert np.max(np.abs(residual)) <= 1e-3 * np.max(np.abs(supplied))  # RK4's books, to the method's order


def test_a_seed_fixes_the_cycle_to_cycle_variation(model):
    def run(seed: int):
        signals = {"alpha": parse_signal("30", "--input"),
                   "burn": parse_signal(f"noise(1, 0.05, 0.03, {seed})", "--input")}
        return pogc.simulate(model, "c", 0.3, DT, "rk4", signals, every=50).column("torque")

    first, again, other = run(7), run(7), run(8)
    assert np.array_equal(first, again)
    assert np.max(np.abs(first - other)) > 1e-3 * np.ptp(first)


def test_the_report_books_combustion_as_supplied_and_the_orifices_as_dissipated(model, runs):
    signals = {"alpha": parse_signal(MANOEUVRE, "--input")}
    simulation = pogc.analyse(model, runs["c"], signals).simulation
    supplied = {name: float(values[-1]) for name, values in simulation.supplied}
    dissipated = {name: float(values[-1]) for name, values in simulation.dissipated}
    assert any(value > 0 for name, value in supplied.items() if "P_c" in name), supplied  # the combustion
    for orifice in ("throttle", "intake", "exhaust", "tailpipe", "friction"):
        assert any(value > 0 for name, value in dissipated.items() if orifice in name), (orifice, dissipated)


def test_the_noise_signal_is_reproducible_and_spread_as_asked():
    first, again = parse_signal("noise(1, 0.03, 0.06, 11)", "--input"), parse_signal("noise(1, 0.03, 0.06, 11)", "x")
    assert first == again
    samples = np.array([first(0.06 * k + 0.03) for k in range(5000)])
    assert abs(samples.mean() - 1) < 3 * 0.03 / np.sqrt(5000) * 2 and abs(samples.std() / 0.03 - 1) < 0.05
    with pytest.raises(pogc.PogError):
        parse_signal("noise(1, 0.03, 0, 11)", "--input")
    with pytest.raises(pogc.PogError):
        parse_signal("noise(1, 0.03, 0.06, 1.5)", "--input")


def test_wide_open_throttle_at_2800_rpm_has_the_cited_magnitudes():
    """Held at 2800 rpm (a huge inertia), wide open: about the 45 g/s of speed-density and, before friction,
    a torque near the 175 N*m brake torque the engine is cited with (docs/engine-data.md, "Magnitudes")."""
    model = pogc.load(MODELS / "engine_full.pog", J_e=1e4, omega_0="2800 rpm", alpha=90, p_i0=95000)
    run = pogc.simulate(model, "c", 0.6, DT, "rk4", every=5)
    theta = run.column("theta")
    last_cycle = theta >= theta[-1] - CYCLE
    torque = run.column("torque")[last_cycle].mean()
    air = run.column("air_flow")[last_cycle].mean()
    assert 180 < torque < 215 and 42e-3 < air < 55e-3
    assert 0.95 * 101325 < run.column("p_manifold")[last_cycle].mean() < 101325


def test_idle_and_wide_open_throttle_are_within_the_published_ranges():
    """#27 item 6: the idle was half a real engine's (1.5 g/s, 18-20 kPa at 1050 rpm).  bench/engine_figures.py's
    operating points, on shorter runs (3 s of idle, 0.3 s at a held speed, 8 s from 1200 rpm), within every
    published range of docs/engine-data.md; since #49 item 12 (the air filter) the wide-open manifold pressure
    too, which had been above the derived 95-99 kPa."""
    import sys

    sys.path.insert(0, str(MODELS.parent / "bench"))
    import engine_figures

    points = engine_figures.operating_points(MODELS / "engine_full.pog", idle_seconds=3.0, held_seconds=0.3,
                                             settle_seconds=8.0)
    checked = 0
    for point, quantity, _, _, span, _ in engine_figures.PUBLISHED:
        if span is None:
            continue
        assert span[0] <= points[point][quantity] <= span[1], (point, quantity, points[point][quantity])
        checked += 1
    assert checked == 9


def test_the_fuel_cut_off_has_hysteresis():
    """Closed throttle: the fuel stops above n_cut (1300 rpm) and comes back below n_resume (1100 rpm); between
    the two it stays as it was (#27 item 6: the cut had no hysteresis, a jump of the right-hand side)."""
    def run(rpm: str, seconds: float):
        model = pogc.load(MODELS / "engine_full.pog", omega_0=rpm, J_dyno=0)  # the engine alone: a quick fall
        return pogc.simulate(model, "c", seconds, DT, "rk4", every=50)

    held = run("1200 rpm", 0.05)  # between the two speeds, fuel on: it stays on
    assert held.column("fuel").min() > 0.99
    falling = run("1500 rpm", 0.6)
    t, speed, fuel = falling.column("t"), falling.column("speed_rpm"), falling.column("fuel")
    between = (t > 0.05) & (speed > 1120) & (speed < 1280)
    assert between.sum() > 10 and fuel[between].max() < 0.01  # cut, and still cut below n_cut
    assert speed[-1] < 1100 and fuel[-1] > 0.99  # back below n_resume
