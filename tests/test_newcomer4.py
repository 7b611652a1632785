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


@pytest.mark.parametrize("unit, meant", [("kN/mmm", "kN/mm"), ("kgg*m", "kg*m"), ("Ohm", "ohm")])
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
