"""The generated simulators against each other, against independent references, and analytic solutions."""

import shutil
import subprocess

import numpy as np
import pytest
import sympy as sp
from conftest import MODELS
from scipy.integrate import solve_ivp

import pogc
from pogc.running.signals import Signal
from pogc.running.simulation import build_c, simulate, simulate_python

needs_cc = pytest.mark.skipif(shutil.which("cc") is None and shutil.which("gcc") is None,
                              reason="no C compiler on this machine")


@pytest.fixture(scope="module")
def engine():
    """The engine in absolute pressures (its default P_a = 0 gives deviations): the ambient 1e5 Pa on the
    pistons turns the shaft, which these checks need to see move."""
    return pogc.load(MODELS / "engine.pog", P_a=101325)


@pytest.fixture(scope="module")
def engine_gauge():
    """The engine with the ambient pressure as the zero of pressure (P_a = 0).

    The model is linear in the states, so this is the same dynamics, driven by
    the turning crank; but the pressures no longer sit at 1e5 where a double
    resolves their 1e-4 swings to only seven digits, so a reference can be
    compared to 1e-8.
    """
    return pogc.load(MODELS / "engine.pog", P_a=0)


def states(trajectory, model):
    names = model.states + model.kinematic_states
    return np.column_stack([trajectory.column(n) for n in names])


def relative_difference(a, b):
    """The largest difference relative to how far `b` moves, per column, once the rounding a double makes at
    b's size is forgiven (1e-12 of it: a few thousand ulps, what thousands of steps accumulate).

    Not relative to b's size: for a pressure of 1e5 swinging by 1e-4 that would let any error below 0.1 pass.
    """
    moved = np.maximum(np.ptp(b, axis=0), 1e-300)
    excess = np.maximum(np.abs(a - b) - 1e-12 * np.max(np.abs(b), axis=0), 0.0)
    return float(np.max(excess / moved))


# ---- Python and C agree --------------------------------------------------------------

@needs_cc
@pytest.mark.parametrize("method", ["rk4", "midpoint"])
def test_python_and_c_agree_on_the_engine(engine, method):
    python = simulate(engine, "python", 0.2, 1e-5, method, every=500)
    c = simulate(engine, "c", 0.2, 1e-5, method, every=500)
    assert python.columns == c.columns
    assert np.ptp(python.column("omega_m")) > 0.1  # a real trajectory, not a constant
    assert relative_difference(python.data, c.data) < 1e-12


@needs_cc
@pytest.mark.parametrize("stem", ["rlc", "dc_motor", "drivetrain", "msd"])
def test_python_and_c_agree_on_the_small_models(stem):
    model = pogc.load(MODELS / f"{stem}.pog")
    signals = {model.inputs[0]: Signal((0.0, 0.01, 0.01), (0.0, 0.0, 1.0))}
    python = simulate(model, "python", 0.1, 1e-4, "rk4", signals)
    c = simulate(model, "c", 0.1, 1e-4, "rk4", signals)
    assert np.max(np.abs(python.data[:, 1])) > 0
    assert relative_difference(python.data, c.data) < 1e-12


# ---- an independent reference ---------------------------------------------------------

def reference(model, t_end, grid, inputs):
    """solve_ivp on x' = L^-1 (A x + B u) built numerically from the derived matrices."""
    defaults = model.defaults
    z_symbols = list(model.space.states) + [s for s, _ in model.space.kinematic]
    t = sp.Symbol("t", real=True)
    A = sp.lambdify([t] + z_symbols, model.inline(sp.Matrix(model.A)).subs(defaults), "numpy")
    B = np.array(sp.Matrix(model.B).subs(defaults), dtype=float)
    L = np.array(sp.Matrix(model.L).subs(defaults), dtype=float)
    rates = sp.lambdify([t] + z_symbols, [r.subs(defaults) for _, r in model.space.kinematic], "numpy")
    n = len(model.states)
    u = np.array(inputs, dtype=float)

    def f(time, z):
        x = z[:n]
        dx = np.linalg.solve(L, np.array(A(time, *z), dtype=float) @ x + B @ u)
        return np.concatenate([dx, np.array(rates(time, *z), dtype=float).ravel()])

    z0 = [float(sp.sympify(v).subs(defaults).subs({s: d for s, d in zip(model.space.inputs, inputs)}))
          for v in list(model.space.initial) + list(model.space.kinematic_initial)]
    return solve_ivp(f, (0, t_end), z0, t_eval=grid, rtol=1e-12, atol=1e-12, method="DOP853").y.T


def test_generated_python_matches_an_independent_reference_on_the_engine(engine_gauge):
    trajectory = simulate_python(engine_gauge, 0.05, 1e-5, "rk4", {}, every=250)
    expected = reference(engine_gauge, 0.05, trajectory.column("t"), [0.0, 0.0])
    assert np.max(np.abs(expected[:, engine_gauge.states.index("P_c[0]")])) > 0
    assert relative_difference(states(trajectory, engine_gauge), expected) < 1e-8


@pytest.mark.parametrize("stem", ["rlc", "dc_motor", "drivetrain"])
def test_generated_python_matches_an_independent_reference_on_small_models(stem):
    model = pogc.load(MODELS / f"{stem}.pog")
    defaults = [float(i.default) for i in model.checked.inputs]
    trajectory = simulate_python(model, 0.05, 1e-5, "rk4", {}, every=100)
    expected = reference(model, 0.05, trajectory.column("t"), defaults)
    assert np.max(np.abs(expected)) > 0
    assert relative_difference(states(trajectory, model), expected) < 1e-8


# ---- orders of convergence --------------------------------------------------------------

@pytest.mark.parametrize("method,order", [("rk4", 4), ("midpoint", 2)])
def test_order_of_convergence(engine_gauge, method, order):
    t_end = 0.004
    exact = reference(engine_gauge, t_end, [t_end], [0.0, 0.0])[-1]
    scale = np.maximum(np.abs(exact), 1e-12)
    errors = []
    for dt in (1e-4, 5e-5, 2.5e-5):
        final = states(simulate_python(engine_gauge, t_end, dt, method, {}, every=1000), engine_gauge)[-1]
        errors.append(np.max(np.abs(final - exact) / scale))
    observed = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(observed - order) < 0.3), (errors, observed)


# ---- the discrete power balance -----------------------------------------------------------

def balance_residual(trajectory):
    energy = trajectory.column("E")
    residual = energy - energy[0] - trajectory.column("W_in") + trajectory.column("W_diss")
    scale = max(np.max(np.abs(energy)), np.max(np.abs(trajectory.column("W_in"))),
                np.max(np.abs(trajectory.column("W_diss"))))
    return float(np.max(np.abs(residual)) / scale)


def test_midpoint_closes_the_power_balance_on_the_engine(engine):
    signals = {"R_t": Signal((0.0, 0.02, 0.02), (140.0, 140.0, 40.0))}
    trajectory = simulate_python(engine, 0.05, 1e-5, "midpoint", signals, every=50)
    assert trajectory.column("W_in")[-1] != 0
    assert balance_residual(trajectory) < 1e-10


@pytest.mark.parametrize("stem", ["rlc", "dc_motor", "drivetrain", "msd"])
def test_midpoint_closes_the_power_balance_on_small_models(stem):
    model = pogc.load(MODELS / f"{stem}.pog")
    signals = {model.inputs[0]: Signal((0.0, 0.02, 0.02), (0.5, 0.5, 1.0))}
    trajectory = simulate_python(model, 0.2, 1e-4, "midpoint", signals, every=10)
    assert trajectory.column("W_diss")[-1] > 0
    assert balance_residual(trajectory) < 1e-10
    rk4 = simulate_python(model, 0.2, 1e-4, "rk4", signals, every=10)
    assert balance_residual(rk4) > balance_residual(trajectory)  # RK4 only approximates it


# ---- analytic solutions ---------------------------------------------------------------

def test_rlc_step_response_is_the_analytic_one():
    model = pogc.load(MODELS / "rlc.pog")  # R = 10, L = 0.1, C = 1e-3, V = 1: underdamped
    R, L, C = 10.0, 0.1, 1e-3
    trajectory = simulate_python(model, 0.1, 1e-5, "rk4", {}, every=100)
    t = trajectory.column("t")
    alpha, w0 = R / (2 * L), 1 / np.sqrt(L * C)
    wd = np.sqrt(w0**2 - alpha**2)
    v = 1 - np.exp(-alpha * t) * (np.cos(wd * t) + alpha / wd * np.sin(wd * t))
    i = C * np.exp(-alpha * t) * w0**2 / wd * np.sin(wd * t)
    assert np.max(np.abs(trajectory.column("v") - v)) < 1e-9
    assert np.max(np.abs(trajectory.column("i") - i)) < 1e-9


def test_mass_spring_damper_step_response_is_the_analytic_one():
    model = pogc.load(MODELS / "msd.pog")  # m = 1, c = 0.4, k = 4, force step of 1 at t = 0
    m, c, k = 1.0, 0.4, 4.0
    trajectory = simulate_python(model, 5.0, 1e-3, "midpoint", {"F": Signal((0.0,), (1.0,))}, every=50)
    t = trajectory.column("t")
    w0, zeta = np.sqrt(k / m), c / (2 * np.sqrt(k * m))
    wd = w0 * np.sqrt(1 - zeta**2)
    x = (1 - np.exp(-zeta * w0 * t) * (np.cos(wd * t) + zeta * w0 / wd * np.sin(wd * t))) / k
    v = np.exp(-zeta * w0 * t) * w0**2 / wd * np.sin(wd * t) / k
    assert np.max(np.abs(trajectory.column("F_k") - k * x)) < 1e-5  # second order, h = 1e-3
    assert np.max(np.abs(trajectory.column("v") - v)) < 1e-5


# ---- the C library ---------------------------------------------------------------------

@needs_cc
def test_c_simulator_is_clean_under_sanitizers(engine, tmp_path):
    flags = ("-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-fsanitize=address,undefined",
             "-fno-omit-frame-pointer", "-fno-sanitize-recover=all")
    executable = build_c(engine, flags)
    signal = tmp_path / "R_t.csv"
    signal.write_text("0,140\n0.01,140\n0.01,60\n")
    for method in ("rk4", "midpoint", "adaptive"):
        run = subprocess.run([str(executable), "--t-end", "0.02", "--dt", "1e-5", "--method", method,
                              "--signal", f"R_t={signal}", "--every", "100"], capture_output=True, text=True)
        assert run.returncode == 0, run.stderr
        assert "runtime error" not in run.stderr and "AddressSanitizer" not in run.stderr
        assert len(run.stdout.splitlines()) == 22


@needs_cc
def test_c_driver_rejects_bad_options(engine):
    executable = build_c(engine)
    for args, message in ((["--t-end", "x", "--dt", "1e-5"], "--t-end needs a positive number"),
                          (["--t-end", "1", "--dt", "1e-5", "--set", "nope=1"], "unknown parameter"),
                          (["--t-end", "1", "--dt", "1e-5", "--method", "euler"], "rk4, midpoint or adaptive")):
        run = subprocess.run([str(executable), *args], capture_output=True, text=True)
        assert run.returncode == 2 and message in run.stderr


# ---- batches ------------------------------------------------------------------------------

def test_a_batch_of_parameter_sets_equals_single_runs(tmp_path):
    import importlib.util

    from pogc.targets import render
    model = pogc.load(MODELS / "drivetrain.pog")
    (name, text), = render(model, "python").items()
    (tmp_path / name).write_text(text)
    spec = importlib.util.spec_from_file_location("drivetrain_batch", tmp_path / name)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    stiffness = np.array([100.0, 500.0, 2000.0])
    batch_p = np.repeat(module.params()[:, None], 3, axis=1)
    batch_p[module.PARAMS.index("k_s")] = stiffness
    batch = module.simulate(0.05, 1e-4, "rk4", p=batch_p)
    for index, k in enumerate(stiffness):
        single = module.simulate(0.05, 1e-4, "rk4", p=module.params(k_s=k))
        np.testing.assert_allclose(batch["z"][:, :, index], single["z"], rtol=1e-13, atol=1e-15)
    assert np.ptp(batch["z"][-1, 1, :]) > 0  # the shaft torques differ


def test_the_comparison_sees_a_one_percent_error_in_a_small_swing_on_a_large_value():
    t = np.linspace(0, 1, 101)[:, None]
    pressure = 101325 + 1e-4 * np.sin(2 * np.pi * t)  # the engine's: ambient plus a tiny swing
    assert relative_difference(pressure, pressure) == 0
    assert relative_difference(pressure + 2e-6, pressure) > 1e-3  # 1 % of the swing
