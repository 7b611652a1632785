"""Networks (docs/language.md, "Networks"): a circuit, a mechanism or a hydraulic scheme becomes its POG.

Checked against the paper (the engine's equivalent circuit gives equations (9)-(10) for n = 1...8), against
hand derivations in each domain, against the same model written as chains by hand, and against an
independent modified nodal analysis of the same circuit (tests/support/mna.py) for networks that are not
series-parallel.  The third-party referees, ngspice and lcapy, are in tests/test_network_referees.py.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from conftest import MODELS
from test_engine import paper_matrices

import pogc
from pogc.ground.diagnostics import PogError
from pogc.network.text import pog_text
from pogc.source.formatter import format_source


def rows(model) -> dict[str, tuple[sp.Expr, sp.Expr]]:
    """Each state's equation `L[i, i] x_i' = (A x + B u)_i`, as (coefficient, right side), by state name."""
    x = sp.Matrix([model.symbols[name] for name in model.states])
    u = sp.Matrix([model.symbols[name] for name in model.inputs]) if model.inputs else sp.zeros(0, 1)
    right = sp.Matrix(model.A) * x + (sp.Matrix(model.B) * u if model.inputs else sp.zeros(len(model.states), 1))
    return {name: (model.L[i, i], sp.expand(right[i])) for i, name in enumerate(model.states)}


def assert_equations(model, expected: dict[str, tuple[object, object]]) -> None:
    found = rows(model)
    assert set(found) == set(expected)
    for name, (coefficient, right) in expected.items():
        symbols = {s.name: s for s in (*model.symbols.values(), *sp.Matrix(model.L).free_symbols)}
        coefficient = sp.sympify(coefficient, locals=symbols)
        right = sp.sympify(right, locals=symbols)
        assert sp.simplify(found[name][0] - coefficient) == 0, (name, found[name][0], coefficient)
        assert sp.simplify(found[name][1] - right) == 0, (name, found[name][1], right)


# ---- the paper, from its circuit ------------------------------------------------------------------------

@pytest.mark.parametrize("n", range(1, 9))
def test_the_engines_circuit_derives_the_engines_matrices(n):
    """models/engine_circuit.pog (Fig. 3) and models/engine.pog (Fig. 4): the same states in the same order
    and the same L, A, B, entry for entry."""
    scheme = pogc.load(MODELS / "engine.pog", n=n)
    circuit = pogc.load(MODELS / "engine_circuit.pog", n=n)
    assert circuit.states == scheme.states
    assert circuit.inputs == scheme.inputs
    assert circuit.kinematic_states == scheme.kinematic_states
    assert sp.Matrix(circuit.L) == sp.Matrix(scheme.L)
    assert sp.Matrix(circuit.B) == sp.Matrix(scheme.B)
    assert sp.Matrix(circuit.A) == sp.Matrix(scheme.A)


@pytest.mark.parametrize("n", [1, 3])
def test_the_engines_circuit_is_the_papers_equations_9_and_10(n):
    model = pogc.load(MODELS / "engine_circuit.pog", n=n)
    L, A_expected, B = paper_matrices(n)
    A_derived = model.inline(sp.Matrix(model.A))
    assert sp.Matrix(model.L) == L
    assert sp.Matrix(model.B) == B
    difference = (A_derived - A_expected).applyfunc(sp.simplify)
    assert difference.is_zero_matrix


def test_the_pog_a_network_became_is_chain_text_that_derives_the_same_and_fmt_keeps():
    path = MODELS / "engine_circuit.pog"
    text = pog_text(path.read_text(), str(path))
    assert text is not None and "network" not in text.split("# network")[0]
    assert format_source(text) == text
    # Fig. 4, with the paper's section numbers: the cylinders are section (6), where the shaft meets them
    assert ("chain { P_a -> (1) Q_in (2) P_i (3) Q_i_from_P_i (4) Q_i (5) P_c (6) Q_e (7) Q_e_to_P_e (8) P_e (9) "
            "Q_out (10) <- P_a }") in text
    assert "chain { (6) crank (11) omega_m (12) <- tau_e }" in text
    again = pogc.compile_source(text, str(path))
    original = pogc.load(path)
    assert again.states == original.states
    for name in ("L", "A", "B"):
        assert sp.Matrix(getattr(again, name)) == sp.Matrix(getattr(original, name))
    assert pog_text((MODELS / "rlc.pog").read_text(), "rlc.pog") is None


def test_derive_format_pog_as_a_user_types_it(capsys):
    from pogc.front.cli import main

    assert main(["derive", str(MODELS / "engine_circuit.pog"), "--format", "pog"]) == 0
    out = capsys.readouterr().out
    assert "block crank:        gyrator(K = (A * Phi)')" in out
    assert main(["derive", str(MODELS / "rlc.pog"), "--format", "pog"]) == 2
    assert "has no network" in capsys.readouterr().err


# ---- hand derivations, one domain at a time ---------------------------------------------------------------

LADDER = """
model ladder
param R_s: positive = 10 [ohm]
param L_1: positive = 1e-3 [H]
param C_1: positive = 1e-6 [F]
param L_2: positive = 2e-3 [H]
param C_2: positive = 2e-6 [F]
param R_l: positive = 50 [ohm]
input V: across = 1 [V]
network circuit {
    V                  (in, 0)
    R1: resistor(R_s)  (in, a)
    L1: inductor(L_1)  (a, b)
    C1: capacitor(C_1) (b, 0)
    L2: inductor(L_2)  (b, c)
    C2: capacitor(C_2) (c, 0)
    RL: resistor(R_l)  (c, 0)
}
"""


def test_a_ladder_with_a_series_resistor_is_one_chain():
    model = pogc.compile_source(LADDER, "ladder.pog")
    assert model.states == ("L1", "C1", "L2", "C2")
    assert_equations(model, {"L1": ("L_1", "V - R_s*L1 - C1"), "C1": ("C_1", "L1 - L2"),
                             "L2": ("L_2", "C1 - C2"), "C2": ("C_2", "L2 - C2/R_l")})
    text = pog_text(LADDER, "ladder.pog")
    assert "chain { V -> (1) L1 (2) C1 (3) L2 (4) C2 (5) RL (6) <- 0 }" in text
    assert "chain { (2) R1 (7) <- 0 }" in text  # the series resistor shares the inductor's through
    assert "connection" not in text  # series and shunt elements only: no gain between them


MASS_SPRING_DAMPER = """
model msd_network
param m: positive = 2 [kg]
param k: positive = 50 [N/m]
param b: positive = 3 [N*s/m]
input F: through = 1 [N]
network mechanics {
    F                  (0, v)       "the force pushes the mass"
    mass: mass(m)      (v, 0) [m/s]
    spring: spring(k)  (v, 0) [N]
    damper: damper(b)  (v, 0)
}
"""


def test_a_mass_on_a_spring_and_a_damper():
    model = pogc.compile_source(MASS_SPRING_DAMPER, "msd.pog", units="check")
    assert model.states == ("mass", "spring")
    assert_equations(model, {"mass": ("m", "F - spring - b*mass"), "spring": ("1/k", "mass")})


DC_MOTOR = """
model motor_network
param R_a: positive = 1 [ohm]
param L_a: positive = 1e-3 [H]
param K_m: positive = 0.05 [N*m/A]
param J: positive = 1e-4 [kg*m^2]
param b: positive = 1e-4 [N*m*s/rad]
input V: across = 12 [V]
input tau_l: through = 0 [N*m]
network motor {
    V                          (a, 0)
    R: resistor(R_a)           (a, b)
    i: inductor(L_a)           (b, c)   [A]
    emf: transformer(K_m)      (c, 0) (shaft, 0)   "back-EMF K_m w, torque K_m i"
    w: inertia(J)              (shaft, 0)   [rad/s]
    friction: damper(b)        (shaft, 0)
    tau_l                      (shaft, 0)
}
"""


def test_a_dc_motor_through_a_transformer():
    model = pogc.compile_source(DC_MOTOR, "motor.pog", units="check")
    assert set(model.states) == {"i", "w"}
    assert_equations(model, {"i": ("L_a", "V - R_a*i - K_m*w"), "w": ("J", "K_m*i - b*w - tau_l")})


HYDRAULIC = """
model hydraulic_network
param L_p: positive = 1e5 [Pa*s^2/m^3]
param R_p: positive = 1e6 [Pa*s/m^3]
param C_t: positive = 1e-7 [m^3/Pa]
param R_o: positive = 1e8 [Pa*s/m^3]
input p_s: across = 2e5 [Pa]
input q_d: through = 0 [m^3/s]
network hydraulics {
    p_s                                (supply, 0)
    pipe: inertance(L_p, R = R_p)      (supply, tank) [m^3/s]
    tank: volume(C_t)                  (tank, 0)      [Pa]
    drain: resistor(R_o)               (tank, 0)
    q_d                                (tank, 0)
}
"""


def test_a_pipe_filling_a_tank():
    model = pogc.compile_source(HYDRAULIC, "hydraulic.pog", units="check")
    assert_equations(model, {"pipe": ("L_p", "p_s - R_p*pipe - tank"),
                             "tank": ("C_t", "pipe - tank/R_o - q_d")})


PISTON = """
model piston_network
param C_g: positive = 1e-8 [m^3/Pa]
param A: positive = 1e-3 [m^2]
param m: positive = 0.5 [kg]
param k: positive = 1e4 [N/m]
param R_v: positive = 1e8 [Pa*s/m^3]
input p_s: across = 1e5 [Pa]
network actuator {
    p_s                              (supply, 0)
    valve: resistor(R_v)             (supply, chamber)
    gas: volume(C_g)                 (chamber, 0)   [Pa]
    piston: gyrator(A)               (chamber, 0) (rod, 0)   "pressure to force, rod speed to flow"
    mass: mass(m)                    (rod, 0)       [m/s]
    spring: spring(k)                (rod, 0)       [N]
}
"""


def test_a_piston_joins_gas_and_mechanics_through_a_gyrator():
    model = pogc.compile_source(PISTON, "piston.pog", units="check")
    assert_equations(model, {"gas": ("C_g", "(p_s - gas)/R_v - A*mass"),
                             "mass": ("m", "A*gas - spring"), "spring": ("1/k", "mass")})


TANK = """
model tank_network "the tank of models/tank_orifice.pog, as a network"
param A_t: positive = 0.5  [m^2]
param rho: positive = 1000 [kg/m^3]
param g:   positive = 9.81 [m/s^2]
param k:   positive = 2e-4 [m^3/(s*Pa^0.5)]
param p_0: positive = 2e4  [Pa]
input Q_in: through = 0 [m^3/s]
network tank {
    Q_in                                                         (0, bottom)
    p:       volume(A_t / (rho * g), init = p_0)                 (bottom, 0) [Pa]
    orifice: resistor(law = k * sign(delta) * sqrt(abs(delta)))  (bottom, 0) [m^3/s]
}
"""


def test_a_law_in_a_network_is_the_hand_written_chains_law():
    network = pogc.compile_source(TANK, "tank.pog", units="check")
    chains = pogc.load(MODELS / "tank_orifice.pog")
    assert network.states == chains.states
    for name in ("L", "A", "B"):
        assert sp.Matrix(getattr(network, name)) == sp.Matrix(getattr(chains, name))
    run = pogc.simulate(network, "python", 2.0, 1e-3, "rk4")
    reference = pogc.simulate(chains, "python", 2.0, 1e-3, "rk4")
    moved = np.ptp(reference.column("p"))
    assert moved > 1e3
    assert np.max(np.abs(run.column("p") - reference.column("p"))) <= 1e-12 * moved


# ---- a network that is not series-parallel, against modified nodal analysis ---------------------------

BRIDGE = """
model bridge "a Wheatstone bridge of inductors and capacitors, driven through a resistor"
input V: across = 1 [V]
network bridge {
    V                       (in, 0)
    Rs: resistor(5)         (in, a)
    L1: inductor(1e-3)      (a, b)
    L2: inductor(2e-3)      (a, c)
    C1: capacitor(1e-6)     (b, 0)
    C2: capacitor(3e-6)     (c, 0)
    Rb: resistor(20)        (b, c)    "the bridge"
    Lb: inductor(5e-4)      (b, c)    "and a coil across it"
    Cx: capacitor(2e-6)     (a, 0)
}
"""


def test_a_bridge_has_the_poles_modified_nodal_analysis_gives():
    from support.mna import Circuit

    model = pogc.compile_source(BRIDGE, "bridge.pog")
    circuit = Circuit()
    circuit.voltage_source("V", "in", "0")
    circuit.resistor("Rs", "in", "a", 5)
    circuit.inductor("L1", "a", "b", 1e-3)
    circuit.inductor("L2", "a", "c", 2e-3)
    circuit.capacitor("C1", "b", "0", 1e-6)
    circuit.capacitor("C2", "c", "0", 3e-6)
    circuit.resistor("Rb", "b", "c", 20)
    circuit.inductor("Lb", "b", "c", 5e-4)
    circuit.capacitor("Cx", "a", "0", 2e-6)
    expected = circuit.poles()
    L, A = (np.array(sp.Matrix(m).evalf(), dtype=float) for m in (model.L, model.A))
    found = np.linalg.eigvals(np.linalg.solve(L, A))
    assert len(found) == len(expected) == 6
    assert_same_poles(found, expected)


def assert_same_poles(found, expected, rtol=1e-9):
    """Each expected pole matched by one found pole, within rtol of the largest pole (a zero pole, of the
    bridge's loop of inductors, is zero to rounding on both sides)."""
    scale = max(np.max(np.abs(expected)), 1.0)
    left = list(found)
    for pole in expected:
        nearest = min(range(len(left)), key=lambda k: abs(left[k] - pole))
        assert abs(left[nearest] - pole) <= rtol * scale, (pole, left[nearest])
        left.pop(nearest)


# ---- what a network cannot be --------------------------------------------------------------------------

def test_dependent_stores_are_named_by_their_loop_or_cut_set():
    loop = "model m\ninput V: across = 1\nnetwork n {\n V (a, 0)\n C_1: capacitor(1) (a, b)\n" \
           " C_2: capacitor(2) (b, 0)\n R: resistor(1) (a, b)\n}\n"
    with pytest.raises(PogError) as raised:
        pogc.compile_source(loop, "m.pog")
    (diagnostic,) = raised.value.diagnostics
    assert diagnostic.code == "P402"
    assert diagnostic.message == "dependent states: `C_2`, `C_1` and `V` form a loop"
    assert diagnostic.span.line == 6


def test_the_readmes_network_is_the_readmes_chain_model():
    """The README shows the series RLC circuit twice, as chains and as a network: one model."""
    from conftest import ROOT

    readme = (ROOT / "README.md").read_text()
    blocks = [block.split("```", 1)[0] for block in readme.split("```pog\n")[1:]]
    (network,) = [block for block in blocks if "network circuit" in block]
    chains = pogc.load(MODELS / "rlc.pog")
    model = pogc.compile_source(network, "README.md", units="check")
    assert model.states == chains.states and model.inputs == chains.inputs
    for name in ("L", "A", "B"):
        assert sp.Matrix(getattr(model, name)) == sp.Matrix(getattr(chains, name))
    assert "chain { V -> (1) i (2) v (3) <- 0 }" in pog_text(network, "README.md")


LINE_LIBRARY = """
subsystem lc(L: positive = 1e-3, C: positive = 1e-6, R: nonnegative = 0) "one LC section, as its circuit"
    port (a): across  "from the source side"
    port (b): across  "to the load side"
    network section {
        (a)                        (in, 0)
        i: inductor(L, R = R)      (in, out) [A]  "series current"
        v: capacitor(C)            (out, 0)  [V]  "shunt voltage"
        (b)                        (out, 0)
    }
end
"""

LINE = """
model ladder "models/ladder.pog's line, its section a network in an imported library"
import "sections.pog" as lib
analogy [A] = [m^3/s] "an ampere stands for a volume flow, so a volt for a pascal"
dim N = 8
param L0:     positive = 1e-3 [H]
param C0:     positive = 1e-4 [F]
param R0:     positive = 0.05 [ohm]
param R_load: positive = 3    [ohm]
input V: across = 1 [V]
block cell: lib.lc(L = L0, C = C0, R = R0)
block load: static(R = R_load)
chain line { V -> (1) cell * N (2) load (3) <- 0 }
"""


def test_a_network_as_a_subsystem_imported_and_repeated_is_the_chain_subsystem(tmp_path):
    """A network is a subsystem's body (its ports placed between nodes), in an imported file, repeated
    `cell * N`: the same model as models/ladder.pog, whose section is written as chains."""
    (tmp_path / "sections.pog").write_text(LINE_LIBRARY)
    (tmp_path / "line.pog").write_text(LINE)
    for n in (1, 3, 8):
        network = pogc.load(tmp_path / "line.pog", N=n)
        chains = pogc.load(MODELS / "ladder.pog", N=n)
        assert network.states == chains.states
        for name in ("L", "A", "B"):
            assert sp.Matrix(getattr(network, name)) == sp.Matrix(getattr(chains, name))
    text = pog_text(LINE_LIBRARY, "sections.pog")
    assert "chain { (a) i (1) v (b) }" in text  # the section's spine, from port to port


def test_a_port_placed_in_a_network_needs_its_kind_and_to_be_a_port():
    text = LINE_LIBRARY.replace("port (a): across", "port (a)").replace("(b)                        (out, 0)",
                                                                        "(c)                        (out, 0)")
    with pytest.raises(PogError) as raised:
        pogc.compile_source(text + "model m\ninput V: across = 1\nblock c: lc()\nchain { V -> (1) c (2) <- 0 }\n",
                            "m.pog")
    codes = sorted(d.code for d in raised.value.diagnostics)
    assert codes == ["P204", "P309"]


def test_every_verb_takes_a_network_model():
    """A network is an ordinary model once lowered: the report books each element by its own name, the
    equilibrium is the hand-derived steady speed, and a sweep and a fit run on the DC motor's circuit."""
    from pogc.report.view import render_report

    model = pogc.compile_source(DC_MOTOR, "motor.pog", units="check")
    run = pogc.simulate(model, "c", 0.05, 1e-5, "rk4")
    text = render_report(pogc.analyse(model, run), "text", "pogc report")
    for name in ("R", "friction", "i", "w"):
        assert f"`{name}`" in text or f" {name} " in text, name
    point = pogc.equilibrium(model)
    # L i' = V - R i - K w = 0, J w' = K i - b w = 0:  w = K V / (K^2 + R b)
    assert point.states["w"] == pytest.approx(0.05 * 12 / (0.05**2 + 1 * 1e-4), rel=1e-9)
    assert np.array(pogc.linearize(model, "equilibrium").A, dtype=float).shape == (2, 2)
    sweep = pogc.sweep(model, 0.02, 1e-5, grid={"K_m": [0.04, 0.05, 0.06]}, workers=1)
    assert len(sweep.rows) == 3 and np.ptp(sweep.values) > 0
    heavier = pogc.compile_source(DC_MOTOR, "motor.pog", {"b": 3e-4})
    measured = pogc.simulate(heavier, "c", 0.05, 1e-5, "rk4")
    result = pogc.fit(model, measured.column("t"), {"w": measured.column("w")}, ["b"], 1e-5, t_end=0.05)
    assert result.estimates[0] == pytest.approx(3e-4, rel=1e-4)


def test_a_network_beside_chains_and_read_by_them():
    """A network and a chain in one model: the chain's source reads the network's capacitor (its sections
    keep their numbers; the network's skip them)."""
    text = """
model mixed
param C1: positive = 1e-3 [F]
param R1: positive = 10 [ohm]
input V: across = 1 [V]
network circuit {
    V                   (a, 0)
    R: resistor(R1)     (a, b)
    cap: capacitor(C1)  (b, 0)  [V]
}
block m: dynamic(1, 0.5, state = through, source = 2 * cap)
chain { 0 -> (1) m (2) <- 0 }
"""
    model = pogc.compile_source(text, "mixed.pog")
    assert_equations(model, {"cap": ("C1", "(V - cap)/R1"), "m": ("1", "-m/2")})  # and N: the source 2 cap
    from pogc.targets.state_space import to_text
    assert "m' = -m/2 + 2*cap" in to_text(model).replace("1*m'", "m'")
    assert "chain { V -> (3) R (4) cap (5) <- 0 }" in pog_text(text, "mixed.pog")


STORE = """
model nonlinear_network
param k: positive = 2 [V/C^3]
param R1: positive = 10 [ohm]
input V: across = 1 [V]
network circuit {
    V                                                     (a, 0)
    R: resistor(R1)                                       (a, b)
    q: dynamic(energy = k * q^4 / 4, state = across, init = 0.1)  (b, 0)  [C]
}
"""


def test_a_store_given_by_its_energy_in_a_network_is_the_chains_store():
    chains = """
model nonlinear_chains
param k: positive = 2 [V/C^3]
param R1: positive = 10 [ohm]
input V: across = 1 [V]
block R: static(R = R1)
block q: dynamic(energy = k * q^4 / 4, state = across, init = 0.1) [C]
chain { V -> (1) R (2) q (3) <- 0 }
"""
    network, written = (pogc.compile_source(text, "s.pog") for text in (STORE, chains))
    assert network.states == written.states
    a = pogc.simulate(network, "python", 0.5, 1e-3, "rk4")
    b = pogc.simulate(written, "python", 0.5, 1e-3, "rk4")
    moved = np.ptp(b.column("q"))
    assert moved > 1e-3
    assert np.max(np.abs(a.column("q") - b.column("q"))) <= 1e-12 * moved


def test_the_language_server_finds_a_network_element_where_it_is_declared():
    """Navigation knows networks: `omega_m` in an output refers to the element of that name in the network,
    a source placed between nodes refers to its input, and every use of an element is found."""
    from pogc.semantics import navigation
    from pogc.source.syntax import parse

    text = (MODELS / "engine_circuit.pog").read_text()
    module = parse(text, "engine_circuit.pog")
    found = navigation.occurrences(navigation.Index(lambda decl, key: None), "engine_circuit.pog", module)
    lines = text.splitlines()
    declared = {o.symbol.name: o.span.line for o in found if o.declares and o.symbol.kind == "block"}
    assert lines[declared["omega_m"] - 1].strip().startswith("omega_m: inertia(")
    uses = [o for o in found if o.symbol.name == "omega_m" and not o.declares]
    assert {lines[o.span.line - 1].split()[0] for o in uses} >= {"output", "block"}  # the output, the crank angle
    sources = [o for o in found if o.symbol.name == "P_a" and not o.declares]
    assert sum(1 for o in sources if lines[o.span.line - 1].strip().startswith("P_a ")) == 2


def test_hover_shows_a_network_element_as_the_block_it_is():
    from pogc.front.lsp import _declaration
    from pogc.semantics import navigation
    from pogc.source import ast
    from pogc.source.syntax import parse

    module = parse((MODELS / "engine_circuit.pog").read_text(), "engine_circuit.pog")
    shown = _declaration(module, navigation.Symbol("engine_circuit.pog", "", "P_i", "block"))
    assert isinstance(shown, ast.BlockDecl) and shown.kind.id == "capacitor" and shown.doc == "intake manifold"


def test_a_port_placed_outside_any_subsystem_is_not_a_port():
    """A network after a subsystem's `end` is the file's own: the subsystem's ports are not its ports."""
    text = LINE_LIBRARY + """
model m
input V: across = 1
network top {
    V                   (a, 0)
    (a)                 (a, 0)
    R: resistor(1)      (a, 0)
}
"""
    with pytest.raises(PogError) as raised:
        pogc.compile_source(text, "m.pog")
    assert [d.code for d in raised.value.diagnostics] == ["P204"]


def test_a_transformer_whose_tree_port_needs_its_matrix_inverted_says_so():
    text = ("model m\ninput V: across = 1\nnetwork k {\n T: transformer([1, 2; 3, 4]) (a, 0) (b, 0)\n"
            " C: capacitor(1) (a, 0)\n L: inductor(1) (b, 0)\n}\n")
    with pytest.raises(PogError) as raised:
        pogc.compile_source(text, "m.pog")
    (diagnostic,) = raised.value.diagnostics
    assert diagnostic.code == "P805" and "inverse of its matrix gain" in diagnostic.message


COUPLED = """model coupled_pair "a source, a resistor, two coupled coils and a load"
param k = 0.9
input V: across = 1 [V]
network n {
    V                                          (in, 0)
    R1: resistor(10)                           (in, a)
    K1: coupled(L1 = 1e-3, L2 = 4e-3, k = k, init1 = 0.5) (a, 0) (b, 0) [A]
    R2: resistor(50)                           (b, 0)
}
"""


def test_coupled_inductors_are_one_store_of_two_currents_with_the_mutual_inductance():
    model = pogc.compile_source(COUPLED, "coupled.pog")
    assert model.states == ("K1[0]", "K1[1]")
    k = sp.Symbol("k", real=True)
    mutual = k * sp.sqrt(sp.Rational(1, 1000) * sp.Rational(4, 1000))
    expected_L = sp.Matrix([[sp.Rational(1, 1000), mutual], [mutual, sp.Rational(4, 1000)]])
    names = {s.name: s for s in sp.Matrix(model.L).free_symbols}
    assert sp.simplify(sp.Matrix(model.L).subs(names.get("k", k), k) - expected_L) == sp.zeros(2, 2)
    assert sp.Matrix(model.A) == sp.Matrix([[-10, 0], [0, -50]])  # v1 = V - 10 i1, v2 = -50 i2
    assert sp.Matrix(model.B) == sp.Matrix([[1], [0]])
    assert [float(v) for v in model.z_initial] == [0.5, 0.0]


def test_coupled_inductors_refuse_a_unit_a_missing_value_and_a_cut_set():
    with pytest.raises(PogError) as raised:
        pogc.compile_source(COUPLED.replace("L1 = 1e-3", "L1 = 1 [mH]"), "coupled.pog")
    assert [d.code for d in raised.value.diagnostics] == ["P705"]
    with pytest.raises(PogError) as raised:
        pogc.compile_source(COUPLED.replace(", k = k", ""), "coupled.pog")
    assert [d.code for d in raised.value.diagnostics] == ["P205"]
    cut = COUPLED.replace("(a, 0) (b, 0)", "(a, m) (m, 0)").replace("R2: resistor(50)                           (b, 0)",
                                                                     "R2: resistor(50)    (in, 0)")
    with pytest.raises(PogError) as raised:
        pogc.compile_source(cut, "coupled.pog")
    assert [d.code for d in raised.value.diagnostics] == ["P402"]
    assert "`K1.1` and `K1.2` form a cut-set" in raised.value.diagnostics[0].message


def test_a_coupled_pair_is_drawn_and_written_back_as_chains():
    model = pogc.compile_source(COUPLED, "coupled.pog")
    files = pogc.generate(model, ["network"])
    assert "<svg" in files["coupled_pair_network.svg"]
    again = pogc.compile_source(files["coupled_pair_pog.pog"], "again.pog")
    assert again.L == model.L and again.A == model.A and again.B == model.B


def test_a_text_past_the_default_size_limit_writes_its_network_files_and_a_chain_model_none():
    """The network and SPICE targets read the model's text again: under the limits its compile passed (a
    5 MB text is past the default 4 MB), and, for a model with no line starting `network`, not at all."""
    import dataclasses

    from pogc.compiler.model import Origin
    from pogc.network.text import may_have_networks
    from pogc.targets import render

    padding = ("#" + "p" * 9_998 + "\n") * 410  # 4.1 MB of comments
    motor = pogc.compile_source(DC_MOTOR, "motor.pog")
    large = dataclasses.replace(motor, origin=Origin(DC_MOTOR + padding))
    assert {path.rsplit(".", 1)[1] for path in render(large, "network")} == {"svg", "pog"}
    assert render(large, "spice")
    chains = pogc.compile_source((MODELS / "rlc.pog").read_text(), "rlc.pog")
    assert render(dataclasses.replace(chains, origin=Origin(chains.origin.source + padding)), "network") == {}
    assert not may_have_networks("model m\n# network x\nlet networks = 1\n")
    assert may_have_networks("model m\n  network n {\n}\n") and may_have_networks("\ufeffnetwork n {\n}\n")
