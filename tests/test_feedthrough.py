"""Static blocks at sources: y = C x + D u, the books that include what the sources feed straight into them.

Each model is derived by hand here (Kirchhoff on the circuit it stands for), and
pogc's D, y, power books and passivity verdict are held to the hand result;
simulated with the midpoint rule, W_in - W_diss - dE closes to rounding.
"""

import shutil

import numpy as np
import pytest
import sympy as sp

import pogc
from pogc.report.analysis import PROVEN, analyse
from pogc.running.signals import Signal

RC_SOURCE = """model rc_source "a capacitor charged through the source's resistance"
param R_s: positive = 2 [ohm] "source resistance"
param C: positive = 0.5 [F] "capacity"
input V: across = 1 [V] "source voltage"
block r: static(R = R_s) "the source's resistance"
block v: dynamic(C, state = across) [V] "capacitor voltage"
chain { V -> (1) r (2) v (3) <- 0 }
"""

VALVES = """model valves "a volume between two pressure sources, an orifice on each side"
param G_1: positive = 2 "inlet orifice conductance"
param G_2: positive = 3 "outlet orifice conductance"
param C: positive = 0.25 "volume capacity"
input P_a: across = 2 "inlet pressure"
input P_b: across = 1 "outlet pressure"
block inlet: static(G = G_1)
block P: dynamic(C, state = across)
block outlet: static(G = G_2)
chain { P_a -> (1) inlet (2) P (3) outlet (4) <- P_b }
"""

# series conductance, shunt resistance (a static of through in, across out: y = R_2 (i_in - i_out),
# written `R = R_2`: the physical resistance, whichever way the block is turned),
# series conductance, capacitor: the statics are eliminated together
LADDER = """model ladder "series, shunt, series, then a capacitor"
param G_1: positive = 2
param R_2: positive = 3
param G_3: positive = 5
param C: positive = 1
input V: across = 1
block a: static(G = G_1)
block b: static(R = R_2)
block c: static(G = G_3)
block v: dynamic(C, state = across)
chain { V -> (1) a (2) b (3) c (4) v (5) <- 0 }
"""


# a current source with its shunt conductance (a static that receives a through variable and sends the
# voltage across it, e = (I - i) / G_n) driving an inductive load
NORTON = """model norton "a Norton current source and its shunt conductance, driving an inductor"
param G_n: positive = 4 "shunt conductance"
param L: positive = 0.5 "load inductance"
input I: through = 2 "source current"
block shunt: static(G = G_n)
block i: dynamic(L, state = through) "load current"
chain { I -> (1) shunt (2) i (3) <- 0 }
"""


def symbols(model):
    return {s.name: s for s in model.space.states + model.space.inputs} | {
        p.name: p.symbol for p in model.param_records}


def test_a_source_resistor_gives_the_current_the_source_delivers():
    model = pogc.compile_source(RC_SOURCE, "rc.pog")
    s = symbols(model)
    V, v, R_s = s["V"], s["v"], s["R_s"]
    assert sp.simplify(model.y[0] - (V - v) / R_s) == 0
    assert model.D == sp.Matrix([[1 / R_s]]) and model.C == sp.Matrix([[-1 / R_s]])
    assert sp.expand(model.supplied - V * (V - v) / R_s) == 0
    assert sp.expand(model.dissipated - (V - v) ** 2 / R_s) == 0
    report = analyse(model)
    assert report.sources == (("V", sp.expand(V * (V - v) / R_s)),)
    assert report.dissipation_covers_A_s and report.passivity.verdict == PROVEN
    assert "u' D_s u" in report.passivity.dissipation


def test_two_sources_behind_orifices():
    model = pogc.compile_source(VALVES, "valves.pog")
    s = symbols(model)
    P_a, P_b, P, G_1, G_2 = s["P_a"], s["P_b"], s["P"], s["G_1"], s["G_2"]
    assert list(model.y) == [sp.expand(G_1 * (P_a - P)), sp.expand(G_2 * (P_b - P))]
    assert model.D == sp.diag(G_1, G_2) and model.D_w == sp.zeros(2, 2)
    assert sp.expand(model.dissipated - G_1 * (P_a - P) ** 2 - G_2 * (P - P_b) ** 2) == 0
    assert analyse(model).passivity.verdict == PROVEN


def test_a_ladder_eliminated_through_series_and_shunt_statics():
    model = pogc.compile_source(LADDER, "ladder.pog")
    s = symbols(model)
    V, v, G_1, R_2, G_3, C = (s[n] for n in ("V", "v", "G_1", "R_2", "G_3", "C"))
    e = sp.Symbol("e")  # the node voltage between a and c, by Kirchhoff's current law at the shunt
    (node,) = sp.solve(sp.Eq(e / R_2, G_1 * (V - e) - G_3 * (e - v)), e)
    delivered = G_1 * (V - node)
    assert sp.simplify(model.y[0] - delivered) == 0
    assert sp.simplify(model.A[0, 0] * v + model.B[0, 0] * V - G_3 * (node - v)) == 0  # C v' = i_c
    hand = G_1 * (V - node) ** 2 + node ** 2 / R_2 + G_3 * (node - v) ** 2
    assert sp.simplify(model.dissipated - hand) == 0
    report = analyse(model)
    assert report.dissipation_covers_A_s and report.passivity.verdict == PROVEN
    assert C not in model.D.free_symbols


def test_a_norton_source_sees_the_voltage_across_its_shunt():
    model = pogc.compile_source(NORTON, "norton.pog")
    s = symbols(model)
    current, i, G_n, L = s["I"], s["i"], s["G_n"], s["L"]
    assert sp.simplify(model.y[0] - (current - i) / G_n) == 0  # the voltage across the source
    assert sp.simplify(model.A[0, 0] * i + model.B[0, 0] * current - (current - i) / G_n) == 0
    assert model.L[0, 0] == L and sp.simplify(model.dissipated - (current - i) ** 2 / G_n) == 0
    assert analyse(model).passivity.verdict == PROVEN


@pytest.mark.parametrize("text", [RC_SOURCE, VALVES, LADDER, NORTON], ids=["rc_source", "valves", "ladder", "norton"])
@pytest.mark.parametrize("target", ["python", "c"])
def test_the_midpoint_books_close_with_the_feedthrough(text, target):
    if target == "c" and shutil.which("cc") is None:
        pytest.skip("no C compiler")
    model = pogc.compile_source(text, "m.pog")
    run = pogc.simulate(model, target, 2.0, 1e-3, "midpoint")
    energy, w_in, w_diss = (run.column(n) for n in ("E", "W_in", "W_diss"))
    scale = max(np.ptp(energy), np.max(np.abs(w_in)), np.max(np.abs(w_diss)))
    assert np.ptp(energy) > 1e-3 and np.max(np.abs(w_diss)) > 1e-3  # something moved and was dissipated
    residual = energy - energy[0] - w_in + w_diss
    assert np.max(np.abs(residual)) <= 1e-10 * scale
    # and the supplied power is the sources' u' y, not x' B u
    t = run.column("t")
    p_in = run.column("P_in")
    y = sp.lambdify([list(model.space.states), list(model.space.inputs), [p.symbol for p in model.param_records]],
                    model.supplied)
    defaults = [float(p.default) for p in model.param_records]
    inputs = [float(v) for v in model.input_defaults.values()]
    expected = [y([float(run.column(name)[k]) for name in model.states], inputs, defaults) for k in range(len(t))]
    assert np.allclose(p_in, expected, rtol=1e-12, atol=1e-12 * np.max(np.abs(expected)))


@pytest.mark.parametrize("path", ["models/rlc.pog", "models/msd.pog", "models/dc_motor.pog",
                                  "models/drivetrain.pog", "models/engine.pog"])
def test_without_a_static_block_at_a_source_C_is_B_transposed_and_D_zero(path):
    model = pogc.load(path)
    assert model.C == model.B.T and not model.D.nnz() and not model.has_feedthrough


def test_the_report_of_a_bridge_of_static_blocks_is_proven_on_its_unexpanded_forms():
    # expanding and cancelling these identities took over ten minutes; at random points it costs a fraction
    # of the derivation (bench/report.py has the figures)
    model = pogc.load("tests/models/bridge.pog")
    report = analyse(model)
    assert report.dissipation_covers_A_s and report.skew_vanishes and report.passivity.verdict == PROVEN


def test_the_report_of_a_200_state_ladder():
    from support.networks import rc_ladder

    model = pogc.compile_source(rc_ladder(200), "ladder.pog")
    report = analyse(model)
    assert len(model.states) == 200 and report.passivity.verdict == PROVEN and report.dissipation_covers_A_s


def test_the_identity_check_tells_a_wrong_book_from_a_right_one():
    from pogc.report.analysis import identical

    model = pogc.load("tests/models/bridge.pog")
    total = sum((d.expression for d in analyse(model).dissipations), sp.Integer(0))
    assert identical(model, total, model.dissipated)
    p1 = next(s for s in model.space.states if s.name == "p1")
    assert not identical(model, total, model.dissipated + sp.Rational(1, 10**12) * p1 ** 2)


@pytest.mark.parametrize("argument", ["R = R_L", "G = 1/R_L"])
def test_a_resistor_after_an_inductor_takes_its_physical_resistance(argument):
    # current in, voltage out: y = R_L i, so L i' = V - R_L i, written with R (or G) as on the circuit
    model = pogc.compile_source(f"""model load
param L: positive = 0.1
param R_L: positive = 5
input V: across = 1
block i: dynamic(L, state = through)
block load: static({argument})
chain {{ V -> (1) i (2) load (3) <- 0 }}
""", "load.pog")
    s = symbols(model)
    assert sp.simplify(model.A[0, 0] + s["R_L"]) == 0 and model.L[0, 0] == s["L"]
    assert sp.simplify(model.dissipated - s["R_L"] * s["i"] ** 2) == 0


@pytest.mark.parametrize("path", ["models/rlc.pog", "models/msd.pog", "models/dc_motor.pog", "models/drivetrain.pog",
                                  "models/engine.pog", "tests/models/bridge.pog"])
def test_the_midpoint_books_close_for_every_model(path):
    # the engine with ambient pressure as the zero of pressure: the same dynamics, whose stored energy is
    # then not 1e10 against swings a double cannot resolve (see tests/test_simulators.py)
    model = pogc.load(path, **({"P_a": 0} if "engine" in path else {}))
    signals = {model.inputs[0]: Signal((0.0, 0.01, 0.01), (0.0, 0.0, 1.0))} if "engine" not in path else {}
    run = pogc.simulate(model, "python", 0.05, 1e-4, "midpoint", signals)
    energy, w_in, w_diss = (run.column(n) for n in ("E", "W_in", "W_diss"))
    moved = max(np.ptp(energy), np.max(np.abs(w_in)), np.max(np.abs(w_diss)))
    assert moved > 0
    # 1e-10 of the energy moved, above the rounding of E itself (the engine's shaft holds 1.6e4 and moves 3e-4)
    allowed = 1e-10 * moved + 1e-12 * np.max(np.abs(energy))
    assert np.max(np.abs(energy - energy[0] - w_in + w_diss)) <= allowed


def test_the_report_prints_an_eliminated_term_as_one_fraction():
    from pogc.report.view import render_report

    text = render_report(analyse(pogc.compile_source(LADDER, "ladder.pog")), "text", "pogc report ladder")
    assert "Δ1 = G_1*R_2 + G_3*R_2 + 1" in text
    assert "R_2*(G_1*V + G_3*v)**2/Δ1**2" in text  # the shunt's dissipation: its voltage squared over R_2
