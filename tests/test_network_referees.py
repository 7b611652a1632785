"""Networks against referees no one here wrote: ngspice's transient runs and lcapy's transfer functions.

Random linear RLC networks with a voltage source and sometimes a current source, 3 to 40 elements,
series-parallel or not (tests/support/networks_random.py), are written as a `.pog` network and as a SPICE
netlist of the same circuit.  pogc's C simulator (RK4, a step well inside the fastest mode) and ngspice
(the trapezoidal rule, tolerances tightened and a step of 20 ns: with gear and 1 µs ngspice itself was
3e-6 of range from scipy's solve_ivp at rtol 1e-13 on an RC filter under a ramp, pogc 5e-8; an undamped
LC loop needed the 20 ns for 1e-7 of range, where pogc was the same at its step and a quarter of it; both
ad hoc, found on failing draws of this test) must agree within
1e-6 of each state's range; lcapy (sympy underneath) must give the same transfer functions from the
source to each capacitor, which no choice of states changes.  A failing draw is kept
as its two files under $TMPDIR/pogc-network-failures, named in the assertion.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy.interpolate import CubicSpline
from support.networks_random import RAMPS, T_END, draw, lcapy_text, pog_text, spice_text

import pogc
from pogc.ground.limits import DEFAULT_LIMITS
from pogc.running.signals import Signal

NGSPICE = shutil.which("ngspice")
WIDE = replace(DEFAULT_LIMITS, static_network=64)  # a random mesh can couple many resistors
FAILURES = Path(tempfile.gettempdir()) / "pogc-network-failures"

networks = st.builds(lambda seed, nodes, extra, current: (seed, nodes, extra, current),
                     st.integers(0, 2**32 - 1), st.integers(2, 12), st.integers(1, 14), st.booleans())


def keep(pog: str, netlist: str) -> Path:
    """The failing circuit's two files, kept where the message says."""
    FAILURES.mkdir(parents=True, exist_ok=True)
    stem = hashlib.sha256(pog.encode()).hexdigest()[:12]
    (FAILURES / f"{stem}.pog").write_text(pog)
    (FAILURES / f"{stem}.cir").write_text(netlist)
    return FAILURES / stem


def read_wrdata(path: Path, columns: int) -> tuple[np.ndarray, np.ndarray]:
    data = np.loadtxt(path)
    return data[:, 0], data[:, 1::2][:, :columns]


@pytest.mark.skipif(NGSPICE is None, reason="ngspice is not installed (apt-get install ngspice; .ci/run does)")
@settings(max_examples=25, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(networks)
def test_random_networks_simulate_as_ngspice_does(tmp_path_factory, drawn):
    seed, nodes, extra, current = drawn
    elements = draw(np.random.default_rng(seed), nodes, extra, current)
    assert 3 <= len(elements) <= 40
    pog = pog_text(elements)
    model = pogc.compile_source(pog, "random.pog", limits=WIDE)
    states = list(model.states)
    L, A = (np.array(sp.Matrix(m).evalf(), dtype=float) for m in (model.L, model.A))
    fastest = np.max(np.abs(np.linalg.eigvals(np.linalg.solve(L, A))))
    dt = T_END / np.ceil(T_END / (min(1e-7, 0.01 / fastest) if fastest > 0 else 1e-7))  # whole steps
    signals = {name: Signal(*zip(*RAMPS[name[0]])) for name in model.inputs}  # V1 a voltage ramp, I1 a current
    run = pogc.simulate(model, "c", T_END, dt, "rk4", signals)
    folder = tmp_path_factory.mktemp("ngspice")
    netlist = spice_text(elements, "out.txt", states, 2e-8)
    (folder / "circuit.cir").write_text(netlist)
    done = subprocess.run([NGSPICE, "-b", "circuit.cir"], cwd=folder, capture_output=True, text=True, timeout=120)
    # batch mode exits 1 for want of a .print card; the data file is what it was asked for
    assert (folder / "out.txt").exists(), done.stdout[-2000:] + done.stderr[-2000:]
    times, values = read_wrdata(folder / "out.txt", len(states))
    inside = times <= run.column("t")[-1]
    moved = 0
    for k, state in enumerate(states):
        ours = CubicSpline(run.column("t"), run.column(state))(times[inside])
        theirs = values[inside, k]
        scale = np.ptp(theirs)
        if scale < 1e-9:
            continue  # a state the sources never reach (a branch past a loop that cancels): nothing to compare
        moved += 1
        error = np.max(np.abs(ours - theirs)) / scale
        assert error <= 1e-6, f"{state}: {error:.2e} of its range; kept as {keep(pog, netlist)}.*"
    assert moved >= 1


@pytest.mark.filterwarnings("ignore:Removing voltage source:UserWarning")  # lcapy's: the source is the input
@settings(max_examples=8, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(networks)
def test_random_networks_have_the_transfer_functions_lcapy_gives(drawn):
    """From the voltage source to each capacitor's voltage: lcapy's H(s) (a nodal analysis in sympy) and
    pogc's e_k' (s L - A)^-1 b at five frequencies, to 1e-9 of the largest |H|.  (lcapy's own state space,
    `Circuit.ss`, does not finish on some of these circuits in minutes; its transfer functions take 0.1 s.)"""
    lcapy = pytest.importorskip("lcapy", reason="lcapy is not installed (pip install lcapy; the test extra has it)")
    seed, nodes, extra, current = drawn
    elements = draw(np.random.default_rng(seed), min(nodes, 6), min(extra, 6), current)
    model = pogc.compile_source(pog_text(elements), "random.pog", limits=WIDE)
    L, A, B = (np.array(sp.Matrix(m).evalf(), dtype=float) for m in (model.L, model.A, model.B))
    b = B[:, model.inputs.index("V1")]
    circuit = lcapy.Circuit(lcapy_text(elements))
    source = next(e for e in elements if e.name == "V1")
    s = sp.Symbol("s")
    compared = 0
    for element in elements:
        if element.kind != "C" or element.name not in model.states:
            continue
        k = model.states.index(element.name)
        expression = circuit.transfer(source.p, source.q, element.p, element.q).sympy
        theirs = sp.lambdify(s, expression.subs({x: s for x in expression.free_symbols if x.name == "s"}), "numpy")
        values = []
        for omega in (1e2, 1e3, 1e4, 3e4, 1e5):
            ours = np.linalg.solve(1j * omega * L - A, b)[k]
            values.append((ours, complex(theirs(1j * omega))))
        scale = max(abs(v) for pair in values for v in pair)
        if scale < 1e-12:  # a capacitor the source does not reach (a part joined to it by the reference only)
            continue
        for ours, theirs_value in values:
            assert abs(ours - theirs_value) <= 1e-9 * scale, (element.name, ours, theirs_value, pog_text(elements))
        compared += 1
    assume(compared >= 1)


def test_the_failing_circuit_is_kept_where_the_message_says(tmp_path, monkeypatch):
    monkeypatch.setattr("test_network_referees.FAILURES", tmp_path / "kept")
    stem = keep("model x\n", "* x\n")
    assert (stem.with_suffix(".pog")).read_text() == "model x\n"
    assert (stem.with_suffix(".cir")).read_text() == "* x\n"
    assert os.path.dirname(stem) == str(tmp_path / "kept")
