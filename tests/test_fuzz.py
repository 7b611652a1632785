"""Fuzzing: whatever a `.pog` file holds, pogc answers with a positioned error or a correct result.

The suite runs a bounded number of cases (grammar-derived and mutated, see
tests/support/fuzzing.py); `python bench/fuzz.py` is the long run, with a time
and a memory bound per case (a wall-clock budget is the bench's to keep, not
the suite's: a busy machine failed three cases at 10 s), and its findings are
the regression cases of tests/test_trust.py.
"""

import json
import random
from pathlib import Path

import pytest
from conftest import ROOT
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from support.fuzzing import (
    any_case,
    grammar_case,
    mutated_case,
    option_case,
    override_case,
    run_case,
    run_option_case,
    run_override_case,
)

# The suite's cases are the same on every run (derandomize): a new finding is for `bench/fuzz.py` to make,
# not for a CI run to stumble on, and hypothesis's shrinking of a slow case could outlast the suite's budget.
CASES = {"deadline": None, "derandomize": True,
         "suppress_health_check": [HealthCheck.too_slow, HealthCheck.large_base_example]}


def _assert_clean(text: str) -> None:
    outcome = run_case(text)
    assert outcome.verdict != "crash", f"{outcome.detail}\n--- input ---\n{text!r}"


@settings(max_examples=150, **CASES)
@given(st.randoms(use_true_random=False))
def test_grammar_derived_models_are_answered_cleanly(rng):
    _assert_clean(grammar_case(rng))


@settings(max_examples=250, **CASES)
@given(st.randoms(use_true_random=False))
def test_mutated_models_are_answered_cleanly(rng):
    _assert_clean(mutated_case(rng))


@settings(max_examples=60, **CASES)
@given(rng=st.randoms(use_true_random=False))
def test_hostile_command_lines_get_pogcs_own_answer(tmp_path_factory, rng):
    argv = option_case(rng)
    outcome = run_option_case(argv, str(tmp_path_factory.mktemp("outputs")))
    assert outcome.verdict != "crash", f"{outcome.detail}\n--- command line ---\npogc {argv!r}"


@settings(max_examples=150, **CASES)
@given(st.randoms(use_true_random=False))
def test_hostile_api_overrides_are_a_result_or_a_pog_error(rng):
    model, overrides = override_case(rng)
    outcome = run_override_case(model, overrides)
    assert outcome.verdict != "crash", f"{outcome.detail}\n--- pogc.load({model!r}, **{overrides!r})"


def test_the_option_fuzzer_reaches_commands_that_run(tmp_path):
    # every command is drawn, and some command lines get past their checks to a result
    cases = [option_case(random.Random(seed)) for seed in range(400)]
    assert {argv[0] for argv in cases} == {"check", "derive", "gen", "simulate", "report", "sweep", "fit",
                                           "equilibrium", "linearize", "scheme", "fmt", "import", "transfer", "reduce",
                                           "invert"}
    verdicts = [run_option_case(argv, str(tmp_path)).verdict for argv in cases[:40]]
    assert verdicts.count("ok") >= 3 and verdicts.count("error") >= 10


@pytest.mark.parametrize("seed", range(3))
def test_a_case_is_reproduced_from_its_seed(seed):
    assert any_case(seed * 7 + 8) == any_case(seed * 7 + 8)  # a command line, and overrides
    assert mutated_case(random.Random(seed)) == mutated_case(random.Random(seed))
    assert grammar_case(random.Random(seed)) == grammar_case(random.Random(seed))


def test_the_fuzzer_reaches_models_that_compile():
    # a fuzzer whose cases all fail to parse would test the parser only
    verdicts = [run_case(mutated_case(random.Random(seed)), generate=False).verdict for seed in range(200)]
    assert verdicts.count("ok") >= 10 and verdicts.count("error") >= 50


FINDINGS = sorted((Path(__file__).parent / "fuzz_findings").glob("*.pog"))


@pytest.mark.parametrize("path", FINDINGS, ids=[p.stem for p in FINDINGS])
def test_every_input_the_long_run_found_is_now_answered_cleanly(path):
    # each crashed pogc once (`python bench/fuzz.py`, docs/trust.md); tests/test_trust.py names the fixes
    _assert_clean(path.read_text(encoding="utf-8"))


COMMAND_LINES = json.loads((Path(__file__).parent / "fuzz_findings" / "command_lines.json").read_text())


@pytest.mark.parametrize("found", COMMAND_LINES, ids=[str(found["seed"]) for found in COMMAND_LINES])
def test_every_command_line_the_long_run_found_is_now_answered_cleanly(found, tmp_path):
    # each was a traceback once (`was`: where and what); a NUL in a path, a name too long, 1e308 / 1e-320 steps
    outcome = run_option_case([arg.replace("models/", str(ROOT / "models") + "/", 1) if arg.startswith("models/")
                               else arg for arg in found["argv"]], str(tmp_path))
    # an invalid command line is a clean error; a valid one that crashed (`answer`: ok) now simply works
    assert outcome.verdict == found.get("answer", "error"), f"{found['was']}: {outcome.detail}"


def test_mutated_netlists_and_schemes_import_or_fail_at_a_position():
    """`pogc import` under the fuzzer: 300 mutated corpus netlists and schemes, no traceback, no unpositioned
    error, and some of them still import (bench/fuzz.py runs many more)."""
    from support.fuzzing import netlist_case, run_netlist_case

    outcomes = [run_netlist_case(*netlist_case(random.Random(seed))) for seed in range(300)]
    crashes = [o.detail for o in outcomes if o.verdict == "crash"]
    assert crashes == []
    verdicts = [o.verdict for o in outcomes]
    assert verdicts.count("ok") >= 20 and verdicts.count("error") >= 20


@pytest.mark.parametrize("kind", ["frames", "units", "cards"])
def test_the_fourth_rounds_surfaces_answer_cleanly_under_the_fuzzer(kind):
    """Language-server frames of the wrong length, unit strings, damaged run cards (#47): 150 cases each, no
    finding (bench/fuzz.py --only KIND runs many more)."""
    from support import fuzzing_surfaces as surfaces
    from support.fuzzing import kind_of

    seeds = [seed for seed in range(20_000) if kind_of(seed) == kind][:150]
    draw = getattr(surfaces, f"{kind}_case")
    run = getattr(surfaces, f"run_{kind}_case")
    outcomes = [run(*draw(random.Random(seed))) if kind == "units" else run(draw(random.Random(seed)), seed)
                for seed in seeds]
    assert [o.detail for o in outcomes if o.verdict == "crash"] == []
    assert len(outcomes) == 150
