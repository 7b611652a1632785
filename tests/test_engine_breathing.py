"""#49 item 12: the full engine breathes (runners, ports, a filter, the air each cylinder draws), its full-load
curve has the published ratings' shape, its idle settles; and `entry(v, k)`, which the model reads them with."""

from __future__ import annotations

import pickle
import sys

import numpy as np
import pytest
from conftest import MODELS

import pogc
from pogc.ground.diagnostics import Diagnostic, PogError, Span

sys.path.insert(0, str(MODELS.parent / "bench"))
import full_load  # noqa: E402

ENGINE = MODELS / "engine_full.pog"

ENTRY = """model entries
dim n = 3
param c: positive = 2 [V]
param w: positive = 1 [1/s]
let v = [c * (k + 1) for k in range(n)]
block x[n]: kinematic([(ENTRY - entry(x, k)) * w for k in range(n)]) [V] "each follows its entry of v"
block y: dynamic(1, state = across, init = 1) [1]
chain a { 0 -> (1) y (2) <- 0 }
"""


def _entries(compile_text, entry: str):
    return compile_text(ENTRY.replace("ENTRY", entry))


def test_entry_takes_a_vectors_element_counted_from_zero(compile_text):
    model = _entries(compile_text, "entry(v, k)")
    run = pogc.simulate(model, "python", 12.0, 1e-3, "rk4", every=100)
    finals = [run.column(f"x[{k}]")[-1] for k in range(3)]
    assert np.allclose(finals, [2.0, 4.0, 6.0], rtol=1e-4), finals


@pytest.mark.parametrize("entry, code, says", [
    ("entry(v, 3)", "P304", "outside the vector's 3 entries (0 to 2)"),
    ("entry(v, -1)", "P304", "outside the vector's 3 entries"),
    ("entry(c, k)", "P305", "`entry` takes a vector, got a scalar"),
    ("entry(v, 1/2)", "P304", "must be a whole number"),
    ("entry(v)", "P205", "entry"),
])
def test_entry_refuses_what_is_no_element_at_its_argument(compile_text, entry, code, says):
    with pytest.raises(PogError) as raised:
        _entries(compile_text, entry)
    (diagnostic,) = raised.value.diagnostics
    assert diagnostic.code == code and says in diagnostic.message, diagnostic
    assert diagnostic.span is not None and diagnostic.span.line == 6


def test_entry_keeps_its_vectors_unit():
    """`entry(v, k)` is in v's unit: a rate in V where V/s is due is the unit error it is without entry."""
    text = ENTRY.replace("ENTRY", "entry(v, k)").replace(" * w for", " for")
    with pytest.raises(PogError) as raised:
        pogc.compile_source(text, "entries.pog", units="strict")
    assert any(d.code == "P702" and "V/s" in d.message for d in raised.value.diagnostics)


def test_a_pog_error_crosses_a_process_boundary_whole():
    """A process pool sends an error back pickled: it came back as a TypeError about the diagnostics."""
    error = PogError([Diagnostic("P304", "an index out of range", Span("m.pog", 5, 3, 5, 8), "out of range")],
                     {"m.pog": "text"}, omitted=2)
    again = pickle.loads(pickle.dumps(error))
    assert again.diagnostics == error.diagnostics and again.sources == error.sources and again.omitted == 2
    assert str(again) == str(error)


# ---- the engine --------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def curve():
    return full_load.curve(full_load.held_model(ENGINE))


def test_the_full_load_curve_has_the_ratings_shape(curve):
    """The issue's checks (bench/full_load.py): peak torque at 2800 +- 300 rpm within 3 % of 175 N m, peak
    power at 5500 +- 300 rpm within 3 % of 82 kW, eta_v in 0.85-0.95 over 1500-5500 rpm, the manifold at
    2800 rpm in 95-99 kPa.  Before: the torque was highest at 1000 rpm and the power still rose at 6500."""
    failed = [(what, value) for what, value, ok in full_load.checks(curve) if not ok]
    assert not failed, full_load.table(curve)
    torque = [p.brake for p in curve]
    assert torque[0] < max(torque) - 10 and torque[-1] < max(torque) - 40  # a hump, not a plateau
    power = [p.power for p in curve]
    assert power[-1] < max(power) - 3


def test_the_air_a_cylinder_counts_is_the_air_the_throttle_lets_in():
    """Held at 2800 rpm, wide open, settled: over one engine cycle the n cylinders' counts of drawn air (each
    read just before its combustion) add up to the throttle's air in that cycle (the manifold, runners and
    ports hold as much at its end as at its start).  It is what scales each combustion."""
    model = full_load.held_model(ENGINE, omega_0="2800 rpm", p_i0=95000)
    run = pogc.simulate(model, "c", 0.4, full_load.DT, "rk4", every=1)
    t, theta = run.column("t"), run.column("theta")
    end = theta[-1]
    inside = theta >= end - full_load.CYCLE
    air_in = np.trapezoid(run.column("air_flow")[inside], t[inside])
    drawn = 0.0
    for k in range(4):  # cylinder k fires at theta = pi k (mod 4 pi); its count is read 25 degrees before
        read = np.pi * k - np.radians(25)
        read += full_load.CYCLE * np.floor((end - read) / full_load.CYCLE)
        drawn += np.interp(read, theta, run.column(f"air[{k}]"))
    assert air_in > 1e-3
    assert abs(drawn / air_in - 1) < 0.02, (drawn, air_in)


def test_the_idle_settles_in_seconds_where_it_took_eighteen():
    """From 1200 rpm at a closed throttle the idle speed control brings the speed within 20 rpm of the idle in
    under 6 s (4.0 s here; 18 s before it, bench/engine_figures.py), and the idle stays in 780-1000 rpm."""
    sys.path.insert(0, str(MODELS.parent / "bench"))
    import engine_figures

    settled = engine_figures._settling(ENGINE, 8.0)["settled within 20 rpm [s]"]
    assert 0.5 < settled < 6.0
    model = pogc.load(ENGINE, omega_0="1200 rpm")
    run = pogc.simulate(model, "c", 8.0, full_load.DT, "rk4", every=200)
    speed = run.column("speed_rpm")
    assert speed[0] > 1190 and 780 < speed[-1] < 1000


# ---- #49 item 7: the work of an output in watts, the pumping work, the books in joules ------------------------

POWERED_RLC = (MODELS / "rlc.pog").read_text() + """
output heat    = R * i^2         [W]   "the winding's heat"
output heat_mW = R * i^2         [mW]  "the same, written in milliwatts"
output voltage = v               [V]   "not a power: no work booked"
"""


def test_the_report_books_the_work_of_each_output_in_a_unit_of_power(compile_text):
    """An output declared in W (or mW) is booked as its work over the run: the winding's heat R i^2 is the
    energy the inductor's resistance dissipates, which the report books independently, from the scheme."""
    from pogc.report.view import render_report

    model = compile_text(POWERED_RLC)
    run = pogc.simulate(model, "c", 0.2, 1e-5, "rk4", every=10)
    report = pogc.analyse(model, run)
    works = dict((name, values[-1]) for name, values in report.simulation.works)
    dissipated = dict((name, values[-1]) for name, values in report.simulation.dissipated)["i"]
    assert set(works) == {"heat", "heat_mW"} and dissipated > 1e-4
    assert works["heat"] == pytest.approx(dissipated, rel=1e-6)
    assert works["heat_mW"] == pytest.approx(dissipated, rel=1e-6)  # mW converted: the same joules
    text = render_report(report, "md", "pogc report")
    assert "| output (a power) | its work over the run |" in text and "`heat_mW`" in text


def test_the_engines_books_name_the_pumping_work_and_its_joules_close_on_the_shaft():
    """The README's tip-in (0.3 s at 7 degrees, 30 degrees to 1.0 s, back to 7): the pistons' work in the gas
    exchange is booked (`pumping_power`, negative: the engine pulls its charge past a closed throttle); the
    books in joules close on the shaft, the crank's indicated work (the `omega_m` source) equal to the shaft's
    kinetic energy gained plus the friction's heat within 1 % (0.04 % here)."""
    from pogc.running.signals import parse_signal

    model = pogc.load(ENGINE)
    signals = {"alpha": parse_signal("pwl(0:7, 0.3:7, 0.35:30, 1.0:30, 1.05:7)", "--input")}
    run = pogc.simulate(model, "c", 2.0, full_load.DT, "rk4", signals, every=50)
    report = pogc.analyse(model, run, signals)
    books = report.simulation
    pumping = dict((n, v[-1]) for n, v in books.works)["pumping_power"]
    indicated = dict((n, v[-1]) for n, v in books.supplied)["omega_m (source)"]
    stored = dict((n, v[-1] - v[0]) for n, v in books.stored)["omega_m"]
    friction = dict((n, v[-1]) for n, v in books.dissipated)["friction"]
    assert -5000 < pumping < -500 and indicated > 5000
    assert abs(stored + friction - indicated) < 0.01 * indicated


# ---- `nominal`: a state's typical size, for solvers' absolute tolerances ---------------------------------------

NOMINAL = """model flows
param L: positive = 2 [H]
param m: real = -1 [A]
input V: across = 1 [V]
block i: dynamic(L, R = 1 [ohm], state = through, NOMINAL) [A]  "a current that starts at rest"
block v: dynamic(L = 1 [F], state = across, init = 2) [V]
chain { V -> (1) i (2) v (3) <- 0 }
"""


def test_a_declared_nominal_is_the_states_size_where_its_initial_value_is_none(compile_text):
    """A flow that starts at 0 had the nominal 1 whatever its unit; `nominal =` gives its size, in any unit."""
    model = compile_text(NOMINAL.replace("NOMINAL", "nominal = 50 [mA]"))
    assert model.nominal_sizes == pytest.approx((0.05, 2.0))
    assert compile_text(NOMINAL.replace(", NOMINAL", "")).nominal_sizes == pytest.approx((1.0, 2.0))


@pytest.mark.parametrize("nominal", ["nominal = 0 [A]", "nominal = m", "nominal = m / 0"])
def test_a_nominal_that_is_no_size_is_refused_at_it(compile_text, nominal):
    with pytest.raises(PogError) as raised:
        compile_text(NOMINAL.replace("NOMINAL", nominal))
    codes = {d.code for d in raised.value.diagnostics}
    assert codes <= {"P405", "P306", "P307"} and codes, raised.value
    first = raised.value.diagnostics[0]
    assert first.span is not None and first.span.line == 5
