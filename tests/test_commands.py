"""The commands table: a command is one module and one record; `--help` imports none of them; the lists
users read (the README, docs/design.md, the help) come from the tables."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from conftest import ROOT

from pogc.front.cli import main
from pogc.front.commands import COMMANDS, CommandInfo, find, register, unregister
from pogc.ground.methods import method_names
from pogc.targets import target_names

THROWAWAY = '''"""`pogc hello FILE`: a command of one module."""

from pogc.front.api import equilibrium

DESCRIPTION = "Say hello to a model's states."
EPILOG = "example:\\n  pogc hello models/rlc.pog"


def add_arguments(parser):
    parser.add_argument("file")
    parser.add_argument("--shout", action="store_true")


def run(args, invocation):
    model = invocation.compile(args.file, invocation.overrides(args))
    text = "hello " + ", ".join(equilibrium(model).states)
    print(text.upper() if args.shout else text)
    return 0
'''


@pytest.fixture
def throwaway_command(tmp_path, monkeypatch):
    (tmp_path / "throwaway_hello.py").write_text(THROWAWAY)
    monkeypatch.syspath_prepend(str(tmp_path))
    register(CommandInfo("hello", "say hello to the states", "throwaway_hello", ("hi",)))
    yield
    unregister("hello")
    sys.modules.pop("throwaway_hello", None)


def test_a_new_command_is_one_module_and_one_record(throwaway_command, capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    assert re.search(r"hello \(hi\)\s+say hello to the states", capsys.readouterr().out)
    with pytest.raises(SystemExit):
        main(["hello", "--help"])
    help_text = capsys.readouterr().out
    assert "Say hello to a model's states." in help_text and "--shout" in help_text and "--limit" in help_text
    assert main(["hi", "models/rlc.pog", "--shout"]) == 0
    assert capsys.readouterr().out == "HELLO I, V\n"
    assert main(["hello", "models/missing.pog"]) == 2  # the CLI's errors, exit codes and all
    assert "P501" in capsys.readouterr().err


def test_a_name_is_taken_once():
    with pytest.raises(ValueError, match="taken"):
        register(CommandInfo("draw", "another", "x", ("check",)))
    assert find("diagram") is COMMANDS["scheme"] and find("nothing") is None


def test_help_imports_no_command_and_no_numpy():
    probe = ("import contextlib, io, sys\nfrom pogc.front.cli import main\n"
             "with contextlib.redirect_stdout(io.StringIO()):\n"
             "    try:\n        main(['--help'])\n    except SystemExit:\n        pass\n"
             "print(sorted(m for m in sys.modules\n"
             "             if m.startswith('pogc.front.commands.') or m in ('numpy', 'pogc.front.api')))")
    result = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert result.returncode == 0, result.stderr
    shared = "['pogc.front.commands.invocation', 'pogc.front.commands.options']"  # shared, not commands
    assert result.stdout.strip() == shared


def test_the_readme_and_the_design_name_every_command_target_and_method():
    readme = (ROOT / "README.md").read_text()
    commands = readme[readme.index("## Commands"):]
    design = (ROOT / "docs" / "design.md").read_text()
    for name, info in COMMANDS.items():
        assert f"`pogc {name} " in commands, name
        assert f"commands/{info.module.rsplit('.', 1)[1]}.py" in design, name  # `import_.py`: `import` is a keyword
    (targets,) = re.findall(r"`pogc gen FILE… \[--target ([a-z0-9|-]+)\]", readme)
    assert targets.split("|") == [*target_names(), "all"]
    (methods,) = re.findall(r"\[--method ([a-z0-9|]+)\]", readme)
    assert tuple(methods.split("|")) == method_names()


def test_every_verb_of_the_command_line_is_a_function_of_the_api(tmp_path, capsys):
    """What a notebook gets from pogc.* is what the command prints or writes, number for number."""
    import json

    import numpy as np

    import pogc

    motor = pogc.load("models/dc_motor.pog")
    assert main(["equilibrium", "models/dc_motor.pog", "--input", "V=12", "--format", "json"]) == 0
    assert json.loads(capsys.readouterr().out)["states"] == pogc.equilibrium(motor, {"V": 12}).states
    assert main(["linearize", "models/dc_motor.pog", "--at", "equilibrium", "--input", "V=12", "--format",
                 "json"]) == 0
    assert json.loads(capsys.readouterr().out)["A"] == pogc.linearize(motor, "equilibrium", {"V": 12}).A.tolist()
    msd = pogc.load("models/msd.pog")
    table = tmp_path / "sweep.csv"
    assert main(["sweep", "models/msd.pog", "--t-end", "2", "--dt", "1e-3", "--grid", "c=0.1,0.5,1",
                 "--metric", "max:v", "--workers", "1", "-o", str(table)]) == 0
    swept = pogc.sweep(msd, 2.0, 1e-3, grid={"c": [0.1, 0.5, 1.0]}, metrics=["max:v"], workers=1)
    rows = np.loadtxt(table, delimiter=",", skiprows=1)
    assert np.array_equal(rows[:, 2], swept.values[:, 0]) and np.ptp(swept.values) > 1e-3  # the damping moved it
    drawing = tmp_path / "motor.svg"
    assert main(["scheme", "models/dc_motor.pog", "-o", str(drawing)]) == 0
    assert drawing.read_text() == pogc.scheme(motor, f"pogc scheme models/dc_motor.pog -o {drawing}")
    run = pogc.simulate(msd, "c", 2.0, 1e-3)  # measured: the default damping, 0.4
    truth = pogc.fit(pogc.load("models/msd.pog", c=0.3), run.data[::20, 0], {"v": run.column("v")[::20]}, ["c"],
                     1e-3)
    assert truth.names == ("c",) and abs(truth.estimates[0] - 0.4) < 1e-6
