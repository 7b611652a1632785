"""Target `xcos`: the block diagram as a Scilab Xcos diagram (`.xcos`, XML), with its parameters in the context."""

from __future__ import annotations

from itertools import count

import sympy as sp
from sympy.printing.octave import OctaveCodePrinter

from pogc.compiler.model import Model
from pogc.ground import reserved
from pogc.ground.kinds import DispatchTable
from pogc.semantics.expressions import is_matrix
from pogc.targets.block_diagram import Block, Diagram, Level, build_diagram, guard_text, nest
from pogc.targets.printers import OWN_SETTINGS, AtomsOnce
from pogc.targets.registry import Comment, Target, visible
from pogc.targets.templates import escaper, render_template


@escaper("xml_comment")
def comment(text: str) -> str:
    """Text inside an XML `<!-- -->` comment: no `--` (nor a final `-`), no control character."""
    return visible(text).replace("--", "- -").replace("--", "- -")


def instruction(text: str) -> str:
    """Text inside the `<?pogc ?>` processing instruction that holds the banner: no `?>`."""
    return visible(text).replace("?>", "? >")


XML_BANNER = Comment("<?pogc ", " ?>", escape=instruction)
RESERVED = reserved.SCILAB

# interface function, simulation function, its type, block type, dependsOnU, dependsOnT
CELLS = DispatchTable("the xcos target", over="diagram block", rules={
    "constant": ("CONST_m", "cstblk4", "C_OR_FORTRAN", "d", 0, 0),
    "sum": ("SUMMATION", "summation", "C_OR_FORTRAN", "c", 1, 0),
    "gain": ("GAINBLK_f", "gain", "DEFAULT", "c", 1, 0),
    "integrator": ("INTEGRAL_m", "integral_func", "C_OR_FORTRAN", "c", 0, 1),
    "fcn": ("EXPRESSION", "evaluate_expr", "C_OR_FORTRAN", "c", 1, 0),
    "mux": ("MUX", "multiplex", "C_OR_FORTRAN", "c", 1, 0),
    "product": ("PRODUCT", "product", "C_OR_FORTRAN", "c", 1, 0),
    "switch": ("SWITCH2_m", "switch2_m", "C_OR_FORTRAN", "c", 1, 0),
    "clock": ("TIME_f", "timblk", "DEFAULT", "c", 0, 1),
    "outport": ("TOWS_c", "tows_c", "C_OR_FORTRAN", "d", 0, 0),
    "port_in": ("IN_f", "input", "DEFAULT", "c", 0, 0),
    "port_out": ("OUT_f", "output", "DEFAULT", "c", 0, 0),
})
# The element a cell is written as: a superblock's boundary has elements of its own.
TAGS = {"port_in": "ExplicitInBlock", "port_out": "ExplicitOutBlock"}


class _ScilabPrinter(OctaveCodePrinter):
    """Scilab: Octave's syntax but for its constants, `%pi` and `%e` (a bare `pi` is an undefined variable, and
    the EXPRESSION block's dialog stops a batch run on it)."""

    def _print_Pi(self, expr) -> str:
        return "%pi"

    def _print_Exp1(self, expr) -> str:
        return "%e"

    def _print_Infinity(self, expr) -> str:
        return "%inf"

    def _print_NegativeInfinity(self, expr) -> str:
        return "-%inf"

    def _print_NaN(self, expr) -> str:
        return "%nan"

    def _print_atan2(self, expr) -> str:
        return f"atan({self._print(expr.args[0])}, {self._print(expr.args[1])})"  # Scilab's atan2


_SCILAB = AtomsOnce(_ScilabPrinter({**OWN_SETTINGS, "strict": True, "inline": True}))


def _scilab(value) -> str:
    if is_matrix(value):
        return "[" + "; ".join(", ".join(_SCILAB.text(value[i, j]) for j in range(value.cols))
                               for i in range(value.rows)) + "]"
    return _SCILAB.text(value)


class _ScilabExpressionPrinter(_ScilabPrinter):
    """Scalar Scilab for the EXPRESSION block, whose evaluator knows no `sqrt`: powers of one half instead.

    Its dialog evaluates the expression as Scilab before compiling it, and the two
    have no two-argument arctangent in common (Scilab's is `atan(y, x)`, the
    block's `atan2`, which Scilab does not know): `atan2(y, x)` is written as
    `atan(y/x)` moved to its quadrant, `+ pi` with the sign of `y` where `x < 0`,
    the signs of zeros read as `1/x < 0` (true for `-0`), as IEEE's atan2 has it
    everywhere but at the origin (NaN there, 0 for atan2)."""

    def _print_atan2(self, expr) -> str:
        y, x = (f"({self._print(a)})" for a in expr.args)
        return f"(atan({y}/{x}) + %pi*(1/{x} < 0)*(1 - 2*(1/{y} < 0)))"

    def _print_Guard(self, expr) -> str:
        return guard_text(self, expr)

    def _print_Pow(self, expr):
        if expr.exp in (sp.S.Half, -sp.S.Half):
            return f"({self._print(expr.base)})^({'0.5' if expr.exp > 0 else '-0.5'})"
        return super()._print_Pow(expr)


def _scalar_scilab(expression) -> str:
    text = _ScilabExpressionPrinter({**OWN_SETTINGS, "strict": True, "inline": True}).doprint(sp.sympify(expression))
    return text.replace(".*", "*").replace("./", "/").replace(".^", "^")


def _fcn(block: Block, buffer: int, outports) -> list[str]:
    mapping = {s: sp.Symbol(f"u{k}") for k, s in enumerate(block.args, 1)}
    # one input port, a vector (the Mux of the arguments) whose entries are u1, u2, ...: EXPRESSION
    # reads "number of inputs" above 1 as that many scalar ports
    return ["1", _scalar_scilab(block.value.xreplace(mapping)), "0"]


def _sum(block: Block, buffer: int, outports) -> list[str]:
    signs = block.signs or "+"
    return ["1", "[" + ";".join("1" if s == "+" else "-1" for s in signs) + "]", "0"]


# The `exprs` (dialog values) of each primitive's cell.
EXPRS = DispatchTable("the xcos target (dialog values)", over="diagram block", rules={
    "constant": lambda block, buffer, outports: [_scilab(block.value)],
    "sum": _sum,
    "gain": lambda block, buffer, outports: [_scilab(block.value)],
    "integrator": lambda block, buffer, outports: [_scilab(block.value), "0", "0", "1", "-1"],
    "fcn": _fcn,
    "mux": lambda block, buffer, outports: [str(block.inputs)],
    "product": lambda block, buffer, outports: ["[1;1]"],
    # real data, the first input passed where u2 ~= 0 (rule 2, threshold 0), no zero crossing (see simulink.py)
    "switch": lambda block, buffer, outports: ["1", "2", "0", "0"],
    "clock": lambda block, buffer, outports: [],
    "outport": lambda block, buffer, outports: [str(buffer), f"x_{outports[block.name]}", "0"],
    "port_in": lambda block, buffer, outports: [str(block.value)],
    "port_out": lambda block, buffer, outports: [str(block.value)],
})


def _port_cells(cells: list[dict], owner: str, inputs: int, outputs: int, next_id) -> tuple[list[str], list[str]]:
    """A block's input and output port cells, appended to `cells`; their ids."""
    found = ([next_id() for _ in range(inputs)], [next_id() for _ in range(outputs)])
    for tag, ids in zip(("ExplicitInputPort", "ExplicitOutputPort"), found):
        cells.extend(dict(tag=tag, id=port, parent=owner, ordering=k) for k, port in enumerate(ids, 1))
    return found


def _level_cells(level: Level, parent: str, next_id, buffer: int, outports: dict[str, str],
                 clock_ports: list[str]) -> tuple[list[dict], list[dict]]:
    """The cells and links of one level; a nested level is a SuperBlock cell holding its own."""
    cells: list[dict] = []
    links: list[dict] = []
    ports: dict[str, tuple[list[str], list[str]]] = {}
    for block in level.blocks:
        iface, simfun, simtype, btype, dep_u, dep_t = CELLS[block.kind]
        exprs = EXPRS[block.kind](block, buffer, outports)
        block_id = next_id()
        left, top, right, bottom = block.position
        cells.append(dict(tag=TAGS.get(block.kind, "BasicBlock"), id=block_id, parent=parent, iface=iface,
                          simfun=simfun, simtype=simtype, btype=btype, dep_u=dep_u, dep_t=dep_t, exprs=exprs,
                          ipar=block.value if block.kind in TAGS else None, x=left, y=top, w=right - left,
                          h=bottom - top, name=block.name, child=None,
                          shown=f"{block.name} [{block.unit}]" if block.unit else block.name))  # its label
        ports[block.name] = _port_cells(cells, block_id, block.inputs,
                                        0 if block.kind in ("outport", "port_out") else 1, next_id)
        if block.kind == "outport":
            control = next_id()
            cells.append(dict(tag="ControlPort", id=control, parent=block_id, ordering=1))
            clock_ports.append(control)
    for child in level.levels:
        block_id, root, inner_parent = next_id(), next_id(), next_id()
        inner_cells, inner_links = _level_cells(child, inner_parent, next_id, buffer, outports, clock_ports)
        left, top, right, bottom = child.position
        cells.append(dict(tag="SuperBlock", id=block_id, parent=parent, iface="SUPER_f", simfun="super",
                          simtype="DEFAULT", btype="h", dep_u=0, dep_t=0, exprs=[], ipar=None, x=left, y=top,
                          w=right - left, h=bottom - top, name=child.name,
                          child=dict(root=root, parent=inner_parent, cells=inner_cells, links=inner_links,
                                     title=f"{child.name}: {child.subsystem}")))
        ports[child.name] = _port_cells(cells, block_id, child.inputs, child.outputs, next_id)
    for line in level.lines:
        links.append(dict(tag="ExplicitLink", id=None, parent=parent,  # numbered after the clock: `_number_links`
                          source=ports[line.source][1][line.source_port - 1],
                          target=ports[line.target][0][line.target_port - 1]))
    return cells, links


def _number_links(cells: list[dict], links: list[dict], next_id) -> None:
    """Ids for a level's links, then for those of each superblock in it, in order."""
    for link in links:
        link["id"] = next_id()
    for cell in cells:
        if cell.get("child"):
            _number_links(cell["child"]["cells"], cell["child"]["links"], next_id)


def xcos_context(diagram: Diagram, banner: str, buffer: int = 100001, period: str = "1e-3",
                 smallest_state: float = 1.0) -> dict:
    """The template's context; the diagram's one absolute tolerance is its relative one (1e-10) times the
    `smallest_state`'s nominal size (`Model.nominal_sizes`), so that no state is integrated more loosely
    than to 1e-10 of its size."""
    counter = count(1)

    def next_id() -> str:
        return f"pogc:{next(counter)}"
    outports = {o[0]: o[1] for o in diagram.outputs}
    clock_ports: list[str] = []
    cells, links = _level_cells(nest(diagram, shared_outputs=False), "0:2:0", next_id, buffer, outports, clock_ports)
    clock_id = next_id()
    cells.append(dict(tag="BasicBlock", id=clock_id, parent="0:2:0", iface="SampleCLK", simfun="sampleclk",
                      simtype="C_OR_FORTRAN", btype="d", dep_u=0, dep_t=0, exprs=[period, "0"], ipar=None, x=10,
                      y=10, w=40, h=40, name="sample_clock", child=None))
    command = next_id()
    cells.append(dict(tag="CommandPort", id=command, parent=clock_id, ordering=1))
    _number_links(cells, links, next_id)
    for control in clock_ports:  # the outports are all at the top level
        links.append(dict(tag="CommandControlLink", id=next_id(), parent="0:2:0", source=command, target=control))
    context = [f"{name}={_scilab(value)}" for name, value, _ in diagram.params]
    context += [f"{name}={_scilab(value)}" for name, value in diagram.inputs]
    return dict(d=diagram, cells=cells, links=links, context=context, banner=banner,
                absolute_tolerance=f"{1e-10 * min(smallest_state, 1.0):.3E}",
                outputs=[(f"x_{state}", state, width) for _, state, width in diagram.outputs])


def _files(model: Model) -> dict[str, str | bytes]:
    context = xcos_context(build_diagram(model, "switch"), TARGET.banner(model, ".xcos"),
                           smallest_state=min(model.nominal_sizes, default=1.0))
    return {f"{model.name}.xcos": render_template("xcos/diagram.xcos.j2", **context)}


TARGET = Target("xcos", "the POG scheme as a Scilab Xcos diagram", _files, {".xcos": XML_BANNER},
                         RESERVED, "Scilab")
