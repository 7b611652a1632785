"""#50 item 4, models of 10^4 states and more: the C target's long functions cut into parts
(pogc.targets.chunks), so that gcc's time grows linearly with a model, the parts computing what the whole
function did, bit for bit; and the RK4 step check by products past DENSE_MOST states."""

from __future__ import annotations

import ctypes
import re

import numpy as np
import pytest
from conftest import MODELS
from hypothesis import given, settings
from hypothesis import strategies as st
from test_simulators import needs_cc

import pogc
import pogc.running.simulation
from pogc.targets import chunks

FUNCTION = """void m_rhs(double t, const double *z, const double *u, const m_params *p, double *dz)
{
    const double _c0 = cos(t);
    const double _c1 = _c0*p->_c0 + z[0];
    dz[0] = _c1 + _c0;
    dz[1] = z[1]*_c1;
    dz[2] = LADDER_N_Z*_c10;
    (void)t; (void)z; (void)u; (void)p;
}"""


def test_a_long_function_becomes_parts_with_its_temporaries_in_an_array():
    cut = chunks.cut_long_functions(FUNCTION, most=2)
    bodies = {part.name: part.body for part in cut.parts}
    assert list(bodies) == ["m_rhs_part0", "m_rhs_part1", "m_rhs_part2", "m_rhs_part3"]  # 1, 2, 2, 1 + 1 terms
    assert bodies["m_rhs_part0"] == ("    _w[0] = cos(t);",)
    assert bodies["m_rhs_part1"] == ("    _w[1] = _w[0]*p->_c0 + z[0];",)  # a member is not a temporary
    assert bodies["m_rhs_part3"] == ("    dz[1] = z[1]*_w[1];", "    dz[2] = LADDER_N_Z*_c10;")
    assert [part.cost for part in cut.parts] == [1, 2, 2, 2]
    table = re.findall(r"^        (m_rhs_part\d),$", cut.text, flags=re.M)  # called in turn from a table
    assert table == list(bodies) and "    double _w[2];" in cut.text
    assert "for (int k = 0; k < 4; ++k) {\n        parts[k](t, z, u, p, dz, _w);\n    }" in cut.text
    assert chunks.cut_long_functions(FUNCTION, most=10) == chunks.Cut(FUNCTION, ())  # short enough: untouched


def test_the_parts_leave_the_translation_unit_in_files_of_a_bounded_size(monkeypatch):
    source = '// banner\n#include "m.h"\n#include <math.h>\n\n' + FUNCTION + "\n"
    files = chunks.split_unit("m", source, "// banner", most=2, file_most=4)
    assert list(files) == ["m.c", "m_part0.c", "m_part1.c"]  # parts of 1 + 2 terms, 2 + 2
    prototype = ("void m_rhs_part0(double t, const double *z, const double *u, const m_params *p, double *dz, "
                 "double *_w);")
    assert files["m.c"].index(prototype) < files["m.c"].index("void m_rhs(") < files["m.c"].index("  m_rhs_part0,\n")
    for name in ("m_part0.c", "m_part1.c"):
        assert files[name].startswith('// banner\n#include "m.h"\n#include <math.h>\n\n')
    assert files["m_part1.c"].count("{") == 2 and "(void)p; (void)dz; (void)_w;" in files["m_part1.c"]
    assert prototype in files["m_part0.c"] and prototype not in files["m_part1.c"]  # each file its own
    assert chunks.unit_sources("m.c", reversed([*files, "m_run.c", "m_part10.c"])) == [
        "m.c", "m_part0.c", "m_part1.c", "m_part10.c"]
    assert chunks.split_unit("m", source, "// banner", most=10) == {"m.c": source}
    monkeypatch.setattr(chunks, "FILES", 2)  # the number of files is bounded: each parses the model's header
    assert list(chunks.split_unit("m", source, "", most=1, file_most=1)) == ["m.c", "m_part0.c", "m_part1.c"]


def test_the_parts_of_any_costs_fit_in_the_files_allowed(monkeypatch):
    """Parts of uneven costs packed in order: never more than `FILES` files, as full as the bound lets."""
    import random

    rng = random.Random(7)
    for files in (1, 2, 5, 16):
        monkeypatch.setattr(chunks, "FILES", files)
        for _ in range(200):
            parts = tuple(chunks.Part(f"p{k}", "void", (), rng.randint(1, 100)) for k in range(rng.randint(1, 400)))
            grouped = chunks._files_of(parts, rng.choice([1, 50, 1000]))
            assert 1 <= len(grouped) <= files and [p for group in grouped for p in group] == list(parts)


def test_a_function_with_a_block_is_never_cut():
    looped = FUNCTION.replace("    dz[1] = z[1]*_c1;", "    for (int i = 0; i < 2; ++i) {\n        dz[i] = 0;\n    }")
    assert chunks.cut_long_functions(looped, most=1).text == looped


def test_no_shipped_model_is_cut():
    for path in sorted(MODELS.glob("*.pog")):
        for name, text in pogc.generate(pogc.load(path), ["c"]).items():
            assert "_part0(" not in text, name


@needs_cc
@pytest.mark.parametrize("stem", ["engine_full", "rlc", "duffing"])
def test_the_parts_run_as_the_whole_functions_bit_for_bit(monkeypatch, tmp_path, stem):
    model = pogc.load(MODELS / f"{stem}.pog")
    method = "gradient" if model.is_nonlinear_model else "midpoint"
    whole = {m: pogc.simulate(model, "c", 0.01, 1e-5, m, every=50) for m in ("rk4", method, "adaptive")}
    monkeypatch.setattr(chunks, "MOST", 3)
    monkeypatch.setattr(chunks, "FILE_MOST", 6)  # several files of parts, built in parallel
    # a cache of its own: the simulator cache finds a model it has built by its key, which MOST is not part of
    monkeypatch.setenv("POGC_CACHE_DIR", str(tmp_path / "cache"))
    model = pogc.load(MODELS / f"{stem}.pog")  # a model keeps the simulator it was built with
    files = pogc.generate(model, ["c"])
    assert "_part0(" in files[f"{model.name}.c"] and f"{model.name}_part1.c" in files
    for m, run in whole.items():
        parts = pogc.simulate(model, "c", 0.01, 1e-5, m, every=50)
        assert np.ptp(run.data[:, 1:1 + len(model.states)], axis=0).max() > 0, "nothing moved"
        assert np.array_equal(parts.data, run.data), m
    built = {path.name for path in (tmp_path / "cache").rglob("*.c")}
    assert {f"{model.name}.c", f"{model.name}_part0.c", f"{model.name}_part1.c"} <= built


def test_a_long_sum_is_accumulated_in_its_order():
    function = ("void m_power(const double *z, double *power)\n{\n"
                "    power[0] = z[0] + (z[1] - z[2]) - -z[3] + z[4]*z[5] - z[6];\n    (void)z;\n}")
    cut = chunks.cut_long_functions(function, most=2)
    assert [line for part in cut.parts for line in part.body] == [
        "    power[0] = z[0] + (z[1] - z[2]);", "    power[0] = power[0] - -z[3] + z[4]*z[5];",
        "    power[0] = power[0] - z[6];"]


def test_the_step_limit_of_a_large_model_comes_from_products_as_the_dense_one_does(monkeypatch):
    """#50 item 4: past DENSE_MOST states the RK4 step check is Arnoldi on J v products (linear in the model),
    not the dense Jacobian's eigenvalues (n^2 memory, n^3 time); on a ladder both give the same step."""
    from support.networks import lc_ladder

    from pogc.running import runtime

    model = pogc.compile_source(lc_ladder(120), "ladder.pog")
    dense = pogc.running.simulation.rk4_step_limit(model, "python")
    calls = []
    real = runtime.largest_by_products
    monkeypatch.setattr(runtime, "DENSE_MOST", 50)
    monkeypatch.setattr(runtime, "largest_by_products", lambda *a: calls.append(1) or real(*a))
    again = pogc.compile_source(lc_ladder(120), "ladder.pog")  # a model keeps the limit it computed
    by_products = pogc.running.simulation.rk4_step_limit(again, "python")
    assert calls and dense is not None and by_products is not None
    assert abs(by_products - dense) <= 1e-3 * dense


def test_products_find_the_largest_eigenvalue_of_a_sparse_matrix():
    from pogc.running.runtime import largest_by_products

    rng = np.random.default_rng(4)
    n = 400
    matrix = np.diag(rng.uniform(-5, -1, n)) + np.diag(rng.uniform(-3, 3, n - 1), 1) + np.diag(
        rng.uniform(-3, 3, n - 1), -1)
    matrix[7, 7] = -40.0  # one fast mode
    wanted = float(np.abs(np.linalg.eigvals(matrix)).max())
    found = largest_by_products(lambda z: matrix @ z[:n], np.ones(n + 1), n)
    assert found is not None and abs(found - wanted) <= 1e-4 * wanted


COUPLED = ('model coupled "two stores with a full L, one kinematic state"\nparam M: positive = 0.5\n'
           'param w: positive = 3\ninput u = 1\n'
           'block x[2]: dynamic(L = [2, M; M, 1], R = [1, -w; w, 1])\nblock k: connection([1; 0.5])\n'
           'chain { u -> (1) k (2) x (3) <- 0 }\n')


def _sparse(monkeypatch, tmp_path, most: int = 1) -> None:
    """Every model past the dense bound: a simulator cache of its own (its key is the model's, not the bound)."""
    from pogc.ground import methods
    from pogc.running import runtime

    monkeypatch.setattr(methods, "DENSE_MOST", most)
    monkeypatch.setattr(runtime, "DENSE_MOST", most)
    monkeypatch.setenv("POGC_CACHE_DIR", str(tmp_path / "cache"))


def _model(source: str):
    if source.endswith(".pog"):
        return pogc.load(MODELS / source)
    return pogc.compile_source(source, "model.pog")


@pytest.mark.parametrize("source", ["rlc.pog", "engine.pog", "ladder.pog", COUPLED])
def test_the_sparse_python_simulator_runs_as_the_dense_one(monkeypatch, tmp_path, source):
    """#50 item 4: past DENSE_MOST states the Python target's matrices are scipy.sparse and its midpoint step
    solves them with SuperLU; it runs as the dense module does (a full L, a kinematic state, a modulated A,
    a batch), to rounding of what moves."""
    dense_model = _model(source)
    params = [{}, {record.name: 1.5 * float(record.default) for record in dense_model.param_records[:1]}]
    runs = {m: pogc.simulate(dense_model, "python", 0.02, 1e-4, m, every=20) for m in ("rk4", "midpoint", "adaptive")}
    batch = pogc.simulate_batch(dense_model, "python", 0.02, 1e-4, "midpoint", params=params, every=20)
    _sparse(monkeypatch, tmp_path)
    model = _model(source)
    module = pogc.running.simulation.load_simulator(model)
    assert module.SPARSE and hasattr(module.L_matrix(module.params()), "tocsc")
    for method, run in runs.items():
        sparse = pogc.simulate(model, "python", 0.02, 1e-4, method, every=20)
        moved = np.ptp(run.data[:, 1:1 + len(model.states)], axis=0).max()
        assert moved > 0, "nothing moved"
        assert np.abs(sparse.data - run.data).max() <= 1e-9 * max(moved, np.abs(run.data).max()), method
    again = pogc.simulate_batch(model, "python", 0.02, 1e-4, "midpoint", params=params, every=20)
    for k in range(len(params)):
        assert np.abs(again.run(k).data - batch.run(k).data).max() <= 1e-9 * np.abs(batch.run(k).data).max()
    assert not np.array_equal(batch.run(0).data, batch.run(1).data)


def test_a_sparse_matrix_is_of_one_point(monkeypatch, tmp_path):
    _sparse(monkeypatch, tmp_path)
    module = pogc.running.simulation.load_simulator(_model(COUPLED))
    p = module.params()
    assert module.L_matrix(p).toarray().tolist() == [[2.0, 0.5], [0.5, 1.0]]
    with pytest.raises(ValueError, match="sparse, of one point"):
        module.A_matrix(0.0, np.zeros((module.N_Z, 3)), p)


def test_past_the_dense_bound_the_implicit_steps_of_a_nonlinear_python_model_are_refused(monkeypatch, tmp_path):
    _sparse(monkeypatch, tmp_path)
    model = pogc.load(MODELS / "duffing.pog")
    for method in ("midpoint", "gradient"):
        with pytest.raises(pogc.PogError, match="dense Jacobian") as error:
            pogc.simulate(model, "python", 0.01, 1e-3, method)
        assert error.value.diagnostics[0].code == "P502"
    assert np.isfinite(pogc.simulate(model, "python", 0.01, 1e-3, "rk4").data).all()


@needs_cc
def test_past_the_dense_bound_the_c_implicit_steps_are_refused_and_the_library_says_so(monkeypatch, tmp_path):
    """The runtime refuses before the run (P502); a caller of the library that asks anyway gets -3 and the
    reason, not a stack overflow."""
    from pogc.ground import methods

    _sparse(monkeypatch, tmp_path)
    model = pogc.load(MODELS / "rlc.pog")
    with pytest.raises(pogc.PogError, match="only to 1 states") as error:
        pogc.simulate(model, "c", 0.01, 1e-3, "midpoint")
    assert error.value.diagnostics[0].code == "P502"
    from pogc.running import runtime

    monkeypatch.setattr(runtime, "DENSE_MOST", 1000)  # the runtime lets it through: the library answers
    assert methods.DENSE_MOST == 1
    with pytest.raises(pogc.PogError, match="which it does only to 1 states"):
        pogc.simulate(_model(COUPLED.replace("coupled", "coupled_c")), "c", 0.01, 1e-3, "midpoint")


@needs_cc
def test_the_c_implicit_step_of_a_thousand_states_runs_off_the_stack():
    """#50 item 4: the dense implicit steps keep their matrices on the heap; at 1 000 states they were 24 MB
    of stack, past the 8 MB a thread has, and the run died of a segmentation fault."""
    from support.networks import lc_ladder

    model = pogc.compile_source(lc_ladder(1000), "ladder.pog")
    c = pogc.simulate(model, "c", 3e-3, 1e-3, "midpoint")
    python = pogc.simulate(model, "python", 3e-3, 1e-3, "midpoint")
    moved = np.ptp(python.data[:, 1:1001], axis=0).max()
    assert moved > 0 and np.abs(c.data - python.data).max() <= 1e-9 * np.abs(python.data).max()


def test_a_long_sum_outside_c_is_accumulated_in_partial_sums_in_its_order():
    from pogc.targets import codegen

    partials: list[tuple[str, str]] = []
    terms = [f"t{k}" for k in range(450)]
    last = codegen._accumulated(terms, lambda term: "-x" if term == "t200" else term, "_c_s", partials)
    assert [name for name, _ in partials] == ["_c_s0", "_c_s1"]
    assert partials[0][1] == " + ".join(terms[:200])
    assert partials[1][1].startswith("_c_s0 - x + t201 + ") and partials[1][1].endswith(" + t399")
    assert last == "_c_s1 + " + " + ".join(terms[400:])


@pytest.mark.parametrize("stem", ["engine", "engine_full"])
def test_the_partial_sums_compute_what_the_whole_sum_did(monkeypatch, tmp_path, stem):
    """#50 item 4: Python's compiler recurses once per `+` of a sum, and a 12 500-state model's energy
    overflowed it (RecursionError while importing its module); the sums are now accumulated SUM_MOST terms
    at a time.  With SUM_MOST = 3 every book is, the runs equal bit for bit."""
    from pogc.targets import codegen

    model = pogc.load(MODELS / f"{stem}.pog")
    whole = pogc.simulate(model, "python", 0.01, 1e-4, "rk4", every=10)
    monkeypatch.setattr(codegen, "SUM_MOST", 3)
    monkeypatch.setenv("POGC_CACHE_DIR", str(tmp_path / "cache"))
    model = pogc.load(MODELS / f"{stem}.pog")
    text = pogc.generate(model, ["python"])[f"{model.name}_sim.py"]
    assert "_c_s0 = " in text
    parts = pogc.simulate(model, "python", 0.01, 1e-4, "rk4", every=10)
    assert np.ptp(whole.data[:, -5], axis=0) > 0, "no energy moved"
    assert np.array_equal(parts.data, whole.data)


@needs_cc
def test_past_the_stack_bound_a_c_run_is_on_a_thread_of_its_own_with_the_same_result(monkeypatch):
    """#50 item 4: the generated C keeps its work arrays on the stack, some 25 arrays of the states on the
    adaptive method's path: 20 MB at 100 000 states, past the 8 MB of the main thread (that run died of a
    segmentation fault).  Past STACK_MOST a run is called on a thread with a stack sized to the model."""
    import threading

    from pogc.running import runtime

    model = pogc.load(MODELS / "engine.pog")
    direct = {m: pogc.simulate(model, "c", 0.01, 1e-5, m, every=50) for m in ("rk4", "adaptive")}
    threads = []
    real = runtime.on_a_stack_for

    def watched(n_z, call):
        return real(n_z, lambda: threads.append(threading.current_thread().name) or call())

    monkeypatch.setattr(runtime, "STACK_MOST", 1)
    monkeypatch.setattr(runtime, "on_a_stack_for", watched)
    for method, run in direct.items():
        again = pogc.simulate(model, "c", 0.01, 1e-5, method, every=50)
        assert np.ptp(run.data[:, 1], axis=0) > 0 and np.array_equal(again.data, run.data), method
    assert threads == ["pogc-run", "pogc-run"]  # and never the step check's calls of the right-hand side
    assert runtime.stack_bytes(100_000) >= 8 * 25 * 100_000 + 8 * 2 ** 20
    with pytest.raises(pogc.PogError, match="is not finite at t = ") as error:
        pogc.simulate(model, "c", 1.0, 1e-2, "rk4")  # the run's own stop (status 3), through the thread
    assert error.value.diagnostics[0].code == "P510" and threads[-1] == "pogc-run"


def test_an_error_on_the_run_thread_is_raised_in_the_caller():
    from pogc.running import runtime

    def failing():
        raise ArithmeticError("from the thread")

    with pytest.raises(ArithmeticError, match="from the thread"):
        runtime.on_a_stack_for(runtime.STACK_MOST + 1, failing)
    assert runtime.on_a_stack_for(runtime.STACK_MOST + 1, lambda: 42) == 42


@needs_cc
def test_a_build_of_several_files_links_them_and_a_rejected_one_is_one_error(tmp_path):
    from pogc.ground import toolchain
    from pogc.ground.diagnostics import PogError

    (tmp_path / "a.c").write_text("int b(void);\nint a(void) { return b() + 1; }\n")
    (tmp_path / "b.c").write_text("int b(void) { return 41; }\n")
    product = tmp_path / "lib.so"
    toolchain.build_program("cc", ("-O2",), ["a.c", "b.c"], product, True, tmp_path, "the test", "")
    assert ctypes.CDLL(str(product)).a() == 42
    (tmp_path / "b.c").write_text("int b(void) { return x; }\n")
    with pytest.raises(PogError) as raised:
        toolchain.build_program("cc", ("-O2",), ["a.c", "b.c"], tmp_path / "other.so", True, tmp_path, "the test", "")
    assert raised.value.diagnostics[0].code == "P507" and "b.c" in raised.value.diagnostics[0].message
    assert not (tmp_path / "other.so").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.c", "b.c", "lib.so"]  # no object left behind


def _terms_by_character(expression: str) -> list[str]:
    """`chunks._terms` as a loop over every character: the oracle for the expression it reads its marks with."""
    pieces, depth, start, k = [], 0, 0, 0
    while k < len(expression):
        if expression[k] in "([":
            depth += 1
        elif expression[k] in ")]":
            depth -= 1
        elif depth == 0 and expression.startswith((" + ", " - "), k) and k > start:
            pieces.append(expression[start:k])
            start, k = k, k + 3
            continue
        k += 1
    pieces.append(expression[start:])
    return pieces


def _balanced(text: str) -> bool:
    depth = 0
    for character in text:
        depth += (character in "([") - (character in ")]")
        if depth < 0:
            return False
    return True


@settings(max_examples=2000, deadline=None)
@given(st.lists(st.sampled_from(["a", " + ", " - ", "(", ")", "[", "]", " ", "+", "-", "x1", "p->R"]), max_size=16)
       .map("".join).filter(_balanced))
def test_a_sum_is_cut_where_a_loop_over_its_characters_cuts_it(expression):
    assert chunks._terms(expression) == _terms_by_character(expression)
