"""Target `fmu3`: an FMI 3.0 Functional Mock-up Unit (Model Exchange and Co-Simulation) from the C simulator.

The same unit as the FMI 2.0 one (`fmu`: its variables, units, nominals, event indicators and signed
parameters' `min`, its C library and the interface's model side, `templates/fmu/core.c.j2`), in FMI 3.0's
terms: typed variables (`Float64`, `Int32`) with value references unique across types, an independent
`time`, the event indicators as variables the model structure names, the structure by value reference,
FMI 3.0's platform names, and `fmi3.c`.  Not part of `--target all` (its binary is the compiler's).
"""

from __future__ import annotations

import platform
from dataclasses import replace

from pogc.compiler.model import Model
from pogc.targets import c
from pogc.targets.fmu import TOOL, Variable, archive, packed, parts_of
from pogc.targets.registry import Target
from pogc.targets.templates import render_template
from pogc.targets.xcos import XML_BANNER

# FMI 3.0's names of the platforms (`<architecture>-<system>`), and each one's shared-library suffix
PLATFORMS = {("Linux", "x86_64"): ("x86_64-linux", ".so"), ("Linux", "aarch64"): ("aarch64-linux", ".so"),
             ("Darwin", "x86_64"): ("x86_64-darwin", ".dylib"), ("Darwin", "arm64"): ("aarch64-darwin", ".dylib"),
             ("Windows", "AMD64"): ("x86_64-windows", ".dll")}
_TYPES = {"Real": "Float64", "Integer": "Int32"}


def _variables(parts) -> tuple[list[Variable], dict[str, int]]:
    """FMI 2.0's variables in FMI 3.0's terms, with `time` and a variable per event indicator after them."""
    offsets = dict(parts.offsets)
    offsets.update(method=offsets["max_step"] + 1, time=offsets["max_step"] + 2, g=offsets["max_step"] + 3)
    by_index = {v.index: v for v in parts.variables}
    found = [Variable(index=0, name="time", vr=offsets["time"], causality="independent", variability="continuous",
                      initial="", start=None, unit="s", description="time", type="Float64")]
    for v in parts.variables:
        found.append(replace(v, index=len(found), vr=offsets["method"] if v.name == f"{TOOL}.method" else v.vr,
                             initial="" if v.causality == "output" or v.name.startswith("der(") else v.initial,
                             type=_TYPES[v.type], derivative=by_index[v.derivative].vr if v.derivative else None))
    for k in range(len(parts.indicators)):
        found.append(Variable(index=len(found), name=f"{TOOL}.indicator[{k}]", vr=offsets["g"] + k,
                              causality="local", variability="continuous", initial="", start=None, unit="",
                              description=f"event indicator {k}: the solver stops where it crosses zero",
                              type="Float64"))
    return found, offsets


def fmu3_entries(model: Model) -> dict[str, bytes]:
    """The FMU's entries by path (without `binaries/` on a platform FMI 3.0 has no name for)."""
    parts = parts_of(model, TARGET)
    variables, offsets = _variables(parts)
    sources = parts.model_sources | {"fmi3.c": parts.glue(model, "fmu/fmi3.c.j2", offsets)}
    calculated = {v.vr for v, flag in zip(parts.variables, parts.calculated) if flag}
    outputs = [v.vr for v in variables if v.causality == "output"]
    derivatives = [v.vr for v in variables if v.derivative is not None]
    description = render_template(
        "fmu/modelDescription3.xml.j2", s=parts.spec, prefix=model.name, guid=parts.guid,
        banner=TARGET.banner(model, ".xml"), naming=parts.naming, units=parts.units, variables=variables,
        outputs=outputs, derivatives=derivatives, initial_unknowns=sorted(set(outputs + derivatives) | calculated),
        indicators=[v.vr for v in variables if v.name.startswith(f"{TOOL}.indicator[")])
    where = PLATFORMS.get((platform.system(), platform.machine()))
    return packed(model, description, sources, where[0] if where else None, where[1] if where else "", TARGET)


def _files(model: Model) -> dict[str, str | bytes]:
    # beside the FMI 2.0 unit's NAME.fmu in one directory (the model identifier is the binary's name, not this)
    return {f"{model.name}_fmi3.fmu": archive(fmu3_entries(model))}


TARGET = Target("fmu3", "an FMI 3.0 FMU (Model Exchange and Co-Simulation; sources and a binary for this platform)",
                _files, {".xml": XML_BANNER, ".c": c.COMMENT, ".h": c.COMMENT}, c.RESERVED, "C", in_all=False)
