"""#50 item 4, models of 10^4 states and more: the C target's long functions cut into parts
(pogc.targets.chunks), so that gcc's time grows linearly with a model, the parts computing what the whole
function did, bit for bit; and the RK4 step check by products past DENSE_MOST states."""

from __future__ import annotations

import re

import numpy as np
import pytest
from conftest import MODELS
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
    text = chunks.split_long_functions(FUNCTION, most=2)
    assert text.count("POGC_PART m_rhs_part") == 3 and text.count("#define POGC_PART") == 2  # GCC's, others'
    assert "__attribute__((noinline))" in text
    assert "_w[0] = cos(t);" in text and "_w[1] = _w[0]*p->_c0 + z[0];" in text  # a member is not a temporary
    assert "dz[0] = _w[1] + _w[0];" in text and "dz[2] = LADDER_N_Z*_c10;" in text
    calls = re.findall(r"^    (m_rhs_part\d)\(t, z, u, p, dz, _w\);$", text, flags=re.M)
    assert calls == ["m_rhs_part0", "m_rhs_part1", "m_rhs_part2"]
    assert chunks.split_long_functions(FUNCTION, most=10) == FUNCTION  # short enough: untouched


def test_a_function_with_a_block_is_never_cut():
    looped = FUNCTION.replace("    dz[1] = z[1]*_c1;", "    for (int i = 0; i < 2; ++i) {\n        dz[i] = 0;\n    }")
    assert chunks.split_long_functions(looped, most=1) == looped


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
    # a cache of its own: the simulator cache finds a model it has built by its key, which MOST is not part of
    monkeypatch.setenv("POGC_CACHE_DIR", str(tmp_path / "cache"))
    model = pogc.load(MODELS / f"{stem}.pog")  # a model keeps the simulator it was built with
    assert "_part0(" in pogc.generate(model, ["c"])[f"{model.name}.c"]
    for m, run in whole.items():
        parts = pogc.simulate(model, "c", 0.01, 1e-5, m, every=50)
        assert np.ptp(run.data[:, 1:1 + len(model.states)], axis=0).max() > 0, "nothing moved"
        assert np.array_equal(parts.data, run.data), m
    built = list((tmp_path / "cache").rglob("*.c"))
    assert built and all("_part0(" in path.read_text() for path in built if path.name == f"{model.name}.c")


def test_a_long_sum_is_accumulated_in_its_order():
    function = ("void m_power(const double *z, double *power)\n{\n"
                "    power[0] = z[0] + (z[1] - z[2]) - -z[3] + z[4]*z[5] - z[6];\n    (void)z;\n}")
    text = chunks.split_long_functions(function, most=2)
    assert re.findall(r"^    power\[0\] = .*;$", text, flags=re.M) == [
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
