"""Printing a `Diagram` for Simulink (.mdl, a MATLAB build script, an init script) and bdsim (a Python script).

Values are printed with sympy's Octave printer (MATLAB syntax) or its Python
printer, strict, with the model's parameters as named variables.
"""

from __future__ import annotations

import sympy as sp
from sympy.printing.octave import OctaveCodePrinter
from sympy.printing.pycode import PythonCodePrinter

from .diagram import Block, Diagram
from .expressions import is_matrix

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


def bdsim_context(diagram: Diagram, banner: str) -> dict:
    blocks = []
    for block in diagram.blocks:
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
            call = f"bd.PROD('**', matrix=False, name={block.name!r})"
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
