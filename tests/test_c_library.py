"""The generated C as a shared library called from Python: single runs, batches, and the driver on the same code."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from test_simulators import needs_cc, relative_difference

import pogc
from pogc.running.signals import Signal
from pogc.running.simulation import CLibrary, build_c, simulate_batch

MODELS = Path(__file__).resolve().parent.parent / "models"
STEMS = sorted(p.stem for p in MODELS.glob("*.pog"))


def _driven(model) -> tuple[str, float]:
    """A parameter to vary across a batch (the first one with a nonzero default) and its default."""
    for param in model.param_records:
        if float(param.default) != 0:
            return param.name, float(param.default)
    raise AssertionError("no parameter to vary")


# The full engine: 100 steps, not 1000 (its Python batch of implicit steps is slow: numpy per branch), and
# 1e-10 (its laws switch between choked and unchoked flow and its valves open and close: a rounding
# difference between C and NumPy near a switch moves the Newton iterates by more than 1e-12).  Its single
# runs are compared for one parameter set, not three: each set is a simulator of its own to compile
# (the defaults are in its code), 3-4 s apiece for this model.
# With the gradient method 1e-8: its cylinders' gas masses (1e-5 kg) now take the exact difference quotient
# (the switch to the midpoint rule is relative to each quantity's size, #32; it was absolute, so these masses
# always had the midpoint rule), and a quotient of energies over a change a millionth of the mass carries
# the rounding of libm's and NumPy's exp and pow amplified: 2.3e-9 between the two targets.
# With the adaptive method 1e-7: its absolute tolerance is relative to each state's size (#49 item 3), so the
# cylinders' 1e-5 kg are stepped as closely as the rest, and near t = 0.04 s, where a valve's law switches, the
# two simulators' steps land a rounding apart: 1e-13 of range before, 5e-9 and 1.5e-8 (the two parameter
# sets) after; the method's own error there is 1e-5 of range against a run at rtol 1e-12.
# Since the engine breathes through runners and ports and counts each cylinder's air (#49 item 12), its states
# switch more often (a window empties each count; the ports' small volumes follow the valves): the gradient
# method's two simulators are 1.1e-6 of range apart over the first millisecond (P_c[1], whose range there is
# small), the adaptive ones 1.6e-6 (runner[0] at 0.048 s), each a hundredth of the method's own error on the
# same run (3.6e-4 of range against h / 4; 1.3e-4 against rtol = atol = 1e-12): 5e-6 for both.
HORIZON = {"engine_full": (0.001, 5)}
TOLERANCE = {"engine_full": 1e-10, ("engine_full", "gradient"): 5e-6, ("engine_full", "adaptive"): 5e-6}
SINGLE_RUNS = {"engine_full": (0,)}


@needs_cc
@pytest.mark.parametrize("method", ["rk4", "midpoint", "gradient"])
@pytest.mark.parametrize("stem", STEMS)
def test_c_and_python_batches_agree_with_each_other_and_with_single_runs(stem, method):
    model = pogc.load(MODELS / f"{stem}.pog")
    name, default = _driven(model)
    sets = [{name: default * factor} for factor in (0.5, 1.0, 2.0)]
    t_end, every = HORIZON.get(stem, (0.01, 50))
    tolerance = TOLERANCE.get((stem, method), TOLERANCE.get(stem, 1e-12))
    signals = {}
    if model.inputs:  # a step at t_end / 5, to twice the input's default (to 1 from a zero default)
        level = float(model.input_defaults[model.space.inputs[0]].xreplace(model.defaults))
        at = t_end / 5
        signals = {model.inputs[0]: Signal((0.0, at, at), (level, level, 2 * level if level else 1.0))}
    c = simulate_batch(model, "c", t_end, 1e-5, method, sets, [signals], every=every)
    python = simulate_batch(model, "python", t_end, 1e-5, method, sets, [signals], every=every)
    assert c.columns == python.columns and c.data.shape == python.data.shape == (3, 21, len(c.columns))
    for k in range(3):
        assert relative_difference(c.data[k], python.data[k]) < tolerance
        if k not in SINGLE_RUNS.get(stem, (0, 1, 2)):
            continue
        single = pogc.simulate(pogc.load(MODELS / f"{stem}.pog", **sets[k]), "c", t_end, 1e-5, method, signals,
                               every=every)
        assert relative_difference(c.data[k], single.data) < 1e-12
    moved = np.ptp(c.data[:, -1, 1:1 + len(model.states)], axis=0)
    assert moved.max() > 0  # the parameter sets give different trajectories


@needs_cc
def test_each_run_of_a_batch_can_have_its_own_signals():
    model = pogc.load(MODELS / "rlc.pog")
    source = model.inputs[0]
    runs = [{source: Signal((0.0, 1.0), (level, level))} for level in (1.0, 2.0)]
    batch = simulate_batch(model, "c", 0.02, 1e-5, "rk4", [{}, {}], runs, every=100)
    first, second = batch.run(0), batch.run(1)
    current = model.states[0]
    assert np.ptp(first.column(current)) > 0
    # a linear circuit from rest: twice the voltage, twice the current
    np.testing.assert_allclose(second.column(current), 2 * first.column(current), rtol=1e-12,
                               atol=1e-12 * np.ptp(first.column(current)))


@needs_cc
@pytest.mark.parametrize("method", ["rk4", "midpoint"])
def test_the_command_line_driver_runs_the_same_code_as_the_library(method, tmp_path):
    model = pogc.load(MODELS / "engine.pog")
    signal = tmp_path / "R_t.csv"
    signal.write_text("0,140\n0.005,140\n0.005,60\n")
    executable = build_c(model)
    run = subprocess.run([str(executable), "--t-end", "0.01", "--dt", "1e-5", "--method", method, "--every", "50",
                          "--signal", f"R_t={signal}"], capture_output=True, text=True, check=True)
    lines = run.stdout.splitlines()
    from_driver = np.array([[float(v) for v in line.split(",")] for line in lines[1:]])
    library = CLibrary(model)
    tables = {"R_t": Signal((0.0, 0.005, 0.005), (140.0, 140.0, 60.0))}
    from_library = library.run_batch(0.01, 1e-5, method, [library.defaults()], [tables], every=50)[0]
    assert tuple(lines[0].split(",")) == tuple(f"{c} [{u}]" if u else c for c, u in zip(library.columns,
                                                                                       library.units))
    assert np.array_equal(from_driver, from_library)  # %.17g reads back to the same doubles


@needs_cc
def test_the_driver_writes_at_most_10000_rows_unless_told_otherwise():
    """As `pogc simulate` does (#25): a CSV row per step was 34x the run itself."""
    executable = build_c(pogc.load(MODELS / "rlc.pog"))

    def rows(*options: str) -> int:
        run = subprocess.run([str(executable), "--t-end", "1", "--dt", "1e-5", *options], capture_output=True,
                             text=True, check=True)
        return len(run.stdout.splitlines()) - 1  # the header

    assert rows() == 10_001  # t = 0 and every 10th of 100 000 steps
    assert rows("--every", "1") == 100_001
    assert rows("--every", "30000") == 5  # 0, 30 000, 60 000, 90 000 and the last step
    refused = subprocess.run([str(executable), "--t-end", "1", "--dt", "1e-5", "--every", "9.3e18"],
                             capture_output=True, text=True)
    assert refused.returncode != 0 and "--every" in refused.stderr


@needs_cc
def test_a_library_run_that_is_not_finite_is_a_positioned_error():
    model = pogc.load(MODELS / "msd.pog")
    dt = 4 * pogc.analyse(model).modal.rk4_step  # far above the stability limit: the run blows up
    with pytest.raises(pogc.PogError) as raised:
        simulate_batch(model, "c", 4000 * dt, dt, "rk4", [{}, {}])
    (diagnostic,) = raised.value.diagnostics
    assert diagnostic.code == "P510" and "not finite" in diagnostic.message


@needs_cc
def test_a_batch_refuses_parameter_sets_of_the_wrong_size():
    model = pogc.load(MODELS / "rlc.pog")
    with pytest.raises(pogc.PogError):
        simulate_batch(model, "c", 0.01, 1e-5, "rk4", np.zeros((2, len(model.param_records) + 1)))
    with pytest.raises(pogc.PogError):
        simulate_batch(model, "c", 0.01, 1e-5, "rk4", [{"no_such_parameter": 1.0}])
    source = model.inputs[0]
    three = [{source: Signal((0.0, 1.0), (v, v))} for v in (1.0, 2.0, 3.0)]
    for target in ("c", "python"):  # two parameter sets cannot be paired with three signal sets
        with pytest.raises(pogc.PogError, match="2 parameter sets but 3 sets of signals"):
            simulate_batch(model, target, 0.01, 1e-5, "rk4", [{}, {}], three)
    # one parameter set under several signal sets is a run per signal set, in both simulators
    c = simulate_batch(model, "c", 0.01, 1e-5, "rk4", None, three, every=100)
    python = simulate_batch(model, "python", 0.01, 1e-5, "rk4", None, three, every=100)
    assert len(c) == len(python) == 3 and relative_difference(c.data[2], python.data[2]) < 1e-12


# ---- the adaptive method: Dormand-Prince 5(4), the same in both simulators ----------------------------

def _gauge_or(stem):
    # the engine with the ambient pressure as zero: at 101 325 Pa its pressures swing by 1e-9 of their size,
    # and the adaptive steps would follow the rounding of each simulator's arithmetic there
    return pogc.load(MODELS / f"{stem}.pog", **({"P_a": 0} if stem == "engine" else {}))


@needs_cc
@pytest.mark.parametrize("stem", STEMS)
def test_the_adaptive_method_is_the_same_in_c_and_python(stem):
    model = _gauge_or(stem)
    name, default = _driven(model)
    sets = [{name: default}, {name: 1.5 * default}]
    c = simulate_batch(model, "c", 0.05, 1e-3, "adaptive", sets)
    python = simulate_batch(model, "python", 0.05, 1e-3, "adaptive", sets)
    assert c.data.shape == python.data.shape == (2, 51, len(c.columns))
    for k in range(2):
        assert relative_difference(c.data[k], python.data[k]) < TOLERANCE.get((stem, "adaptive"),
                                                                              TOLERANCE.get(stem, 1e-12))
    single = pogc.simulate(model, "c", 0.05, 1e-3, "adaptive")
    assert relative_difference(single.data, c.data[0]) < 1e-12
    assert np.ptp(single.data[:, 1:1 + len(model.states)], axis=0).max() > 0


@needs_cc
def test_the_adaptive_method_meets_its_tolerance_against_a_converged_reference():
    from scipy.integrate import solve_ivp

    model = pogc.load(MODELS / "engine.pog", P_a=0)
    library = CLibrary(model)
    rows = {}
    for rtol in (1e-5, 1e-8):
        rows[rtol] = library.run_batch(0.05, 1e-3, "adaptive", [library.defaults()], rtol=rtol, atol=rtol * 1e-2)[0]
    from pogc.running.simulation import load_simulator
    module = load_simulator(model)
    p, u = module.params(), module.inputs()
    reference = solve_ivp(lambda t, z: module.rhs(t, z, u, p), (0, 0.05), module.initial_state(p), method="DOP853",
                          rtol=1e-13, atol=1e-13, t_eval=rows[1e-8][:, 0]).y.T
    n_z = reference.shape[1]
    moved = np.ptp(reference, axis=0).max()
    errors = {rtol: np.abs(r[:, 1:1 + n_z] - reference).max() / moved for rtol, r in rows.items()}
    assert errors[1e-8] < 1e-6 and errors[1e-5] < 1e-3
    assert errors[1e-8] < errors[1e-5] / 10  # a tighter tolerance is closer: the control works


@needs_cc
def test_the_adaptive_books_close(tmp_path):
    model = pogc.load(MODELS / "rlc.pog")
    source = model.inputs[0]
    run = pogc.simulate(model, "c", 0.1, 1e-3, "adaptive", {source: Signal((0.0, 1.0), (1.0, 1.0))})
    stored = run.column("E") - run.column("E")[0]
    residual = stored - run.column("W_in") + run.column("W_diss")
    assert np.ptp(run.column("W_in")) > 0
    assert np.max(np.abs(residual)) < 1e-3 * np.ptp(run.column("W_in"))


@needs_cc
@pytest.mark.parametrize("method", ["rk4", "midpoint", "adaptive"])
def test_a_run_without_books_has_the_same_trajectory_and_no_energy_columns(method):
    model = pogc.load(MODELS / "drivetrain.pog")
    library = CLibrary(model)
    with_books = library.run_batch(0.02, 1e-4, method, [library.defaults()], every=10)[0]
    without = library.run_batch(0.02, 1e-4, method, [library.defaults()], every=10, books=False)[0]
    w_columns = [library.columns.index("W_in"), library.columns.index("W_diss")]
    kept = [k for k in range(len(library.columns)) if k not in w_columns]
    assert np.array_equal(with_books[:, kept], without[:, kept])
    assert np.isnan(without[:, w_columns]).all() and np.isfinite(with_books[:, w_columns]).all()
