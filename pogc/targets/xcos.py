"""Target `xcos`: the block diagram as a Scilab Xcos diagram (`.xcos`, XML), with its parameters in the context."""

from __future__ import annotations

from itertools import count

import sympy as sp
from sympy.printing.octave import OctaveCodePrinter

from ..model import Model
from .block_diagram import Block, Diagram, build_diagram
from .registry import Comment, Rules, Target, visible
from .simulink import matlab
from .templates import escaper, render_template


@escaper("xml_comment")
def comment(text: str) -> str:
    """Text inside an XML `<!-- -->` comment: no `--` (nor a final `-`), no control character."""
    return visible(text).replace("--", "- -").replace("--", "- -")


def instruction(text: str) -> str:
    """Text inside the `<?pogc ?>` processing instruction that holds the banner: no `?>`."""
    return visible(text).replace("?>", "? >")


XML_BANNER = Comment("<?pogc ", " ?>", escape=instruction)
# Scilab's keywords: parameters become variables of the diagram's context.
RESERVED = frozenset("""abort break case catch continue do else elseif end endfunction for function if resume
return select then try while""".split())

# interface function, simulation function, its type, block type, dependsOnU, dependsOnT
CELLS = Rules("the xcos target", {
    "constant": ("CONST_m", "cstblk4", "C_OR_FORTRAN", "d", 0, 0),
    "sum": ("SUMMATION", "summation", "C_OR_FORTRAN", "c", 1, 0),
    "gain": ("GAINBLK_f", "gain", "DEFAULT", "c", 1, 0),
    "integrator": ("INTEGRAL_m", "integral_func", "C_OR_FORTRAN", "c", 0, 1),
    "fcn": ("EXPRESSION", "evaluate_expr", "C_OR_FORTRAN", "c", 1, 0),
    "mux": ("MUX", "multiplex", "C_OR_FORTRAN", "c", 1, 0),
    "product": ("PRODUCT", "product", "C_OR_FORTRAN", "c", 1, 0),
    "clock": ("TIME_f", "timblk", "DEFAULT", "c", 0, 1),
    "outport": ("TOWS_c", "tows_c", "C_OR_FORTRAN", "d", 0, 0),
})


def _scilab(value) -> str:
    return matlab(value)


class _ScilabExpressionPrinter(OctaveCodePrinter):
    """Scalar Scilab for the EXPRESSION block, whose evaluator knows no `sqrt`: powers of one half instead."""

    def _print_Pow(self, expr):
        if expr.exp in (sp.S.Half, -sp.S.Half):
            return f"({self._print(expr.base)})^({'0.5' if expr.exp > 0 else '-0.5'})"
        return super()._print_Pow(expr)


def _scalar_scilab(expression) -> str:
    text = _ScilabExpressionPrinter({"strict": True, "inline": True}).doprint(sp.sympify(expression))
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
EXPRS = Rules("the xcos target (dialog values)", {
    "constant": lambda block, buffer, outports: [_scilab(block.value)],
    "sum": _sum,
    "gain": lambda block, buffer, outports: [_scilab(block.value)],
    "integrator": lambda block, buffer, outports: [_scilab(block.value), "0", "0", "1", "-1"],
    "fcn": _fcn,
    "mux": lambda block, buffer, outports: [str(block.inputs)],
    "product": lambda block, buffer, outports: ["[1;1]"],
    "clock": lambda block, buffer, outports: [],
    "outport": lambda block, buffer, outports: [str(buffer), f"x_{outports[block.name]}", "0"],
})


def xcos_context(diagram: Diagram, banner: str, buffer: int = 100001, period: str = "1e-3") -> dict:
    counter = count(1)

    def next_id() -> str:
        return f"pogc:{next(counter)}"
    cells: list[dict] = []
    links: list[dict] = []
    ports: dict[str, tuple[list[str], list[str]]] = {}
    outports = {o[0]: o[1] for o in diagram.outputs}
    clock_ports = []
    for block in diagram.blocks:
        iface, simfun, simtype, btype, dep_u, dep_t = CELLS[block.kind]
        exprs = EXPRS[block.kind](block, buffer, outports)
        block_id = next_id()
        left, top, right, bottom = block.position
        cells.append(dict(tag="BasicBlock", id=block_id, iface=iface, simfun=simfun, simtype=simtype, btype=btype,
                          dep_u=dep_u, dep_t=dep_t, exprs=exprs, x=left, y=top, w=right - left, h=bottom - top,
                          name=block.name))
        inputs = [next_id() for _ in range(block.inputs)]
        outputs = [] if block.kind == "outport" else [next_id()]
        for k, port in enumerate(inputs, 1):
            cells.append(dict(tag="ExplicitInputPort", id=port, parent=block_id, ordering=k))
        for k, port in enumerate(outputs, 1):
            cells.append(dict(tag="ExplicitOutputPort", id=port, parent=block_id, ordering=k))
        if block.kind == "outport":
            control = next_id()
            cells.append(dict(tag="ControlPort", id=control, parent=block_id, ordering=1))
            clock_ports.append(control)
        ports[block.name] = (inputs, outputs)
    clock_id = next_id()
    cells.append(dict(tag="BasicBlock", id=clock_id, iface="SampleCLK", simfun="sampleclk", simtype="C_OR_FORTRAN",
                      btype="d", dep_u=0, dep_t=0, exprs=[period, "0"], x=10, y=10, w=40, h=40, name="sample_clock"))
    command = next_id()
    cells.append(dict(tag="CommandPort", id=command, parent=clock_id, ordering=1))
    for line in diagram.lines:
        links.append(dict(tag="ExplicitLink", id=next_id(), source=ports[line.source][1][line.source_port - 1],
                          target=ports[line.target][0][line.target_port - 1]))
    for control in clock_ports:
        links.append(dict(tag="CommandControlLink", id=next_id(), source=command, target=control))
    context = [f"{name}={_scilab(value)}" for name, value, _ in diagram.params]
    context += [f"{name}={_scilab(value)}" for name, value in diagram.inputs]
    return dict(d=diagram, cells=cells, links=links, context=context, banner=banner,
                outputs=[(f"x_{state}", state, width) for _, state, width in diagram.outputs])


def _files(model: Model) -> dict[str, str | bytes]:
    context = xcos_context(build_diagram(model), TARGET.banner(model, ".xcos"))
    return {f"{model.name}.xcos": render_template("xcos/diagram.xcos.j2", **context)}


TARGET = Target("xcos", "the POG scheme as a Scilab Xcos diagram", _files, {".xcos": XML_BANNER},
                         RESERVED, "Scilab")
