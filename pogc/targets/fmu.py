"""Target `fmu`: an FMI 2.0 Functional Mock-up Unit (Model Exchange and Co-Simulation) from the C simulator.

One zip, `NAME.fmu`: the `modelDescription.xml` (every state, input, output,
parameter with its unit and description, and the energy books), the sources
(the C target's library and an FMI 2.0 interface, `fmi2.c`, that declares the
standard's types itself, so any C99 compiler builds it), and a binary for this
platform built with the C compiler pogc finds.  See docs/simulators.md, "FMU".

The archive is deterministic: fixed entry order, times and modes, a GUID
derived from the sources.  It is not part of `--target all` (its binary is
the compiler's, not pogc's alone), so `generated/` holds no FMU.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import platform
import re
import tempfile
import uuid
import zipfile
from dataclasses import dataclass, replace
from pathlib import Path

import sympy as sp

from pogc.compiler.model import Model
from pogc.ground import toolchain, units
from pogc.ground.diagnostics import Diagnostic, PogError
from pogc.semantics.checked import Block
from pogc.semantics.expressions import TIME, substitute
from pogc.targets import c
from pogc.targets.codegen import SimulatorSpec, blocks_of, code_for, spec_for
from pogc.targets.registry import ZIP_MARKER, Target, banner_text, visible
from pogc.targets.templates import escaper, render_template
from pogc.targets.xcos import XML_BANNER

# pogc's own variables, next to the model's: only an instance named `pogc` could clash (a P202 here)
TOOL = "pogc"
NO_COMPILER = "install gcc or clang, or set CC: the FMU carries a binary built with it"
BUILD_FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-fvisibility=hidden")  # and -fPIC
# FMI 2.0's names of the platforms, and each one's shared-library suffix
PLATFORMS = {("Linux", "x86_64"): ("linux64", ".so"), ("Linux", "i686"): ("linux32", ".so"),
             ("Darwin", "x86_64"): ("darwin64", ".dylib"), ("Darwin", "arm64"): ("darwin64", ".dylib"),
             ("Windows", "AMD64"): ("win64", ".dll")}
_STRUCTURED = re.compile(r"[A-Za-z_][A-Za-z0-9_]*(\[[0-9]+\])?(\.[A-Za-z_][A-Za-z0-9_]*(\[[0-9]+\])?)*")
_ZIP_TIME = (1980, 1, 1, 0, 0, 0)


@escaper("xml_attr")
def xml_attribute(text: str) -> str:
    """A quoted XML attribute value: markup and quotes as entities, a newline as `&#10;` (a reader's
    normalisation would make a raw one a space; an importing tool shows the doc string's lines)."""
    inert = visible(text, keep_newlines=True).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
    return '"' + inert.replace('"', "&quot;").replace("\n", "&#10;") + '"'


@dataclass(frozen=True)
class Variable:
    index: int  # 1-based, its place in ModelVariables (what ModelStructure refers to)
    name: str
    vr: int
    causality: str
    variability: str
    initial: str
    start: str | None
    unit: str
    description: str
    type: str = "Real"
    derivative: int | None = None  # the state this is the derivative of: its index (FMI 2.0), its reference (3.0)
    nominal: str | None = None  # a state's typical magnitude, for an importer's absolute tolerance
    minimum: str | None = None  # a parameter declared positive or nonnegative: 0 (fmi2SetReal refuses below)


def _literal(value: float) -> str:
    return repr(float(value))


def _owners(model: Model) -> dict[str, Block]:
    return {str(symbol): block for block in model.blocks for symbol in block.symbols}


def _describe(kind: str, doc: str) -> str:
    return f"{kind}: {doc}" if doc else kind


def _variables(model: Model, spec: SimulatorSpec) -> tuple[list[Variable], dict[str, int], list[int]]:
    """The model variables in value-reference order, the offsets of each group, and which states are calculated."""
    nz, nu, ny = spec.n_z, len(spec.inputs), len(spec.outputs)
    offsets = {"z": 0, "dz": nz, "u": 2 * nz, "y": 2 * nz + nu, "books": 2 * nz + nu + ny}
    offsets["p"] = offsets["books"] + 3
    offsets["max_step"] = offsets["p"] + len(spec.params)
    owners = _owners(model)
    variables: list[Variable] = []

    def add(**fields) -> Variable:
        variable = Variable(index=len(variables) + 1, **fields)
        variables.append(variable)
        return variable

    calculated = []
    state_index = {}
    names = spec.states + spec.kinematic
    for k, (name, value) in enumerate(zip(names, model.z_initial)):
        initial = substitute(value, model.input_defaults)
        block = owners.get(name)
        kind = "kinematic state" if k >= spec.n_states else "energy state"
        description = _describe(f"{kind} of block {block.name}" if block is not None else kind,
                                block.doc if block is not None else "")
        constant = initial.is_number
        calculated.append(0 if constant else 1)
        state_index[name] = add(name=name, vr=k, causality="local", variability="continuous",
                                initial="exact" if constant else "calculated",
                                start=_literal(initial) if constant else None,
                                unit=block.unit if block is not None else "", description=description,
                                nominal=_literal(model.nominal_sizes[k])).index
    for k, name in enumerate(names):
        add(name=f"der({name})", vr=offsets["dz"] + k, causality="local", variability="continuous", initial="",
            start=None, unit="", description=f"the rate of {name}", derivative=state_index[name])
    records = {record.name: record for record in model.input_records}
    for k, name in enumerate(spec.inputs):
        record = records.get(name.split("[")[0])
        add(name=name, vr=offsets["u"] + k, causality="input", variability="continuous", initial="",
            start=spec.input_defaults[k], unit=record.unit if record else "", description=record.doc if record else "")
    outputs = {output.name: output for output in model.outputs}
    for k, name in enumerate(spec.outputs):
        output = outputs.get(name.split("[")[0])
        if output is not None:
            unit, description = output.unit, output.doc
        elif model.space.y[k] == 0:  # kept, as every target keeps it: the outputs are the same everywhere
            unit, description = "", f"0: input {name[2:]} is a signal at no power port, with no conjugate (y = B'x)"
        else:
            unit, description = "", f"the power-conjugate output of input {name[2:]} (y = B'x)"
        add(name=name, vr=offsets["y"] + k, causality="output", variability="continuous", initial="",
            start=None, unit=unit, description=description)
    joules = model.unit_table.energies_in_joules
    for k, (name, unit, description) in enumerate((
            ("E", "J", "stored energy 1/2 x'Lx (or the sum of the stores' E)"),
            ("P_diss", "W", "dissipated power"), ("P_in", "W", "power supplied by the inputs"))):
        add(name=f"{TOOL}.{name}", vr=offsets["books"] + k, causality="local", variability="continuous",
            initial="", start=None, unit=unit if joules else "", description=description)
    for k, name in enumerate(spec.params):
        add(name=name, vr=offsets["p"] + k, causality="parameter", variability="fixed", initial="exact",
            start=spec.param_defaults[k], unit=spec.param_units[k], description=spec.param_docs[k],
            minimum="0.0" if spec.param_signs[k] in ("positive", "nonnegative") else None)
    add(name=f"{TOOL}.max_step", vr=offsets["max_step"], causality="parameter", variability="fixed",
        initial="exact", start="0.0", unit="s",
        description="Co-Simulation: the longest step inside a communication step (0: RK4's stable step, "
                    "estimated when initialisation ends; the midpoint rule then takes one step)")
    add(name=f"{TOOL}.method", vr=0, causality="parameter", variability="fixed", initial="exact", start="0",
        unit="", description="Co-Simulation: 0 RK4, 1 the implicit midpoint rule", type="Integer")
    return variables, offsets, calculated


_BASE_ATTRIBUTES = ("kg", "m", "s", "A", "K", "mol", "cd")


def unit_definitions(model: Model, names) -> list[tuple[str, str | None]]:
    """Each unit as FMI 2.0's `<Unit>` defines it: (name, the attributes of its `<BaseUnit>`), the exponents of
    the SI base units and rad, the factor and offset to them, so that an importing tool can convert.  A unit
    with a fractional exponent (`Pa^0.5`), which FMI's integers cannot say, is named without a BaseUnit."""
    parsed = units.parse(names)
    found: list[tuple[str, str | None]] = []
    for name in sorted(names):
        unit = parsed[name]
        if not isinstance(unit, units.Unit):
            found.append((name, None))
            continue
        exponents = list(zip(_BASE_ATTRIBUTES, unit.dimension)) + [("rad", unit.radians)]
        if any(e.denominator != 1 for _, e in exponents):
            found.append((name, None))
            continue
        attributes = [f'{key}="{int(e)}"' for key, e in exponents if e]
        if unit.factor != 1:
            attributes.append(f'factor="{float(unit.factor)!r}"')
        if unit.offset:
            attributes.append(f'offset="{float(unit.offset)!r}"')
        found.append((name, " ".join(attributes)))
    return found


def _check_names(model: Model, variables: list[Variable]) -> None:
    """No two variables of one name (the checker refuses every clash it can see; this is the FMU's own guard)."""
    seen: set[str] = set()
    for variable in variables:
        if variable.name in seen:
            raise PogError([Diagnostic("P202", f"the FMU of `{model.name}` would have two variables named "
                                       f"`{variable.name}`", None, hints=("rename it in the model",))])
        seen.add(variable.name)


def _structure(variables: list[Variable], calculated: list[int]) -> dict:
    outputs = [v.index for v in variables if v.causality == "output"]
    derivatives = [v.index for v in variables if v.derivative]
    states = [v.index for v, flag in zip(variables, calculated) if flag]
    return dict(outputs=outputs, derivatives=derivatives,
                initial_unknowns=sorted(outputs + derivatives + states))


def _guid(sources: dict[str, str]) -> str:
    digest = hashlib.sha256("\0".join(f"{name}\0{text}" for name, text in sorted(sources.items())).encode())
    return "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "pogc:" + digest.hexdigest())) + "}"


def _platform() -> tuple[str, str] | None:
    return PLATFORMS.get((platform.system(), platform.machine()))


def _build(model: Model, sources: dict[str, str], suffix: str) -> bytes:
    """The shared library, built in a private temporary directory."""
    cc = toolchain.compiler(NO_COMPILER)
    with tempfile.TemporaryDirectory(prefix="pogc-fmu-") as directory:
        root = Path(directory)
        for name, text in sources.items():
            (root / name).write_text(text, encoding="utf-8")
        product = root / f"{model.name}{suffix}"
        toolchain.build_program(cc, BUILD_FLAGS, sorted(n for n in sources if n.endswith(".c")), product, True, root,
                                f"the FMU of `{model.name}`", NO_COMPILER)
        return product.read_bytes()


def archive(entries: dict[str, bytes]) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name in sorted(entries, key=lambda n: (n != "modelDescription.xml", n)):
            info = zipfile.ZipInfo(name, _ZIP_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = (0o755 if name.startswith("binaries/") else 0o644) << 16
            info.create_system = 3  # unix, so that the modes above are read as such everywhere
            archive.writestr(info, entries[name])
    return buffer.getvalue()


# functions whose kink is where their argument (or the difference of their two) crosses zero
_KINKS = (sp.Abs, sp.sign, sp.Heaviside, sp.Max, sp.Min)


def event_indicators(model: Model) -> list[sp.Expr]:
    """Where the right-hand side has a jump or a kink, as functions that cross zero there: each comparison's
    difference (`a - b` of `a < b`, in an `if` or a condition of it) and each `abs`, `sign`, `max`, `min`
    argument, of the states, inputs or time (a comparison of parameters only does not change along a run).
    An importer's solver stops at each crossing and restarts there, instead of stepping over the kink of a
    valve law (its error stays of the step's order, not the tolerance's)."""
    moving = set(model.z) | set(model.space.inputs) | {TIME}
    found: dict[sp.Expr, None] = {}
    for row in blocks_of(model)["f"]:
        for node in sp.preorder_traversal(model.inline(sp.sympify(row))):
            if isinstance(node, sp.core.relational.Relational):
                differences = [node.lhs - node.rhs]
            elif isinstance(node, (sp.Max, sp.Min)):
                differences = [a - b for a, b in zip(node.args, node.args[1:])]
            elif isinstance(node, _KINKS):
                differences = [node.args[0]]
            else:
                continue
            for difference in differences:
                if difference.free_symbols & moving and difference not in found:
                    found[difference] = None
    return list(found)


@dataclass(frozen=True)
class FmuParts:
    """What every FMI version's unit of a model is made of: its variables and C sources, before the version's
    own interface and model description."""

    spec: SimulatorSpec
    variables: list[Variable]
    offsets: dict[str, int]
    calculated: list[int]
    model_sources: dict[str, str]
    guid: str
    indicators: list[sp.Expr]
    naming: str
    units: list[tuple[str, str | None]]
    c_banner: str

    def glue(self, model: Model, template: str, offsets: dict[str, int]) -> str:
        """The version's C interface over the model's library (`core.c.j2` inside it)."""
        return render_template(template, s=self.spec, prefix=model.name, banner=self.c_banner, guid=self.guid,
                               v=offsets, calculated=[str(flag) for flag in self.calculated],
                               nominals=[v.nominal for v in self.variables[:self.spec.n_z]],
                               indicators=code_for(model, self.indicators, "c", "_g"),
                               n_indicators=len(self.indicators))


def parts_of(model: Model, target: Target) -> FmuParts:
    spec = spec_for(model, "c")
    variables, offsets, calculated = _variables(model, spec)
    _check_names(model, variables)
    c_banner = target.banner(model, ".c")
    model_sources = c.sources(model, spec, c_banner, c.LIBRARY)
    # of what the FMU computes and exposes, not of the path the model was named by on the command line
    # (`models/m.pog` and `./models/m.pog` are one FMU): the sources without the banner, with the file's name
    placeless = c.sources(model, dataclasses.replace(spec, source=Path(spec.source).name), "", c.LIBRARY)
    guid = _guid(placeless | {"variables": repr(variables), "target": target.name})
    naming = "structured" if all(_STRUCTURED.fullmatch(v.name) or v.name.startswith("der(") for v in variables) \
        else "flat"
    # each unit as Modelica writes it, the convention FMI's importers read (`N.m`, `m3/s`, `Ohm`)
    written = {v.unit: units.in_modelica_spelling(v.unit) for v in variables if v.unit}
    definitions = dict((written[name], base) for name, base in unit_definitions(model, set(written)))
    variables = [replace(v, unit=written.get(v.unit, v.unit)) for v in variables]
    return FmuParts(spec, variables, offsets, calculated, model_sources, guid, event_indicators(model), naming,
                sorted(definitions.items()), c_banner)


def packed(model: Model, description: str, sources: dict[str, str], directory: str | None, suffix: str,
           target: Target) -> dict[str, bytes]:
    """The entries of an FMU: its model description, sources, and a binary for this platform (`directory`
    None: the version has no name for it)."""
    entries = {"modelDescription.xml": description.encode("utf-8"),
               ZIP_MARKER: (banner_text(model, target.name) + "\n").encode("utf-8")}
    entries.update({f"sources/{name}": text.encode("utf-8") for name, text in sources.items()})
    if directory is not None:
        entries[f"binaries/{directory}/{model.name}{suffix}"] = _build(model, sources, suffix)
    return entries


def fmu_entries(model: Model) -> dict[str, bytes]:
    """The FMU's entries by path (without `binaries/` on a platform FMI 2.0 has no name for)."""
    unit = parts_of(model, TARGET)
    sources = unit.model_sources | {"fmi2.c": unit.glue(model, "fmu/fmi2.c.j2", unit.offsets)}
    description = render_template("fmu/modelDescription.xml.j2", s=unit.spec, prefix=model.name, guid=unit.guid,
                                  banner=TARGET.banner(model, ".xml"), naming=unit.naming,
                                  n_indicators=len(unit.indicators), units=unit.units, variables=unit.variables,
                                  sources=sorted(n for n in sources if n.endswith(".c")),
                                  **_structure(unit.variables, unit.calculated))
    where = _platform()
    return packed(model, description, sources, where[0] if where else None, where[1] if where else "", TARGET)


def _files(model: Model) -> dict[str, str | bytes]:
    return {f"{model.name}.fmu": archive(fmu_entries(model))}


TARGET = Target("fmu", "an FMI 2.0 FMU (Model Exchange and Co-Simulation; sources and a binary for this platform)",
                _files, {".xml": XML_BANNER, ".c": c.COMMENT, ".h": c.COMMENT}, c.RESERVED, "C", in_all=False)
