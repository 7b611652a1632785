"""#49 items 5 and 6: every use of an input in a block diagram goes through the input's own signal, and the
outputs are the same in every target."""

from __future__ import annotations

import io
import re
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest
from conftest import MODELS
from support.blocks import BlockSystem
from support.mdl import to_block_system

import pogc
from pogc.running.simulation import columns_of, load_simulator
from pogc.targets import render
from pogc.targets.block_diagram import diagram_name
from pogc.targets.codegen import output_names

STEMS = sorted(p.stem for p in MODELS.glob("*.pog"))


@pytest.mark.parametrize("stem", STEMS)
def test_no_block_of_a_diagram_reads_an_input_but_its_source(stem):
    """The full engine's fuel relay read `alpha` from the workspace (`pi*alpha < pi*a_0 + pi`), so a throttle
    driven through its block `u_alpha` left the relay at the default: the fuel was cut at an open throttle."""
    model = pogc.load(MODELS / f"{stem}.pog")
    mdl = render(model, "simulink")[f"{stem}.mdl"]
    names = set(model.inputs)
    readers = {}
    for block in re.findall(r"Block \{(.*?)\n\s*\}", mdl, re.S):
        name = re.search(r'Name\s+"([^"]*)"', block)
        # an integrator's initial condition is read once, at t = 0, from the input's default in every target
        texts = re.findall(r'(?:Expr|Value|Gain)\s+"([^"]*)"', block)
        for text in texts:
            for used in names & set(re.findall(r"[A-Za-z_][A-Za-z0-9_]*", text)):
                readers.setdefault(used, []).append(name.group(1) if name else "?")
    assert all(set(blocks) == {f"u_{used}"} for used, blocks in readers.items()), readers


def test_the_full_engines_diagram_follows_a_throttle_given_to_its_input_block():
    """The rates of the diagram's integrators, with `u_alpha` holding another angle than the default and the
    engine above its fuel cut-off speed, are the generated simulator's at that angle (not at the default)."""
    model = pogc.load(MODELS / "engine_full.pog")
    files = render(model, "simulink")
    blocks, lines, fcn = to_block_system(files["engine_full.mdl"], files["engine_full_init.m"])
    module = load_simulator(model)
    u = module.inputs().copy()
    alpha = model.inputs.index("alpha")
    u[alpha] = 60.0  # an open throttle, where the default is closed
    kind, params = blocks["u_alpha"]
    blocks["u_alpha"] = (kind, {**params, "value": np.array([u[alpha]])})
    system = BlockSystem(blocks, lines, fcn)
    z = module.initial_state(module.params()).copy()
    names = model.states + model.kinematic_states
    z[names.index("omega_m")] = 2000 * 2 * np.pi / 60 if model.unit("omega_m") == "rad/s" else 2000.0
    x = system.initial()
    offsets = dict(zip(system.integrators, zip(system.offsets[:-1], system.offsets[1:])))
    for name in system.integrators:  # the diagram's states in its integrators' order (`air[0]` is `air_0`)
        start, end = offsets[name]
        columns = [k for k, n in enumerate(names) if diagram_name(n) == name or n.startswith(f"{name}[")]
        x[start:end] = z[columns]
    got = system.derivative(0.0, x)

    def rates(inputs):
        values = np.asarray(module.rhs(0.0, z, inputs, module.params()))
        return np.concatenate([values[[k for k, n in enumerate(names) if diagram_name(n) == name
                                       or n.startswith(f"{name}[")]] for name in system.integrators])
    wanted, at_default = rates(u), rates(module.inputs())
    assert np.max(np.abs(wanted - at_default)) > 0  # the angle matters at this state
    assert np.allclose(got, wanted, rtol=1e-10, atol=1e-12 * np.max(np.abs(wanted)))


@pytest.mark.parametrize("stem", ["engine_full", "orifice_eq6", "rlc"])
def test_the_fmu_has_the_outputs_every_other_target_has(stem):
    """y_alpha and y_burn (inputs that are signals at no power port, their y 0) were in the CSV and the Python
    simulator and not in the FMU: one rule for every target (item 6)."""
    model = pogc.load(MODELS / f"{stem}.pog")
    data = pogc.generate(model, ["fmu"])[f"{stem}.fmu"]
    description = ET.fromstring(zipfile.ZipFile(io.BytesIO(data)).read("modelDescription.xml"))
    fmu_outputs = [v.get("name") for v in description.iter("ScalarVariable") if v.get("causality") == "output"]
    assert fmu_outputs == list(output_names(model))
    assert list(load_simulator(model).OUTPUTS) == list(output_names(model))
    assert set(output_names(model)) <= set(columns_of(model))
