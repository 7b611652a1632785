"""Target `simulink`: the block diagram as a Simulink `.mdl`, a MATLAB script that builds it, and an init script.

Values are printed with sympy's Octave printer (MATLAB syntax), strict, with
the model's parameters as workspace variables.
"""

from __future__ import annotations

import re

import sympy as sp
from sympy.printing.octave import OctaveCodePrinter

from pogc.compiler.model import Model
from pogc.ground import reserved
from pogc.ground.kinds import DispatchTable
from pogc.semantics.expressions import is_matrix
from pogc.targets.block_diagram import Block, Diagram, Level, build_diagram, guard_text, nest
from pogc.targets.printers import OWN_SETTINGS, AtomsOnce
from pogc.targets.registry import Comment, Target, banner_text, visible
from pogc.targets.templates import escaper, render_template


@escaper("m_comment")
def comment(text: str) -> str:
    """Text for the rest of a MATLAB `%` comment line."""
    return visible(text)


@escaper("mdl_string")
def mdl_string(text: str) -> str:
    """Text inside a quoted `.mdl` parameter value."""
    return visible(text).replace('"', "'")


COMMENT = Comment("% ", escape=comment)
MDL_BANNER = Comment('Description\t\t"', open_ended=True, escape=mdl_string)
RESERVED = reserved.MATLAB

LIBRARY = DispatchTable("the simulink target (library blocks)", over="diagram block", rules={
    "constant": "simulink/Sources/Constant", "clock": "simulink/Sources/Clock",
    "sum": "simulink/Math Operations/Sum", "gain": "simulink/Math Operations/Gain",
    "integrator": "simulink/Continuous/Integrator", "fcn": "simulink/User-Defined Functions/Fcn",
    "mux": "simulink/Signal Routing/Mux", "product": "simulink/Math Operations/Product",
    "switch": "simulink/Signal Routing/Switch", "outport": "simulink/Sinks/Out1",
    "port_in": "simulink/Sources/In1", "port_out": "simulink/Sinks/Out1",
})
TYPES = DispatchTable("the simulink target (block types)", over="diagram block", rules={
    "constant": "Constant", "clock": "Clock", "sum": "Sum", "gain": "Gain", "integrator": "Integrator",
    "fcn": "Fcn", "mux": "Mux", "product": "Product", "switch": "Switch", "outport": "Outport", "port_in": "Inport",
    "port_out": "Outport"})


class _MatlabPrinter(OctaveCodePrinter):
    def _print_Guard(self, expr) -> str:
        return guard_text(self, expr)


_MATLAB = AtomsOnce(_MatlabPrinter({**OWN_SETTINGS, "strict": True, "inline": True}))


def matlab(value) -> str:
    if is_matrix(value):
        rows = ["; ".join(", ".join(_MATLAB.text(value[i, j]) for j in range(value.cols))
                          for i in range(value.rows))]
        return f"[{rows[0]}]"
    return _MATLAB.text(value)


def _fcn_matlab(block: Block) -> str:
    mapping = {s: sp.Symbol(f"u({k})") for k, s in enumerate(block.args, 1)}
    value = block.value.xreplace(mapping)
    # min and max are not in the Fcn block's list: (a + b -+ |a - b|) / 2 is
    value = value.replace(sp.Min, lambda *args: _fold(args, -1)).replace(sp.Max, lambda *args: _fold(args, +1))
    text = matlab(value)
    text = text.replace(".*", "*").replace("./", "/").replace(".^", "^")  # scalars: the same operation
    # the Fcn block's logic is C's (a condition is 1 or 0): `!`, `&&`, `||` and `!=` for MATLAB's `~`, `&`, `|`
    text = text.replace("~=", "!=").replace("~", "!")
    text = re.sub(r"(?<![&|])([&|])(?![&|])", r"\1\1", text)
    return re.sub(r"\bsign\(", "sgn(", text)


def _fold(args, sign: int):
    result = args[0]
    for other in args[1:]:
        result = (result + other + sign * sp.Abs(result - other)) / 2
    return result


def _gain(block: Block) -> list[tuple[str, str]]:
    pairs = [("Gain", matlab(block.value))]
    if is_matrix(block.value):
        pairs.append(("Multiplication", "Matrix(K*u)"))
    return pairs


# (Simulink parameter, value) pairs of each primitive, values as MATLAB expressions.
PARAMETERS = DispatchTable("the simulink target", over="diagram block", rules={
    "constant": lambda block: [("Value", matlab(block.value))],
    "clock": lambda block: [],
    "sum": lambda block: [("Inputs", block.signs or "+")],
    "gain": _gain,
    "integrator": lambda block: [("InitialCondition", matlab(block.value))],
    "fcn": lambda block: [("Expr", _fcn_matlab(block))],
    "mux": lambda block: [("Inputs", str(block.inputs))],
    "product": lambda block: [("Inputs", "2"), ("Multiplication", "Element-wise(.*)")],
    # without zero-crossing detection: a Switch that holds its branch between detected crossings would pass,
    # within a step, a branch whose condition no longer holds (`sqrt` of a state just below zero)
    "switch": lambda block: [("Criteria", "u2 ~= 0"), ("ZeroCross", "off")],
    "outport": lambda block: [],
    "port_in": lambda block: [("Port", str(block.value))],
    "port_out": lambda block: [("Port", str(block.value))],
})


def simulink_params(block: Block) -> list[tuple[str, str]]:
    return PARAMETERS[block.kind](block)


def _block_entry(block: Block, port_of: dict[str, int]) -> dict:
    outputs = 0 if block.kind in ("outport", "port_out") else 1
    extra = [("Port", str(port_of[block.name]))] if block.kind == "outport" else []
    return dict(name=block.name, type=TYPES[block.kind], library=LIBRARY[block.kind], sid=0,
                ports=[block.inputs, outputs], position=list(block.position),
                params=simulink_params(block) + extra, system=None, label="")


def _view(level: Level, port_of: dict[str, int], where: str | None = None) -> dict:
    """A level for the templates: its blocks (each SubSystem's `system` nested), its lines by source port
    (fan-out is one Line with Branches), and `where` it is below the model ("" the top, "/cell_1" a
    SubSystem: the build script's paths)."""
    where = "" if where is None else where
    blocks = [_block_entry(b, port_of) for b in level.blocks]
    for child in level.levels:
        blocks.append(dict(name=child.name, type="SubSystem", library="built-in/Subsystem", sid=0,
                           ports=[child.inputs, child.outputs], position=list(child.position), params=[],
                           system=_view(child, port_of, f"{where}/{child.name}"), label=child.subsystem))
    grouped: dict[tuple[str, int], list[tuple[str, int]]] = {}
    for line in level.lines:
        grouped.setdefault((line.source, line.source_port), []).append((line.target, line.target_port))
    # a state's signal is named with its unit, `i [A]`, as Simulink shows a line's name beside it
    named = {b.name: f"{b.name} [{b.unit}]" for b in level.blocks if b.unit}
    return dict(name=level.name, where=where, blocks=blocks,
                lines=[(source, port, targets, named.get(source, "")) for (source, port), targets in grouped.items()])


def _number(view: dict, sid: int = 0) -> int:
    """SIDs in a fixed walk: a level's blocks, each SubSystem's contents after its own block."""
    for block in view["blocks"]:
        sid += 1
        block["sid"] = sid
        if block["system"] is not None:
            sid = _number(block["system"], sid)
    return sid


def simulink_context(diagram: Diagram, banner_mdl: str, banner_m: str) -> dict:
    port_of = {o[0]: k for k, o in reversed(list(enumerate(diagram.outputs, 1)))}  # the first, as list.index
    system = _view(nest(diagram), port_of)
    _number(system)
    return dict(d=diagram, system=system, banner_mdl=banner_mdl, banner_m=banner_m,
                params=[(name, matlab(value), doc) for name, value, doc in diagram.params],
                inputs=[(name, matlab(value)) for name, value in diagram.inputs])


def _files(model: Model) -> dict[str, str | bytes]:
    context = simulink_context(build_diagram(model, "switch"), banner_text(model, "simulink"),
                               TARGET.banner(model, ".m"))
    return {f"{model.name}.mdl": render_template("simulink/model.mdl.j2", **context),
            f"{model.name}_build.m": render_template("simulink/build.m.j2", **context),
            f"{model.name}_init.m": render_template("simulink/init.m.j2", **context)}


TARGET = Target("simulink", "the POG scheme as a Simulink .mdl, with build and init scripts", _files,
                         {".m": COMMENT, ".mdl": MDL_BANNER}, RESERVED, "MATLAB")
