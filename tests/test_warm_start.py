"""The warm start (#29): the second `pogc simulate` of a command line runs from its run card, without the
compiler, and says and writes exactly what the cold run did; any change to what the model was read from
makes the run cold again.

Each run is a process as a user starts it (`python -m pogc`); whether the compiler was imported is read
from the process itself (sympy in `sys.modules`), not from a clock."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from test_simulators import needs_cc

from pogc.running import runcard

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
# a process as `pogc` starts it, that says at its end whether the compiler was imported
DRIVER = ("import sys\nfrom pogc.front.launch import main\nstatus = main(sys.argv[1:])\n"
          "sys.stderr.write('[cold]' if 'sympy' in sys.modules else '[warm]')\nraise SystemExit(status)\n")
COLD_CLI = ("import sys\nfrom pogc.front.cli import main\nraise SystemExit(main(sys.argv[1:]))\n")

pytestmark = needs_cc


def _pogc(args: list[str], cwd: Path, cache: Path, driver: str = DRIVER) -> tuple[int, str, str]:
    env = {**os.environ, "POGC_CACHE_DIR": str(cache), "PYTHONPATH": str(ROOT)}
    env.pop("POGC_PATH", None)
    result = subprocess.run([sys.executable, "-c", driver, *args], cwd=cwd, env=env, capture_output=True,
                            text=True, timeout=600)
    return result.returncode, result.stdout, result.stderr


def _run(args: list[str], cwd: Path, cache: Path) -> tuple[str, str, str]:
    """stdout, stderr without the marker, and the marker: `cold` or `warm`."""
    status, out, err = _pogc(args, cwd, cache)
    assert status == 0, err
    return out, err[:-6], err[-5:-1]


@pytest.fixture
def project(tmp_path):
    """A model directory of the user's own (the ladder imports pogc's block library) and a cache."""
    folder = tmp_path / "project"
    folder.mkdir()
    shutil.copy(MODELS / "ladder.pog", folder / "ladder.pog")
    shutil.copy(MODELS / "rlc.pog", folder / "rlc.pog")
    return folder, tmp_path / "cache"


def test_the_second_run_is_warm_and_says_and_writes_what_the_first_did(project):
    folder, cache = project
    args = ["simulate", "ladder.pog", "--target", "c", "--t-end", "0.02", "--dt", "1e-5", "--every", "10",
            "--input", "V=step(0.001,0,2)", "--csv", "out.csv"]
    out, err, how = _run(args, folder, cache)
    assert how == "cold"
    first = (folder / "out.csv").read_bytes()
    out_again, err_again, how_again = _run(args, folder, cache)
    assert how_again == "warm"
    assert (out_again, err_again) == (out, err)
    assert (folder / "out.csv").read_bytes() == first
    rows = [line.split(",") for line in first.decode().splitlines()[1:]]
    voltages = [float(row[2]) for row in rows]
    assert max(voltages) - min(voltages) > 0.5  # the run moved: the step drove the line
    # the run's own options are not the model: another end time, step or signal is still warm
    _, _, how = _run(args[:5] + ["0.01"] + args[6:-4] + ["--input", "V=1"], folder, cache)
    assert how == "warm"


def test_a_changed_model_or_override_is_cold_and_its_card_then_warm(project):
    folder, cache = project
    args = ["simulate", "rlc.pog", "--target", "c", "--t-end", "0.01", "--dt", "1e-4", "--csv", "out.csv"]
    assert _run(args, folder, cache)[2] == "cold"
    before = (folder / "out.csv").read_text()
    source = folder / "rlc.pog"
    source.write_text(source.read_text().replace("param R: positive = 10 ", "param R: positive = 20 "))
    assert _run(args, folder, cache)[2] == "cold"
    assert (folder / "out.csv").read_text() != before  # the new resistance, not the old library
    assert _run(args, folder, cache)[2] == "warm"
    assert _run(args + ["--set", "C=2e-3"], folder, cache)[2] == "cold"
    assert _run(args + ["--set", "C=2e-3"], folder, cache)[2] == "warm"


def test_a_library_file_that_appears_earlier_on_the_import_path_is_seen(project):
    """`lib/fluid.pog` beside the model comes before pogc's own library: a warm run must not miss it."""
    folder, cache = project
    args = ["simulate", "ladder.pog", "--target", "c", "--t-end", "0.01", "--dt", "1e-5", "--csv", "out.csv"]
    assert _run(args, folder, cache)[2] == "cold"
    assert _run(args, folder, cache)[2] == "warm"
    (folder / "lib").mkdir()
    shutil.copy(MODELS / "lib" / "fluid.pog", folder / "lib" / "fluid.pog")
    assert _run(args, folder, cache)[2] == "cold"
    assert _run(args, folder, cache)[2] == "warm"
    shadow = folder / "lib" / "fluid.pog"
    shadow.write_text(shadow.read_text() + "\n# edited\n")
    assert _run(args, folder, cache)[2] == "cold"


def test_a_tampered_card_or_library_is_a_miss_not_an_input(project):
    folder, cache = project
    args = ["simulate", "rlc.pog", "--target", "c", "--t-end", "0.01", "--dt", "1e-4", "--csv", "out.csv"]
    assert _run(args, folder, cache)[2] == "cold"
    expected = (folder / "out.csv").read_bytes()
    (card,) = (cache / "cards").iterdir()
    whole = json.loads(card.read_text())
    facts = whole["body"]
    library = Path(facts["library"][0])
    for garbage in ("{", "[]", json.dumps({**whole, "body": {**facts, "kernel": {**facts["kernel"], "n_z": "two"}}})):
        card.write_text(garbage)
        assert _run(args, folder, cache)[2] == "cold"  # no traceback: the CLI ran it from the start
    assert _run(args, folder, cache)[2] == "warm"
    library.write_bytes(library.read_bytes() + b"\0")  # not the library the card recorded
    assert _run(args, folder, cache)[2] == "cold"
    assert (folder / "out.csv").read_bytes() == expected


def _damaged(card: Path, change, digest: bool) -> None:
    """The card with `change` made to its kernel facts, its digest left as it was or made to match."""
    whole = json.loads(card.read_text())
    change(whole["body"]["kernel"])
    if digest:
        whole["digest"] = runcard._digest(whole["body"])
    card.write_text(json.dumps(whole))


@pytest.mark.parametrize("change", [lambda k: k["columns"].pop(1), lambda k: k.update(n_z=k["n_z"] + 1),
                                    lambda k: k.update(n_energy=0), lambda k: k["params"].reverse()],
                         ids=["a column removed", "one state more", "no energy state", "parameters reordered"])
@pytest.mark.parametrize("digest", [False, True], ids=["digest stale", "digest made to match"])
def test_a_damaged_card_is_a_miss_whether_or_not_its_digest_was_remade(project, change, digest):
    """#47 item 16: a card whose facts are not its library's ran it with buffers of the wrong size (exit 139)."""
    folder, cache = project
    args = ["simulate", "rlc.pog", "--target", "c", "--t-end", "0.01", "--dt", "1e-4", "--csv", "out.csv"]
    assert _run(args, folder, cache)[2] == "cold"
    expected = (folder / "out.csv").read_bytes()
    (card,) = (cache / "cards").iterdir()
    _damaged(card, change, digest)
    assert _run(args, folder, cache)[2] == "cold"  # exit 0 (`_run` checks), the card a miss
    assert (folder / "out.csv").read_bytes() == expected


def test_a_warm_run_refuses_what_the_cold_run_refuses_in_the_same_words(project):
    folder, cache = project
    args = ["simulate", "rlc.pog", "--target", "c", "--t-end", "0.01", "--dt", "1e-4"]
    assert _run(args, folder, cache)[2] == "cold"
    (folder / "mine.csv").write_text("my own data\n")
    for bad in (["--input", "nothing=1"], ["--input", "V=pwl(0:1"], ["--every", "0"], ["--dt", "3e-4"],
                ["--input", "nothing=1", "--error-format", "json"], ["--csv", "mine.csv"], ["--input", "R=-1"],
                ["--input", "L=pwl(0:0.1, 0.005:-0.1)"]):
        status, _, err = _pogc(args + bad, folder, cache)
        cold_status, _, cold_err = _pogc(args + bad, folder, cache, COLD_CLI)
        if bad[0] != "--csv":  # a file pogc did not write is told by every target's banner: those are imported
            assert err.endswith("[warm]"), (bad, err)
        assert (status, err[:-6]) == (2, cold_err)
        assert "Traceback" not in err
    assert (folder / "mine.csv").read_text() == "my own data\n"


def test_what_the_warm_start_does_not_cover_runs_cold(project):
    folder, cache = project
    args = ["simulate", "rlc.pog", "--target", "c", "--t-end", "0.01", "--dt", "1e-4"]
    assert _run(args, folder, cache)[2] == "cold"
    assert _run(args + ["--plot", "out.png"], folder, cache)[2] == "cold"
    python = ["simulate", "rlc.pog", "--target", "python", "--t-end", "0.01", "--dt", "1e-4"]
    assert _run(python, folder, cache)[2] == "cold"
    # without --target a machine with a C compiler runs C: the card of the same run
    assert _run(["simulate", "rlc.pog", "--t-end", "0.01", "--dt", "1e-4"], folder, cache)[2] == "warm"
    status, _, err = _pogc(args + ["--no-such-option"], folder, cache)
    assert status == 2 and "error[P502]: unrecognized arguments: --no-such-option" in err  # the CLI's words
