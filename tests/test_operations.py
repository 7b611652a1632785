"""Congruent transformations, reduction of rigid couplings and input-output inversion (docs/operations.md).

The references are the formulas themselves (Lt = Tᵀ L T ...), the paper's matrices (test_engine), the
full model in the limit of a stiff coupling, and the forward model driving its own inverse.
"""

import random
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp
from conftest import MODELS, ROOT
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from test_engine import paper_matrices

import pogc
from pogc.analyses.congruence import invert, reduce, transform
from pogc.analyses.realization import ExpressionWriter
from pogc.running.signals import Signal

TESTS = ROOT / "tests" / "models"
LINEAR = ["rlc", "msd", "dc_motor", "drivetrain", "ladder"]


def _zero(matrix) -> bool:
    return sp.Matrix(matrix).applyfunc(sp.cancel) == sp.zeros(*sp.Matrix(matrix).shape)


def _invertible(n: int, seed: int) -> sp.Matrix:
    rng = random.Random(seed)
    while True:
        T = sp.Matrix(n, n, lambda i, j: sp.Rational(rng.randint(-9, 9), rng.randint(1, 5)))
        if T.det() != 0:
            return T


def _permutation(n: int, seed: int) -> sp.Matrix:
    order = list(range(n))
    random.Random(seed).shuffle(order)
    T = sp.zeros(n, n)
    for column, row in enumerate(order):
        T[row, column] = 1
    return T


def _range_error(reference: np.ndarray, value: np.ndarray) -> float:
    spread = float(np.ptp(reference))
    assert spread > 0, "the reference does not move"
    return float(np.max(np.abs(reference - value))) / spread


@pytest.mark.parametrize("name", LINEAR)
def test_transform_gives_the_formulas_and_keeps_eigenvalues_and_trajectories(name):
    model = pogc.load(MODELS / f"{name}.pog")
    n = len(model.states)
    T = _invertible(n, seed=n)
    result = transform(model, T).model
    L, A = sp.Matrix(model.L), sp.Matrix(model.A)
    assert _zero(sp.Matrix(result.L) - T.T * L * T)
    assert _zero(sp.Matrix(result.A) - T.T * A * T)
    assert _zero(sp.Matrix(result.B) - T.T * sp.Matrix(model.B))
    # the split stays a POG's: Tᵀ A_s T dissipates, Tᵀ A_w T redistributes
    assert _zero(sp.Matrix(result.A_s) - T.T * sp.Matrix(model.A_s) * T)
    assert _zero(sp.Matrix(result.A_w) - T.T * sp.Matrix(model.A_w) * T)
    defaults = model.numeric_defaults

    def eigenvalues(m):
        Ln = np.array(sp.Matrix(m.L).xreplace(defaults), dtype=float)
        An = np.array(sp.Matrix(m.A).xreplace(defaults), dtype=float)
        return np.sort_complex(np.linalg.eigvals(np.linalg.solve(Ln, An)))
    before, after = eigenvalues(model), eigenvalues(result)
    assert np.max(np.abs(before - after)) <= 1e-10 * np.max(np.abs(before))
    # trajectories mapped back by T (the old states are outputs of the new model), and the energy books
    t_end, dt = (1e-2, 5e-6) if name == "ladder" else (0.05, 1e-5)  # long enough for the far cells to move
    forward = pogc.simulate(model, "c", t_end, dt, "rk4")
    mapped = pogc.simulate(result, "c", t_end, dt, "rk4")
    for state in model.states:
        column = state if state in mapped.columns else state.split("[")[0]
        assert _range_error(forward.column(state), mapped.column(column)) < 1e-10, state
    assert _range_error(forward.column("E"), mapped.column("E")) < 1e-10


@pytest.mark.parametrize("n", [1, 2, 4])
def test_the_permutation_that_reorders_the_engine_gives_the_papers_order(n):
    model = pogc.load(MODELS / "engine.pog", n=n)
    size = len(model.states)
    T = _permutation(size, seed=n)
    flat = [s.replace("[", "_").replace("]", "") for s in model.states]
    scrambled = transform(model, T, names=[flat[list(T.col(c)).index(1)] for c in range(size)]).model
    assert list(scrambled.states) != flat
    back = transform(scrambled, T.T, names=flat).model
    assert list(back.states) == flat
    L, A, B = paper_matrices(n)
    assert sp.Matrix(back.L) == L
    assert sp.Matrix(back.B) == B
    assert (back.inline(sp.Matrix(back.A)) - A).applyfunc(sp.simplify) == sp.zeros(size, size)
    assert back.kinematic_states == ("theta",)


def test_transform_with_Tu_shifts_the_input_matrix_and_gives_what_each_source_sees():
    model = pogc.load(MODELS / "rlc.pog")
    T = sp.Matrix([[2, 1], [0, 1]])
    Tu = sp.Matrix([[sp.Rational(1, 3)], [0]])
    operated = transform(model, T, Tu)
    result = operated.model
    A, B = sp.Matrix(model.A), sp.Matrix(model.B)
    assert _zero(sp.Matrix(result.B) - T.T * (B + A * Tu))
    seen = next(o for o in result.outputs if o.name == f"seen_by_{model.inputs[0]}")
    z = sp.Matrix(result.space.states)
    expected = (sp.Matrix(model.C) * T * z + (sp.Matrix(model.D) + sp.Matrix(model.C) * Tu) *
                sp.Matrix(result.space.inputs))[0]
    assert sp.cancel(seen.value - expected) == 0


def test_transform_refuses_a_singular_T_a_wrong_shape_and_a_nonlinear_model():
    model = pogc.load(MODELS / "rlc.pog")
    with pytest.raises(pogc.PogError, match="P822"):
        transform(model, [[1, 2], [2, 4]])
    with pytest.raises(pogc.PogError, match="P822"):
        transform(model, [[1, 0, 0], [0, 1, 0]])
    with pytest.raises(pogc.PogError, match="P820"):
        transform(pogc.load(MODELS / "duffing.pog"), sp.eye(2))


def test_units_survive_a_transformation():
    source = ('model coil "a coil in mH"\nparam L: positive = 5 [mH] "inductance"\n'
              'param R: positive = 2 [ohm] "resistance"\ninput V: across = 3 [V] "voltage"\n'
              'block i: dynamic(L, R, state = through) [A] "current"\nchain { V -> (1) i (2) <- 0 }\n'
              'output i_mA = i [mA] "the current in mA"\n')
    model = pogc.compile_source(source, "coil.pog")
    result = transform(model, [[2]]).model
    forward = pogc.simulate(model, "python", 0.01, 1e-5, "rk4")
    mapped = pogc.simulate(result, "python", 0.01, 1e-5, "rk4")
    assert _range_error(forward.column("i_mA"), mapped.column("i_mA")) < 1e-12
    assert _range_error(forward.column("i"), mapped.column("i")) < 1e-12


def test_reduce_the_drivetrains_shaft():
    model = pogc.load(MODELS / "drivetrain.pog")
    reduced = reduce(model, ["tau_s"]).model
    J_1, J_2, b_1, b_2 = (model.symbols[n] for n in ("J_1", "J_2", "b_1", "b_2"))
    assert reduced.states == ("w_1",)
    assert sp.Matrix(reduced.L) == sp.Matrix([[J_1 + J_2]])
    assert sp.Matrix(reduced.A) == sp.Matrix([[-b_1 - b_2]])  # the shaft's damper sees no twist any more
    assert sp.Matrix(reduced.B) == sp.Matrix([[1, -1]])
    assert {o.name for o in reduced.outputs} >= {"w_2", "twist_rate"}


def test_reduce_through_a_gear_gives_J1_plus_J2_n_squared():
    model = pogc.load(TESTS / "geared_shaft.pog")
    reduced = reduce(model, ["tau_s"]).model
    J_1, J_2, b_1, b_2, ratio = (model.symbols[n] for n in ("J_1", "J_2", "b_1", "b_2", "ratio"))
    assert sp.Matrix(reduced.L) == sp.Matrix([[J_1 + J_2 * ratio**2]])
    assert sp.expand(sp.Matrix(reduced.A)[0] + b_1 + b_2 * ratio**2) == 0
    assert sp.Matrix(reduced.B) == sp.Matrix([[1, -ratio]])
    w_2 = next(o for o in reduced.outputs if o.name == "w_2")
    assert sp.expand(w_2.value - ratio * reduced.space.states[0]) == 0


@pytest.mark.parametrize("path", [MODELS / "drivetrain.pog", TESTS / "geared_shaft.pog"])
def test_the_full_model_tends_to_the_reduced_one_as_the_shaft_stiffens(path):
    model = pogc.load(path)
    reference = pogc.simulate(reduce(model, ["tau_s"]).model, "c", 2.0, 1e-4, "midpoint").column("w_1")
    errors = []
    for factor in (10, 100, 1000):
        stiff = pogc.load(path, k_s=model.params["k_s"] * factor)
        errors.append(_range_error(reference, pogc.simulate(stiff, "c", 2.0, 1e-4, "midpoint").column("w_1")))
    assert errors[0] < 0.05
    assert errors[1] < errors[0] / 2.5 and errors[2] < errors[1] / 2.5, errors


def test_reduce_refuses_what_is_not_a_tie(tmp_path):
    model = pogc.load(MODELS / "drivetrain.pog")
    with pytest.raises(pogc.PogError, match="P823") as raised:
        reduce(model, ["w_1"])  # it has a friction of its own
    assert raised.value.diagnostics[0].span.line == 22
    with pytest.raises(pogc.PogError, match="not an energy store"):
        reduce(model, ["shaft"])
    with pytest.raises(pogc.PogError, match="P820"):
        reduce(pogc.load(MODELS / "duffing.pog"), ["x"])


DC_MOTOR_WITH_V_L = (MODELS / "dc_motor.pog").read_text() + (
    '\noutput v_L = V - R_a * i - K_m * w [V]  "the voltage across the armature inductance, L_a i\'"\n')


def test_the_inverse_driven_by_the_forward_output_gives_back_the_input():
    model = pogc.compile_source(DC_MOTOR_WITH_V_L, "dc_motor_v_L.pog")
    inverse = invert(model, "V", "v_L").model
    assert "v_L" in inverse.inputs and "V" in [o.name for o in inverse.outputs]
    dt, t_end = 1e-4, 0.2
    times = tuple(np.round(np.arange(0, t_end + dt / 2, dt), 12))
    voltage = Signal(times, tuple(12 * np.sin(40 * np.array(times)) + 3 * (np.array(times) > 0.05)))
    forward = pogc.simulate(model, "c", t_end, dt, "midpoint", {"V": voltage})
    # the implicit midpoint rule on the inverse, driven at the same points, repeats the forward steps exactly
    drive = Signal(tuple(forward.column("t")), tuple(forward.column("v_L")))
    back = pogc.simulate(inverse, "c", t_end, dt, "midpoint", {"v_L": drive})
    assert _range_error(np.array([voltage(t) for t in forward.column("t")]), back.column("V")) < 1e-9


def test_invert_refuses_an_output_without_feedthrough_with_its_relative_degree():
    model = pogc.load(MODELS / "dc_motor.pog")
    with pytest.raises(pogc.PogError, match="P824") as raised:
        invert(model, "V", "speed")
    diagnostic = raised.value.diagnostics[0]
    assert "relative degree 2" in diagnostic.message and diagnostic.span.line == 25
    with pytest.raises(pogc.PogError, match="relative degree 1"):
        invert(model, "V", "y_V")
    with pytest.raises(pogc.PogError, match="P503"):
        invert(model, "V", "nothing")


def test_reduce_and_invert_from_the_command_line(tmp_path):
    source = tmp_path / "drivetrain.pog"
    source.write_text((MODELS / "drivetrain.pog").read_text())

    def pogc_cli(*words):
        return subprocess.run([sys.executable, "-m", "pogc", *words], capture_output=True, text=True,
                              cwd=tmp_path)
    done = pogc_cli("reduce", "drivetrain.pog", "--rigid", "tau_s")
    assert done.returncode == 0, done.stderr
    written = tmp_path / "drivetrain_reduced.pog"
    assert written.read_text().startswith("# generated by pogc: pogc reduce drivetrain.pog --rigid tau_s")
    assert pogc_cli("reduce", "drivetrain.pog", "--rigid", "tau_s").returncode == 0  # its own file: replaced
    derived = pogc_cli("derive", "drivetrain_reduced.pog")
    assert derived.returncode == 0 and "(J_1 + J_2)*w_1'" in derived.stdout
    mine = tmp_path / "mine.pog"
    mine.write_text("keep me\n")
    refused = pogc_cli("reduce", "drivetrain.pog", "--rigid", "tau_s", "-o", "mine.pog")
    assert refused.returncode == 2 and "P504" in refused.stderr and mine.read_text() == "keep me\n"
    wrong = pogc_cli("reduce", "drivetrain.pog", "--rigid", "w_2")
    assert wrong.returncode == 2 and "drivetrain.pog:25:1" in wrong.stderr and "Traceback" not in wrong.stderr
    stdout = pogc_cli("invert", str(MODELS / "dc_motor.pog"), "--input", "V", "--output", "speed", "-o", "-")
    assert stdout.returncode == 2 and "relative degree 2" in stdout.stderr and not stdout.stdout


def test_doc_strings_are_escaped_in_the_written_model():
    hostile = 'a \\"quoted\\" \\\\ doc \\"\\"\\" */ </script> '
    source = (MODELS / "rlc.pog").read_text().replace('model rlc "', f'model rlc "{hostile}')
    model = pogc.compile_source(source, "rlc.pog")
    operated = transform(model, sp.eye(2))
    assert '"""' in model.doc and "*/" in model.doc
    again = pogc.compile_source(operated.text, "again.pog")
    assert again.doc == model.doc
    for name, text in pogc.generate(again, ["python"]).items():  # it stays text where it lands
        if name.endswith(".py"):
            compile(text, name, "exec")


_PARAMS = sp.symbols("a b c", positive=True)
_leaves = st.sampled_from(list(_PARAMS)) | st.integers(-20, 20).map(sp.Integer) | \
    st.tuples(st.integers(-30, 30), st.integers(1, 12)).map(lambda pq: sp.Rational(*pq))


def _grow(children):
    return st.one_of(
        st.tuples(children, children).map(lambda ab: ab[0] + ab[1]),
        st.tuples(children, children).map(lambda ab: ab[0] * ab[1]),
        st.tuples(children, children).map(lambda ab: ab[0] - ab[1]),
        st.tuples(children, st.sampled_from(_PARAMS)).map(lambda ab: ab[0] / ab[1]),
        st.tuples(children, st.integers(-3, 3)).map(lambda ab: ab[0] ** ab[1]),
        children.map(lambda a: sp.sqrt(a ** 2 + 1)),
        children.map(sp.sin), children.map(sp.exp), children.map(sp.Abs))


@settings(max_examples=60, deadline=None)
@given(st.recursive(_leaves, _grow, max_leaves=8))
def test_written_expressions_read_back_as_themselves(expression):
    # 0 ** -1 is sympy's complex infinity, and zoo * 0 is nan: no model's expression, and refused as Unwritable
    assume(not expression.has(sp.nan, sp.zoo, sp.oo, -sp.oo))
    text = ExpressionWriter({s: s.name for s in _PARAMS}).text(expression)
    source = ("model e \"e\"\nparam a: positive = 1.5\nparam b: positive = 2\nparam c: positive = 3\n"
              "input u = 0\nblock x: dynamic(1)\nchain { u -> (1) x (2) <- 0 }\n"
              f"output y = {text}\n")
    model = pogc.compile_source(source, "e.pog")
    value = model.outputs[0].value
    names = {s.name: s for s in _PARAMS}
    back = value.xreplace({s: names[s.name] for s in value.free_symbols if s.name in names})
    assert sp.simplify(back - expression) == 0, text


def test_a_stores_R_may_be_any_square_matrix_its_skew_part_redistributing():
    source = ('model frame "a rotating frame"\nparam w: positive = 3\ninput u = 1\n'
              'block x[2]: dynamic(L = [2, 0; 0, 2], R = [1, -w; w, 1])\nblock k: connection([1; 0])\n'
              'chain { u -> (1) k (2) x (3) <- 0 }\n')
    model = pogc.compile_source(source, "frame.pog")
    w = model.symbols["w"]
    assert sp.Matrix(model.A_s) == sp.Matrix([[-1, 0], [0, -1]])
    assert sp.Matrix(model.A_w) == sp.Matrix([[0, w], [-w, 0]])
    with pytest.raises(pogc.PogError, match="must be symmetric"):
        pogc.compile_source(source.replace("L = [2, 0; 0, 2]", "L = [2, 1; 0, 2]"), "frame.pog")


def test_python_control_sees_the_inverse_undo_the_forward_model():
    # a referee no one here wrote: python-control's frequency responses of the two linearisations multiply to 1
    model = pogc.compile_source(DC_MOTOR_WITH_V_L, "dc_motor_v_L.pog")
    inverse = invert(model, "V", "v_L").model
    forward = pogc.linearize(model, input_names=["V"], output_names=["v_L"]).to_control()
    backward = pogc.linearize(inverse, input_names=["v_L"], output_names=["V"]).to_control()
    omega = np.logspace(-1, 5, 20)
    there = np.ravel(forward(1j * omega))
    back = np.ravel(backward(1j * omega))
    assert np.ptp(np.abs(there)) > 0.1  # the forward response moves over the band
    assert np.max(np.abs(there * back - 1)) < 1e-9
