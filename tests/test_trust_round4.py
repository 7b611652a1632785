"""The fourth hostile pass (#47 items 7-21, the language server's in tests/test_lsp_trust.py, the run cards' in
tests/test_warm_start.py): values that leave the double range once in SI units, values that break the C,
signs that signals and the FMU did not keep, non-finite energies, tracebacks on models that passed check,
files and the cache, and the words of the messages.  Each test failed before its fix."""

from __future__ import annotations

import io
import os
import shutil
import subprocess
import sys
import tracemalloc
import zipfile
from pathlib import Path

import pytest
from conftest import ROOT
from test_simulators import needs_cc

import pogc
from pogc.front.cli import main
from pogc.ground import writer
from pogc.targets.registry import ZIP_MARKER, is_generated

RLC = str(ROOT / "models" / "rlc.pog")
RUN = ["--t-end", "0.001", "--dt", "1e-4"]


def refused(capsys, argv: list[str], code: str) -> str:
    """The one error a command line gets (exit 2, no traceback), with its code."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("error[") == 1 and f"error[{code}]" in err, err
    return err


def _model(tmp_path: Path, text: str, name: str = "m.pog") -> str:
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _rlc_with(tmp_path: Path, old: str, new: str) -> str:
    text = Path(RLC).read_text()
    assert old in text
    return _model(tmp_path, text.replace(old, new), "rlc.pog")


# ---- 7: finite as written, not in SI ------------------------------------------------------------

def test_a_default_past_the_double_range_once_in_si_is_refused_at_check(tmp_path, capsys):
    path = _rlc_with(tmp_path, "param R: positive = 10   [ohm]", "param R: positive = 1e308 [kohm]")
    err = refused(capsys, ["check", path], "P405")
    assert "once in SI units" in err and ":8:" in err


@pytest.mark.parametrize("value", ["1e308 kohm", "1e306 Mohm"])
def test_a_setting_past_the_double_range_once_in_si_is_P502(value, capsys):
    assert "once in SI units" in refused(capsys, ["check", RLC, "--set", f"R={value}"], "P502")
    with pytest.raises(pogc.PogError) as caught:
        pogc.load(RLC, R=value)
    assert [d.code for d in caught.value.diagnostics] == ["P502"]


def test_a_signal_past_the_double_range_once_converted_is_P506(capsys):
    assert "beyond the double range" in refused(capsys, ["simulate", RLC, *RUN, "--input", "V=1e308 kV"], "P506")


# ---- 8: integers past a C int -------------------------------------------------------------------

@needs_cc
@pytest.mark.parametrize("init, value", [("1e19", 1e19), ("2^63", 2.0 ** 63), ("P_big", 2.0 ** 63)])
def test_an_initial_value_past_a_c_integer_is_a_double_in_the_c(tmp_path, init, value):
    path = _rlc_with(tmp_path, "block v: dynamic(C, state = across)",
                     f"param P_big = 9223372036854775808\nblock v: dynamic(C, state = across, init = {init})")
    model = pogc.load(path)
    assert pogc.simulate(model, "c", 1e-4, 1e-5).column("v")[0] == value
    assert "9223372036854775808;" not in pogc.generate(model, ["c"])["rlc.c"]


# ---- 10: the declared sign holds for signals and the C driver -----------------------------------

@pytest.mark.parametrize("signal", ["R=-1", "L=-0.1", "R=0", "C=pwl(0:1e-3, 0.0005:-1e-3)"])
def test_a_signal_cannot_take_a_positive_parameter_below_zero(signal, capsys):
    assert "declared `positive`" in refused(capsys, ["simulate", RLC, *RUN, "--input", signal], "P506")


def test_a_unit_written_as_one_over_a_unit_is_read_by_input_as_by_set(capsys):
    assert main(["simulate", RLC, *RUN, "--input", "R=10 1/siemens"]) == 0
    assert main(["check", RLC, "--set", "R=10 1/siemens"]) == 0


@needs_cc
def test_the_generated_c_driver_refuses_a_negative_positive_parameter(tmp_path):
    files = pogc.generate(pogc.load(RLC), ["c"])
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    program = tmp_path / "rlc"
    sources = [str(tmp_path / n) for n in files if n.endswith(".c")]
    subprocess.run([os.environ.get("CC", "cc"), "-std=c99", "-O1", "-o", str(program), *sources, "-lm"], check=True)
    (tmp_path / "negative.csv").write_text("0,-5\n1,-5\n")
    for option in (["--set", "R=-1"], ["--set", "L=0"], ["--signal", f"R={tmp_path / 'negative.csv'}"]):
        result = subprocess.run([str(program), "--t-end", "0.001", "--dt", "1e-4", *option], capture_output=True,
                                text=True)
        assert result.returncode != 0 and "does not allow" in result.stderr, (option, result.stderr)
    assert subprocess.run([str(program), "--t-end", "0.001", "--dt", "1e-4", "--set", "R=5"],
                          capture_output=True).returncode == 0


# ---- 11: an energy that is not finite at the start --------------------------------------------

LOG_STORE = """model m
param R: positive = 2
block q: dynamic(energy = log(q))
block r: static(R)
chain { 0 -> (1) q (2) r (3) <- 0 }
"""


@pytest.mark.parametrize("target", ["c", "python"])
def test_a_store_whose_energy_is_not_finite_at_the_start_stops_with_P510(tmp_path, capsys, target):
    if target == "c" and shutil.which("cc") is None:
        pytest.skip("no C compiler")
    path = _model(tmp_path, LOG_STORE)
    err = refused(capsys, ["simulate", path, "--t-end", "0.01", "--dt", "1e-3", "--target", target], "P510")
    assert "not finite at the start" in err


@pytest.mark.parametrize("command", ["linearize", "equilibrium"])
def test_linearize_and_equilibrium_at_a_point_where_the_energy_is_not_finite_are_P510(tmp_path, capsys, command):
    refused(capsys, [command, _model(tmp_path, LOG_STORE)], "P510")


# ---- 12-15: tracebacks on models that passed check -----------------------------------------------

def test_a_function_parameter_may_be_named_self(tmp_path, capsys):
    path = _model(tmp_path, "model m\nfn g(self) = 2*self\nblock v: dynamic(1, init = g(3))\n"
                            "chain { 0 -> (1) v (2) <- 0 }\n")
    assert pogc.simulate(pogc.load(path), "python", 0.1, 0.1).column("v")[0] == 6


def test_a_dim_defined_as_itself_is_P207_not_a_recursion(tmp_path, capsys):
    text = (ROOT / "models" / "ladder.pog").read_text().replace("dim N = 8 ", "dim N = N ")
    (tmp_path / "lib").mkdir()
    shutil.copy(ROOT / "models" / "lib" / "fluid.pog", tmp_path / "lib" / "fluid.pog")
    refused(capsys, ["check", _model(tmp_path, text, "ladder.pog")], "P207")


def _repeated(count: str, dims: list[str]) -> str:
    return "\n".join(["model m", "subsystem c()", "    port (a)", "    port (b)", "    block x: dynamic(1)",
                      "    chain { (a) x (b) }", "end", *dims, "block cell: c()",
                      f"chain {{ 0 -> (1) cell * {count} (2) <- 0 }}"]) + "\n"


def test_a_repetition_count_through_600_dims_is_computed_without_recursion(tmp_path, capsys):
    dims = ["dim N600 = 2"] + [f"dim N{k} = N{k + 1}" for k in range(599, -1, -1)]
    assert len(pogc.load(_model(tmp_path, _repeated("N0", dims))).states) == 2


def test_a_cycle_of_dims_in_a_repetition_count_is_P207(tmp_path, capsys):
    refused(capsys, ["check", _model(tmp_path, _repeated("A", ["dim A = B", "dim B = A"]))], "P207")


def test_a_chain_of_2000_connection_blocks_derives_without_recursion(tmp_path):
    text = ("model m\nblock a: dynamic(1)\nblock b: dynamic(1)\nblock g: connection(1)\n"
            "chain { 0 -> (1) a (2) g * 2000 (3) b (4) <- 0 }\n")
    model = pogc.load(_model(tmp_path, text))
    assert model.states == ("a", "b")


@pytest.mark.parametrize("law", ["1/0^(1/u)*delta", "delta/0^u", "0^(u - 3)*delta", "log(0)*delta",
                                 "tan(pi/2)*delta"])
def test_zero_to_a_power_of_unknown_sign_or_a_function_at_a_pole_is_P405_at_check(tmp_path, capsys, law):
    text = (f"model m\ninput u = 2\nblock q: dynamic(1)\nblock r: static(law = {law})\n"
            "chain { 0 -> (1) q (2) r (3) <- 0 }\n")
    refused(capsys, ["check", _model(tmp_path, text)], "P405")


def test_an_equilibrium_guess_of_1e308_is_one_error_and_lapack_prints_nothing(tmp_path):
    result = subprocess.run([sys.executable, "-m", "pogc", "equilibrium", str(ROOT / "models" / "engine.pog"),
                             "--guess", "theta=1e308"], capture_output=True, text=True, timeout=300)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert "DLASCL" not in result.stdout + result.stderr and result.stderr.count("error[") == 1


# ---- 17-19: files ---------------------------------------------------------------------------------

def _failing(error: OSError):
    def fail(*args, **kwargs):
        raise error
    return fail


@pytest.mark.parametrize("where, error", [("tempfile.mkstemp", PermissionError(13, "Permission denied")),
                                          ("os.replace", OSError(28, "No space left on device"))],
                         ids=["a read-only directory", "a full disk"])
def test_fmt_that_cannot_write_is_P505_the_file_whole_and_no_temporary_left(tmp_path, capsys, monkeypatch,
                                                                           where, error):
    path = _model(tmp_path, "model   m\nblock x: dynamic(1)\nchain { 0 -> (1) x (2) <- 0 }\n")
    before = Path(path).read_bytes()
    module, name = where.split(".")
    monkeypatch.setattr(getattr(writer, module), name, _failing(error))
    assert "cannot rewrite" in refused(capsys, ["fmt", path], "P505")
    assert Path(path).read_bytes() == before and sorted(os.listdir(tmp_path)) == ["m.pog"]


def test_the_temporaries_of_a_killed_run_are_removed_by_the_next(tmp_path, capsys):
    """#47 item 18: a run killed between writing aside and renaming left a hidden file for good."""
    out = tmp_path / "out"
    assert main(["gen", RLC, "--target", "python", "-o", str(out)]) == 0
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    leftover = out / f".rlc_sim.py.pogc-{dead.pid}-abc123.tmp"
    leftover.write_text("half a file")
    living = out / f".rlc_sim.py.pogc-{os.getpid()}-def456.tmp"  # a run still going: not touched
    living.write_text("being written")
    mine = out / ".notes.txt"
    mine.write_text("the user's own hidden file")
    (out / "rlc_sim.py").write_text((out / "rlc_sim.py").read_text() + "# changed\n")
    assert main(["gen", RLC, "--target", "python", "-o", str(out)]) == 0
    assert not leftover.exists() and living.exists() and mine.exists()


def test_a_planted_zip_bomb_at_an_output_path_is_told_apart_within_the_promised_memory(tmp_path):
    """#47 item 19: the marker entry inflated to gigabytes before it was refused."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr(ZIP_MARKER, b"\0" * (400 << 20))  # 400 MB of zeros, a few hundred kB compressed
    data = buffer.getvalue()
    assert len(data) < 2 << 20
    tracemalloc.start()
    try:
        assert not is_generated("planted.fmu", data)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 32 << 20


# ---- 20-21: messages ----------------------------------------------------------------------------

@pytest.mark.parametrize("unit, words", [("ohm/0", "divides by zero"), ("ohm**-0", "a power of zero"),
                                         ("ohm^1e400", "exponent notation"), ("ohm^999999", "a power above 99")])
def test_unit_messages_are_pogcs_words_not_pythons(tmp_path, capsys, unit, words):
    err = refused(capsys, ["check", _rlc_with(tmp_path, "= 10   [ohm]", f"= 10 [{unit}]")], "P701")
    assert words in err
    assert not any(name in err for name in ("ZeroDivisionError", "KeyError", "ValueError", "Fraction("))


@pytest.mark.parametrize("value", ["10 NaN", "10 inf", "10 ohm/0", "10 ohm^999999"])
def test_setting_messages_are_pogcs_words_not_pythons(capsys, value):
    err = refused(capsys, ["check", RLC, "--set", f"R={value}"], "P502")
    assert not any(name in err for name in ("ZeroDivisionError", "KeyError", "ValueError", "integer ratio", "EiB"))


def test_an_absolute_import_says_it_is_one(tmp_path, capsys):
    err = refused(capsys, ["check", _model(tmp_path, 'model m\nimport "/etc/passwd" as p\n')], "P211")
    assert "cannot import `/etc/passwd`: it is an absolute path" in err


def test_the_smallest_subnormal_double_is_a_double(capsys):
    assert main(["check", RLC, "--set", "R=4.9e-324"]) == 0
    assert "below the smallest double" in refused(capsys, ["check", RLC, "--set", "R=1e-400"], "P502")


def test_a_model_saved_with_a_byte_order_mark_reads_as_without(tmp_path):
    path = tmp_path / "bom.pog"
    path.write_bytes(b"\xef\xbb\xbf" + Path(RLC).read_bytes())
    model = pogc.load(path)
    assert model.states == pogc.load(RLC).states
    assert model.L == pogc.load(RLC).L and model.A == pogc.load(RLC).A


@pytest.mark.parametrize("unit", ["kg**+1e31", "kg0.5**1e30", "m^1E5"])
def test_a_power_in_exponent_notation_is_refused_before_pint_computes_it(tmp_path, capsys, unit):
    """Found by the fuzzer (seeds 1 140 039 and 1 309 189): pint raised `kg` to 10^31, 30 s and 2.7 GB."""
    err = refused(capsys, ["check", _rlc_with(tmp_path, "= 10   [ohm]", f"= 10 [{unit}]")], "P701")
    assert "a power above 99" in err


def test_the_report_of_a_store_whose_energy_is_a_log_over_parameters_is_written(tmp_path, capsys):
    """#47 item 14, second half (`Can't calculate derivative wrt 200000`): not reproduced on this code; kept."""
    path = _model(tmp_path, "model m\nparam R: positive = 8.314\nparam T: positive = 300\ninput P = 1e5\n"
                            "block q: dynamic(energy = log(q)/(R*T), init = 200000)\nblock r: static(R)\n"
                            "chain { P -> (1) q (2) r (3) <- 0 }\n")
    for extra in ([], ["--transfer"]):
        assert main(["report", path, "-o", str(tmp_path / "r.md"), *extra]) == 0
        assert "q" in (tmp_path / "r.md").read_text()
