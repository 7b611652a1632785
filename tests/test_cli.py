"""The command line as a user types it: exit codes, stdout, stderr, no tracebacks."""

import json
import subprocess
import sys

import pytest
import sympy as sp
from conftest import ROOT

import pogc
from pogc.front.cli import main


def run(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "pogc", *args], cwd=cwd, capture_output=True, text=True)


def test_derive_latex_prints_the_papers_matrices():
    result = run("derive", "models/engine.pog", "--format", "latex")
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "\\mathbf{L} = \\begin{bmatrix}" in out
    assert "0 & 0 & L_{i} \\mathbf{I}_{n} & 0 & 0 & 0 & 0 & 0" in out
    assert "0 & 0 & \\mathbf{I}_{n} & 0 & -\\mathbf{I}_{n} & 0 & 0 & - A \\boldsymbol{\\Phi}" in out
    assert "0 & 0 & 0 & A \\boldsymbol{\\Phi}^{T} & 0 & 0 & 0 & 0" in out
    assert "1 & 0 & -\\mathbf{K}_{n}^{T} & 0 & 0 & 0 & 0 & 0" in out


def test_derive_set_n_gives_six_cylinders(capsys):
    assert main(["derive", "models/engine.pog", "--set", "n=6", "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["dims"] == {"n": 6}
    assert len(data["states"]) == 3 * 6 + 5
    assert data["states"][2:8] == [f"Q_i[{k}]" for k in range(6)]


def test_json_matrices_parse_back_with_sympy(capsys):
    assert main(["derive", "models/engine.pog", "--format", "json"]) == 0
    data = json.loads(capsys.readouterr().out)
    model = pogc.load(ROOT / "models/engine.pog")
    names = {**model.symbols, **{name: f.symbol for name, f in model.functions.items()}}
    for key in ("L", "A", "B", "A_s", "A_w"):
        rows, cols = data[key]["shape"]
        parsed = sp.Matrix(sp.SparseMatrix(rows, cols, {(i, j): sp.sympify(entry, locals=names)
                                                        for i, j, entry in data[key]["entries"]}))
        expected = sp.Matrix(getattr(model, key))
        assert (parsed - expected).applyfunc(sp.expand) == sp.zeros(*expected.shape), key


def test_check_accepts_all_models(capsys):
    files = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "models").glob("*.pog"))
    assert main(["check", *files]) == 0
    out = capsys.readouterr().out
    assert "ok: models/engine.pog: model `engine`, 17 states, 2 inputs" in out


@pytest.mark.parametrize("args,code,fragment", [
    (["derive", "models/missing.pog"], "P501", "cannot read `models/missing.pog`"),
    (["derive", "models/engine.pog", "--set", "n=two"], "P502", "`two` is not a number"),
    (["derive", "models/engine.pog", "--set", "nn=2"], "P503", "cannot set `nn`"),
    (["derive", "models/engine.pog", "--set", "n=0"], "P304", "must be a positive whole number"),
    (["derive", "models/engine.pog", "--set", "R_f=-1"], "P403", "declared positive"),
    (["derive", "models/engine.pog", "--format", "xml"], "P502", "invalid choice"),
    (["frobnicate"], "P502", "invalid choice"),
])
def test_bad_input_is_one_clear_error_with_exit_2(args, code, fragment):
    result = run(*args)
    assert result.returncode == 2
    assert f"error[{code}]" in result.stderr and fragment in result.stderr
    assert "Traceback" not in result.stderr
    assert result.stdout == ""


def test_model_error_points_at_file_line_column(tmp_path):
    bad = tmp_path / "bad.pog"
    bad.write_text("model bad\nparam R: positive = 1\nblock i: dynamic(1, R\nchain { (1) i (2) }\n")
    result = run("check", str(bad))
    assert result.returncode == 2
    assert f"--> {bad}:3:22" in result.stderr
    assert "Traceback" not in result.stderr
    short = run("check", "--error-format", "short", str(bad))
    assert short.stderr.strip() == f"{bad}:3:22: error[P101] expected ')', found end of line"
    as_json = json.loads(run("check", "--error-format", "json", str(bad)).stderr)
    assert as_json[0]["code"] == "P101" and as_json[0]["line"] == 3 and as_json[0]["column"] == 22


def test_check_reports_every_file_and_fails_if_one_fails(tmp_path, capsys):
    bad = tmp_path / "bad.pog"
    bad.write_text("model bad\nblock i: dynamic(x)\n")
    assert main(["check", "models/rlc.pog", str(bad)]) == 2
    captured = capsys.readouterr()
    assert "ok: models/rlc.pog" in captured.out
    assert "unknown name `x`" in captured.err


@pytest.mark.parametrize("command", [[], ["check"], ["derive"], ["gen"], ["simulate"], ["report"], ["diagram"]])
def test_help_says_what_and_shows_an_example(command):
    result = run(*command, "--help")
    assert result.returncode == 0
    assert "usage: pogc" in result.stdout
    if command:
        assert "example" in result.stdout


def test_python_api_errors_are_pog_errors():
    with pytest.raises(pogc.PogError) as raised:
        pogc.load(ROOT / "models/engine.pog", n=-1)
    assert raised.value.diagnostics[0].code == "P304"


def test_a_long_run_writes_at_most_ten_thousand_rows_unless_asked(tmp_path, capsys):
    out = tmp_path / "run.csv"
    assert main(["simulate", "models/rlc.pog", "--t-end", "0.5", "--dt", "1e-5", "--csv", str(out)]) == 0
    rows = [line for line in out.read_text().splitlines() if line and line[0].isdigit()]
    assert len(rows) == 10_001  # 50 000 steps, every fifth written, t = 0 included
    assert main(["simulate", "models/rlc.pog", "--t-end", "0.5", "--dt", "1e-5", "--every", "1",
                 "--csv", str(out)]) == 0
    assert sum(1 for line in out.read_text().splitlines() if line and line[0].isdigit()) == 50_001


@pytest.mark.skipif(not any(__import__("shutil").which(c) for c in ("cc", "gcc")), reason="no C compiler")
def test_the_adaptive_method_runs_from_the_command_line_on_both_targets(tmp_path, capsys):
    for target in ("python", "c"):
        out = tmp_path / f"{target}.csv"
        assert main(["simulate", "models/msd.pog", "--target", target, "--method", "adaptive", "--t-end", "1",
                     "--dt", "0.01", "--input", "F=1", "--csv", str(out)]) == 0
        assert f"with adaptive ({target}): 101 rows" in capsys.readouterr().out
    python, c = ((tmp_path / f"{t}.csv").read_text().splitlines()[-1] for t in ("python", "c"))
    assert python.split(",")[0] == c.split(",")[0] == "1.0"


def test_version_is_printed_as_a_user_asks(capsys):
    """`pogc --version` (#48 item 16): the installed distribution's version, exit 0."""
    import importlib.metadata

    from pogc.front.cli import main

    with pytest.raises(SystemExit) as exited:
        main(["--version"])
    assert exited.value.code == 0
    try:
        expected = importlib.metadata.version("pogc")
    except importlib.metadata.PackageNotFoundError:
        expected = "(not installed"
    assert capsys.readouterr().out.startswith(f"pogc {expected}")


def test_the_lazy_api_completes_in_a_notebook():
    """`pogc.<TAB>` (#48 item 13): dir() lists the verbs before any of them was used."""
    import pogc

    assert {"load", "simulate", "sweep", "Model", "PogError"} <= set(dir(pogc))


def test_the_readmes_c_files_build_the_driver(tmp_path):
    """The README names the C files the driver is built from (#48 item 3); built as it says, it links."""
    import re
    import shutil
    import subprocess

    readme = (ROOT / "README.md").read_text()
    (command,) = re.findall(r"`(cc -O2 NAME\.c[^`]*)`", readme)
    compiler = shutil.which("cc")
    if compiler is None:
        pytest.skip("no C compiler")
    for suffix in (".c", ".h", "_run.c", "_main.c"):
        shutil.copy(ROOT / "generated" / f"rlc{suffix}", tmp_path)
    words = command.replace("NAME", "rlc").split()
    done = subprocess.run([compiler, *words[1:], "-o", "driver"], cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
