"""Importers: SPICE netlists and POG Modeler schemes as `.pog` networks, and `gen --target spice` back.

The corpus (tests/netlists/) holds circuits of our own in the styles of ngspice, LTspice (CRLF lines, a
Latin-1 `µ`, `;` comments, `.tran TSTOP`) and a KiCad export (`.title`, `/in`, `Net-(C1-Pad1)`, an
`.include`d library) and a transformer and a gyrator as controlled-source pairs:
each is imported, simulated by pogc (C, RK4) and by ngspice on the same circuit cards
(trapezoidal, tolerances tightened, a 5 ns step), and must agree within 1e-6 of each state's range.  The three
POG Modeler examples of docs/importing.md must give the hand-derived state space (eigenvalues, and the
transfer function between named variables at 20 frequencies).  Import → gen spice → import is a fixed
point; every refused card has its golden diagnostic.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from support.golden import check_golden

import pogc
from pogc.ground.diagnostics import PogError, render_json
from pogc.importing.load import import_file
from pogc.targets import generate

HERE = Path(__file__).parent
CORPUS = HERE / "netlists"
INVALID = CORPUS / "invalid"
GOLDEN = HERE / "golden" / "import"
NGSPICE = shutil.which("ngspice")
NETLISTS = sorted(CORPUS.glob("*.cir"))
MARK = re.compile(r"error:\s*(P\d{3})")


def numeric(model, matrix) -> np.ndarray:
    return np.array(sp.Matrix(matrix).subs(model.numeric_defaults).evalf(), dtype=float)


def ngspice_run(netlist: Path, vectors: list[str], step: float, end: float, folder: Path,
                largest: float = 5e-9) -> np.ndarray:
    """ngspice on the netlist's own cards, its `.tran` replaced by a tight one that writes the vectors."""
    # LTspice's Latin-1 `µ` is its micro, which ngspice spells `u`
    text = netlist.read_bytes().decode("latin-1").replace("\r\n", "\n").replace("\xb5", "u")
    # ngspice's expression parser cannot read a node named like KiCad's `Net-(C1-Pad1)` inside `v(...)`:
    # such a node is renamed (in the whole netlist, so the circuit is the same one)
    inside = r"v\(([^()]*(?:\([^()]*\))?[^()]*)\)"
    odd = {n for v in vectors for n in re.findall(inside, v) if not re.fullmatch(r"[a-z0-9_.]+", n)}
    for index, node in enumerate(sorted(odd)):
        text = re.sub(re.escape(node), f"renamed{index}", text, flags=re.IGNORECASE)
        vectors = [v.replace(node, f"renamed{index}") for v in vectors]
    kept = [line for line in text.split("\n")
            if line.strip().lower().split(" ")[0] not in (".tran", ".end", ".backanno")]
    kept += [".options reltol=1e-9 abstol=1e-15 vntol=1e-12 method=trap",
             f".tran {step!r} {end!r} 0 {largest!r} uic", ".control", "run", f"wrdata out.txt {' '.join(vectors)}",
             ".endc", ".end"]
    for library in netlist.parent.glob("*.lib"):
        shutil.copy(library, folder / library.name)
    (folder / "circuit.cir").write_text("\n".join(kept) + "\n", encoding="latin-1", errors="replace")
    subprocess.run([NGSPICE, "-b", "circuit.cir"], cwd=folder, capture_output=True, text=True, timeout=300)
    assert (folder / "out.txt").exists(), f"ngspice wrote nothing for {netlist.name}"
    return np.loadtxt(folder / "out.txt")


@pytest.mark.skipif(NGSPICE is None, reason="ngspice is not installed (apt-get install ngspice; .ci/run does)")
@pytest.mark.parametrize("netlist", NETLISTS, ids=lambda p: p.stem)
def test_corpus_simulates_as_ngspice_does(netlist, tmp_path):
    imported = pogc.import_network(netlist)
    model = imported.model
    assert imported.transient is not None and imported.signals, "every corpus circuit has a .tran and a signal"
    rates = np.abs(np.linalg.eigvals(np.linalg.solve(numeric(model, model.L), numeric(model, model.A))))
    step, end = imported.transient  # a step the signals' corners fall on, divided to the stability's need
    dt = float(step / np.ceil(step / min(2e-7, 0.02 / rates.max())))
    run = pogc.simulate(model, "c", end, dt, "rk4", imported.signals)
    vectors = [v for part in imported.circuit.parts for v in part.vectors]
    states = [s for part in imported.circuit.parts for s in _states_of(part, model)]
    assert len(vectors) == len(states) == len(model.states)
    # ngspice's trapezoidal rule needs its step well inside the fastest mode too (the coupled coils' leakage)
    data = ngspice_run(netlist, vectors, dt, end, tmp_path, float(min(5e-9, 0.005 / rates.max())))
    times = data[:, 0]
    for column, state in enumerate(states):
        ours = run.column(state)
        theirs = np.interp(run.column("t"), times, data[:, 2 * column + 1])
        span = float(np.ptp(ours))
        assert span > 0, f"{state} did not move"
        error = float(np.max(np.abs(ours - theirs))) / span
        assert error < 1e-6, f"{netlist.name}: {state} is {error:.2e} of its range from ngspice"


def _states_of(part, model) -> list[str]:
    return [s for s in model.states if s == part.name or s.startswith(f"{part.name}[")]


@pytest.mark.parametrize("netlist", NETLISTS, ids=lambda p: p.stem)
def test_import_then_gen_spice_then_import_is_a_fixed_point(netlist, tmp_path):
    first = import_file(netlist)
    model = pogc.compile_source(first.text, f"{first.circuit.name}.pog")
    (written,) = generate(model, ["spice"]).values()
    again = tmp_path / f"{first.circuit.name}.cir"
    again.write_text(written)
    second = import_file(again)

    def body(text: str) -> list[str]:  # the provenance comments name the file each was read from
        return [re.sub(r"\s*#.*", "", line) for line in text.split("\n") if not line.startswith("#")]
    assert body(second.text) == body(first.text)
    assert import_file(netlist).text == first.text  # and an import is deterministic


def test_the_imported_file_is_laid_out_and_keeps_names_values_and_lines():
    text = import_file(CORPUS / "rc_ladder.cir").text
    assert text == pogc.compile_source(text, "rc_ladder.pog").origin.source
    from pogc.source.formatter import format_source
    assert format_source(text, "rc_ladder.pog") == text
    assert re.search(r"C3: +capacitor\(C = 4\.7 \[nF\]\) +\(out, 0\) +\[V\] +# .*rc_ladder\.cir:10", text)
    assert re.search(r"param Rs +\= 1000 ", text)
    assert "Rload: resistor(R = 100 [kohm])" in text


def test_a_pulse_is_written_exactly_and_the_run_command_is_given(tmp_path):
    imported = pogc.import_network(CORPUS / "rc_ladder.cir")
    signal = imported.signals["V1"]
    assert signal.times[:5] == (0.0, 1e-6, 21e-6, 22e-6, 50e-6) and signal.values[:5] == (0, 1, 1, 0, 0)
    assert "pogc simulate rc_ladder.pog --t-end 0.0001 --dt 1e-07 --input 'V1=csv(rc_ladder.signals.csv, 2)'" \
        in imported.text


# ---- POG Modeler ---------------------------------------------------------------------------------------
def _hand(example: str):
    """The state space of each example, derived by hand: (L, A, B, index of the output state)."""
    if example == "rlc":
        R1, L1, C1, R2 = 10, 0.01, 1e-4, 100
        return np.diag([L1, C1]), np.array([[-R1, -1], [1, -1 / R2]]), np.array([[1], [0]]), 1
    if example == "masses":
        m1, b1, k, m2 = 2, 0.5, 100, 1
        return (np.diag([m1, 1 / k, m2]), np.array([[-b1, -1, 0], [1, 0, -1], [0, 1, 0]]),
                np.array([[1], [0], [0]]), 2)
    R, L, Km, J, b, Kp, C, G = 1.2, 0.003, 1, 0.01, 0.001, 1, 1e-9, 1e-10
    return (np.diag([L, J, C]), np.array([[-R, -Km, 0], [Km, -b, -Kp], [0, Kp, -G]]), np.array([[1], [0], [0]]), 2)


@pytest.mark.parametrize("example", ["rlc", "masses", "motor"])
def test_the_pog_modeler_examples_give_the_hand_derived_state_space(example):
    imported = pogc.import_network(CORPUS / f"modeler_{example}.txt")
    model = imported.model
    L, A, B = (numeric(model, m) for m in (model.L, model.A, model.B))
    hand_L, hand_A, hand_B, output = _hand(example)
    ours = np.sort_complex(np.linalg.eigvals(np.linalg.solve(L, A)))
    theirs = np.sort_complex(np.linalg.eigvals(np.linalg.solve(hand_L, hand_A)))
    assert np.allclose(ours, theirs, rtol=1e-10, atol=0)
    named = {"rlc": "V_C", "masses": "v_2", "motor": "p_1"}[example]
    state = model.states.index(named)
    for omega in np.logspace(-1, 6, 20):
        s = 1j * omega
        h_ours = np.linalg.solve(s * L - A, B)[state, 0]
        h_hand = np.linalg.solve(s * hand_L - hand_A, hand_B)[output, 0]
        assert abs(h_ours - h_hand) <= 1e-9 * abs(h_hand)


# ---- refused input --------------------------------------------------------------------------------------
INVALID_FILES = sorted([*INVALID.glob("*.cir"), *INVALID.glob("*.txt")])


def _marked(path: Path) -> tuple[int, str]:
    lines = path.read_text().split("\n")
    for number, line in enumerate(lines, 1):
        found = MARK.search(line)
        if found:
            return (number + 1 if line.startswith("%") else number), found.group(1)
    raise AssertionError(f"{path} marks no error")


@pytest.mark.parametrize("path", INVALID_FILES, ids=lambda p: p.name)
def test_every_refused_card_is_one_positioned_error_with_its_golden(path, update_generated, monkeypatch):
    monkeypatch.chdir(HERE.parent)  # the messages name the file as the command line did: relative, the same anywhere
    with pytest.raises(PogError) as raised:
        import_file(path.relative_to(HERE.parent), "pog-modeler" if path.suffix == ".txt" else "spice")
    (diagnostic,) = raised.value.diagnostics
    assert (diagnostic.span.line, diagnostic.code) == _marked(path)
    assert diagnostic.span.column >= 1
    check_golden(GOLDEN, path.name, {".txt": raised.value.render(), ".json": render_json(raised.value.diagnostics)
                                     + "\n"}, update_generated)


def test_an_include_outside_the_root_is_refused_before_it_is_read(tmp_path):
    outside = tmp_path / "outside.lib"
    outside.write_text("R9 a 0 1\n")
    project = tmp_path / "project"
    project.mkdir()
    (project / "link.lib").symlink_to(outside)
    (project / "top.cir").write_text('top\n.include "link.lib"\nV1 a 0 DC 1\n.end\n')
    with pytest.raises(PogError) as raised:
        import_file(project / "top.cir")
    assert raised.value.diagnostics[0].code == "P211"
    assert "R9" not in raised.value.render()


def test_a_self_instantiating_subcircuit_and_deep_nesting_are_bounded(tmp_path):
    lines = ["deep"] + [f".subckt s{k} a b\nX1 a b s{k + 1}\n.ends" for k in range(60)]
    lines += [".subckt s60 a b\nR1 a b 1\n.ends", "V1 in 0 DC 1", "X0 in 0 s0", ".end"]
    (tmp_path / "deep.cir").write_text("\n".join(lines) + "\n")
    with pytest.raises(PogError) as raised:
        import_file(tmp_path / "deep.cir")
    assert raised.value.diagnostics[0].code == "P616"
    doubling = ["doubling"] + [f".subckt d{k} a b\nX1 a b d{k + 1}\nX2 a b d{k + 1}\n.ends" for k in range(30)]
    doubling += [".subckt d30 a b\nR1 a b 1\n.ends", "V1 in 0 DC 1", "X0 in 0 d0", ".end"]
    (tmp_path / "doubling.cir").write_text("\n".join(doubling) + "\n")
    with pytest.raises(PogError) as raised:  # 2^30 resistors: refused when the count passes the limit
        import_file(tmp_path / "doubling.cir")
    assert raised.value.diagnostics[0].code == "P616"


def test_a_long_line_and_a_fifo_are_refused(tmp_path):
    (tmp_path / "long.cir").write_text("long\nR1 a 0 " + "1" * 200_001 + "\n")
    with pytest.raises(PogError) as raised:
        import_file(tmp_path / "long.cir")
    assert raised.value.diagnostics[0].code == "P615"
    import os
    os.mkfifo(tmp_path / "pipe.cir")
    with pytest.raises(PogError) as raised:
        import_file(tmp_path / "pipe.cir")
    assert raised.value.diagnostics[0].code == "P501"


def test_hostile_text_lands_only_in_comments_and_strings(tmp_path):
    title = 'evil """ */ \x1b[31m" \\ end\n'
    (tmp_path / "evil.cir").write_text(title + "V1 a 0 DC 1\nR1 a b 1k\nC1 b 0 1u\n.end\n")
    text = import_file(tmp_path / "evil.cir").text
    model = pogc.compile_source(text, "evil.pog")
    assert "\x1b" not in text and model.name == "evil"
    for target in ("python", "c", "spice"):
        for content in generate(model, [target]).values():
            assert "\x1b" not in str(content)


def test_the_command_writes_the_model_and_its_signals_and_refuses_a_foreign_file(tmp_path, capsys):
    from pogc.front.cli import main
    shutil.copy(CORPUS / "rc_ladder.cir", tmp_path / "rc.cir")
    assert main(["import", str(tmp_path / "rc.cir")]) == 0
    assert (tmp_path / "rc.pog").exists() and (tmp_path / "rc.signals.csv").exists()
    assert main(["import", str(tmp_path / "rc.cir")]) == 0  # its own files are replaced
    (tmp_path / "mine.pog").write_text("model mine\n")
    assert main(["import", str(tmp_path / "rc.cir"), "-o", str(tmp_path / "mine.pog")]) == 2
    assert (tmp_path / "mine.pog").read_text() == "model mine\n"
    (tmp_path / "loop.cir").write_text("loop\nV1 a 0 DC 1\nC1 a 0 1u\n.end\n")
    capsys.readouterr()
    assert main(["import", str(tmp_path / "loop.cir")]) == 2  # not a POG: nothing written
    assert not (tmp_path / "loop.pog").exists()
    error = capsys.readouterr().err
    assert "error[P402]" in error and "`C1` and `V1` form a loop" in error
    assert "read from this line" in error and "loop.cir:3" in error  # the netlist's own line, as a note


def test_gen_spice_refuses_what_a_netlist_cannot_say():
    law = ("model m\ninput V: across = 1\nnetwork n {\n    V (a, 0)\n    R1: resistor(law = delta^3) (a, b)\n"
           "    C1: capacitor(C = 1) (b, 0)\n}\n")
    with pytest.raises(PogError) as raised:
        generate(pogc.compile_source(law, "m.pog"), ["spice"])
    assert raised.value.diagnostics[0].code == "P811" and raised.value.diagnostics[0].span.line == 5
    with pytest.raises(PogError) as raised:
        generate(pogc.load(HERE.parent / "models" / "rlc.pog"), ["spice"])
    assert "no network" in raised.value.diagnostics[0].message


def test_controlled_sources_pair_only_when_they_conserve_power(tmp_path):
    head = "pairs\nV1 in 0 DC 1\nR1 in p 10\nC1 s 0 1u\nR2 s 0 100\n"
    transformer = "Exf p x s 0 {2*n}\nVxf x 0 DC 0\nFxf s 0 Vxf {-n*2}\n.param n=1.5\n.end\n"
    (tmp_path / "good.cir").write_text(head + transformer)
    assert "xf: transformer(K = 2 * n)" in import_file(tmp_path / "good.cir").text
    for broken in (transformer.replace("{-n*2}", "{-n*3}"),       # gains that are not opposite
                   transformer.replace("Fxf s 0", "Fxf 0 s"),      # F on the control nodes the other way round
                   transformer.replace("Vxf x 0 DC 0", "Vxf x 0 DC 1"),  # a sense source that is not 0 V
                   transformer + "R9 x 0 1k\n"):                   # something else drawing on the sense node
        (tmp_path / "bad.cir").write_text(head + broken.replace(".end\n", "") + ".end\n")
        with pytest.raises(PogError) as raised:
            import_file(tmp_path / "bad.cir")
        assert raised.value.diagnostics[0].code == "P811", broken
