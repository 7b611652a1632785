"""The FMI 3.0 unit (`--target fmu3`, #49 item 1): validated by fmpy against the FMI 3.0 schema, simulated by
fmpy's FMI 3 support in Co-Simulation (equal to pogc's RK4 at the same step) and Model Exchange (CVode
following pogc's adaptive run), with the FMI 2.0 unit's nominals, event indicators, signed parameters' `min`
and units; its C interface built against the standard's own headers."""

from __future__ import annotations

import io
import os
import shutil
import subprocess
import xml.etree.ElementTree as ElementTree
import zipfile
from pathlib import Path

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import simulate_fmu  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402
from test_fmu import MODELS, ROOT, RUNS, assert_co_simulation_is_pogc_rk4  # noqa: E402

import pogc  # noqa: E402
from pogc.targets.fmu import event_indicators  # noqa: E402

pytestmark = pytest.mark.skipif(shutil.which("cc") is None and not os.environ.get("CC"), reason="no C compiler")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """Every model's FMI 3.0 unit, built once for the module."""
    directory = tmp_path_factory.mktemp("fmu3")
    models = {name: pogc.load(ROOT / "models" / name) for name in MODELS}
    paths = {}
    for name, model in models.items():
        paths[name] = directory / f"{model.name}_fmi3.fmu"
        paths[name].write_bytes(pogc.generate(model, ["fmu3"])[f"{model.name}_fmi3.fmu"])
    return models, paths


@pytest.mark.parametrize("name", MODELS)
def test_fmpy_validates_the_fmi3_unit_of_every_model(built, name):
    _, fmus = built
    assert validate_fmu(str(fmus[name])) == []
    description = fmpy.read_model_description(str(fmus[name]))
    assert description.fmiVersion == "3.0"
    assert description.modelExchange is not None and description.coSimulation is not None


@pytest.mark.parametrize("name", MODELS)
def test_fmi3_co_simulation_equals_pogc_rk4_with_the_same_step(built, name):
    models, fmus = built
    assert_co_simulation_is_pogc_rk4(models[name], fmus[name], *RUNS[name])


@pytest.mark.parametrize("name", ["msd.pog", "duffing.pog", "engine.pog", "dc_motor.pog", "tank_orifice.pog"])
def test_fmi3_model_exchange_with_cvode_follows_pogc_adaptive(built, name):
    models, fmus = built
    model = models[name]
    t_end, dt = RUNS[name]
    every = 10
    ours = pogc.simulate(model, "c", t_end, dt * every, "adaptive", rtol=1e-12)
    state = (model.states + model.kinematic_states)[-1] if name != "engine.pog" else "omega_m"
    theirs = simulate_fmu(str(fmus[name]), fmi_type="ModelExchange", solver="CVode", stop_time=t_end,
                          output_interval=dt * every, relative_tolerance=1e-10, output=[state])
    column = ours.column(state)
    spread = float(np.ptp(column))
    assert spread > 0 and len(theirs) == len(column)
    assert np.max(np.abs(theirs[state] - column)) <= 1e-6 * spread


def test_fmi3_takes_parameters_inputs_and_the_midpoint_rule(built):
    _, fmus = built
    model = pogc.load(ROOT / "models" / "msd.pog", c=2.0, F=3.0)
    ours = pogc.simulate(model, "c", 2.0, 1e-3, "midpoint")
    theirs = simulate_fmu(str(fmus["msd.pog"]), fmi_type="CoSimulation", stop_time=2.0, output_interval=1e-3,
                          start_values={"c": 2.0, "F": 3.0, "pogc.method": 1}, output=["v", "F_k"])
    for state in ("v", "F_k"):
        column = ours.column(state)
        assert np.ptp(column) > 0
        assert np.max(np.abs(theirs[state] - column)) <= 1e-10 * np.ptp(column)


def _description(built, name) -> ElementTree.Element:
    _, fmus = built
    with zipfile.ZipFile(fmus[name]) as archive:
        return ElementTree.fromstring(archive.read("modelDescription.xml"))


def test_fmi3_has_the_fmi2_units_nominals_indicators_and_signs(built):
    root = _description(built, "engine_full.pog")
    model = pogc.load(ROOT / "models" / "engine_full.pog")
    variables = {v.get("name"): v for v in root.find("ModelVariables")}
    nominals = [float(variables[name].get("nominal")) for name in model.states + model.kinematic_states]
    assert nominals == pytest.approx(list(model.nominal_sizes), rel=1e-15) and min(nominals) < 1e-3
    structure = root.find("ModelStructure")
    indicators = [e.get("valueReference") for e in structure if e.tag == "EventIndicator"]
    assert len(indicators) == len(event_indicators(model)) > 0
    assert all(variables_by_vr(root)[vr].get("causality") == "local" for vr in indicators)
    signed = [p.name for p in model.param_records if p.sign in ("positive", "nonnegative")]
    assert signed and all(variables[name].get("min") == "0.0" for name in signed)
    units = {u.get("name") for u in root.iter("Unit")}
    assert "Pa" in units and not [u for u in units if ("*" in u or "^" in u) and "(" not in u]  # Modelica's
    assert variables["time"].get("causality") == "independent"
    references = [v.get("valueReference") for v in root.find("ModelVariables")]
    assert len(references) == len(set(references))  # unique across types, as FMI 3.0 asks


def variables_by_vr(root) -> dict[str, ElementTree.Element]:
    return {v.get("valueReference"): v for v in root.find("ModelVariables")}


def test_the_fmi3_interface_builds_against_the_standards_headers(built, tmp_path):
    headers = Path(fmpy.__file__).parent / "c-code"
    assert (headers / "fmi3Functions.h").exists()
    _, fmus = built
    with zipfile.ZipFile(fmus["engine_full.pog"]) as archive:
        for name in archive.namelist():
            if name.startswith("sources/"):
                (tmp_path / Path(name).name).write_bytes(archive.read(name))
    compiler = os.environ.get("CC") or "cc"
    result = subprocess.run([compiler, "-std=c99", "-Wall", "-Wextra", "-Werror", "-DPOGC_FMI3_HEADERS",
                             f"-I{headers}", "-c", "fmi3.c", "-o", "fmi3.o"], cwd=tmp_path, capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stderr[-3000:]


def test_the_fmi3_unit_is_the_same_bytes_on_every_build():
    model = pogc.load(ROOT / "models" / "rlc.pog")
    first = pogc.generate(model, ["fmu3"])["rlc_fmi3.fmu"]
    assert pogc.generate(model, ["fmu3"])["rlc_fmi3.fmu"] == first
    with zipfile.ZipFile(io.BytesIO(first)) as archive:
        assert "binaries/x86_64-linux/rlc.so" in archive.namelist() or os.uname().machine != "x86_64"


def test_hostile_text_stays_inside_the_fmi3_model_description():
    """The FMI 3.0 description and interface carry model text as the FMI 2.0 ones do: a doc string that closes
    a comment, a string or an element stays text (well-formed XML, the C built with no injected symbol)."""
    from test_injection import PAYLOADS, hostile_model

    for k, doc in enumerate(PAYLOADS):
        model = pogc.compile_source(hostile_model(doc, "ohm"), "m/*/x.pog")
        data = pogc.generate(model, ["fmu3"])["hostile_fmi3.fmu"]
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            root = ElementTree.fromstring(archive.read("modelDescription.xml"))  # well-formed
            binaries = [archive.read(n) for n in archive.namelist() if n.startswith("binaries/")]
        described = [v.get("description") for v in root.find("ModelVariables") if v.get("name") == "R"]
        assert described and "\x00" not in described[0], k
        assert all(b"injected_symbol" not in binary for binary in binaries), k
