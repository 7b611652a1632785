"""Model text is data in every generated language: docs, units and the file name cannot become code.

Each payload tries to end the comment or string it lands in and run a
statement after it; the generated Python must compile and import without
running it, the generated C must compile with -Wall -Werror and define no
symbol of the payload's, and the other outputs must keep the payload inside
their comments.
"""

import dataclasses
import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import pogc
from pogc.targets import all_target_names

ESCAPE_PYTHON = '\\"\\"\\"\\nraise SystemExit(77)\\n\\"\\"\\"'  # a one-line .pog string holding """ ... """
NEWLINE_CODE = "x\\nraise SystemExit(78)  # "
C_COMMENT = "Ohm */ int injected_symbol = 1; /* "
PAYLOADS = [ESCAPE_PYTHON, NEWLINE_CODE, "100 % \\n disp(66) %", "-- --> </script> ?> ]]>", "back\\\\slash\\\\",
            "quote \\\" and ' ??/", "nul \x00 bidi \u202e\u2066 sep \u2028 cr \r end"]


def hostile_model(doc: str, unit: str) -> str:
    return (f'model hostile "{doc}"\n'
            f'param R: positive = 2 [{unit}] "{doc}"\n'
            f'param C: positive = 1 [F] "{doc}"\n'
            f'input V: across = 1 [V] "{doc}"\n'
            f'block i: dynamic(1, R, state = through) [A] "{doc}"\n'
            f'block v: dynamic(C, state = across) [V] "{doc}"\n'
            f'chain {{ V -> (1) i (2) v (3) <- 0 }}\n'
            f'section (2) "{doc}"\n')


FILE_NAMES = ["models/hostile.pog", "models/evil\nraise SystemExit(79)\n.pog", "m/*/x.pog", "a%b--c\\.pog"]


@pytest.fixture(params=range(len(PAYLOADS)), ids=lambda k: f"payload{k}")
def hostile(request):
    doc = PAYLOADS[request.param]
    name = FILE_NAMES[request.param % len(FILE_NAMES)]
    return pogc.compile_source(hostile_model(doc, "ohm"), name)


def test_a_unit_that_is_code_is_refused_at_its_span():
    """Units are parsed (by pint) before anything is generated, so unit text that would close a C comment never
    reaches a generated file: it is P701 where it is written."""
    with pytest.raises(pogc.PogError) as raised:
        pogc.compile_source(hostile_model("doc", C_COMMENT), "m/*/x.pog")
    [problem] = raised.value.diagnostics
    assert problem.code == "P701" and problem.span.line == 2 and problem.span.column == 23


def test_generated_python_compiles_and_imports_without_running_the_payload(hostile, tmp_path):
    for target in ("python", "bdsim"):
        for relative, text in pogc.generate(hostile, [target]).items():
            compile(text, relative, "exec")  # a payload that escaped would be a syntax error or a statement
            assert "\x00" not in text and "\u202e" not in text and "\r" not in text
    path = tmp_path / "hostile_sim.py"
    path.write_text(pogc.generate(hostile, ["python"])["hostile_sim.py"])
    spec = importlib.util.spec_from_file_location("hostile_sim", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)  # SystemExit(77/78/79) if a payload were live
    assert module.STATES == ("i", "v")


@pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler")
def test_generated_c_compiles_strictly_and_defines_nothing_of_the_payload(hostile, tmp_path):
    for relative, text in pogc.generate(hostile, ["c"]).items():
        (tmp_path / relative).write_text(text)
        assert "\x00" not in text and "\r" not in text
    for source in ("hostile.c", "hostile_run.c", "hostile_main.c"):
        built = subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-c", source],
                               cwd=tmp_path, capture_output=True, text=True)
        assert built.returncode == 0, built.stderr
    symbols = subprocess.run(["nm", "hostile.o"], cwd=tmp_path, capture_output=True, text=True).stdout
    assert "injected_symbol" not in symbols


def test_comment_payloads_stay_inside_their_comments(hostile):
    others = [name for name in all_target_names() if name not in ("python", "c")]  # those have tests of their own
    files = {path: text for path, text in pogc.generate(hostile, others).items() if isinstance(text, str)}
    assert {path.rsplit(".", 1)[-1] for path in files} >= {"m", "mdl", "xcos", "tex", "json", "svg", "py"}
    for relative, text in files.items():
        assert "\x00" not in text and "\u2028" not in text and "\r" not in text, relative
        if relative.endswith(".m"):
            # every line that mentions the payload is a comment (or the tail of one after a statement)
            for line in text.splitlines():
                if "disp(66)" in line or "SystemExit" in line:
                    assert "%" in line and line.index("%") < line.find("disp(66)" if "disp(66)" in line
                                                                       else "SystemExit"), line
        if relative.endswith(".xcos"):
            import xml.etree.ElementTree as ElementTree

            ElementTree.fromstring(text.encode())  # well-formed: no comment or instruction was closed early
        if relative.endswith(".tex"):
            for line in text.splitlines():
                assert "SystemExit" not in line or line.startswith("%"), line


def test_escaping_leaves_ordinary_text_alone():
    from pogc.targets import c, python, simulink, xcos

    text = "inlet pressure [Pa], at 20 °C; see eq. (6)"
    for escape in (python.comment, python.docstring, c.comment, simulink.comment, xcos.comment):
        assert escape(text) == text


# Every side effect a simulation could have outside its own memory, as Python's audit events name them.
_WATCHED = ("subprocess.Popen", "os.system", "os.exec", "os.posix_spawn", "os.spawn", "os.fork", "os.forkpty",
            "socket.__new__", "socket.connect", "socket.bind", "os.mkdir", "os.rename", "os.replace",
            "os.remove", "os.rmdir", "os.symlink", "os.link", "os.truncate", "os.chmod", "shutil.rmtree")
_WRITE_FLAGS = os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_APPEND | os.O_TRUNC
_effects: list | None = None  # None: not recording (an audit hook cannot be removed once added)


def _audit(event: str, args) -> None:
    if _effects is None:
        return
    if event == "open":
        path, mode, flags = (tuple(args) + (None, None, None))[:3]
        writes = isinstance(mode, str) and any(c in mode for c in "wax+")
        if writes or (isinstance(flags, int) and flags & _WRITE_FLAGS):
            _effects.append((event, path))
    elif event in _WATCHED:
        _effects.append((event, args[:2]))


sys.addaudithook(_audit)


def _inside(args, root: Path) -> bool:
    """Whether every path among an event's arguments is in `root` (a process or a socket has none)."""
    paths = [a for a in args if isinstance(a, (str, bytes, os.PathLike))]
    return bool(paths) and all(Path(os.fsdecode(a)).resolve().is_relative_to(root.resolve()) for a in paths)


def test_simulating_a_hostile_model_writes_only_into_the_cache_runs_no_process_and_opens_no_socket(
        hostile, tmp_path, monkeypatch):
    """The Python simulator is written once into the private cache (found by the model's key next time) and
    nothing else: no other file, no process, no socket."""
    global _effects
    cache = tmp_path / "cache"
    monkeypatch.setenv("POGC_CACHE_DIR", str(cache))
    _effects = []
    try:
        trajectory = pogc.simulate(hostile, "python", 0.01, 0.001, "midpoint")
        pogc.analyse(hostile, trajectory)
    finally:
        seen, _effects = _effects, None
    outside = [effect for effect in seen if not _inside(effect[1] if effect[0] != "open" else (effect[1],), cache)]
    assert outside == []
    assert any(event == "open" for event, _ in seen)  # the watch saw the cache being written
    assert np.ptp(trajectory.column("i")) > 0  # it did run
    _effects = []
    try:
        pogc.simulate(dataclasses.replace(hostile), "python", 0.01, 0.001, "midpoint")  # the same key, no memo
    finally:
        seen, _effects = _effects, None
    # the same model again: its simulator read from the cache, nothing written (the cache root is made if missing)
    assert all(event == "os.mkdir" and Path(args[0]) == cache for event, args in seen), seen


def test_the_side_effect_watch_sees_what_it_watches(tmp_path):
    global _effects
    _effects = []
    try:
        (tmp_path / "written").write_text("x")
        subprocess.run([sys.executable, "-c", "pass"], check=True)
        os.mkdir(tmp_path / "made")
    finally:
        seen, _effects = _effects, None
    assert [event for event, _ in seen] == ["open", "subprocess.Popen", "os.mkdir"]


def hostile_network(doc: str) -> str:
    return (f'model hostile "{doc}"\n'
            f'input V: across = 1 [V] "{doc}"\n'
            f'network circuit "{doc}" {{\n'
            f'    V                     (a, 0)  "{doc}"\n'
            f'    R: resistor(2)        (a, b)  "{doc}"\n'
            f'    C: capacitor(1)       (b, 0)  [V]  "{doc}"\n'
            f'}}\n')


@pytest.mark.parametrize("index", range(len(PAYLOADS)), ids=lambda k: f"payload{k}")
def test_a_hostile_network_stays_text_in_its_schematic_its_pog_and_the_terminal(index, capsys, tmp_path):
    """The network target's SVG is well-formed XML, its .pog compiles back to the same model with the same
    docs, and `derive --format pog` prints no control character, whatever the doc strings hold."""
    import xml.etree.ElementTree as ElementTree

    from pogc.front.cli import main

    model = pogc.compile_source(hostile_network(PAYLOADS[index]), "models/hostile.pog")
    files = pogc.generate(model, ["network"])
    assert set(files) == {"hostile_network.svg", "hostile_pog.pog"}
    ElementTree.fromstring(files["hostile_network.svg"].encode())
    svg = files["hostile_network.svg"]
    assert "\x00" not in svg and "\u2028" not in svg and "\r" not in svg
    # the .pog is the model's own language: its docs are the model's, written so that they read back the same
    again = pogc.compile_source(files["hostile_pog.pog"], "models/hostile.pog")
    assert again.states == model.states and again.block("R").doc == model.block("R").doc
    path = tmp_path / "hostile.pog"
    path.write_text(hostile_network(PAYLOADS[index]))
    assert main(["derive", str(path), "--format", "pog"]) == 0
    printed = capsys.readouterr().out
    assert not any(0 < ord(c) < 32 and c != "\n" or 0x7f <= ord(c) < 0xa0 for c in printed)
