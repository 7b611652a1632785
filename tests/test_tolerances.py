"""The public adaptive run takes its tolerances (#49 item 3): `pogc.simulate(..., "adaptive", rtol=, atol=)` and
`pogc simulate --rtol --atol`, on both simulators, checked by what they buy against a tighter run."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import ROOT
from test_simulators import needs_cc

import pogc
from pogc.front.cli import main

DUFFING = ROOT / "models" / "duffing.pog"


@pytest.mark.parametrize("target", ["python", pytest.param("c", marks=needs_cc)])
def test_a_tighter_tolerance_buys_a_closer_run(target):
    model = pogc.load(DUFFING)
    state = model.states[0]
    reference = pogc.simulate(model, target, 5.0, 0.05, "adaptive", rtol=1e-13, atol=1e-15).column(state)
    spread = float(np.ptp(reference))
    assert spread > 0.1  # the oscillator moved
    loose = pogc.simulate(model, target, 5.0, 0.05, "adaptive", rtol=1e-5, atol=1e-7).column(state)
    tight = pogc.simulate(model, target, 5.0, 0.05, "adaptive", rtol=1e-11, atol=1e-13).column(state)
    loose_error, tight_error = (float(np.max(np.abs(run - reference))) / spread for run in (loose, tight))
    assert tight_error < 1e-8 and loose_error > 100 * tight_error


@needs_cc
def test_the_command_line_takes_rtol_and_atol_and_refuses_what_cannot_be_met(tmp_path, capsys):
    out = tmp_path / "d.csv"
    argv = ["simulate", str(DUFFING), "--t-end", "1", "--dt", "0.05", "--method", "adaptive", "--csv", str(out)]
    assert main(argv + ["--rtol", "1e-11", "--atol", "1e-13"]) == 0
    tight = out.read_text()
    assert main(argv + ["--rtol", "1e-4"]) == 0
    assert out.read_text() != tight  # the tolerance reached the run
    capsys.readouterr()
    assert main(argv + ["--rtol", "1e-300"]) == 2
    err = capsys.readouterr().err
    assert "rtol" in err and "Traceback" not in err


def _oscillator(size: float) -> str:
    return f"""model tiny "a lossless oscillator whose states are of size {size!r}"
param m: positive = 1
param k: positive = 40
block v: dynamic(m, state = across, init = {size!r})
block x: dynamic(1 / k, state = through, init = 0)
chain {{ 0 -> (1) v (2) x (3) <- 0 }}
"""


@pytest.mark.parametrize("target", ["c", "python"])
def test_the_absolute_tolerance_is_relative_to_each_states_size(target):
    """#49 item 3: atol is scaled by each state's nominal size, so a state of 1e-7 is held as closely as one of 1
    (with atol = 1e-10 absolute, a state of 1e-7 was held to 1e-3 of its size)."""
    errors = []
    for size in (1.0, 1e-7):
        model = pogc.compile_source(_oscillator(size), "tiny.pog")
        run = pogc.simulate(model, target, 5.0, 0.5, "adaptive")  # output every 0.5 s: the steps are its own
        t = run.column("t")
        exact = size * np.cos(np.sqrt(40.0) * t)
        assert np.ptp(run.column("v")) > 1.9 * size  # it swung
        errors.append(float(np.max(np.abs(run.column("v") - exact))) / size)
    # 1.2e-3 of its size for the state of 1e-7 before, 1.8e-7 now (4e-8 for the state of 1)
    assert errors[0] <= 1e-6 and errors[1] <= 1e-5, errors
