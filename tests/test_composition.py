"""Composition (issue #13): subsystems, imports, repetition and the block library, against the same
schemes written out by hand (generated here), and the names an instance reaches."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import sympy as sp
from conftest import MODELS, ROOT
from test_simulators import needs_cc, relative_difference

import pogc
from pogc.front.cli import main
from pogc.ground.diagnostics import PogError

CELL = '''subsystem cell(L_c: positive = 1e-3, C_c: positive = 1e-6, R_c: positive = 0.5) "an LC section, a series R"
    port (a)
    port (b)
    block i: dynamic(L_c, R_c, state = through)  "series current"
    block v: dynamic(C_c, state = across)        "shunt voltage"
    chain { (a) i (m) v (b) }
end
'''


def repeated_ladder(n: int) -> str:
    return (CELL + f'model ladder "a ladder by repetition"\ndim N = {n}\nparam L0: positive = 2e-3\n'
            "param C0: positive = 1e-6\ninput V: across = 1\n"
            "block c: cell(L_c = L0, C_c = C0, R_c = 0.5)\nblock load: static(R = 50)\n"
            "chain { V -> (1) c * N (2) load (3) <- 0 }\n")


def written_out_ladder(n: int) -> str:
    lines = ['model ladder "the same ladder, written out"', "param L0: positive = 2e-3", "param C0: positive = 1e-6",
             "input V: across = 1"]
    chain = ["V -> (s0)"]
    for k in range(1, n + 1):
        lines.append(f"block i{k}: dynamic(L0, 0.5, state = through)")
        lines.append(f"block v{k}: dynamic(C0, state = across)")
        chain.append(f"i{k} (m{k}) v{k} ({'s' + str(k) if k < n else 'end'})")
    lines.append("block load: static(R = 50)")
    lines.append("chain { " + " ".join(chain) + " load (out) <- 0 }")
    return "\n".join(lines) + "\n"


def same_state_space(a, b) -> None:
    for name in ("L", "A", "B", "C", "D"):
        assert sp.Matrix(getattr(a.space, name).matrix) == sp.Matrix(getattr(b.space, name).matrix), name


@pytest.mark.parametrize("n", [5, 20, 200])
def test_a_repeated_ladder_equals_the_same_ladder_written_out(compile_text, n):
    repeated = compile_text(repeated_ladder(n))
    written = compile_text(written_out_ladder(n))
    assert len(repeated.states) == len(written.states) == 2 * n
    same_state_space(repeated, written)
    assert repeated.states[:2] == ("c_1.i", "c_1.v") and repeated.states[-1] == f"c_{n}.v"


def test_set_changes_the_number_of_repetitions(compile_text):
    assert len(compile_text(repeated_ladder(5), N=7).states) == 14


def test_two_instances_equal_their_blocks_written_out_twice(compile_text):
    twice = compile_text(CELL + "model two\nparam L1: positive = 1e-3\nparam L2: positive = 3e-3\n"
                         "input V: across = 1\nblock a: cell(L_c = L1)\nblock b: cell(L_c = L2, R_c = 2)\n"
                         "chain { V -> (1) a (2) b (3) <- 0 }\n")
    by_hand = compile_text("model two\nparam L1: positive = 1e-3\nparam L2: positive = 3e-3\n"
                           "param a_C: positive = 1e-6\nparam a_R: positive = 0.5\nparam b_C: positive = 1e-6\n"
                           "input V: across = 1\n"
                           "block a_i: dynamic(L1, a_R, state = through)\nblock a_v: dynamic(a_C, state = across)\n"
                           "block b_i: dynamic(L2, 2, state = through)\nblock b_v: dynamic(b_C, state = across)\n"
                           "chain { V -> (1) a_i (x) a_v (2) b_i (y) b_v (3) <- 0 }\n")
    # what is not given is the instance's own parameter, `a.C_c` (its default 1e-6); by hand, `a_C`
    own = {"a.C_c": "a_C", "a.R_c": "a_R", "b.C_c": "b_C"}  # b's R_c is given: 2
    assert {p.name for p in twice.param_records} == {"L1", "L2", *own}
    rename = {sp.Symbol(a, positive=True): sp.Symbol(b, positive=True) for a, b in own.items()}
    for name in ("L", "A", "B"):
        got = sp.Matrix(getattr(twice.space, name).matrix).xreplace(rename)
        assert got == sp.Matrix(getattr(by_hand.space, name).matrix), name
    assert twice.states == ("a.i", "a.v", "b.i", "b.v")


def test_set_reaches_an_instance_parameter(compile_text):
    text = CELL + ("model m\ninput V: across = 1\nblock a: cell()\nchain { V -> (1) a (2) <- 0 }\n")
    model = compile_text(text, **{"a.C_c": 2e-6})
    assert model.defaults[sp.Symbol("a.C_c", positive=True)] == sp.Rational(1, 500000)


# ---- imports -----------------------------------------------------------------------------------------

def write_library(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "cells.pog").write_text(CELL)
    (tmp_path / "model.pog").write_text('model m\nimport "lib/cells.pog" as cells\ninput V: across = 1\n'
                                        "block a: cells.cell()\nblock r: static(R = 10)\n"
                                        "chain { V -> (1) a (2) r (3) <- 0 }\n")


def test_imports_resolve_relative_to_the_file_then_the_path_then_the_variable(tmp_path, monkeypatch):
    write_library(tmp_path)
    assert pogc.load(tmp_path / "model.pog").states == ("a.i", "a.v")
    elsewhere = tmp_path / "elsewhere"
    (tmp_path / "lib").rename(elsewhere)
    with pytest.raises(PogError) as raised:
        pogc.load(tmp_path / "model.pog")
    assert raised.value.diagnostics[0].code == "P501"
    (elsewhere / "lib").mkdir()
    (elsewhere / "cells.pog").rename(elsewhere / "lib" / "cells.pog")
    assert pogc.load(tmp_path / "model.pog", search_path=[str(elsewhere)]).states == ("a.i", "a.v")
    monkeypatch.setenv("POGC_PATH", str(elsewhere))
    assert pogc.load(tmp_path / "model.pog").states == ("a.i", "a.v")
    assert main(["check", str(tmp_path / "model.pog")]) == 0
    monkeypatch.delenv("POGC_PATH")
    assert main(["check", str(tmp_path / "model.pog"), "--path", str(elsewhere)]) == 0


def test_an_error_inside_an_imported_subsystem_points_into_its_file(tmp_path):
    write_library(tmp_path)
    library = tmp_path / "lib" / "cells.pog"
    library.write_text(library.read_text().replace("dynamic(C_c, state", "dynamic(C_x, state"))
    with pytest.raises(PogError) as raised:
        pogc.load(tmp_path / "model.pog")
    (diagnostic,) = raised.value.diagnostics
    assert diagnostic.code == "P201" and diagnostic.span.file.endswith("cells.pog") and diagnostic.span.line == 5
    assert "cells.pog:5" in raised.value.render_short()


@needs_cc
def test_a_composed_model_runs_in_both_simulators_and_equals_its_written_out_twin(compile_text):
    repeated = compile_text(repeated_ladder(5))
    written = compile_text(written_out_ladder(5))
    runs = {target: pogc.simulate(repeated, target, 2e-3, 1e-6, "rk4", every=100) for target in ("python", "c")}
    twin = pogc.simulate(written, "python", 2e-3, 1e-6, "rk4", every=100)
    assert relative_difference(runs["c"].data, runs["python"].data) < 1e-12
    assert np.ptp(twin.data[:, 1]) > 0
    assert relative_difference(runs["python"].data[:, 1:11], twin.data[:, 1:11]) < 1e-12


def test_hierarchical_names_become_identifiers_in_every_target(compile_text):
    model = compile_text(repeated_ladder(3))
    files = pogc.generate(model, ["all"])
    assert 'p->c_1_C_c' not in files["ladder.c"]  # given values are the caller's: no parameter of the instance
    assert "c_1.i" in files["ladder_sim.py"]  # names stay as they are in strings
    defined = [line.split("=")[0].strip() for line in files["ladder_init.m"].splitlines() if " = " in line]
    assert defined and all(name.isidentifier() for name in defined)  # MATLAB variables, no dots
    for text in (files["ladder.mdl"], files["ladder_build.m"], files["ladder.xcos"]):
        assert "c_1.i" not in text and "c_1_i" in text


def test_composition_is_reproducible_byte_for_byte(tmp_path):
    write_library(tmp_path)
    script = ("import pogc, sys; m = pogc.load(sys.argv[1]); files = pogc.generate(m, ['all']); "
              "sys.stdout.write(''.join(files[k] for k in sorted(files) if isinstance(files[k], str)))")
    outputs = {subprocess.run([sys.executable, "-c", script, str(tmp_path / "model.pog")], capture_output=True,
                              text=True, check=True, env={**os.environ, "PYTHONHASHSEED": seed}).stdout
               for seed in ("1", "2")}
    assert len(outputs) == 1 and len(next(iter(outputs))) > 1000


# ---- the library and the engine ------------------------------------------------------------------------

LIBRARY = sorted((MODELS / "lib").glob("*.pog"))


def test_every_library_subsystem_compiles_in_a_model_of_its_own():
    """Each subsystem of models/lib between a source and a load, with its defaults."""
    import re

    checked = 0
    for path in LIBRARY:
        for name in re.findall(r"^subsystem (\w+)\(", path.read_text(), re.M):
            for source in ("input S: across = 1", "input S: through = 1"):
                text = (f'model t\nimport "{path.relative_to(MODELS)}" as lib\n{source}\n'
                        f"block x: lib.{name}()\nblock load: static(R = 2)\nblock c: dynamic(1, 1)\n"
                        "chain { S -> (1) x (2) load (3) c (4) <- 0 }\n")
                try:
                    model = pogc.compile_source(text, str(MODELS / "t.pog"))
                except PogError as error:
                    # a kind this wrapper does not suit, or a law beside its load (no store between)
                    assert {d.code for d in error.diagnostics} <= {"P309", "P402", "P407"}, (name, error)
                    continue
                stateless = ("restriction", "orifice", "fan", "gear", "crank", "piston", "piston_crank")
                assert any(s.startswith("x") for s in model.states) or name in stateless
                checked += 1
                break
    assert checked >= 10


def test_the_engine_is_built_from_the_library_and_stays_the_paper():
    text = (MODELS / "engine.pog").read_text()
    assert 'import "lib/fluid.pog"' in text and "fluid.volume(" in text and "mech.shaft(" in text
    assert "dynamic(" not in text.split("import")[-1]  # every store is a library element
    engine = pogc.load(MODELS / "engine.pog")
    assert engine.states[:3] == ("Q_in", "P_i", "Q_i[0]")  # the paper's names, not `Q_in.self`
    assert not any("." in p.name for p in engine.param_records)


def test_the_library_documentation_names_every_subsystem():
    import re

    doc = (ROOT / "docs" / "library.md").read_text()
    for path in LIBRARY:
        for name in re.findall(r"^subsystem (\w+)\(", path.read_text(), re.M):
            assert f"`{name}`" in doc, name
            assert (ROOT / "docs" / "library" / f"{name}.svg").exists(), name


def test_the_library_drawings_are_current():
    """docs/library/*.svg are what `python docs/library/draw.py` draws (refresh: run it)."""
    result = subprocess.run([sys.executable, str(ROOT / "docs" / "library" / "draw.py"), "--check"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_the_report_books_each_instance_and_each_subsystem():
    from pogc.front.api import simulate
    from pogc.report import analyse, with_trajectory

    model = pogc.load(MODELS / "ladder.pog", N=3)
    report = analyse(model)
    assert [g.name for g in report.instances] == ["cell_1", "cell_2", "cell_3"]  # one-block ones are their block
    (lc,) = report.subsystems
    assert lc.name == "lc" and lc.instances == ("cell_1", "cell_2", "cell_3")
    assert sp.expand(lc.stored - sum(g.stored for g in report.instances)) == 0
    assert sp.expand(lc.stored - sp.Add(*[s.expression for s in report.stored if s.block.startswith("cell_")])) == 0
    simulated = with_trajectory(report, simulate(report.model, "python", 5e-3, 1e-6, "gradient"), {})
    from pogc.report.view import view
    rows = view(simulated, "text")["groups"]
    assert [r["name"] for r in rows] == ["cell_1", "cell_2", "cell_3", "lc"] and all(r["final"] for r in rows)
    assert not analyse(pogc.load(MODELS / "engine.pog")).instances  # the engine's elements are single blocks


def test_check_of_a_library_file_instantiates_each_subsystem(capsys):
    assert main(["check", str(MODELS / "lib" / "fluid.pog"), str(MODELS / "lib" / "mechanical.pog")]) == 0
    assert "a library of 5 subsystems" in capsys.readouterr().out
    assert main(["check", str(ROOT / "tests" / "invalid" / "imports" / "inside" / "lib.pog"),
                 "--error-format", "short"]) == 2
    assert "lib.pog:4:28: error[P201] unknown name 'R_ext' in subsystem 'leaky'" in capsys.readouterr().err


def test_fuzz_a_block_declared_twice_once_as_an_instance_is_a_duplicate_name(compile_text):
    text = CELL + "model m\ninput V: across = 1\nblock a: dynamic(1)\nblock a: cell()\nchain { V -> (1) a (2) <- 0 }\n"
    with pytest.raises(PogError) as raised:
        compile_text(text)
    assert "P202" in {d.code for d in raised.value.diagnostics}


def test_an_instance_parameter_is_set_from_the_command_line(tmp_path, capsys):
    from pogc.front.cli import main

    model = tmp_path / "inst.pog"
    model.write_text('model inst\nimport "lib/fluid.pog" as fluid\ninput V: across = 1\n'
                     'block p: fluid.pipe(L = 2)\nblock c: fluid.volume()\nchain { V -> (1) p (2) c (3) <- 0 }\n')
    import json

    assert main(["derive", str(model), "--path", str(MODELS), "--set", "p.R=3", "--set", "c.C=0.5",
                 "--format", "json"]) == 0
    params = json.loads(capsys.readouterr().out)["params"]
    assert params["p.R"]["default"] == "3" and params["c.C"]["default"] == "1/2"
    assert main(["derive", str(model), "--path", str(MODELS), "--set", "p.nope=3"]) == 2  # a positioned P2xx
