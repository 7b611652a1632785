"""The generated C under AddressSanitizer, LeakSanitizer and UndefinedBehaviorSanitizer, with hostile inputs.

The command-line driver (`NAME_main.c`) is built with `-fsanitize=address,undefined` and run on what a
user, a script or a downloaded signal file may hand it; the FMU's `fmi2.c` is built into a small harness
and stepped with a communication step a billion times its `pogc.max_step`.  Every run must end with
pogc's own answer (an exit code and one line on stderr), never a sanitizer report, a hang or a leak.
"""

from __future__ import annotations

import io
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT

import pogc

SANITIZE = ["-std=c99", "-O1", "-g", "-fno-omit-frame-pointer", "-fsanitize=address,undefined",
            "-fno-sanitize-recover=all"]
ENVIRONMENT = {**os.environ, "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:exitcode=66",
               "UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1:exitcode=67"}
REPORTS = ("AddressSanitizer", "LeakSanitizer", "runtime error:", "UndefinedBehaviorSanitizer")


def _sanitizers_work(tmp: Path) -> bool:
    if shutil.which("cc") is None:
        return False
    (tmp / "probe.c").write_text("int main(void) { return 0; }\n")
    built = subprocess.run(["cc", *SANITIZE, "-o", str(tmp / "probe"), str(tmp / "probe.c")], capture_output=True)
    return built.returncode == 0 and subprocess.run([str(tmp / "probe")], env=ENVIRONMENT).returncode == 0


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sanitizers")
    if not _sanitizers_work(tmp):
        pytest.skip("no C compiler with -fsanitize=address,undefined (gcc with libasan and libubsan)")
    return tmp


def _build_driver(model_file: str, workdir: Path) -> Path:
    model = pogc.load(ROOT / "models" / model_file)
    directory = workdir / model.name
    directory.mkdir(exist_ok=True)
    for relative, text in pogc.generate(model, ["c"]).items():
        (directory / relative).write_text(text)
    program = directory / f"{model.name}_sim"
    sources = [f"{model.name}.c", f"{model.name}_run.c", f"{model.name}_main.c"]
    built = subprocess.run(["cc", *SANITIZE, "-Wall", "-Wextra", "-Werror", "-o", str(program), *sources, "-lm"],
                           cwd=directory, capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    return program


@pytest.fixture(scope="module")
def rlc_driver(workdir):
    return _build_driver("rlc.pog", workdir)


@pytest.fixture(scope="module")
def orifice_driver(workdir):
    return _build_driver("tank_orifice.pog", workdir)


def _run(program: Path, *args: str) -> subprocess.CompletedProcess:
    result = subprocess.run([str(program), *args], capture_output=True, text=True, timeout=60, env=ENVIRONMENT,
                            cwd=program.parent)
    assert not any(report in result.stderr for report in REPORTS), result.stderr
    return result


def test_a_plain_run_is_clean_and_writes_every_row(rlc_driver):
    result = _run(rlc_driver, "--t-end", "0.01", "--dt", "1e-4", "--every", "1")
    assert result.returncode == 0
    rows = result.stdout.strip().split("\n")
    assert rows[0].startswith("t [s],i [A],v [V]") and len(rows) == 1 + 101


@pytest.mark.parametrize(("args", "says"), [
    (["--signal", "V=/dev/zero"], "not text"),                        # a device that never ends
    (["--signal", "V=/proc/self/environ"], "not text"),              # NUL-separated: nothing of it is echoed
    (["--signal", "V=/nonexistent/file.csv"], "cannot read"),
    (["--signal", "V=/etc/hostname"], "no `time,value` row"),
    (["--method", "adaptive", "--rtol", "1e-300"], "2.2e-14"),      # crawled for minutes before
    (["--method", "adaptive", "--atol", "inf"], "positive number"),
    (["--every", "9.3e18"], "at most 1e15"),                         # a double past what a long holds
    (["--every", "nan"], "positive whole number"),
    (["--t-end", "1e300", "--dt", "1e-300"], "1e15 steps"),
    (["--dt", "nan"], "positive number"),
    (["--csv", "/dev/full"], "cannot finish writing"),               # the disk is full
    (["--set", "V"], "NAME=VALUE"),
    (["--set", "x" * 200 + "=1"], "NAME=VALUE"),
    (["--frobnicate", "1"], "unknown option"),
    (["--dt"], "missing value"),
])
def test_hostile_options_get_an_error_and_leak_nothing(rlc_driver, args, says):
    full = ["--t-end", "0.01", "--dt", "1e-4", *args] if "--t-end" not in args else args
    result = _run(rlc_driver, *full)
    assert result.returncode == 2 and says in result.stderr, result.stderr
    assert len(result.stderr.strip().split("\n")) == 1


def test_what_was_read_is_freed_when_a_later_option_fails(rlc_driver, tmp_path):
    signal = tmp_path / "v.csv"
    signal.write_text("t,v\n0,1\n" + "".join(f"{k / 1000},{k % 7}\n" for k in range(1, 2000)))  # realloc'ed
    result = _run(rlc_driver, "--t-end", "0.01", "--dt", "1e-4", "--signal", f"V={signal}", "--set", "bogus=1")
    assert result.returncode == 2 and "unknown parameter" in result.stderr  # and LeakSanitizer said nothing


def test_a_long_line_and_a_bad_value_in_a_signal_file(rlc_driver, tmp_path):
    signal = tmp_path / "v.csv"
    signal.write_text("# " + "x" * 100_000 + "\n0,1\n0.005,2\n")
    result = _run(rlc_driver, "--t-end", "0.01", "--dt", "1e-4", "--signal", f"V={signal}")
    assert result.returncode == 0 and len(result.stdout.split("\n")) > 100
    result = _run(rlc_driver, "--t-end", "0.01", "--dt", "1e-4", "--set", "R=nan")
    assert result.returncode == 2 and "does not allow" in result.stderr  # R is positive, and finite


def test_the_nonlinear_methods_run_clean(orifice_driver):
    for method in ("gradient", "midpoint", "adaptive", "rk4"):
        result = _run(orifice_driver, "--t-end", "1", "--dt", "0.01", "--method", method)
        assert result.returncode == 0, (method, result.stderr)
        levels = [float(row.split(",")[1]) for row in result.stdout.strip().split("\n")[1:]]
        assert max(levels) - min(levels) > 1e-6  # the tank drained: something moved


HARNESS = r'''
#include <stdarg.h>
#include <stdio.h>
#include "fmi2.c"

static void logger(fmi2ComponentEnvironment environment, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String format, ...)
{
    va_list arguments;
    (void)environment; (void)name; (void)status; (void)category;
    va_start(arguments, format);
    vfprintf(stderr, format, arguments);
    va_end(arguments);
    fputc('\n', stderr);
}

/* argv: max_step, communication step; prints the status of the SetReal and of the DoStep */
int main(int argc, char **argv)
{
    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    fmi2Component c = fmi2Instantiate("h", fmi2CoSimulation, POGC_GUID, "", &callbacks, fmi2False, fmi2False);
    fmi2ValueReference reference = VR_MAX_STEP;
    double max_step = argc > 1 ? atof(argv[1]) : 0.0, step = argc > 2 ? atof(argv[2]) : 1e-3;
    int set, stepped;
    fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 1.0);
    set = fmi2SetReal(c, &reference, 1, &max_step);
    fmi2EnterInitializationMode(c);
    fmi2ExitInitializationMode(c);
    stepped = fmi2DoStep(c, 0.0, step, fmi2True);
    printf("%d %d\n", set, stepped);
    fmi2FreeInstance(c);
    return 0;
}
'''


@pytest.fixture(scope="module")
def fmu_harness(workdir):
    if shutil.which("cc") is None:
        pytest.skip("no C compiler")
    archive = zipfile.ZipFile(io.BytesIO(pogc.generate(pogc.load(ROOT / "models" / "rlc.pog"), ["fmu"])["rlc.fmu"]))
    directory = workdir / "fmu"
    directory.mkdir(exist_ok=True)
    for name in archive.namelist():
        if name.startswith("sources/"):
            (directory / name.removeprefix("sources/")).write_bytes(archive.read(name))
    (directory / "harness.c").write_text(HARNESS)
    built = subprocess.run(["cc", *SANITIZE, "-o", "harness", "harness.c", "rlc.c", "-lm"],
                           cwd=directory, capture_output=True, text=True)
    assert built.returncode == 0, built.stderr
    return directory / "harness"


@pytest.mark.parametrize(("max_step", "step", "statuses", "says"), [
    ("1e-4", "1e-3", "0 0", ""),                          # ten steps
    ("0", "1e-3", "0 0", ""),                             # one step
    ("1e-300", "1", "0 3", "too small"),                  # 1e300 steps: refused, not (long) of a huge double
    ("1e-12", "1e3", "0 3", "more than 1e9 steps"),
    ("-1", "1e-3", "3 0", "cannot be set"),               # refused when set; the step then runs as one
    ("nan", "1e-3", "3 0", "cannot be set"),
    ("0", "nan", "0 3", "not finite"),
    ("0", "-1", "0 3", "negative"),
])
def test_the_fmus_do_step_is_bounded(fmu_harness, max_step, step, statuses, says):
    result = _run(fmu_harness, max_step, step)
    assert result.returncode == 0 and result.stdout.strip() == statuses, (result.stdout, result.stderr)
    assert says in result.stderr


def test_the_library_refuses_a_tolerance_double_precision_cannot_meet():
    from pogc.running.simulation import c_library

    library = c_library(pogc.load(ROOT / "models" / "rlc.pog"))
    with pytest.raises(pogc.PogError) as raised:
        library.run_batch(0.01, 1e-4, "adaptive", [library.defaults()], rtol=1e-300)
    assert raised.value.diagnostics[0].code == "P502" and "2.2e-14" in raised.value.diagnostics[0].message
    kept = library.run_batch(0.01, 1e-4, "adaptive", [library.defaults()], rtol=1e-12)
    assert kept.shape[1] == 101 and float(np.ptp(kept[0, :, 1])) > 0  # the current rose from 0
