"""#51 item 1: the JavaScript target, an ECMAScript module run under node, against the C library on every shipped
model (RK4: the same expressions in the same order, so the runs agree to the last bits that libm and V8's Math
may round apart)."""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest
from conftest import MODELS
from test_injection import hostile_model
from test_simulators import needs_cc

import pogc
from pogc.running.signals import Signal

NODE = shutil.which("node")
needs_node = pytest.mark.skipif(NODE is None, reason="node is not installed (apt-get install nodejs)")

STEMS = sorted(p.stem for p in MODELS.glob("*.pog"))
# (t_end, steps): long enough that every model moves, short enough for the suite
HORIZON = {"msd": (2.0, 2000), "drivetrain": (0.2, 2000), "tank_orifice": (20.0, 2000), "duffing": (5.0, 2000),
           "pendulum": (3.0, 2000), "friction_drive": (0.5, 2000), "engine_full": (0.02, 1000)}
# the full engine too (its valves, orifices and windows switch on comparisons of values that libm and V8 might
# round apart): 3e-14 of range over 0.02 s
TOLERANCE: dict[str, float] = {}

RUNNER = """
const [,, path, options] = process.argv;
const sim = await import(path);
const out = sim.simulate(JSON.parse(options));
process.stdout.write(JSON.stringify({columns: out.columns, rows: out.rows.map((r) => Array.from(r))}));
"""


def run_node(tmp_path, model, options: dict) -> tuple[list[str], np.ndarray]:
    (name, text), = pogc.generate(model, ["js"]).items()
    module = tmp_path / name
    module.write_text(text)
    runner = tmp_path / "run.mjs"
    runner.write_text(RUNNER)
    done = subprocess.run([NODE, str(runner), str(module), json.dumps(options)], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    result = json.loads(done.stdout)
    return result["columns"], np.array(result["rows"], dtype=float)


def _worst(got: np.ndarray, wanted: np.ndarray) -> float:
    scale = np.ptp(wanted, axis=0)
    scale = np.where(scale > 0, scale, np.maximum(np.abs(wanted).max(axis=0), 1e-300))
    return float(np.max(np.abs(got - wanted) / scale))


@needs_node
@needs_cc
@pytest.mark.parametrize("stem", STEMS)
def test_the_js_module_runs_rk4_as_the_c_library_does(tmp_path, stem):
    model = pogc.load(MODELS / f"{stem}.pog")
    t_end, steps = HORIZON.get(stem, (0.01, 1000))
    dt, every = t_end / steps, steps // 20
    columns, rows = run_node(tmp_path, model, {"tEnd": t_end, "dt": dt, "every": every})
    c = pogc.simulate(model, "c", t_end, dt, "rk4", every=every)
    assert tuple(columns) == c.columns and rows.shape == c.data.shape
    states = c.data[:, 1:1 + len(model.states)]
    assert np.max(np.ptp(states, axis=0)) > 0, "nothing moved: the comparison would prove nothing"
    assert _worst(rows, c.data) < TOLERANCE.get(stem, 1e-12)


@needs_node
@needs_cc
def test_a_driven_input_and_parameter_follow_their_signals_as_in_c(tmp_path):
    model = pogc.load(MODELS / "rlc.pog")
    signals = {"V": Signal((0.0, 0.002, 0.004), (0.0, 1.0, -0.5)), "R": Signal((0.0, 0.01), (10.0, 2.0))}
    js = {name: {"times": list(s.times), "values": list(s.values)} for name, s in signals.items()}
    columns, rows = run_node(tmp_path, model, {"tEnd": 0.01, "dt": 1e-5, "every": 50, "signals": js,
                                               "p": {"C": 2e-3}, "z0": [0.01, 0.0]})
    c = pogc.simulate(pogc.load(MODELS / "rlc.pog", C=2e-3), "c", 0.01, 1e-5, "rk4", signals, every=50,
                      initial=[0.01, 0.0])
    assert np.ptp(c.column("v")) > 0.01
    assert _worst(rows, c.data) < 1e-12


@needs_node
def test_the_module_refuses_what_is_no_run(tmp_path):
    model = pogc.load(MODELS / "rlc.pog")
    (name, text), = pogc.generate(model, ["js"]).items()
    (tmp_path / name).write_text(text)
    script = tmp_path / "bad.mjs"
    script.write_text(f"""
const sim = await import({json.dumps(str(tmp_path / name))});
const cases = [{{tEnd: 1, dt: 0.3}}, {{tEnd: 1, dt: 0.1, p: {{R: -1}}}}, {{tEnd: 1, dt: 0.1, p: {{Q: 1}}}},
               {{tEnd: 1, dt: 0.1, method: "euler"}},
               {{tEnd: 1, dt: 0.1, signals: {{W: {{times: [0], values: [1]}}}}}}];
for (const options of cases) {{
  try {{ sim.simulate(options); console.log("ran"); }} catch (error) {{ console.log(error.message); }}
}}
""")
    done = subprocess.run([NODE, str(script)], capture_output=True, text=True, timeout=60)
    lines = done.stdout.splitlines()
    assert done.returncode == 0 and len(lines) == 5 and "ran" not in lines, done.stdout + done.stderr
    assert "whole number of steps" in lines[0] and "declared positive" in lines[1] and "no parameter `Q`" in lines[2]
    assert "`euler`" in lines[3] and "no input or parameter `W`" in lines[4]


@needs_node
@pytest.mark.parametrize("name", ["models/hostile.pog", "m/*/x.pog", "models/evil\n//.pog"])
def test_model_text_stays_text_in_the_module(tmp_path, name):
    """A model's doc, units and file name are untrusted text: a doc that closes its string, a comment or a
    page's script runs nothing when node imports the module, and reads back as it was."""
    doc = '\\"; globalThis.pwned = 1; // </script><script>globalThis.pwned = 2</script> */ \u2028 x'
    model = pogc.compile_source(hostile_model(doc, "ohm"), name)
    (module_name, text), = pogc.generate(model, ["js"]).items()
    assert "</script>" not in text and "\u2028" not in text
    (tmp_path / module_name).write_text(text)
    script = tmp_path / "load.mjs"
    script.write_text(f"const sim = await import({json.dumps(str(tmp_path / module_name))});\n"
                      "console.log(JSON.stringify([sim.DOC, sim.SOURCE, sim.PARAM_DOCS, globalThis.pwned ?? null]));")
    done = subprocess.run([NODE, str(script)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    doc_read, source, param_docs, pwned = json.loads(done.stdout)
    assert pwned is None and doc_read == model.doc and source == model.file and param_docs[0] == model.doc


@needs_node
@needs_cc
@pytest.mark.parametrize("stem", STEMS)
def test_the_js_modules_adaptive_method_is_the_c_librarys(tmp_path, stem):
    """Dormand-Prince 5(4) with the C library's step control and dense output; a signal's point is landed on."""
    model = pogc.load(MODELS / f"{stem}.pog", **({"P_a": 0} if stem == "engine" else {}))
    t_end, _ = HORIZON.get(stem, (0.01, 1000))
    dt = t_end / 50
    options = {"tEnd": t_end, "dt": dt, "method": "adaptive", "rtol": 1e-8, "atol": 1e-10}
    signals = {}
    if model.inputs:  # a step in the first input at a fifth of the run
        level = float(model.input_defaults[model.space.inputs[0]].xreplace(model.defaults))
        signals = {model.inputs[0]: Signal((0.0, t_end / 5, t_end / 5), (level, level, 2 * level if level else 1.0))}
        options["signals"] = {name: {"times": list(s.times), "values": list(s.values)} for name, s in signals.items()}
    if stem == "engine":
        options["u"] = {"P_a": 0}
    columns, rows = run_node(tmp_path, model, options)
    c = pogc.simulate(model, "c", t_end, dt, "adaptive", signals, rtol=1e-8, atol=1e-10)
    assert rows.shape == c.data.shape
    assert np.max(np.ptp(c.data[:, 1:1 + len(model.states)], axis=0)) > 0
    assert _worst(rows, c.data) < ADAPTIVE_TOLERANCE.get(stem, 1e-10)


# the step control's pow(error, -0.2) is libm's in C and V8's in node: a step a rounding apart moves the run by
# the method's own sensitivity (measured: 0 on most models, 8e-12 on the Duffing oscillator; as between the C and
# Python simulators on the full engine, tests/test_c_library.py)
ADAPTIVE_TOLERANCE = {"engine_full": 5e-6}


NONLINEAR = [stem for stem in STEMS if pogc.load(MODELS / f"{stem}.pog").space.nonlinear is not None]
IMPLICIT = [(stem, "midpoint") for stem in STEMS] + [(stem, "gradient") for stem in NONLINEAR]
# Newton's iterations stop at a change relative to the state's size, and libm and V8 round apart: a stop an
# iteration apart is below the tolerance of the step (as between the C and Python simulators)
IMPLICIT_TOLERANCE = {"engine_full": 5e-6}


@needs_node
@needs_cc
@pytest.mark.parametrize("stem, method", IMPLICIT)
def test_the_js_modules_implicit_methods_are_the_c_librarys(tmp_path, stem, method):
    """The midpoint rule (a linear solve on a linear scheme, Newton's method on a nonlinear one) and the discrete
    gradient, with their books, as in the C library: its energy balance closed to rounding on a linear scheme."""
    model = pogc.load(MODELS / f"{stem}.pog", **({"P_a": 0} if stem == "engine" else {}))
    t_end, steps = HORIZON.get(stem, (0.01, 1000))
    if stem == "engine_full":
        t_end, steps = 1e-3, 100  # Newton on 21 states: a millisecond, as tests/test_c_library.py runs it
    dt, every = t_end / steps, max(steps // 20, 1)
    options = {"tEnd": t_end, "dt": dt, "every": every, "method": method}
    if stem == "engine":
        options["u"] = {"P_a": 0}
    columns, rows = run_node(tmp_path, model, options)
    c = pogc.simulate(model, "c", t_end, dt, method, every=every)
    assert np.max(np.ptp(c.data[:, 1:1 + len(model.states)], axis=0)) > 0
    assert _worst(rows, c.data) < IMPLICIT_TOLERANCE.get(stem, 1e-10)
    if stem not in NONLINEAR:
        energy, supplied, dissipated = (rows[:, columns.index(name)] for name in ("E", "W_in", "W_diss"))
        assert np.max(np.abs(energy - energy[0] - supplied + dissipated)) < 1e-9 * np.max(np.abs(energy))
