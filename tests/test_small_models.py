"""The small models a user tries first, each against its hand derivation."""

import sympy as sp
from conftest import MODELS

import pogc

P = dict(positive=True)
R = dict(real=True)


def test_series_rlc():
    model = pogc.load(MODELS / "rlc.pog")
    Rr, L, C = sp.symbols("R L C", **P)
    assert model.states == ("i", "v") and model.inputs == ("V",)
    # L i' = V - R i - v ;  C v' = i
    assert sp.Matrix(model.L) == sp.diag(L, C)
    assert sp.Matrix(model.A) == sp.Matrix([[-Rr, -1], [1, 0]])
    assert sp.Matrix(model.B) == sp.Matrix([1, 0])
    i, v = sp.symbols("i v", **R)
    assert sp.expand(model.energy - (L * i**2 + C * v**2) / 2) == 0
    assert sp.expand(model.dissipation + Rr * i**2) == 0
    assert model.y == sp.Matrix([i])  # the source sees the loop current


def test_dc_motor():
    model = pogc.load(MODELS / "dc_motor.pog")
    R_a, L_a, K_m, J, b = sp.symbols("R_a L_a K_m J b", **P)
    # L_a i' = V - R_a i - K_m w ;  J w' = K_m i - b w - tau_L
    assert sp.Matrix(model.L) == sp.diag(L_a, J)
    assert sp.Matrix(model.A) == sp.Matrix([[-R_a, -K_m], [K_m, -b]])
    assert sp.Matrix(model.B) == sp.Matrix([[1, 0], [0, -1]])
    assert sp.Matrix(model.A_w) == sp.Matrix([[0, -K_m], [K_m, 0]])
    assert sp.Matrix(model.A_s) == sp.diag(-R_a, -b)


def test_two_mass_drivetrain_with_parallel_damping():
    model = pogc.load(MODELS / "drivetrain.pog")
    J_1, b_1, k_s, d_s, J_2, b_2 = sp.symbols("J_1 b_1 k_s d_s J_2 b_2", **P)
    assert model.states == ("w_1", "tau_s", "w_2")
    assert sp.Matrix(model.L) == sp.diag(J_1, 1 / k_s, J_2)
    # the static damper between the two speeds gives a symmetric coupling
    expected_A = sp.Matrix([[-b_1 - d_s, -1, d_s], [1, 0, -1], [d_s, 1, -b_2 - d_s]])
    assert (sp.Matrix(model.A) - expected_A).applyfunc(sp.expand) == sp.zeros(3, 3)
    assert sp.Matrix(model.B) == sp.Matrix([[1, 0], [0, 0], [0, -1]])
    assert sp.Matrix(model.A_w) == sp.Matrix([[0, -1, 0], [1, 0, -1], [0, 1, 0]])
    w_1, tau_s, w_2 = sp.symbols("w_1 tau_s w_2", **R)
    expected_dissipation = -b_1 * w_1**2 - b_2 * w_2**2 - d_s * (w_1 - w_2)**2
    assert sp.expand(model.dissipation - expected_dissipation) == 0


def test_mass_spring_damper():
    model = pogc.load(MODELS / "msd.pog")
    m, c, k = sp.symbols("m c k", **P)
    assert sp.Matrix(model.L) == sp.diag(m, 1 / k)
    assert sp.Matrix(model.A) == sp.Matrix([[-c, -1], [1, 0]])
    assert sp.Matrix(model.B) == sp.Matrix([1, 0])


def test_overrides_change_defaults_not_structure():
    base = pogc.load(MODELS / "rlc.pog")
    changed = pogc.load(MODELS / "rlc.pog", R=2.5, V="3")
    assert changed.params["R"] == sp.Rational(5, 2)
    assert changed.checked.inputs[0].default == 3
    assert changed.A == base.A
