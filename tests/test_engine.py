"""The engine of the paper: its derived matrices are equations (9)-(10), for any n.

The expected matrices are written out here from the paper, independently of
the compiler: block by block, with K_n = [1 ... 1]' and Phi(theta) the column of
phi(theta_k), theta_k = theta + 4 pi k / n (docs/engine.md).
"""

import pytest
import sympy as sp
from conftest import MODELS

import pogc

S = sp.Symbol
POSITIVE = dict(positive=True)
R_f, R_t, L_1, L_2, C_i, R_i, L_i, C_c, R_e, L_e, C_e, R_m, J_m, A, l_1, l_2 = (
    S(name, **POSITIVE) for name in
    "R_f R_t L_1 L_2 C_i R_i L_i C_c R_e L_e C_e R_m J_m A l_1 l_2".split())
theta = S("theta", real=True)


def phi(angle):
    """Slider-crank relation, POG.md section 3 (the paper's formula, corrected)."""
    return l_1 * sp.sin(angle) * (1 + l_1 * sp.cos(angle) / sp.sqrt(l_2**2 - l_1**2 * sp.sin(angle)**2))


def paper_matrices(n: int):
    """Equations (9) and (10) of the paper, assembled block by block."""
    I, Z = sp.eye(n), sp.zeros
    K = sp.ones(n, 1)
    Phi = sp.Matrix([phi(theta + 4 * sp.pi * k / n) for k in range(n)])
    one = sp.Matrix([[1]])
    L = sp.diag(L_1, C_i, L_i * I, C_c * I, L_e * I, C_e, L_2, J_m)
    rows = [  # block columns: Q_in, P_i, Q_i, P_c, Q_e, P_e, Q_out, omega_m
        [-(R_f + R_t) * one, -one, Z(1, n), Z(1, n), Z(1, n), Z(1, 1), Z(1, 1), Z(1, 1)],
        [one, Z(1, 1), -K.T, Z(1, n), Z(1, n), Z(1, 1), Z(1, 1), Z(1, 1)],
        [Z(n, 1), K, -R_i * I, -I, Z(n, n), Z(n, 1), Z(n, 1), Z(n, 1)],
        [Z(n, 1), Z(n, 1), I, Z(n, n), -I, Z(n, 1), Z(n, 1), -Phi * A],
        [Z(n, 1), Z(n, 1), Z(n, n), I, -R_e * I, -K, Z(n, 1), Z(n, 1)],
        [Z(1, 1), Z(1, 1), Z(1, n), Z(1, n), K.T, Z(1, 1), -one, Z(1, 1)],
        [Z(1, 1), Z(1, 1), Z(1, n), Z(1, n), Z(1, n), one, -R_m * one, Z(1, 1)],
        [Z(1, 1), Z(1, 1), Z(1, n), A * Phi.T, Z(1, n), Z(1, 1), Z(1, 1), Z(1, 1)],
    ]
    A_matrix = sp.BlockMatrix(rows).as_explicit()
    B = sp.zeros(3 * n + 5, 2)
    B[0, 0], B[3 * n + 3, 0], B[3 * n + 4, 1] = 1, -1, -1
    return L, A_matrix, B


@pytest.fixture(scope="module", params=[1, 2, 4, 6])
def engine(request):
    return request.param, pogc.load(MODELS / "engine.pog", n=request.param)


def test_state_and_input_order(engine):
    n, model = engine
    vector = lambda name: [name] if n == 1 else [f"{name}[{k}]" for k in range(n)]
    expected = ["Q_in", "P_i", *vector("Q_i"), *vector("P_c"), *vector("Q_e"), "P_e", "Q_out", "omega_m"]
    assert list(model.states) == expected
    assert model.inputs == ("P_a", "tau_e")
    assert len(model.states) == 3 * n + 5
    assert model.kinematic_states == ("theta",)
    assert model.kinematic["theta"] == model.symbols["omega_m"]


def test_matrices_are_the_papers_equations_9_and_10(engine):
    n, model = engine
    L, A_expected, B = paper_matrices(n)
    size = 3 * n + 5
    A_derived = model.inline(sp.Matrix(model.A))
    for i in range(size):
        for j in range(size):
            assert model.L[i, j] == L[i, j], (model.states[i], model.states[j])
            assert sp.simplify(A_derived[i, j] - A_expected[i, j]) == 0, (model.states[i], model.states[j])
        for k in range(2):
            assert model.B[i, k] == B[i, k], (model.states[i], model.inputs[k])


def test_energy_decomposition(engine):
    n, model = engine
    A = sp.Matrix(model.A)
    assert sp.Matrix(model.A_s) + sp.Matrix(model.A_w) == A
    assert sp.Matrix(model.A_s) == (A + A.T) / 2
    assert sp.Matrix(model.A_w).T == -sp.Matrix(model.A_w)
    # only the resistances dissipate: the crank coupling is pure redistribution
    diagonal = [model.A_s[i, i] for i in range(len(model.states))]
    assert sp.Matrix(model.A_s) == sp.diag(*diagonal)
    assert diagonal[0] == -(R_f + R_t)
    x = model.x
    assert sp.expand((x.T * sp.Matrix(model.A_w) * x)[0]) == 0
    assert sp.expand(model.energy - (x.T * sp.Matrix(model.L) * x)[0] / 2) == 0


def test_paper_parameter_values():
    model = pogc.load(MODELS / "engine.pog")
    p = model.params
    assert p["R_f"] + p["R_t"] == 280
    assert (p["L_1"], p["L_2"], p["R_i"], p["L_i"]) == (sp.Rational(1, 10), sp.Rational(1, 100), 1,
                                                        sp.Rational(1, 100))
    assert p["C_c"] == sp.Rational(45, 100000) and p["R_e"] == sp.Rational(13, 1000)
    assert (p["C_e"], p["R_m"], p["J_m"], p["A"]) == (sp.Rational(6, 5), sp.Rational(99, 10),
                                                      sp.Rational(12987, 10000), sp.Rational(161, 10000))
    assert model.dims["n"] == 4
    assert model.checked.inputs[0].default == 0  # deviations from ambient (docs/engine.md, "Values")


def test_crank_pushes_forward_after_top_dead_centre():
    """With phi = dV/dtheta / A, positive pressure just after TDC accelerates the shaft."""
    model = pogc.load(MODELS / "engine.pog", n=1)
    row = model.states.index("omega_m")
    col = model.states.index("P_c")
    gain = model.inline(model.A[row, col]).subs(model.defaults).subs(theta, sp.pi / 6)
    assert float(gain) > 0
