"""The block diagrams (Simulink .mdl, bdsim) re-simulated, against the generated Python simulator."""

import importlib.util

import numpy as np
import pytest
import sympy as sp
from conftest import MODELS
from support.blocks import BlockSystem
from support.mdl import levels, parse_mdl, system_of, to_block_system

import pogc
from pogc.running.simulation import simulate_python
from pogc.semantics.names import identifier
from pogc.targets import render
from pogc.targets.block_diagram import build_diagram, diagram_name

CASES = [("rlc", 0.05), ("dc_motor", 0.05), ("drivetrain", 0.2), ("msd", 2.0), ("engine", 0.02),
         ("tank_orifice", 20.0), ("duffing", 5.0), ("friction_drive", 0.5), ("pendulum", 3.0),
         ("orifice_eq6", 0.05), ("ladder", 2e-3), ("engine_full", 0.02)]
# RK4 steps of the reference: 2000 hold each model's to 1e-7 of its range but the full engine's, whose valve
# lifts and orifice laws switch within a step (6e-7 of the range of a cylinder that hardly moves, against
# 16 000 steps); 8000 hold it to 1e-8
STEPS = {"engine_full": 8000}
# The diagram's own solver (DOP853) at rtol 1e-10 but the full engine's, whose runners, ports and air counts
# (#49 item 12) switch often enough that 1e-10 leaves its exhaust manifold 2.8e-6 of its small range off the
# reference; at 1e-12 2.3e-9
DIAGRAM_RTOL = {"engine_full": 1e-12}


def reference(model, t_end):
    """The generated Python simulator (RK4, 2000 steps), sampled at 21 times."""
    steps = STEPS.get(model.name, 2000)
    return simulate_python(model, t_end, t_end / steps, "rk4", {}, every=steps // 20)


def state_scales(model, integrators, expected) -> np.ndarray:
    """Each integrator's entries' largest magnitude along the reference: the absolute tolerance of the
    diagram's solver is relative to it (the full engine's masses are 1e-5 kg, whose 1e-10 kg would be
    a millionth of a cylinder's range)."""
    columns = {identifier(b.name): [s.name for s in model.checked.block(b.name).symbols] for b in model.space.blocks}
    columns.update({diagram_name(name): [name] for name in model.kinematic_states})
    return np.concatenate([[np.max(np.abs(expected.column(c))) for c in columns[name]] for name in integrators])


def load(stem):
    # the engine with ambient pressure as the zero of pressure: the same dynamics, whose 1e-4 pressure
    # swings are not lost against 1e5 in a double (see tests/test_simulators.py)
    return pogc.load(MODELS / f"{stem}.pog", **({"P_a": 0} if stem == "engine" else {}))


def moved(wanted):
    """Per column, how far the trajectory moves: the scale of an error that matters.

    Not its largest absolute value, which for a pressure near 1e5 swinging by
    1e-4 would let any error below 0.1 pass; a column that does not move is
    held to a billionth of its size.
    """
    return np.maximum(np.ptp(wanted, axis=0), np.maximum(1e-9 * np.max(np.abs(wanted), axis=0), 1e-12))


def compare(model, t_end, integrator_states, times, expected=None):
    expected = expected or reference(model, t_end)
    checked = 0
    for block in model.space.blocks:
        names = model.checked.block(block.name)
        columns = [s.name for s in names.symbols]
        wanted = np.column_stack([expected.column(c) for c in columns])
        got = integrator_states[identifier(block.name)].reshape(len(times), -1)  # the diagram's own name
        assert np.max(np.abs(got - wanted) / moved(wanted)) < 1e-6, block.name
        checked += 1
    assert checked == len(model.space.blocks)
    moving = [c for c in expected.columns[1:len(model.states) + 1] if np.ptp(expected.column(c)) > 0]
    assert moving, "the reference trajectory is constant: the comparison would prove nothing"


@pytest.mark.parametrize("stem,t_end", CASES)
def test_mdl_parses_back_connects_every_port_once_and_simulates_like_pogc(stem, t_end):
    model = load(stem)
    files = render(model, "simulink")
    blocks, lines, fcn = to_block_system(files[f"{stem}.mdl"], files[f"{stem}_init.m"])
    names = set(blocks)
    for source, _, target, _ in lines:
        assert source in names and target in names
    system = BlockSystem(blocks, lines, fcn)  # asserts every input port is connected exactly once
    times = np.linspace(0, t_end, 21)
    expected = reference(model, t_end)
    rtol = DIAGRAM_RTOL.get(stem, 1e-10)
    atol = rtol * np.maximum(state_scales(model, system.integrators, expected), 1e-12)
    compare(model, t_end, system.simulate(t_end, times, rtol=rtol, atol=atol), times, expected)


def test_an_if_is_a_switch_in_simulink_since_a_fcn_evaluates_both_branches():
    """Printed inline, `if(c, a, b)` is `(c)*(a) + (!(c))*(b)`: Simulink evaluates both, and the branch not
    taken is NaN where it is out of its domain (0*NaN is NaN).  The full engine's diagram was NaN at its
    initial state that way (issue #27); with Switch blocks every signal is finite there."""
    from support.mdl import MatlabExpression

    from pogc.targets import simulink
    from pogc.targets.block_diagram import build_diagram

    assert np.isnan(MatlabExpression("(u(1) > 0)*sqrt(u(1)) + (!(u(1) > 0))*0", fcn=True).evaluate({}, [-1.0]))
    model = load("engine_full")

    def derivative_at_start(diagram):
        context = simulink.simulink_context(diagram, "", "")
        files = {name: simulink.render_template(f"simulink/{template}", **context)
                 for name, template in (("mdl", "model.mdl.j2"), ("init", "init.m.j2"))}
        system = BlockSystem(*to_block_system(files["mdl"], files["init"]))
        return system.derivative(0.0, system.initial()), system

    inline, _ = derivative_at_start(build_diagram(model))
    assert not np.all(np.isfinite(inline))  # the failure, reproduced
    switched, system = derivative_at_start(build_diagram(model, "switch"))
    assert np.all(np.isfinite(switched))
    assert [kind for kind, _ in system.blocks.values()].count("switch") > 20


@pytest.mark.parametrize("stem", ["rlc", "engine", "ladder"])
def test_matlab_build_script_adds_the_same_blocks_and_lines_as_the_mdl(stem):
    model = pogc.load(MODELS / f"{stem}.pog")
    files = render(model, "simulink")
    script = files[f"{stem}_build.m"]
    added = [line for line in script.splitlines() if line.startswith("add_block(")]
    wired = [line for line in script.splitlines() if line.startswith("add_line(")]
    found = list(levels(system_of(parse_mdl(files[f"{stem}.mdl"]))))
    assert len(added) == sum(len(names) for _, names, _ in found)
    assert len(wired) == sum(len(lines) for _, _, lines in found)
    for where, names, lines in found:
        system = f"[sys '{where}']" if where else "sys"
        for name in names:
            assert f"[sys '{where}/{name}']" in script
        for source, port, target, target_port in lines:
            assert f"add_line({system}, '{source}/{port}', '{target}/{target_port}'" in script


def test_an_instance_of_two_blocks_or_more_is_a_simulink_subsystem():
    model = pogc.load(MODELS / "ladder.pog", N=3)
    files = render(model, "simulink")
    found = {where: names for where, names, _ in levels(system_of(parse_mdl(files["ladder.mdl"])))}
    assert set(found) == {"", "/cell_1", "/cell_2", "/cell_3"}
    assert {"cell_1", "cell_2", "cell_3", "load", "u_V"} <= set(found[""])
    assert {"cell_2_i", "cell_2_v", "cell_2_i_sum", "cell_2_in1", "cell_2_out1"} <= set(found["/cell_2"])
    import xml.etree.ElementTree as ET

    superblocks = ET.fromstring(render(model, "xcos")["ladder.xcos"]).iter("SuperBlock")
    assert sorted(b.get("value") for b in superblocks) == ["cell_1", "cell_2", "cell_3"]
    # the engine's instances are one block each (the library's `self` elements): no SubSystem
    engine = render(pogc.load(MODELS / "engine.pog"), "simulink")
    assert [where for where, _, _ in levels(system_of(parse_mdl(engine["engine.mdl"])))] == [""]


def _bdsim_available():
    import importlib.util
    return importlib.util.find_spec("bdsim") is not None


@pytest.mark.skipif(not _bdsim_available(), reason="bdsim is not installed (pip install bdsim)")
@pytest.mark.parametrize("stem,t_end", CASES)
def test_bdsim_script_runs_and_matches_pogc(stem, t_end, tmp_path):
    model = load(stem)
    (name, text), = render(model, "bdsim").items()
    (tmp_path / name).write_text(text)
    spec = importlib.util.spec_from_file_location(f"bd_{stem}", tmp_path / name)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    result = module.run(t_end=t_end, dt=t_end / 20)
    times = np.linspace(0, t_end, 21)
    compare(model, t_end, bdsim_states(result, build_diagram(model), times), times)


def bdsim_states(result, diagram, times) -> dict:
    """Each integrator's entries at `times`, from bdsim's result (its states in the integrators' order)."""
    states, offset = {}, 0
    for name in [b.name for b in diagram.blocks if b.kind == "integrator"]:
        width = diagram.block(name).width
        values = result.x[:, offset:offset + width]
        states[name] = np.array([np.interp(times, result.t, values[:, k]) for k in range(width)]).T
        offset += width
    return states


@pytest.mark.skipif(not _bdsim_available(), reason="bdsim is not installed (pip install bdsim)")
def test_a_diagram_with_switches_runs_in_bdsim_too(tmp_path):
    """bdsim's own diagram keeps Python's lazy `a if c else b`; its rule for a Switch block (every diagram
    target has one for each primitive) runs a diagram built with them, guarded branches and all."""
    from pogc.targets.bdsim import TARGET, bdsim_context
    from pogc.targets.templates import render_template

    model = load("orifice_eq6")
    diagram = build_diagram(model, "switch")
    assert any(b.kind == "switch" for b in diagram.blocks)
    text = render_template("bdsim/diagram.py.j2", **bdsim_context(diagram, TARGET.banner(model, ".py")))
    (tmp_path / "switched.py").write_text(text)
    spec = importlib.util.spec_from_file_location("switched", tmp_path / "switched.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    result = module.run(t_end=0.05, dt=0.05 / 20)
    times = np.linspace(0, 0.05, 21)
    compare(model, 0.05, bdsim_states(result, diagram, times), times)


def test_diagram_has_the_papers_three_kinds_of_block_per_dynamic_element():
    diagram = build_diagram(pogc.load(MODELS / "rlc.pog"))
    kinds = {b.name: b.kind for b in diagram.blocks}
    assert kinds["i"] == "integrator" and kinds["i_sum"] == "sum" and kinds["i_invL"] == "gain"
    assert kinds["i_R"] == "gain"
    assert diagram.block("i_sum").signs == "+--"  # V - v - R i
    assert diagram.block("i_invL").value == 1 / sp.Symbol("L", positive=True)


@pytest.mark.parametrize("stem", ["engine", "drivetrain", "rlc"])
def test_scheme_drawing_is_valid_svg_with_every_section_and_block(stem):
    import xml.etree.ElementTree as ET

    from pogc.targets.scheme import draw_scheme
    model = pogc.load(MODELS / f"{stem}.pog")
    svg = draw_scheme(model)
    root = ET.fromstring(svg)
    texts = [t.text for t in root.iter("{http://www.w3.org/2000/svg}text")]
    for section in model.graph.sections:
        assert section.label in texts
    for block in model.checked.blocks:
        if block.kind != "kinematic":
            assert any(t and t.startswith(block.name) for t in texts), block.name
    assert svg == draw_scheme(pogc.load(MODELS / f"{stem}.pog"))  # the same bytes every time


def test_engine_scheme_has_the_mechanical_branch_below_the_cylinders():
    import xml.etree.ElementTree as ET

    from pogc.targets.scheme import draw_scheme
    root = ET.fromstring(draw_scheme(pogc.load(MODELS / "engine.pog")))
    position = {t.text: (float(t.get("x")), float(t.get("y"))) for t in root.iter("{http://www.w3.org/2000/svg}text")}
    assert position["piston (gyrator)"][1] > position["P_c[n]"][1] + 150  # a row below
    assert position["11"][0] > position["6"][0]  # and starting at the cylinders' section


# ---- Xcos, simulated by Scilab --------------------------------------------------------------

XCOS_CASES = {"rlc": (0.05, 1e-5), "dc_motor": (0.05, 1e-5), "drivetrain": (0.2, 1e-5), "msd": (2.0, 1e-4),
              "engine": (0.02, 1e-5), "tank_orifice": (2.0, 1e-3), "duffing": (1.0, 1e-3),
              "friction_drive": (0.5, 1e-4), "pendulum": (1.0, 1e-3), "orifice_eq6": (0.05, 1e-5),
              "ladder": (0.02, 1e-6), "engine_full": (0.01, 2.5e-6)}
# Scilab's own error, as a share of the range moved: 1e-6 everywhere but on the tank, whose Torricelli law
# (`abs(u1)^(0.5)*sign(u1)` in an EXPRESSION block) Scilab integrates with a rate 1.75e-6 too high at any
# horizon (measured by this test: 1.7e-6 at t = 2 s and 20 s, with the diagram's 1e-10 tolerances); pogc's
# simulators hold the analytic solution to 1e-9 of the range there (tests/test_nonlinear.py)
XCOS_TOLERANCE = {"tank_orifice": 1e-5}


DIALOGS_PRINTED = ['function message(t), mprintf("POGC-DIALOG %s\\n", strcat(string(t), " | ")), endfunction',
                   'function messagebox(t, varargin), mprintf("POGC-DIALOG %s\\n", strcat(string(t), " | ")), '
                   'endfunction']


def _scilab_command():
    import shutil
    if shutil.which("scilab-adv-cli") and shutil.which("xvfb-run"):
        return ["xvfb-run", "-a", "scilab-adv-cli", "-nb", "-f"]
    return None


@pytest.fixture(scope="module")
def xcos_runs(tmp_path_factory):
    """Every model's .xcos imported and simulated by Scilab in one session; the states as CSV."""

    command = _scilab_command()
    if command is None:
        pytest.skip("Scilab and xvfb are not installed (apt-get install scilab xvfb)")
    directory = tmp_path_factory.mktemp("xcos")
    # a Scilab dialog (an erroneous block parameter) waits for a click that never comes: its text is printed
    script = ["loadXcosLibs(); loadScicos(); funcprot(0);", *DIALOGS_PRINTED]
    for stem, (t_end, _) in XCOS_CASES.items():
        model = load(stem)
        (name, text), = render(model, "xcos").items()
        (directory / name).write_text(text)
        # a Scilab error waits for input at its prompt: each model's run is caught, so that the session ends
        script.append("try")
        script.append(f'if ~importXcosDiagram("{directory / name}") then mprintf("IMPORT-FAILED {stem}\\n"); end')
        script.append(f'mprintf("POGC-BLOCKS {stem} %d\\n", length(scs_m.objs));')
        script.append(f"scs_m.props.tf = {t_end!r};")
        script.append("Info = scicos_simulate(scs_m, list(), 'nw');")
        for block in model.space.blocks:
            variable = f"x_{identifier(block.name)}"  # an instance's `cell_1.i` is Scilab's `x_cell_1_i`
            script.append(f'csvWrite([{variable}.time, {variable}.values], '
                          f'"{directory / f"{stem}__{block.name}.csv"}");')
        script.append(f'mprintf("POGC-DONE {stem}\\n");')
        script.append(f'catch\n mprintf("POGC-FAILED {stem}: %s\\n", lasterror());\nend')
    script.extend(_driven_engine(directory))
    script.append("exit;")
    (directory / "run.sce").write_text("\n".join(script) + "\n")
    return directory, _run_scilab([*command, str(directory / "run.sce")], 600)


# #49 item 5: the full engine's diagram driven through its throttle's block, as a user drives it, over the
# README's tip-in and tip-out (bench/xcos_drive.py prints the same comparison; Scilab takes about a minute)
DRIVEN_THROTTLE = "7 + 23*(min(max((u1 - 0.3)/0.05, 0), 1) - min(max((u1 - 1)/0.05, 0), 1))"
DRIVEN = "pwl(0:7, 0.3:7, 0.35:30, 1.0:30, 1.05:7)"
DRIVEN_T_END = 2.0


def _driven_model():
    return pogc.load(MODELS / "engine_full.pog")


def _driven_engine(directory) -> list[str]:
    from support.xcos_drive import drive_input

    model = _driven_model()
    (name, text), = render(model, "xcos").items()
    path = directory / f"driven_{name}"
    path.write_text(drive_input(text, "alpha", DRIVEN_THROTTLE))
    lines = ["try", f'if ~importXcosDiagram("{path}") then mprintf("IMPORT-FAILED driven\\n"); end',
             f"scs_m.props.tf = {DRIVEN_T_END!r};", "Info = scicos_simulate(scs_m, list(), 'nw');"]
    for block in model.space.blocks:
        variable = f"x_{identifier(block.name)}"
        lines.append(f'csvWrite([{variable}.time, {variable}.values], "{directory / f"driven__{block.name}.csv"}");')
    return lines + ['mprintf("POGC-DONE driven\\n");',
                    'catch\n mprintf("POGC-FAILED driven: %s\\n", lasterror());\nend']


def _run_scilab(command: list[str], timeout: float) -> str:
    """Its output; on a timeout the whole process group is killed (xvfb-run's Scilab outlived a plain
    timeout, which kills xvfb-run alone, and held on for the next session)."""
    import os
    import signal
    import subprocess

    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                               text=True, start_new_session=True)
    try:
        output, _ = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        output, _ = process.communicate()
        pytest.fail(f"Scilab did not finish in {timeout} s:\n{output[-3000:]}")
    return output


def test_the_full_engine_diagram_loads_in_scilab(xcos_runs):
    """Scilab 6.1.1 stopped at 190 bare `pi` (its constant is `%pi`) and at `atan2`, which the EXPRESSION block
    compiles but its dialog, evaluating the expression as Scilab first, does not know: each block's dialog
    is evaluated when a simulation starts, and a dialog's text is printed (`DIALOGS_PRINTED`).  Its run is
    compared in `test_xcos_diagram_simulated_by_scilab_matches_pogc`: an `if` is a SWITCH2_m block, so
    the branch not taken, NaN out of its domain, is not multiplied by 0 (issue #27, item 1)."""
    _, output = xcos_runs
    assert "POGC-DIALOG" not in output and "block parameters update" not in output, output[-3000:]
    assert int(output.split("POGC-BLOCKS engine_full ")[1].split()[0]) > 100, output[-3000:]


@pytest.mark.parametrize("stem", list(XCOS_CASES))
def test_xcos_diagram_simulated_by_scilab_matches_pogc(stem, xcos_runs):
    directory, output = xcos_runs
    assert f"POGC-DONE {stem}" in output and f"IMPORT-FAILED {stem}" not in output, output[-2000:]
    model = load(stem)
    t_end, dt = XCOS_CASES[stem]
    every = int(round(1e-3 / dt))
    expected = simulate_python(model, t_end, dt, "rk4", {}, every=every)
    grid = expected.column("t")
    compared = 0
    for block in model.space.blocks:
        data = np.loadtxt(directory / f"{stem}__{block.name}.csv", delimiter=",", ndmin=2)
        times, values = data[:, 0], data[:, 1:]
        index = {round(t / 1e-3): k for k, t in enumerate(times)}
        rows = [(k, index[round(t / 1e-3)]) for k, t in enumerate(grid) if round(t / 1e-3) in index]
        assert len(rows) >= 10
        columns = [s.name for s in model.checked.block(block.name).symbols]
        wanted = np.column_stack([expected.column(c) for c in columns])[[r for r, _ in rows]]
        got = values[[x for _, x in rows]]
        assert np.max(np.abs(got - wanted) / moved(wanted)) < XCOS_TOLERANCE.get(stem, 1e-6), block.name
        compared += int(np.ptp(wanted) > 0)
    assert compared > 0, "every compared trajectory is constant: a silent zero would pass"


def test_the_full_engines_xcos_diagram_follows_a_throttle_driven_through_its_block(xcos_runs):
    """#49 item 5: the fuel relay read `alpha` from the context, so a throttle driven through `u_alpha` (the
    diagram's only way to run a tip-in) cut the fuel at an open throttle once the engine passed 1300 rpm: 1479
    rpm against 1721 at 0.2 s.  Driven through the block (an EXPRESSION of the time in place of the constant)
    over the README's whole 2 s, every store is within 1e-5 of its range of pogc's run with the same signal
    (4.7e-6 measured, the first runner's flow), the tip-in's speed and the fuel cut after the tip-out alike."""
    from pogc.running.signals import parse_signal

    directory, output = xcos_runs
    assert "POGC-DONE driven" in output and "IMPORT-FAILED driven" not in output, output[-2000:]
    model = _driven_model()
    # the relay's condition switches inside a step as the throttle passes 8 degrees: RK4 needs 2.5e-7 s to be
    # within 1e-7 of the fuel's range (at 2.5e-6 s, 6e-5, and 6.8e-5 of the runners' over the manoeuvre)
    dt = 2.5e-7
    expected = pogc.simulate(model, "c", DRIVEN_T_END, dt, "rk4", {"alpha": parse_signal(DRIVEN, "--input")},
                             every=int(round(1e-3 / dt)))
    keys = {round(t / 1e-3): k for k, t in enumerate(expected.column("t"))}
    for block in model.space.blocks:
        data = np.loadtxt(directory / f"driven__{block.name}.csv", delimiter=",", ndmin=2)
        rows = [(keys[round(t / 1e-3)], k) for k, t in enumerate(data[:, 0]) if round(t / 1e-3) in keys]
        assert len(rows) >= 1900
        columns = [s.name for s in model.checked.block(block.name).symbols]
        wanted = np.column_stack([expected.column(c) for c in columns])[[r for r, _ in rows]]
        assert np.max(np.abs(data[[k for _, k in rows], 1:] - wanted) / moved(wanted)) < 1e-5, block.name
    t, speed, fuel = expected.column("t"), expected.column("speed_rpm"), expected.column("fuel")
    assert speed[np.searchsorted(t, 1.0)] > speed[0] + 500  # the tip-in, fuel on above 1300 rpm
    assert fuel[np.searchsorted(t, 1.0)] > 0.99 and fuel[-1] < 0.01  # cut after the tip-out


@pytest.mark.parametrize("text", ["u(1).*2", "u(1)./2", "u(1).^2", "max(u(1), 0)", "sign(u(1))", "[u(1); 1]"])
def test_the_mdl_reader_rejects_what_a_fcn_block_rejects(text):
    from support.mdl import MatlabExpression

    with pytest.raises(AssertionError):
        MatlabExpression(text, fcn=True)
    MatlabExpression("sgn(u(1))*abs(u(1))^2/2", fcn=True)  # and reads what it accepts


def test_min_and_max_reach_a_fcn_block_as_abs():
    import sympy as sp

    from pogc.targets.simulink import _fcn_matlab

    x = sp.Symbol("x", real=True)
    block = type("FcnBlock", (), {"args": (x,), "value": sp.Max(x, 0) + sp.Min(x, 1)})()
    text = _fcn_matlab(block)
    assert "max" not in text and "min" not in text and "abs" in text


def test_the_xcos_arctangent_is_atan2_in_every_quadrant_and_on_signed_zeros():
    """The EXPRESSION block's `atan2`, written with the one-argument `atan` both Scilab and the block know,
    evaluated here with IEEE doubles as the block's C evaluator does (`%pi` as pi, `atan` as arctan)."""
    import sympy as sp

    from pogc.targets.xcos import _scalar_scilab

    y, x = sp.symbols("y x", real=True)
    text = _scalar_scilab(sp.atan2(y, x))
    assert "atan2" not in text and "%pi" in text
    python = text.replace("%pi", "numpy.pi").replace("atan(", "numpy.arctan(")
    points = [(a, b) for a in (1.0, -1.0, 0.0, -0.0, 1e-300, -3.5) for b in (1.0, -1.0, 0.0, -0.0, 2e300, -0.25)
              if (a, b) not in ((0.0, 0.0),) and not (a == 0 and b == 0)]
    with np.errstate(divide="ignore", invalid="ignore"):
        for a, b in points:
            value = eval(python, {"numpy": np, "y": np.float64(a), "x": np.float64(b)})  # noqa: S307 (our output)
            assert value == pytest.approx(np.arctan2(a, b), rel=1e-15, abs=1e-300), (a, b)


def test_scilab_constants_are_its_own():
    import sympy as sp

    from pogc.targets.xcos import _scalar_scilab, _scilab

    x = sp.Symbol("x", real=True)
    assert _scilab(sp.pi / 4) == "%pi/4" and _scilab(sp.E) == "%e"
    assert _scalar_scilab(sp.pi * x) == "%pi*x"
    assert _scilab(sp.atan2(1, x)) == "atan(1, x)"  # evaluated by Scilab itself (a gain, the context)


def test_the_full_engines_scheme_draws_the_coupling_of_its_source_terms():
    """The gas path and the shaft were drawn unconnected: the crank torque is a source term on the shaft, and
    the combustion's rate reads the shaft speed.  Each is a dashed signal line between the two rows."""
    import xml.etree.ElementTree as ET

    from pogc.targets.scheme import draw_scheme
    root = ET.fromstring(draw_scheme(pogc.load(MODELS / "engine_full.pog")))
    svg = "{http://www.w3.org/2000/svg}"
    couplings = [p for p in root.iter(f"{svg}path") if p.get("class") == "coupling"]
    labels = sorted(t.text for t in root.iter(f"{svg}text") if t.get("class") == "coupling-text")
    assert len(couplings) == 2 and labels == ["source = tau_gas ← P_c", "source ← omega_m"]
    # a model without a source term draws none
    assert "coupling\"" not in draw_scheme(pogc.load(MODELS / "rlc.pog")).split("</style>")[1]
