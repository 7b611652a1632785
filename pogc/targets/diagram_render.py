"""Printing a `Diagram` for Simulink (.mdl, a MATLAB build script, an init script) and bdsim (a Python script).

Values are printed with sympy's Octave printer (MATLAB syntax) or its Python
printer, strict, with the model's parameters as named variables.
"""

from __future__ import annotations

import sympy as sp
from sympy.printing.octave import OctaveCodePrinter
from sympy.printing.pycode import PythonCodePrinter

from .block_diagram import Block, Diagram
from ..language.expressions import is_matrix

SIMULINK_LIBRARY = {
    "constant": "simulink/Sources/Constant", "clock": "simulink/Sources/Clock",
    "sum": "simulink/Math Operations/Sum", "gain": "simulink/Math Operations/Gain",
    "integrator": "simulink/Continuous/Integrator", "fcn": "simulink/User-Defined Functions/Fcn",
    "mux": "simulink/Signal Routing/Mux", "product": "simulink/Math Operations/Product",
    "outport": "simulink/Sinks/Out1",
}
SIMULINK_TYPES = {"constant": "Constant", "clock": "Clock", "sum": "Sum", "gain": "Gain",
                  "integrator": "Integrator", "fcn": "Fcn", "mux": "Mux", "product": "Product", "outport": "Outport"}


def matlab(value) -> str:
    printer = OctaveCodePrinter({"strict": True, "inline": True})
    if is_matrix(value):
        rows = ["; ".join(", ".join(printer.doprint(sp.sympify(value[i, j])) for j in range(value.cols))
                          for i in range(value.rows))]
        return f"[{rows[0]}]"
    return printer.doprint(sp.sympify(value))


def python(value) -> str:
    printer = PythonCodePrinter({"strict": True, "fully_qualified_modules": True})
    if is_matrix(value):
        rows = ", ".join("[" + ", ".join(printer.doprint(sp.sympify(value[i, j])) for j in range(value.cols)) + "]"
                         for i in range(value.rows))
        return f"numpy.array([{rows}], dtype=float)"
    return printer.doprint(sp.sympify(value))


def _fcn_matlab(block: Block) -> str:
    mapping = {s: sp.Symbol(f"u({k})") for k, s in enumerate(block.args, 1)}
    return matlab(block.value.xreplace(mapping))


def _fcn_python(block: Block) -> str:
    mapping = {s: sp.Symbol(f"u[{k}]") for k, s in enumerate(block.args)}
    return python(block.value.xreplace(mapping))


def simulink_params(block: Block) -> list[tuple[str, str]]:
    """(Simulink parameter, value) pairs of one block, values as MATLAB expressions."""
    if block.kind == "constant":
        return [("Value", matlab(block.value))]
    if block.kind == "sum":
        return [("Inputs", block.signs or "+")]
    if block.kind == "gain":
        pairs = [("Gain", matlab(block.value))]
        if is_matrix(block.value):
            pairs.append(("Multiplication", "Matrix(K*u)"))
        return pairs
    if block.kind == "integrator":
        return [("InitialCondition", matlab(block.value))]
    if block.kind == "fcn":
        return [("Expr", _fcn_matlab(block))]
    if block.kind == "mux":
        return [("Inputs", str(block.inputs))]
    if block.kind == "product":
        return [("Inputs", "2"), ("Multiplication", "Element-wise(.*)")]
    return []


def branches(diagram: Diagram) -> list[tuple[str, int, list[tuple[str, int]]]]:
    """Lines grouped by their source port, in order: fan-out is one Line with Branches."""
    grouped: dict[tuple[str, int], list[tuple[str, int]]] = {}
    for line in diagram.lines:
        grouped.setdefault((line.source, line.source_port), []).append((line.target, line.target_port))
    return [(source, port, targets) for (source, port), targets in grouped.items()]


def simulink_context(diagram: Diagram, banner_mdl: str, banner_m: str) -> dict:
    blocks = []
    for sid, block in enumerate(diagram.blocks, 1):
        outputs = 0 if block.kind == "outport" else 1
        ports = [block.inputs, outputs]
        extra = [("Port", str(1 + [o[0] for o in diagram.outputs].index(block.name)))] if block.kind == "outport" \
            else []
        blocks.append(dict(name=block.name, type=SIMULINK_TYPES[block.kind], library=SIMULINK_LIBRARY[block.kind],
                           sid=sid, ports=ports, position=list(block.position),
                           params=simulink_params(block) + extra))
    return dict(d=diagram, blocks=blocks, lines=branches(diagram), banner_mdl=banner_mdl, banner_m=banner_m,
                params=[(name, matlab(value), doc) for name, value, doc in diagram.params],
                inputs=[(name, matlab(value)) for name, value in diagram.inputs])


def _in_table(diagram: Diagram, value):
    """Parameters and inputs read from the script's table `P`, so no model name shadows a name of the script."""
    names = {name for name, _, _ in diagram.params} | {name for name, _ in diagram.inputs}
    value = sp.sympify(value) if not is_matrix(value) else value
    mapping = {s: sp.Symbol(f'P["{s.name}"]') for s in value.free_symbols if s.name in names}
    return value.xreplace(mapping)


def bdsim_context(diagram: Diagram, banner: str) -> dict:
    blocks = []
    from dataclasses import replace
    for block in diagram.blocks:
        if block.value is not None:
            block = replace(block, value=_in_table(diagram, block.value))
        if block.kind == "constant":
            call = f"bd.CONSTANT({python(block.value)}, name={block.name!r})"
        elif block.kind == "clock":
            call = f"bd.TIME(name={block.name!r})"
        elif block.kind == "sum":
            call = (f"bd.SUM({block.signs!r}, name={block.name!r})" if block.signs else
                    f"bd.FUNCTION(lambda u: numpy.sum(u), nin=1, nout=1, name={block.name!r})")
        elif block.kind == "gain" and is_matrix(block.value) and block.value.cols == 1:
            # a column gain acts on a scalar signal: scale a 1-D vector (bdsim keeps vectors 1-D)
            column = ", ".join(python(v) for v in block.value)
            call = f"bd.GAIN(numpy.array([{column}], dtype=float), name={block.name!r})"
        elif block.kind == "gain":
            call = f"bd.GAIN({python(block.value)}, premul=True, name={block.name!r})" if is_matrix(block.value) \
                else f"bd.GAIN({python(block.value)}, name={block.name!r})"
        elif block.kind == "integrator":
            x0 = block.value
            initial = (f"numpy.array([{', '.join(python(v) for v in x0)}], dtype=float)" if is_matrix(x0)
                       else python(x0))
            call = f"bd.INTEGRATOR(x0={initial}, name={block.name!r})"
        elif block.kind == "fcn":
            call = (f"bd.FUNCTION(lambda v: (lambda u: {_fcn_python(block)})(numpy.ravel(v)), nin=1, nout=1, "
                    f"name={block.name!r})")
        elif block.kind == "mux":
            call = f"bd.MUX({block.inputs}, name={block.name!r})"
        elif block.kind == "product":
            call = f"bd.PROD('**', name={block.name!r})"  # element-wise: the inputs are vectors
        else:
            call = f"bd.NULL(1, name={block.name!r})"  # a sink: the integrators hold the states
        # `pogc...` names are reserved in models, so these cannot shadow a parameter
        blocks.append(dict(name=block.name, call=call, variable=f"pogc_block{len(blocks)}"))
    variables = {b["name"]: b["variable"] for b in blocks}
    lines = [dict(source=variables[l.source], port=l.source_port - 1, target=variables[l.target],
                  target_port=l.target_port - 1) for l in diagram.lines]
    return dict(d=diagram, blocks=blocks, lines=lines, banner=banner,
                params=[(name, python(value), doc) for name, value, doc in diagram.params],
                inputs=[(name, python(value)) for name, value in diagram.inputs],
                integrators=[variables[b.name] for b in diagram.blocks if b.kind == "integrator"])


# ---- Xcos -----------------------------------------------------------------------------

XCOS = {  # interface function, simulation function, its type, block type, dependsOnU, dependsOnT
    "constant": ("CONST_m", "cstblk4", "C_OR_FORTRAN", "d", 0, 0),
    "sum": ("SUMMATION", "summation", "C_OR_FORTRAN", "c", 1, 0),
    "gain": ("GAINBLK_f", "gain", "DEFAULT", "c", 1, 0),
    "integrator": ("INTEGRAL_m", "integral_func", "C_OR_FORTRAN", "c", 0, 1),
    "fcn": ("EXPRESSION", "evaluate_expr", "C_OR_FORTRAN", "c", 1, 0),
    "mux": ("MUX", "multiplex", "C_OR_FORTRAN", "c", 1, 0),
    "product": ("PRODUCT", "product", "C_OR_FORTRAN", "c", 1, 0),
    "clock": ("TIME_f", "timblk", "DEFAULT", "c", 0, 1),
    "outport": ("TOWS_c", "tows_c", "C_OR_FORTRAN", "d", 0, 0),
}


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


def xcos_context(diagram: Diagram, banner: str, buffer: int = 100001, period: str = "1e-3") -> dict:
    counter = iter(range(1, 1_000_000))
    next_id = lambda: f"pogc:{next(counter)}"
    cells, links, ports = [], [], {}
    outports = {o[0]: o[1] for o in diagram.outputs}
    clock_ports = []
    for block in diagram.blocks:
        iface, simfun, simtype, btype, dep_u, dep_t = XCOS[block.kind]
        if block.kind == "constant":
            exprs = [_scilab(block.value)]
        elif block.kind == "sum":
            signs = block.signs or "+"
            exprs = ["1", "[" + ";".join("1" if s == "+" else "-1" for s in signs) + "]", "0"]
        elif block.kind == "gain":
            exprs = [_scilab(block.value)]
        elif block.kind == "integrator":
            exprs = [_scilab(block.value), "0", "0", "1", "-1"]
        elif block.kind == "fcn":
            mapping = {s: sp.Symbol(f"u{k}") for k, s in enumerate(block.args, 1)}
            exprs = [str(len(block.args)), _scalar_scilab(block.value.xreplace(mapping)), "0"]
        elif block.kind == "mux":
            exprs = [str(block.inputs)]
        elif block.kind == "product":
            exprs = ["[1;1]"]
        elif block.kind == "clock":
            exprs = []
        else:
            exprs = [str(buffer), f"x_{outports[block.name]}", "0"]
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
