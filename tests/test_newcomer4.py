"""What a new user hits first, round four (#48): the items done, each as the user met it."""

from __future__ import annotations

from pathlib import Path

import pytest
from conftest import ROOT

from pogc.front.cli import main

RLC = (ROOT / "models" / "rlc.pog").read_text()


def _error(tmp_path: Path, capsys, old: str, new: str) -> str:
    assert old in RLC
    path = tmp_path / "rlc.pog"
    path.write_text(RLC.replace(old, new))
    assert main(["check", str(path)]) == 2
    return capsys.readouterr().err


def test_a_misspelt_argument_of_a_kind_gets_a_did_you_mean(tmp_path, capsys):
    err = _error(tmp_path, capsys, "dynamic(C, state = across)", "dynamic(C, stat = across)")
    assert "`dynamic` has no argument `stat`" in err and "did you mean `state`?" in err


@pytest.mark.parametrize("unit, meant", [("kN/mmm", "kN/mm"), ("kgg*m", "kg*m"), ("OHM", "ohm")])
def test_a_misspelt_unit_is_suggested_whole(tmp_path, capsys, unit, meant):
    """The suggestion is the unit the fix makes (a code action replaces the whole `[...]` with it)."""
    err = _error(tmp_path, capsys, "= 10   [ohm]", f"= 10 [{unit}]")
    assert f"did you mean `[{meant}]`" in err


def test_dependent_states_name_the_gyrator_among_the_fixes(tmp_path, capsys):
    path = tmp_path / "two.pog"
    path.write_text("model two\nblock a: dynamic(1, state = across)\nblock b: dynamic(2, state = across)\n"
                    "chain { 0 -> (1) a (2) b (3) <- 0 }\n")
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "error[P402]" in err and "gyrator(...)" in err


def test_the_rk4_warning_of_a_nonlinear_model_says_it_is_an_estimate_at_the_start(tmp_path, capsys):
    """#48 item 4: an orifice starting at zero pressure difference is at its steepest there; the limit found at
    the start (0.025 s here) is said to be the start's, not a likely blow-up, and the run at 20 times it works."""
    path = tmp_path / "tank.pog"
    path.write_text("model tank\nparam A: positive = 1\nparam k: positive = 0.1\ninput Q_in: through = 0.01\n"
                    "block h: dynamic(A, state = across)\n"
                    "block out: static(law = k * sign(delta) * sqrt(abs(delta)))\n"
                    "chain { Q_in -> (1) h (2) out (3) <- 0 }\n")
    assert main(["simulate", str(path), "--t-end", "5", "--dt", "0.5", "--csv", str(tmp_path / "h.csv")]) == 0
    err = capsys.readouterr().err
    assert "at its initial state" in err and "if the run blows up" in err and "will likely blow up" not in err
    levels = [float(line.split(",")[1]) for line in (tmp_path / "h.csv").read_text().splitlines()[2:]]
    assert max(levels) > 1e-3  # the tank filled: the run moved, and stayed finite
