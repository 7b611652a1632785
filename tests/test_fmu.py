"""The FMU target against fmpy: validation, Co-Simulation and Model Exchange runs against pogc's own simulator."""

import io
import os
import shutil
import subprocess
import xml.etree.ElementTree as ElementTree
import zipfile
from pathlib import Path

import numpy as np
import pytest

import pogc
from pogc.front.cli import main
from pogc.ground.units import in_modelica_spelling
from pogc.ground.units import parse as parse_units

fmpy = pytest.importorskip("fmpy")
from fmpy import simulate_fmu  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
MODELS = sorted(p.name for p in (ROOT / "models").glob("*.pog"))
pytestmark = pytest.mark.skipif(shutil.which("cc") is None and not os.environ.get("CC"), reason="no C compiler")

# (model, t_end, dt): every model with a step pogc's RK4 is stable at
RUNS = {"engine.pog": (0.01, 1e-5), "engine_circuit.pog": (0.01, 1e-5), "engine_full.pog": (0.01, 2e-5),
        "msd.pog": (2.0, 1e-3), "rlc.pog": (0.02, 1e-5), "dc_motor.pog": (0.5, 1e-4),
        "drivetrain.pog": (1.0, 1e-3), "ladder.pog": (0.01, 1e-6), "duffing.pog": (5.0, 1e-3),
        "pendulum.pog": (3.0, 1e-3), "friction_drive.pog": (2.0, 1e-3), "tank_orifice.pog": (20.0, 1e-2),
        "orifice_eq6.pog": (0.05, 1e-5)}


def _fmu(model, directory: Path) -> Path:
    path = directory / f"{model.name}.fmu"
    path.write_bytes(pogc.generate(model, ["fmu"])[f"{model.name}.fmu"])
    return path


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """Every model's FMU, built once for the module."""
    directory = tmp_path_factory.mktemp("fmu")
    models = {name: pogc.load(ROOT / "models" / name) for name in MODELS}
    return models, {name: _fmu(model, directory) for name, model in models.items()}


def _scale(values: np.ndarray) -> float:
    spread = float(np.ptp(values))
    assert spread > 0, "nothing moved: the comparison would prove nothing"
    return spread


@pytest.mark.parametrize("name", MODELS)
def test_fmpy_validates_the_fmu_of_every_model(built, name):
    _, fmus = built
    assert validate_fmu(str(fmus[name])) == []


def test_every_model_has_a_comparison_run():
    assert sorted(RUNS) == MODELS


@pytest.mark.parametrize("name", MODELS)
def test_co_simulation_equals_pogc_rk4_with_the_same_step(built, name):
    models, fmus = built
    assert_co_simulation_is_pogc_rk4(models[name], fmus[name], *RUNS[name])


def assert_co_simulation_is_pogc_rk4(model, fmu: Path, t_end: float, dt: float) -> None:
    """The FMU's Co-Simulation, one step per communication step, is pogc's RK4 (`test_fmu3` asks it too)."""
    ours = pogc.simulate(model, "c", t_end, dt, "rk4")
    names = list(model.states + model.kinematic_states)
    theirs = simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=t_end, output_interval=dt,
                          start_values={"pogc.max_step": dt}, output=names)  # one step per communication step
    assert len(theirs) == len(ours.data)
    moved = False
    for state in names:
        column = ours.column(state)
        spread = float(np.ptp(column))
        moved = moved or spread > 0
        assert np.max(np.abs(theirs[state] - column)) <= 1e-8 * max(spread, 1e-300) + 1e-12 * np.max(np.abs(column))
    assert moved


def test_co_simulation_takes_parameters_inputs_and_the_midpoint_rule(built):
    models, fmus = built
    model = pogc.load(ROOT / "models" / "msd.pog", c=2.0, F=3.0)
    ours = pogc.simulate(model, "c", 2.0, 1e-3, "midpoint")
    theirs = simulate_fmu(str(fmus["msd.pog"]), fmi_type="CoSimulation", stop_time=2.0, output_interval=1e-3,
                          start_values={"c": 2.0, "F": 3.0, "pogc.method": 1}, output=["v", "F_k"])
    for state in ("v", "F_k"):
        assert np.max(np.abs(theirs[state] - ours.column(state))) <= 1e-10 * _scale(ours.column(state))


def test_co_simulation_subdivides_a_long_communication_step(built):
    models, fmus = built
    ours = pogc.simulate(models["msd.pog"], "c", 2.0, 1e-3, "rk4")
    theirs = simulate_fmu(str(fmus["msd.pog"]), fmi_type="CoSimulation", stop_time=2.0, output_interval=1e-2,
                          start_values={"pogc.max_step": 1e-3}, output=["v"])
    assert np.max(np.abs(theirs["v"] - ours.column("v")[::10])) <= 1e-10 * _scale(ours.column("v"))


@pytest.mark.parametrize("name", ["msd.pog", "duffing.pog", "engine.pog"])
def test_model_exchange_with_cvode_follows_pogc_adaptive(built, name):
    models, fmus = built
    model = models[name]
    t_end, dt = RUNS[name]
    every = 10
    ours = pogc.simulate(model, "c", t_end, dt * every, "adaptive")
    state = (model.states + model.kinematic_states)[-1] if name != "engine.pog" else "omega_m"
    theirs = simulate_fmu(str(fmus[name]), fmi_type="ModelExchange", solver="CVode", stop_time=t_end,
                          output_interval=dt * every, relative_tolerance=1e-10, output=[state])
    # CVode's own tolerance bounds the agreement: the check is that ME serves the same derivatives
    assert np.max(np.abs(theirs[state] - ours.column(state))) <= 1e-5 * _scale(ours.column(state))


def test_model_description_lists_every_variable_with_units_and_descriptions(built):
    models, fmus = built
    model = models["engine.pog"]
    with zipfile.ZipFile(fmus["engine.pog"]) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
        listed = set(archive.namelist())
    variables = {v.get("name"): v for v in root.iter("ScalarVariable")}
    causality = {name: v.get("causality") for name, v in variables.items()}
    assert {n for n, c in causality.items() if c == "input"} == set(model.inputs)
    assert {n for n, c in causality.items() if c == "parameter"} == {p.name for p in model.param_records} | {
        "pogc.max_step", "pogc.method"}
    assert {f"der({s})" for s in model.states + model.kinematic_states} <= set(variables)
    for record in model.param_records:  # each unit as Modelica spells it, the convention of FMI's importers
        variable = variables[record.name]
        assert variable.find("Real").get("unit", "") == in_modelica_spelling(record.unit)
        assert variable.get("description", "") == record.doc
    units = {u.get("name") for u in root.iter("Unit")}
    assert {in_modelica_spelling(p.unit) for p in model.param_records if p.unit} <= units
    assert {"Ohm", "m3/s", "m3/Pa"} <= units and not {"ohm", "m^3/s"} & units
    assert {"sources/engine.c", "sources/engine.h", "sources/fmi2.c", "binaries/linux64/engine.so"} <= listed


@pytest.mark.parametrize("name", MODELS)
def test_every_fmu_unit_reads_back_as_its_base_units_say(built, name):
    """#49 item 4: the names are Modelica's (`N.m`, `kg.m2`, `Ohm`), and pogc reads each back to the exponents
    and factor its BaseUnit gives."""
    _, fmus = built
    with zipfile.ZipFile(fmus[name]) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
    written = [(u.get("name"), u.find("BaseUnit")) for u in root.iter("Unit")]
    assert written and all("*" not in n and "^" not in n for n, _ in written if "(" not in n)
    parsed = parse_units([n for n, _ in written])
    for unit_name, base in written:
        if base is None:
            continue
        unit = parsed[unit_name]
        exponents = dict(zip(("kg", "m", "s", "A", "K", "mol", "cd"), unit.dimension))
        assert all(int(base.get(k, "0")) == e for k, e in exponents.items()), unit_name
        assert float(base.get("factor", "1")) == pytest.approx(float(unit.factor), rel=1e-15), unit_name


def test_the_fmu_is_the_same_bytes_on_every_build():
    model = pogc.load(ROOT / "models" / "rlc.pog")
    assert pogc.generate(model, ["fmu"]) == pogc.generate(model, ["fmu"])


def test_the_sources_build_against_the_standard_headers_and_export_only_fmi(built, tmp_path):
    _, fmus = built
    headers = Path(fmpy.__file__).parent / "c-code"
    with zipfile.ZipFile(fmus["duffing.pog"]) as archive:
        archive.extractall(tmp_path)
    sources = sorted(str(p) for p in (tmp_path / "sources").glob("*.c"))
    library = tmp_path / "standard.so"
    built_ = subprocess.run(["cc", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-shared", "-fPIC",
                             "-fvisibility=hidden", "-DPOGC_FMI2_HEADERS", f"-I{headers}", f"-I{tmp_path / 'sources'}",
                             "-o", str(library), *sources, "-lm"], capture_output=True, text=True)
    assert built_.returncode == 0, built_.stderr
    for binary in (library, tmp_path / "binaries" / "linux64" / "duffing.so"):
        exported = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True,
                                  text=True).stdout.split()
        functions = {word for word in exported if word.startswith("fmi2")}
        assert len(functions) == 44  # FMI 2.0's common, Model Exchange and Co-Simulation functions
        assert not [word for word in exported if word.startswith("duffing_")]


def test_gen_writes_the_fmu_and_replaces_only_its_own(tmp_path, capsys):
    assert main(["gen", "models/rlc.pog", "--target", "fmu", "-o", str(tmp_path)]) == 0
    first = (tmp_path / "rlc.fmu").read_bytes()
    assert main(["gen", "models/rlc.pog", "--target", "fmu", "-o", str(tmp_path)]) == 0  # its own: replaced
    assert (tmp_path / "rlc.fmu").read_bytes() == first
    (tmp_path / "rlc.fmu").write_bytes(b"PK\x03\x04 a user's zip")
    assert main(["gen", "models/rlc.pog", "--target", "fmu", "-o", str(tmp_path)]) == 2
    assert (tmp_path / "rlc.fmu").read_bytes() == b"PK\x03\x04 a user's zip"
    assert "Traceback" not in capsys.readouterr().err


def test_target_all_leaves_the_fmu_out():
    model = pogc.load(ROOT / "models" / "rlc.pog")
    assert not [name for name in pogc.generate(model, ["all"]) if name.endswith(".fmu")]


def test_hostile_text_stays_inside_the_model_description(tmp_path):
    from test_injection import PAYLOADS, hostile_model

    for k, doc in enumerate(PAYLOADS):
        model = pogc.compile_source(hostile_model(doc, "ohm"), "m/*/x.pog")  # a hostile unit is P701 (test_injection)
        data = pogc.generate(model, ["fmu"])["hostile.fmu"]
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            root = ElementTree.fromstring(archive.read("modelDescription.xml"))  # well-formed
            binary = archive.read("binaries/linux64/hostile.so")
        descriptions = [v.get("description") for v in root.iter("ScalarVariable") if v.get("name") == "R"]
        assert descriptions and "\x00" not in descriptions[0], k
        # a doc string's lines are lines there too (`&#10;`), not an escape an importer shows as text
        read = next(p.doc for p in model.param_records if p.name == "R")  # the string literal as read
        assert ("\n" in descriptions[0]) == ("\n" in read) and "\\x0a" not in descriptions[0], k
        assert b"injected_symbol" not in binary


def test_no_model_name_can_take_an_fmu_variable_name(compile_text):
    for text, clash in (("input V: across = 1\nblock y_V: dynamic(1, 1, state = through)\n"
                         "chain { V -> (1) y_V (2) <- 0 }\n", "y_V"),
                        ("input V: across = 1\nblock pogc: dynamic(1, 1, state = through)\n"
                         "chain { V -> (1) pogc (2) <- 0 }\n", "pogc")):
        with pytest.raises(pogc.PogError) as raised:
            compile_text("model clash\n" + text)
        assert [d.code for d in raised.value.diagnostics] in (["P202"], ["P203"])
        assert raised.value.diagnostics[0].span.line == 3, clash


def _description(model) -> ElementTree.Element:
    with zipfile.ZipFile(io.BytesIO(pogc.generate(model, ["fmu"])[f"{model.name}.fmu"])) as archive:
        return ElementTree.fromstring(archive.read("modelDescription.xml"))


def test_the_guid_does_not_depend_on_how_the_path_was_spelled(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    guids = {_description(pogc.load(path)).get("guid")
             for path in ("models/rlc.pog", "./models/rlc.pog", str(ROOT / "models" / "rlc.pog"))}
    assert len(guids) == 1
    changed = _description(pogc.load("models/rlc.pog", R=3.5)).get("guid")
    assert changed not in guids  # what the FMU computes still changes it


def test_states_carry_nominal_values_and_signal_inputs_a_zero_conjugate_output():
    """The full engine's cylinder masses are about 1e-5 kg: with a nominal of 1 an importer's absolute tolerance
    was rtol x 1.  And `alpha` (a throttle angle) and `burn` are signals: B'x has no entry for them, and their
    y is 0, an output as in every other target (#49 item 6), described as such."""
    model = pogc.load(ROOT / "models" / "engine_full.pog")
    root = _description(model)
    variables = {v.get("name"): v for v in root.iter("ScalarVariable")}
    nominals = {name: float(variables[name][0].get("nominal")) for name in model.states + model.kinematic_states}
    assert all(value > 0 for value in nominals.values())
    assert min(nominals.values()) < 1e-3 and max(nominals.values()) > 10  # the states' own sizes, not 1
    start = pogc.simulate(model, "python", 1e-6, 1e-6, "rk4")  # its first row: the initial state
    for name in model.states:  # the cylinders' too, whose initial masses read the model's `fn volume`
        if name.startswith("runner["):  # a flow that starts at rest declares its size, `nominal = 0.02 [kg/s]`
            assert nominals[name] == 0.02 and start.column(name)[0] == 0, name
        else:
            assert nominals[name] == pytest.approx(abs(start.column(name)[0]), rel=1e-12), name
    outputs = [name for name, v in variables.items() if v.get("causality") == "output"]
    assert {"y_alpha", "y_burn", "y_tau_load"} <= set(outputs)
    assert variables["y_alpha"].get("description").startswith("0: input alpha is a signal at no power port")


def test_the_nominals_reach_an_importer(tmp_path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model

    model = pogc.load(ROOT / "models" / "engine_full.pog")
    path = tmp_path / "engine_full.fmu"
    path.write_bytes(pogc.generate(model, ["fmu"])["engine_full.fmu"])
    description = read_model_description(str(path))
    unzipped = extract(str(path))
    fmu = FMU2Model(guid=description.guid, unzipDirectory=unzipped,
                    modelIdentifier=description.modelExchange.modelIdentifier, instanceName="nominals")
    import ctypes

    count = len(model.states) + len(model.kinematic_states)
    buffer = (ctypes.c_double * count)()
    fmu.instantiate()
    try:
        fmu.getNominalsOfContinuousStates(buffer, count)
    finally:
        fmu.freeInstance()
    reported = list(buffer)
    declared = [float(v.nominal) for v in description.modelVariables if v.name in model.states + model.kinematic_states]
    assert reported == declared


def _on_grid(times: np.ndarray, interval: float, count: int) -> np.ndarray:
    """The rows of fmpy's result at the output times: it also records a row on each side of an event."""
    steps = np.round(times / interval)
    last = {int(k): i for i, (k, t) in enumerate(zip(steps, times)) if abs(t - k * interval) < 1e-12}
    return np.array([last[k] for k in range(count)])


def test_event_indicators_are_the_differences_of_the_laws_comparisons(tmp_path):
    """orifice_eq6's flow switches with the sign of p_1 - p_2 and at two pressure ratios: three indicators,
    which the importer reads as the FMU computes them; a model without a comparison has none."""
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Model

    from pogc.targets.fmu import event_indicators

    model = pogc.load(ROOT / "models" / "orifice_eq6.pog")
    indicators = event_indicators(model)
    assert len(indicators) == 3 and str(indicators[0]) == "p_1 - p_2"
    assert int(_description(model).get("numberOfEventIndicators")) == 3
    assert _description(pogc.load(ROOT / "models" / "rlc.pog")).get("numberOfEventIndicators") == "0"
    path = tmp_path / "orifice_eq6.fmu"
    path.write_bytes(pogc.generate(model, ["fmu"])["orifice_eq6.fmu"])
    description = read_model_description(str(path))
    fmu = FMU2Model(guid=description.guid, unzipDirectory=extract(str(path)),
                    modelIdentifier=description.modelExchange.modelIdentifier, instanceName="events")
    import ctypes

    states, values = (ctypes.c_double * 2)(), (ctypes.c_double * 3)()
    fmu.instantiate()
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.getContinuousStates(states, 2)
        fmu.getEventIndicators(values, 3)
    finally:
        fmu.freeInstance()
    p_1, p_2 = (states[model.states.index(name)] for name in ("p_1", "p_2"))
    assert values[0] == p_1 - p_2 != 0


def test_model_exchange_on_the_full_engine_within_its_range(tmp_path):
    """CVode at rtol 1e-9 against pogc's adaptive run at rtol 1e-12, as a share of each state's range over
    0.05 s: 3.0e-4 with every nominal 1, 1.9e-5 with the cylinders' nominals 1 (their initial masses read
    a `fn` the nominal did not inline), 1.6e-6 with fmpy's absolute tolerance (rtol * nominal) and 6.7e-7
    with the one FMI 2.0 suggests (rtol * nominal * 0.01); python bench/fmu_me.py prints the same figures.
    Since the engine breathes through runners (#49 item 12) 2.9e-6 (the first runner's flow, a nominal of
    0.02 kg/s) and 7.6e-7.  The nominals stay the states' sizes, as FMI defines them: how an importer uses them
    is its own."""
    from support.fmi import with_fmi_absolute_tolerance

    from pogc.running.simulation import c_library, columns_of

    model = pogc.load(ROOT / "models" / "engine_full.pog")
    path = tmp_path / "engine_full.fmu"
    path.write_bytes(pogc.generate(model, ["fmu"])["engine_full.fmu"])
    params = np.array([[float(p.default) for p in model.param_records]])
    reference = c_library(model).run_batch(0.05, 1e-4, "adaptive", params, rtol=1e-12, atol=1e-16)[0]
    columns = list(columns_of(model))
    for goal, instance in ((5e-6, None), (1e-6, with_fmi_absolute_tolerance(path, tmp_path / "unpacked"))):
        try:
            result = simulate_fmu(str(path), fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-9,
                                  stop_time=0.05, output_interval=1e-4, output=list(model.states),
                                  fmu_instance=instance)
        finally:
            if instance is not None:
                instance.freeInstance()
        rows = _on_grid(result["time"], 1e-4, len(reference))
        assert len(result) > len(reference)  # the importer stopped at events between the output times
        for name in model.states:
            expected = reference[:, columns.index(name)]
            assert np.ptp(expected) > 0
            assert np.max(np.abs(result[name][rows] - expected)) < goal * np.ptp(expected), name


def test_a_positive_parameter_refuses_a_negative_or_infinite_value_and_declares_its_minimum(tmp_path):
    """#47 item 10: fmi2SetReal took R = -1 and inf; the model description now says min = 0 where the sign is."""
    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave

    model = pogc.load(ROOT / "models" / "rlc.pog")
    path = _fmu(model, tmp_path)
    description = read_model_description(str(path))
    minimum = {v.name: v.min for v in description.modelVariables if v.causality == "parameter"}
    assert minimum["R"] == "0.0" and minimum["L"] == "0.0" and minimum["C"] == "0.0"
    references = {v.name: v.valueReference for v in description.modelVariables}
    fmu = FMU2Slave(guid=description.guid, unzipDirectory=extract(str(path), unzipdir=str(tmp_path / "x")),
                    modelIdentifier=description.coSimulation.modelIdentifier, instanceName="signs")
    fmu.instantiate()
    try:
        for bad in (-1.0, 0.0, float("inf"), float("nan")):
            with pytest.raises(FMICallException):
                fmu.setReal([references["R"]], [bad])
        fmu.setReal([references["R"]], [5.0])
        assert fmu.getReal([references["R"]]) == [5.0]
    finally:
        fmu.freeInstance()


def test_co_simulation_at_an_importers_usual_interval_substeps_to_the_stable_step(built):
    """#48 item 15: `simulate_fmu(..., fmi_type="CoSimulation", output_interval=0.01)` on the ladder took one
    RK4 step per communication step and blew up (fmi2DoStep status 3).  With pogc.max_step at its default the
    FMU takes RK4's stable step, estimated when initialisation ends, and agrees with a fine pogc run."""
    from fmpy.fmi1 import FMICallException

    models, fmus = built
    model = models["ladder.pog"]
    state = model.states[-1]
    fine = pogc.simulate(model, "c", 0.05, 1e-6, "rk4", every=10_000)
    theirs = simulate_fmu(str(fmus["ladder.pog"]), fmi_type="CoSimulation", stop_time=0.05, output_interval=1e-2,
                          output=[state])
    spread = float(np.ptp(fine.column(state)))
    assert spread > 0.1 and np.max(np.abs(theirs[state] - fine.column(state))) <= 1e-2 * spread
    try:  # one step per communication step, as before: unstable, it blows up or ends far off
        before = simulate_fmu(str(fmus["ladder.pog"]), fmi_type="CoSimulation", stop_time=0.05,
                              output_interval=1e-2, start_values={"pogc.max_step": 1e-2}, output=[state])
        assert not np.max(np.abs(before[state] - fine.column(state))) <= spread
    except FMICallException:
        pass


def test_an_fmu_of_parts_lists_their_files_builds_them_and_runs_as_the_whole(monkeypatch, tmp_path):
    """#50 item 4: a large model's C is in several files (`targets.chunks`); the FMU ships, lists and builds
    them all, and its Co-Simulation is still pogc's RK4."""
    from pogc.targets import chunks

    monkeypatch.setattr(chunks, "MOST", 3)
    monkeypatch.setattr(chunks, "FILE_MOST", 6)
    monkeypatch.setenv("POGC_CACHE_DIR", str(tmp_path / "cache"))
    model = pogc.load(ROOT / "models" / "engine.pog")
    fmu = _fmu(model, tmp_path)
    with zipfile.ZipFile(fmu) as archive:
        root = ElementTree.fromstring(archive.read("modelDescription.xml"))
        listed = set(archive.namelist())
    parts = {name for name in listed if name.startswith("sources/engine_part")}
    assert {"sources/engine_part0.c", "sources/engine_part1.c"} <= parts
    for kind in ("ModelExchange", "CoSimulation"):
        files = {f.get("name") for f in root.find(kind).iter("File")}
        assert {name.removeprefix("sources/") for name in parts} <= files
    assert validate_fmu(str(fmu)) == []
    assert_co_simulation_is_pogc_rk4(model, fmu, *RUNS["engine.pog"])
