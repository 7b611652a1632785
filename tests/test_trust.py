"""A `.pog` file is untrusted input: each finding of issue #9 as the exact input and the answer pogc gives now.

Code execution through model text is in tests/test_injection.py; the fuzzing
run that looks for new findings is tests/test_fuzz.py (and bench/fuzz.py).
"""

import os
import re
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from conftest import MODELS, ROOT
from hypothesis import given
from hypothesis import strategies as st

import pogc
from pogc.front.cli import main

BASE = """model m
param R: positive = 2 [ohm] "r"
input V: across = 1 [V] "v"
block i: dynamic(1, R, state = through) [A] "i"
chain { V -> (1) i (2) <- 0 }
"""


def codes(text: str, **overrides) -> list[str]:
    with pytest.raises(pogc.PogError) as caught:
        pogc.compile_source(text, "t.pog", overrides, search_path=(str(ROOT / "models"),))  # models/lib
    for d in caught.value.diagnostics:  # in the model, or in the library block it passed a value to
        assert d.span is not None and (d.span.file == "t.pog" or d.span.file.startswith("models/lib/")), d
    return [d.code for d in caught.value.diagnostics]


def output_value(text: str):
    model = pogc.compile_source(text, "t.pog")
    return model.outputs[0].value


# ---- ordinary inputs that used to exhaust the recursion ----------------------------------

def test_a_sum_of_500_terms_compiles_and_generates():
    model = pogc.compile_source(BASE + "output o = " + " + ".join(["R"] * 500) + "\n", "t.pog")
    assert model.outputs[0].value == 500 * model.checked.params[0].symbol
    pogc.generate(model, ["all"])


def test_a_chain_of_200_lets_each_using_the_next_compiles():
    lets = "".join(f"let a{k} = a{k + 1} + 1\n" for k in range(200)) + "let a200 = R\n"
    value = output_value(BASE + lets + "output o = a0\n")
    assert value == pogc.compile_source(BASE, "t.pog").checked.params[0].symbol + 200


def test_a_cycle_through_200_lets_is_one_error():
    lets = "".join(f"let a{k} = a{(k + 1) % 200} + 1\n" for k in range(200))
    assert codes(BASE + lets) == ["P207"]


def test_10000_unary_minus_signs_are_too_deep():
    assert codes(BASE + "let s = " + "-" * 10_000 + "R\n") == ["P604"]


def test_lets_that_nest_too_deep_once_substituted_are_refused_where_the_limit_is_passed():
    lets = "".join(f"let a{k} = sin(a{k + 1})\n" for k in range(200)) + "let a200 = R\n"
    assert set(codes(BASE + lets + "output o = a0\n")) == {"P604"}


# ---- empty models -------------------------------------------------------------------------

@pytest.mark.parametrize("text", ["", "# only a comment\n", "model m\nparam R = 1\n"],
                         ids=["empty", "comment", "declarations"])
def test_a_model_without_state_is_P307_for_every_command(text, tmp_path, capsys):
    path = tmp_path / "empty.pog"
    path.write_text(text)
    for command in (["check", str(path)], ["gen", str(path), "-o", str(tmp_path / "out")],
                    ["simulate", str(path), "--t-end", "1", "--dt", "0.1"], ["report", str(path)]):
        assert main(command) == 2, command
        err = capsys.readouterr().err
        assert "error[P307]" in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


# ---- numbers --------------------------------------------------------------------------------

def test_an_integer_literal_of_4301_digits_is_P605():
    assert codes(BASE + "let s = " + "1" * 4301 + "\n") == ["P605"]


@pytest.mark.parametrize("literal, code", [("1e400", "P606"), ("1e100000000", "P606"), ("1e-400", "P606")])
def test_literals_beyond_the_double_range_are_refused(literal, code):
    assert codes(BASE + f"let s = {literal}\n") == [code]


@pytest.mark.parametrize("expression", ["10^10^10", "10^300*10^300", "2^1025", "(1/7)^400"])
def test_exact_numbers_beyond_the_double_range_are_P607(expression):
    assert codes(BASE + f"let s = {expression}\n") == ["P607"]


def test_a_default_that_overflows_a_double_is_refused_at_check():
    assert codes(BASE.replace("= 2 [ohm]", "= 10^300*10^300 [ohm]")) == ["P607"]


@pytest.mark.parametrize("call", ["min(sqrt(-1), 1)", "max(1, log(-2))"])
def test_min_and_max_of_a_non_real_value_are_P405(call):
    assert codes(BASE + f"output o = {call} * i\n") == ["P405"]


@pytest.mark.parametrize("value", ["1e400", "1e999999999", "inf", "nan", "1/0", "9" * 200])
def test_set_refuses_values_that_are_not_finite_doubles_quickly(value, capsys):
    assert main(["check", "models/rlc.pog", "--set", f"R={value}"]) == 2
    err = capsys.readouterr().err
    assert "error[P502]" in err and "Traceback" not in err


@pytest.mark.parametrize("value", [float("inf"), float("nan"), "1e400"])
def test_the_api_refuses_non_finite_overrides(value):
    assert codes(BASE, R=value) == ["P502"]


@pytest.mark.parametrize("spec", ["V=1e400", "V=step(1e400, 0, 1)", "V=ramp(0, 1, 0, 1e999999999)", "V=nan",
                                  "V=pwl(0:1, 1:inf)"])
def test_signals_refuse_values_that_are_not_finite(spec, capsys):
    assert main(["simulate", "models/rlc.pog", "--t-end", "0.01", "--dt", "0.001", "--input", spec]) == 2
    err = capsys.readouterr().err
    assert "error[P506]" in err and "Traceback" not in err


def test_a_signal_file_with_a_byte_order_mark_reads_as_without(tmp_path, capsys):
    (tmp_path / "bom.csv").write_bytes(b"\xef\xbb\xbf" + b"0,1\n0.005,2\n")
    (tmp_path / "plain.csv").write_bytes(b"0,1\n0.005,2\n")
    from pogc.running.signals import parse_signal

    assert parse_signal("csv(bom.csv)", "--input", tmp_path) == parse_signal("csv(plain.csv)", "--input", tmp_path)


def test_csv_signals_refuse_nan_binary_and_devices(tmp_path, capsys):
    (tmp_path / "nan.csv").write_text("t,v\n0,1\n0.5,nan\n")
    (tmp_path / "big.csv").write_text("0,1e400\n")
    (tmp_path / "binary.csv").write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe\x00")
    (tmp_path / "digits.csv").write_text("t,v\n0,1\n0.5,\u0661\n", encoding="utf-8")  # float() takes U+0661
    for spec, fragment in [("csv(nan.csv)", "line 3"), ("csv(big.csv)", "line 1"), ("csv(binary.csv)", "not a text"),
                           ("csv(/dev/zero)", "not a regular file"), ("csv(digits.csv)", "line 3")]:
        os.chdir(tmp_path)
        try:
            status = main(["simulate", str(ROOT / "models/rlc.pog"), "--t-end", "0.01", "--dt", "0.001",
                           "--input", f"V={spec}"])
        finally:
            os.chdir(ROOT)
        err = capsys.readouterr().err
        assert status == 2 and "error[P506]" in err and fragment in err, err


# ---- limits ---------------------------------------------------------------------------------

@pytest.mark.parametrize("statement, code", [
    ("dim n = 10^9", "P608"), ("let s = ones(10^9)", "P608"), ("let s = [k for k in range(10^7)]", "P608"),
    ("let s = eye(100000)", "P608"), ("let s = zeros(1e5, 1e5)", "P608"), ("dim n = 100000", "P608"),
    ("let s = ones(1000, 1000) * ones(1000, 1000)", "P609"), ("block q[10000]: dynamic(1, state = across)", "P610"),
])
def test_sizes_beyond_the_limits_are_refused_before_the_work(statement, code):
    assert code in codes(BASE + statement + "\n")


def test_a_limit_can_be_raised_from_the_command_line(tmp_path, capsys):
    path = tmp_path / "wide.pog"
    path.write_text(BASE + "dim n = 15000\nlet s = ones(n)\n")
    assert main(["check", str(path)]) == 2
    assert "error[P608]" in capsys.readouterr().err
    assert main(["check", str(path), "--limit", "dimension=20000"]) == 0
    assert main(["check", str(path), "--limit", "dimensions=20000"]) == 2
    assert "unknown limit `dimensions`" in capsys.readouterr().err


def test_a_simulation_beyond_the_step_limit_is_refused_with_its_size(capsys):
    assert main(["simulate", "models/rlc.pog", "--t-end", "1e12", "--dt", "1", "--every", "1"]) == 2
    err = capsys.readouterr().err
    assert "error[P611]" in err and "1_000_000_000_000 steps" in err and "GB" in err
    # by default a run writes at most 10 000 rows, so its output is small whatever its length
    assert main(["simulate", "models/rlc.pog", "--t-end", "1e12", "--dt", "1"]) == 2
    err = capsys.readouterr().err
    assert "error[P611]" in err and "GB" not in err and "MB" in err


def test_a_model_file_above_the_size_limit_is_P601(tmp_path, capsys):
    path = tmp_path / "huge.pog"
    path.write_text('model m "' + "x" * 5_000_000 + '"\n' + BASE[8:])
    assert main(["check", str(path), "--error-format", "short"]) == 2
    assert "error[P601]" in capsys.readouterr().err


def test_syntax_errors_are_listed_up_to_the_cap_then_counted():
    with pytest.raises(pogc.PogError) as caught:
        pogc.compile_source("model m\n" + "param = = =\n" * 20_000, "t.pog")
    assert len(caught.value.diagnostics) == 50 and caught.value.omitted == 20_000 - 50
    assert caught.value.diagnostics[-1].span.line == 51
    assert "and 19_950 more errors not shown" in caught.value.render()


# ---- simulation guards ------------------------------------------------------------------------

def test_an_energy_coefficient_driven_to_zero_stops_the_run_naming_it(capsys, tmp_path):
    # a `positive` C is refused a signal that reaches 0 before the run (#47 item 10): here C is only `real`
    model = tmp_path / "rlc.pog"
    model.write_text((ROOT / "models" / "rlc.pog").read_text().replace("param C: positive =", "param C: real ="))
    for target in ("python", "c"):
        if target == "c" and shutil.which("cc") is None:
            continue
        status = main(["simulate", str(model), "--target", target, "--t-end", "0.02", "--dt", "1e-4",
                       "--input", "C=ramp(0, 0.01, 1e-3, 0)"])
        err = capsys.readouterr().err
        assert status == 2 and "error[P510]" in err, err
        assert "energy coefficient of `v`" in err and "t = 0.01" in err, err


def test_a_step_above_the_rk4_stability_limit_is_a_warning_and_the_blow_up_an_error(capsys):
    model = pogc.load(ROOT / "models/msd.pog")
    limit = pogc.analyse(model).modal.rk4_step
    dt = 4 * limit
    status = main(["simulate", "models/msd.pog", "--t-end", f"{4000 * dt!r}", "--dt", f"{dt!r}"])
    err = capsys.readouterr().err
    assert "warning: --dt" in err and "above the RK4 stability limit" in err
    assert status == 2 and "error[P510]" in err and "not finite" in err


def test_the_generated_adaptive_simulator_takes_as_many_steps_as_one_interval_needs():
    model = pogc.load(ROOT / "models/rlc.pog")
    from pogc.running.simulation import load_simulator

    simulator = load_simulator(model)
    result = simulator.simulate(1.0, 1.0, "adaptive")
    assert result["z"].shape == (2, 2) and np.isfinite(result["z"]).all()
    assert abs(result["z"][-1] - result["z"][0]).max() > 1e-3  # it moved


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_the_engine_with_16_cylinders_builds_as_strict_c99():
    model = pogc.load(ROOT / "models/engine.pog", n=16)
    assert not any("M_PI" in text for text in pogc.generate(model, ["c"]).values())
    trajectory = pogc.simulate(model, "c", 1e-4, 1e-5, "midpoint")
    assert np.isfinite(trajectory.data).all()


# ---- the simulator cache ----------------------------------------------------------------------

def test_an_altered_python_simulator_in_the_cache_is_never_run(tmp_path, monkeypatch):
    """The Python simulator is kept in the private cache (found by the model's key, #25); a file there whose
    bytes are not the ones recorded is rendered again, never executed."""
    monkeypatch.setenv("POGC_CACHE_DIR", str(tmp_path / "cache"))
    reference = pogc.simulate(pogc.load(ROOT / "models/rlc.pog"), "python", 0.01, 0.001).data
    (cached,) = (tmp_path / "cache").glob("*/rlc_sim.py")
    marker = tmp_path / "ran"
    cached.write_text(f"open({str(marker)!r}, 'w').write('hijacked')\n" + cached.read_text(encoding="utf-8"),
                      encoding="utf-8")
    again = pogc.simulate(pogc.load(ROOT / "models/rlc.pog"), "python", 0.01, 0.001).data
    assert not marker.exists() and np.array_equal(again, reference)
    assert "hijacked" not in cached.read_text(encoding="utf-8")


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_an_altered_cache_entry_is_rebuilt_not_run(tmp_path, monkeypatch):
    monkeypatch.setenv("POGC_CACHE_DIR", str(tmp_path / "cache"))
    model = pogc.load(ROOT / "models/rlc.pog")
    from pogc.running.simulation import build_c

    executable = build_c(model)
    reference = pogc.simulate(model, "c", 0.01, 0.001).data
    executable.write_bytes(b"#!/bin/sh\necho hijacked > " + str(tmp_path / "ran").encode() + b"\n")
    (executable.parent / "rlc.c").write_text("/* altered */\n")
    # a model compiled again (the kept one holds its loaded library): found by its key, the entry checked
    again_model = pogc.load(ROOT / "models/rlc.pog")
    again = pogc.simulate(again_model, "c", 0.01, 0.001).data
    assert not (tmp_path / "ran").exists() and np.array_equal(again, reference)
    assert "altered" not in (executable.parent / "rlc.c").read_text()
    assert build_c(again_model) == executable and b"hijacked" not in executable.read_bytes()


def _build_in_a_process(cache: str) -> str:
    os.environ["POGC_CACHE_DIR"] = cache
    from pogc.running.simulation import build_library

    return str(build_library(pogc.load(ROOT / "models/rlc.pog")))


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_runs_building_one_cache_entry_at_once_each_get_a_whole_verified_library(tmp_path, monkeypatch):
    """A sweep's workers or parallel test processes may build the same model at the same moment: each writes
    under a name of its own and puts a whole file in place, so none runs a half-written library."""
    import multiprocessing

    cache = str(tmp_path / "cache")
    with multiprocessing.get_context("spawn").Pool(4) as pool:
        paths = pool.map(_build_in_a_process, [cache] * 4)
    assert len(set(paths)) == 1
    entry = Path(paths[0]).parent
    assert not [p.name for p in entry.iterdir() if p.name.endswith(".tmp")]  # no scratch file left behind
    monkeypatch.setenv("POGC_CACHE_DIR", cache)
    from pogc.ground.cache import verified

    assert verified(Path(paths[0]), Path(paths[0] + ".sha256"))
    model = pogc.load(ROOT / "models/rlc.pog")
    run = pogc.simulate(model, "c", 0.01, 0.001)
    assert np.ptp(run.data[:, 1]) > 0 and np.allclose(run.data, pogc.simulate(model, "python", 0.01, 0.001).data,
                                                      rtol=0, atol=1e-9 * np.ptp(run.data))


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX permissions")
def test_a_cache_others_can_write_or_none_can_be_made_is_P505(tmp_path, monkeypatch, capsys):
    shared = tmp_path / "shared"
    shared.mkdir()
    shared.chmod(0o777)
    monkeypatch.setenv("POGC_CACHE_DIR", str(shared))
    command = ["simulate", "models/rlc.pog", "--target", "c", "--t-end", "0.01", "--dt", "0.001"]
    assert main(command) == 2
    err = capsys.readouterr().err
    assert "error[P505]" in err and "other users can write" in err
    (tmp_path / "a-file").write_text("")
    monkeypatch.setenv("POGC_CACHE_DIR", str(tmp_path / "a-file" / "pogc"))  # cannot be made, even by root
    assert main(command) == 2
    err = capsys.readouterr().err
    assert "error[P505]" in err and "Traceback" not in err


# ---- files ------------------------------------------------------------------------------------

@pytest.mark.parametrize("name, content", [
    ("out.csv", "t,x\n# this file was generated by pogc once, then edited by hand\n"),
    ("report.md", "my notes\n<!-- generated by pogc: pogc report x.pog -->\n"),
    ("report.txt", "see: # generated by pogc: pogc report a.pog\n"),
])
def test_a_file_that_only_mentions_pogc_is_not_overwritten(name, content, tmp_path, capsys):
    path = tmp_path / name
    path.write_text(content)
    if name.endswith(".csv"):
        command = ["simulate", "models/rlc.pog", "--t-end", "0.01", "--dt", "0.001", "--csv", str(path)]
    else:
        command = ["report", "models/rlc.pog", "-o", str(path)]
    assert main(command) == 2
    assert "error[P504]" in capsys.readouterr().err and path.read_text() == content


def test_a_markdown_report_banner_cannot_be_closed_by_the_file_name(tmp_path):
    from pogc.report.view import render_report

    model = pogc.compile_source(BASE.replace('"r"', '"<img src=x onerror=alert(1)> ![x](javascript:y)"'),
                                "a --> <script>x</script>.pog")
    text = render_report(pogc.analyse(model), "md", "pogc report 'a --> <script>x</script>.pog'")
    banner, rest = text.split("\n", 1)
    assert banner.startswith("<!-- ") and banner.endswith(" -->") and banner.count("-->") == 1
    outside_code = re.sub(r"`[^`]*`", "", rest)  # a code span shows its text as it is: no markup in it
    assert "<script>" not in outside_code and "<img" not in outside_code and "](javascript" not in outside_code


# ---- findings of the long fuzzing run (bench/fuzz.py), by seed ---------------------------------

def test_fuzz_2275_params_declared_after_blocks_past_the_state_limit_are_still_checked():
    text = ("model vector\ndim n = 10000\nblock Q_i[n]: dynamic(L)\nparam L: positive = 1\ninput Q = 1\n"
            "block P_i: dynamic(C)\nparam C: positive = 1\nchain { Q -> (1) P_i (2) Q_i (3) <- 0 }    # error: P301\n")
    assert codes(text) == ["P610"]


def test_fuzz_3581_a_model_with_only_a_kinematic_state_stores_no_energy():
    assert codes('\n\nblock x : kinematic ( 100 \' ) [] "doc" \n') == ["P307"]


def test_fuzz_8567_an_exponent_beyond_the_bit_limit_is_refused_even_on_a_symbol():
    text = (ROOT / "models/engine.pog").read_text().replace("l_1^2 * sin(a)^2", "l_1^10^9 * sin(a)^2")
    assert codes(text) == ["P607"]


# ---- exponents that grow only once numbers are put in ------------------------------------------
# An exponent that is a parameter, a state or a quotient passes the evaluator's bit limit (it is not a
# number there), and sympy then computed `3^(10^9)` exactly wherever the defaults went in: the energy
# check, the operating point, the report's samples, the generated literals.  The fuzzer's mutation of
# orifice_eq6.pog (`P^(1e308 / gamma)`) hung `pogc report`.  Numbers now go in as Floats.

HOSTILE = ("model hostile\nparam C: positive = 3\nparam g: positive = 1.4\nparam k: positive = 1000000000\n"
           "input V = {default}\nblock v: dynamic({L}, init = {init}, source = {source})\n"
           "block r: static(law = {law})\nchain {{ V -> (1) r (2) v (3) <- 0 }}\noutput y = {output}\n")


def _hostile(default="1", L="C", init="0", source="0", law="delta", output="v") -> str:
    return HOSTILE.format(default=default, L=L, init=init, source=source, law=law, output=output)


@pytest.mark.parametrize("text, code", [
    (_hostile(L="C^k"), "P403"),
    (_hostile(L="C^(10^9/g)"), "P403"),
    (_hostile(init="C^k"), "P405"),
    (_hostile(default="C^k"), "P405"),
    (_hostile(default="1000000000", init="3^V"), "P405"),
    ("model m\ninput V = 1\nblock i: dynamic(1, init = 1000000000)\nblock r: static(R = 1)\n"
     "block v: dynamic(1, init = 3^i)\nblock r2: static(R = 1)\nchain { V -> (1) i (2) r (3) v (4) r2 (5) <- 0 }\n",
     "P405"),
], ids=["L-power", "L-quotient", "init", "input-default", "init-reads-input", "init-reads-state"])
def test_a_start_or_energy_that_is_no_finite_number_at_the_defaults_is_refused_at_check(text, code):
    assert codes(text) == [code]


@pytest.mark.parametrize("text", [
    _hostile(law="delta*C^k"),
    _hostile(law="delta*(1 + delta^2)^(10^9/g)"),
    _hostile(output="v*C^k"),
    _hostile(source="C^k"),
    (ROOT / "models/orifice_eq6.pog").read_text().replace("P^(1 / gamma)", "P^(1e308 / gamma)"),
], ids=["law", "law-quotient", "output", "source", "fuzz-orifice"])
def test_a_huge_power_inside_the_model_is_answered_by_every_command(text, tmp_path, capsys):
    path = tmp_path / "hostile.pog"
    path.write_text(text)
    assert main(["check", str(path)]) == 0
    for command in (["gen", str(path), "--target", "all", "-o", str(tmp_path / "out")],
                    ["report", str(path), "-o", str(tmp_path / "report.md")],
                    ["simulate", str(path), "--t-end", "0.001", "--dt", "0.0001"],
                    ["linearize", str(path)]):
        status = main(command)
        err = capsys.readouterr().err
        assert status in (0, 2) and "Traceback" not in err, (command, err)
        assert status == 0 or "error[P5" in err, (command, err)  # a run that overflows: P507/P510, said so


def test_numbers_go_into_an_expression_as_floats_of_bounded_cost():
    from pogc.semantics.expressions import as_numbers, substitute

    x, y = sp.symbols("x y")
    assert substitute(2 * x + y ** 2, {x: 5, y: sp.Rational(1, 2)}) == sp.Rational(41, 4)  # exact where small
    huge = substitute(3 ** x, {x: 10 ** 9})
    assert isinstance(huge, sp.Float) and huge > sp.Float(10) ** 400_000_000  # a Float power: no big integer
    assert float((x ** (y / 7)).xreplace(as_numbers({x: sp.Rational(97, 100), y: 5 * 10 ** 9}))) == 0.0


# ---- strings: the unrolled patterns of the grammar (no memory per character) ------------------

_PLAIN_STRINGS = (r'"""(.|\n)*?"""', r'"(\\.|[^"\\\n])*"')  # the obvious forms, which cost ~150 bytes per character


@given(st.text(alphabet='"\\a\n', max_size=14))
def test_the_grammar_string_patterns_match_exactly_what_the_plain_ones_match(text):
    from pogc.source.syntax import _parser

    parser, _ = _parser()
    (terminal,) = [t for t in parser.terminals if t.name == "STRING"]
    unrolled = re.compile(terminal.pattern.value)
    plain = re.compile("|".join(f"(?:{p})" for p in _PLAIN_STRINGS))
    expected, found = plain.match(text), unrolled.match(text)
    assert (expected.end() if expected else None) == (found.end() if found else None)


def test_a_doc_string_near_the_size_limit_compiles():
    text = 'model m "' + "x" * 3_000_000 + '"\n' + BASE[8:]
    assert pogc.compile_source(text, "t.pog").doc == "x" * 3_000_000


def test_fuzz_33172_an_energy_coefficient_that_is_zero_at_t_0_is_refused():
    text = (ROOT / "models/dc_motor.pog").read_text().replace("dynamic(L_a, R_a", "dynamic(t, R_a")
    assert codes(text) == ["P408"]  # it moves with time (once zero at t = 0: P403)


@pytest.mark.parametrize("path, old, new", [
    # seed 46627: L is a kinematic state
    ("models/engine.pog", "fluid.pipe(L = L_2, R = R_m", "fluid.pipe(L = theta, R = R_m"),
    ("models/dc_motor.pog", "dynamic(J, b", "dynamic(i, b"),  # seed 87303: L is another block's state
    ("models/rlc.pog", "dynamic(C, state", "dynamic(i, state"),  # seed 87392
], ids=["46627", "87303", "87392"])
def test_fuzz_an_energy_coefficient_that_is_a_state_is_refused(path, old, new):
    assert codes((ROOT / path).read_text().replace(old, new)) == ["P408"]  # once P403, at the initial state


def test_fuzz_66058_an_input_default_that_uses_the_input_itself_is_refused():
    text = (ROOT / "models/rlc.pog").read_text().replace("across = 1 [V]", "across = 1    *    [V]")
    assert codes(text) == ["P204"]


# ---- #30: no override value reaches code execution ------------------------------------------------

PAYLOADS = ["__import__('os').system('touch MARKER') or 3", "exec('open(\"MARKER\", \"w\")') or 3",
            "Symbol('N') + 2", "lambda: 3", "3 if True else 4"]


@pytest.mark.parametrize("payload", PAYLOADS)
def test_an_api_override_is_a_number_or_refused_and_never_runs(payload, tmp_path, monkeypatch):
    """`pogc.load(..., N="__import__('os')...")` ran the string (compose.count sympified it): now every
    override is read as a number by `values.override_number` or refused with P502; an audit hook sees no
    `exec`, `compile` or `os.system` while the model is loaded."""
    monkeypatch.chdir(tmp_path)
    events: list[str] = []
    watching = [True]

    def hook(event, args):
        if watching[0] and event in ("exec", "compile", "os.system", "subprocess.Popen", "open") and \
                (event != "open" or "MARKER" in str(args[0])):
            events.append(event)

    sys.addaudithook(hook)  # audit hooks cannot be removed: this one stops watching when the test ends
    try:
        with pytest.raises(pogc.PogError) as error:
            pogc.load(ROOT / "models/ladder.pog", N=payload)
    finally:
        watching[0] = False
    assert events == [] and not (tmp_path / "MARKER").exists()
    assert [d.code for d in error.value.diagnostics] == ["P502"], error.value.diagnostics


def test_a_numeric_text_override_still_counts_repetitions():
    assert len(pogc.load(ROOT / "models/ladder.pog", N="3").states) == len(
        pogc.load(ROOT / "models/ladder.pog", N=3).states)


@pytest.mark.parametrize("command", [["check"], ["derive"], ["gen", "--target", "all"], ["report"],
                                     ["simulate", "--target", "python", "--t-end", "0.01", "--dt", "1e-5"],
                                     ["linearize"], ["equilibrium"]])
def test_defaults_that_are_exact_constants_pass_every_command(command, tmp_path, capsys):
    """`2*pi*50`, `sqrt(2)`, `2^(1/3)` as defaults ended every command in `TypeError: cannot create mpf`
    (as_numbers made a Float of an expression, #24, #30)."""
    verb, *options = command
    out = ["-o", str(tmp_path / ("gen" if verb == "gen" else "report.md"))] if verb in ("gen", "report") else []
    status = main([verb, str(ROOT / "tests/models/exact_constants.pog"), *options, *out])
    captured = capsys.readouterr()
    assert status == 0, captured.err
    if verb == "gen":
        simulator = (tmp_path / "gen" / "exact_constants_sim.py").read_text(encoding="utf-8")
        assert '"R": 314.1592653589793' in simulator and '"C": 1.2599210498948732' in simulator


# ---- #24: a model reads only its own files ---------------------------------------------------------

MARKER = "MARKER-6f1d2c-NOT-TO-BE-SHOWN"
RLC = (ROOT / "models/rlc.pog").read_text(encoding="utf-8")
LIBRARY_FILE = (f"# {MARKER}\nsubsystem wire(R: positive = 1) \"a resistor\"\n    port (a) \"in\"\n"
                f"    port (b) \"out\"\n    block r: static(R)\n    chain {{ (a) r (b) }}\nend\n")


def _importing(tmp_path: Path, target: str) -> Path:
    (tmp_path / "outside").mkdir(exist_ok=True)
    (tmp_path / "outside" / "secret.pog").write_text(LIBRARY_FILE, encoding="utf-8")
    model = tmp_path / "project" / "model.pog"
    model.parent.mkdir(exist_ok=True)
    model.write_text(f'import "{target}" as x\n' + RLC, encoding="utf-8")
    return model


def _check(model: Path, capsys, *options: str) -> tuple[int, str]:
    status = main(["check", str(model), *options])
    captured = capsys.readouterr()
    return status, captured.out + captured.err


@pytest.mark.parametrize("target", ["../outside/secret.pog", "/etc/passwd", "/proc/self/environ", "~/.bashrc",
                                    "../../../../../../../../etc/passwd"])
def test_an_import_that_leaves_the_root_is_refused_unread(target, tmp_path, capsys):
    status, output = _check(_importing(tmp_path, target), capsys)
    assert status == 2 and "error[P211]" in output, output
    assert MARKER not in output and "root:x:" not in output and "PATH=" not in output


def test_a_link_that_points_outside_the_root_is_refused(tmp_path, capsys):
    model = _importing(tmp_path, "inside.pog")
    (model.parent / "inside.pog").symlink_to(tmp_path / "outside" / "secret.pog")
    status, output = _check(model, capsys)
    assert status == 2 and "error[P211]" in output and "leads outside" in output and MARKER not in output


@pytest.mark.parametrize("kind", ["fifo", "directory", "not-pog", "device"])
def test_an_import_of_something_that_is_not_a_model_file_is_refused(kind, tmp_path, capsys):
    name = {"fifo": "pipe.pog", "directory": "folder.pog", "not-pog": "notes.txt", "device": "null.pog"}[kind]
    model = _importing(tmp_path, name)
    target = model.parent / name
    if kind == "fifo":
        os.mkfifo(target)  # opening it would wait for a writer forever
    elif kind == "directory":
        target.mkdir()
    elif kind == "device":
        target.symlink_to("/dev/null")
    else:
        target.write_text(LIBRARY_FILE, encoding="utf-8")
    status, output = _check(model, capsys, "--root", "/") if kind == "device" else _check(model, capsys)
    assert status == 2 and "error[P211]" in output, output
    assert MARKER not in output


def test_root_widens_where_imports_may_lead(tmp_path, capsys):
    model = _importing(tmp_path, "../outside/secret.pog")
    status, output = _check(model, capsys, "--root", str(tmp_path))
    assert status == 0, output
    assert main(["check", str(model), "--path", str(tmp_path / "outside")]) == 2  # --path is not a root for ../
    capsys.readouterr()


def test_an_import_path_of_300_characters_is_a_positioned_error(tmp_path, capsys):
    status, output = _check(_importing(tmp_path, "a" * 300 + ".pog"), capsys)
    assert status == 2 and ("error[P501]" in output or "error[P211]" in output) and "Traceback" not in output


def test_an_import_larger_than_the_size_limit_is_refused_before_it_is_read_whole(tmp_path, capsys):
    model = _importing(tmp_path, "big.pog")
    with open(model.parent / "big.pog", "wb") as stream:  # sparse: 6 GB on the file system, no disk used
        stream.truncate(6 * 10 ** 9)
    status, output = _check(model, capsys)
    assert status == 2 and "error[P601]" in output and "Traceback" not in output


def _doubling(depth: int) -> str:
    """Subsystems s0 ... s{depth}, each placing two instances of the one below: 2^depth resistors."""
    lines = ['model deep "subsystems that each place two of the one below"', 'input V: through = 1 [A] "source"',
             'subsystem s0(R: positive = 1) "a resistor"', '    port (a) "in"', '    port (b) "out"',
             '    block r: static(R)', '    chain { (a) r (b) }', 'end']
    for k in range(1, depth + 1):
        lines += [f'subsystem s{k}() "two of s{k - 1}"', '    port (a) "in"', '    port (b) "out"',
                  f'    block x: s{k - 1}()', f'    block y: s{k - 1}()', '    chain { (a) x (m) y (b) }', 'end']
    lines += [f'block top: s{depth}()', 'block c: dynamic(1, state = across) [V] "a store"',
              'chain { V -> (1) top (2) c (3) <- 0 }']
    return "\n".join(lines) + "\n"


def test_a_composition_that_doubles_at_each_of_40_levels_is_refused_before_it_expands():
    """2^40 resistors: the statement count is found from the subsystem graph first (#24), so the refusal costs
    what reading 40 subsystems costs, not what expanding a trillion would."""
    with pytest.raises(pogc.PogError) as raised:
        pogc.compile_source(_doubling(40), "deep.pog")
    (diagnostic,) = raised.value.diagnostics
    assert diagnostic.code == "P602" and "4_398_046_511_106 statements" in diagnostic.message
    assert diagnostic.span.line == _doubling(40).count("\n") - 2  # at the outermost instance, `top`


def test_a_small_doubling_composition_still_compiles():
    assert len(pogc.compile_source(_doubling(3), "deep.pog").states) == 1


def test_a_repetition_counts_in_the_bound_too():
    text = _doubling(4).replace("chain { V -> (1) top (2) c (3) <- 0 }", "chain { V -> (1) top * 2000 (2) c (3) <- 0 }")
    with pytest.raises(pogc.PogError) as raised:
        pogc.compile_source(text, "deep.pog", limits=pogc.ground.limits.DEFAULT_LIMITS.raised({"dimension": 10_000}))
    assert [d.code for d in raised.value.diagnostics] == ["P602"]


def _series_of_statics(count: int) -> str:
    lines = ["model c", "input V: through = 1"]
    for k in range(count):
        lines += [f"param R{k}: positive = {k + 1}", f"block r{k}: static(R{k})"]
    lines += ["block c: dynamic(1, state = across)",
              "chain { V -> (1) " + " ".join(f"r{k} ({k + 2})" for k in range(count)) + f" c ({count + 2}) <- 0 }}"]
    return "\n".join(lines) + "\n"


def test_a_static_network_is_eliminated_fraction_free_and_bounded_by_a_limit(monkeypatch):
    """#30 item 2: ten static blocks in one chain took 17 s (LU over the field of rational functions, a gcd at each
    step), twelve did not end in ten minutes, 1024 were a RecursionError; the 11 of tests/models/bridge.pog
    took 13 s.  Fraction-free elimination (one division per entry at the end) gives the same canonical
    entries (the bridge in 3 s), and a network above `static-network` (12) is P614 at its first block, before
    any elimination: the exact result itself grows quickly (16 in series still take minutes)."""
    from sympy.polys.matrices import DomainMatrix

    from pogc.derivation import derive

    model = pogc.compile_source(_series_of_statics(8), "c.pog")
    (entry,) = model.A  # the eight statics alternate as a ladder: a rational function of all of them
    assert len(entry.free_symbols) == 8 and entry.xreplace({s: 1 for s in entry.free_symbols}) < 0

    def over_the_field(system, rhs):  # the elimination as it was: LU over the field of rational functions
        matrix, right = DomainMatrix.from_Matrix(system).unify(DomainMatrix.from_Matrix(rhs))
        return matrix.to_field().lu_solve(right.to_field()).to_Matrix()

    monkeypatch.setattr(derive, "_solve_exactly", over_the_field)
    assert pogc.compile_source(_series_of_statics(8), "c.pog").A == model.A  # the same canonical entries
    monkeypatch.undo()
    with pytest.raises(pogc.PogError) as raised:
        pogc.compile_source(_series_of_statics(14), "c.pog")
    (diagnostic,) = raised.value.diagnostics
    assert diagnostic.code == "P614" and diagnostic.span.line == 4  # `block r0`
    with pytest.raises(pogc.PogError) as raised:
        pogc.compile_source(_doubling(10), "deep.pog")
    assert [d.code for d in raised.value.diagnostics] == ["P614"]


@pytest.mark.parametrize("word", ["NULL", "HUGE_VAL", "FP_NAN", "EOF", "M_PI", "stdout", "DBL_MAX", "isnan"])
def test_a_c_macro_cannot_name_a_parameter(word):
    # before #47 these passed check and then failed in the C compiler (P507, "a bug in pogc")
    source = (MODELS / "rlc.pog").read_text().replace("param R:", f"param {word}:").replace("(R)", f"({word})")
    source = re.sub(r"\bR\b", word, source)
    with pytest.raises(pogc.PogError, match="P203") as raised:
        pogc.compile_source(source, "rlc.pog")
    assert "the generated C code" in str(raised.value.diagnostics[0].message) + "".join(
        raised.value.diagnostics[0].hints) + str(raised.value.diagnostics[0].label)
