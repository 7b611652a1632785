"""Target `bdsim`: the block diagram as a Python script for the bdsim block-diagram simulator."""

from __future__ import annotations

import keyword
from dataclasses import replace

import sympy as sp
from sympy.printing.pycode import PythonCodePrinter

from pogc.compiler.model import Model
from pogc.ground.kinds import DispatchTable
from pogc.semantics.expressions import is_matrix
from pogc.targets.block_diagram import Block, Diagram, build_diagram, guard_text
from pogc.targets.printers import OWN_SETTINGS
from pogc.targets.python import COMMENT
from pogc.targets.registry import Target
from pogc.targets.templates import render_template


class _Printer(PythonCodePrinter):
    def _print_Guard(self, expr) -> str:  # a diagram built with switches (see CALLS["switch"])
        return guard_text(self, expr)


def python(value) -> str:
    printer = _Printer({**OWN_SETTINGS, "strict": True, "fully_qualified_modules": True})
    if is_matrix(value):
        rows = ", ".join("[" + ", ".join(printer.doprint(sp.sympify(value[i, j])) for j in range(value.cols)) + "]"
                         for i in range(value.rows))
        return f"numpy.array([{rows}], dtype=float)"
    return printer.doprint(sp.sympify(value))


def _fcn_python(block: Block) -> str:
    mapping = {s: sp.Symbol(f"u[{k}]") for k, s in enumerate(block.args)}
    return python(block.value.xreplace(mapping))


def _table_names(diagram: Diagram) -> frozenset[str]:
    return frozenset({name for name, _, _ in diagram.params} | {name for name, _ in diagram.inputs})


def _in_table(names: frozenset[str], value, arguments: frozenset[str] = frozenset()):
    """Parameters and inputs read from the script's table `P`, so no model name shadows a name of the script;
    but not `arguments`, the block's input signals."""
    value = sp.sympify(value) if not is_matrix(value) else value
    mapping = {s: sp.Symbol(f'P["{s.name}"]') for s in value.free_symbols
               if s.name in names and s.name not in arguments}
    return value.xreplace(mapping)


def _sum(block: Block) -> str:
    if block.signs:
        return f"bd.SUM({block.signs!r}, name={block.name!r})"
    return f"bd.FUNCTION(lambda u: numpy.sum(u), nin=1, nout=1, name={block.name!r})"


def _gain(block: Block) -> str:
    if is_matrix(block.value) and block.value.cols == 1:
        # a column gain acts on a scalar signal: scale a 1-D vector (bdsim keeps vectors 1-D)
        column = ", ".join(python(v) for v in block.value)
        return f"bd.GAIN(numpy.array([{column}], dtype=float), name={block.name!r})"
    if is_matrix(block.value):
        return f"bd.GAIN({python(block.value)}, premul=True, name={block.name!r})"
    return f"bd.GAIN({python(block.value)}, name={block.name!r})"


def _integrator(block: Block) -> str:
    x0 = block.value
    initial = f"numpy.array([{', '.join(python(v) for v in x0)}], dtype=float)" if is_matrix(x0) else python(x0)
    return f"bd.INTEGRATOR(x0={initial}, name={block.name!r})"


# The bdsim call that makes each primitive.
CALLS = DispatchTable("the bdsim target", over="diagram block", rules={
    "constant": lambda block: f"bd.CONSTANT({python(block.value)}, name={block.name!r})",
    "clock": lambda block: f"bd.TIME(name={block.name!r})",
    "sum": _sum,
    "gain": _gain,
    "integrator": _integrator,
    # a float: a condition's True is not a number to bdsim's MUX
    "fcn": lambda block: (f"bd.FUNCTION(lambda v: (lambda u: float({_fcn_python(block)}))(numpy.ravel(v)), nin=1, "
                          f"nout=1, name={block.name!r})"),
    "mux": lambda block: f"bd.MUX({block.inputs}, name={block.name!r})",
    "product": lambda block: f"bd.PROD('**', name={block.name!r})",  # element-wise: the inputs are vectors
    # a diagram built with switches (bdsim's own is built without: a Python conditional is lazy already)
    "switch": lambda block: (f"bd.FUNCTION(lambda a, c, b: a if c else b, nin=3, nout=1, "
                             f"name={block.name!r})"),
    "outport": lambda block: f"bd.NULL(1, name={block.name!r})",  # a sink: the integrators hold the states
})


def bdsim_context(diagram: Diagram, banner: str) -> dict:
    blocks: list[dict[str, str]] = []
    names = _table_names(diagram)
    for block in diagram.blocks:
        if block.value is not None:
            # a Fcn's arguments are its input signals, even an input's name (not `names - arguments`: a copy of
            # the table per block, which made the script of a 25 000-state ladder 3.8 times the 12 500's)
            block = replace(block, value=_in_table(names, block.value, frozenset(a.name for a in block.args)))
        # `pogc...` names are reserved in models, so these cannot shadow a parameter
        blocks.append(dict(name=block.name, call=CALLS[block.kind](block), variable=f"pogc_block{len(blocks)}"))
    variables = {b["name"]: b["variable"] for b in blocks}
    lines = [dict(source=variables[line.source], port=line.source_port - 1, target=variables[line.target],
                  target_port=line.target_port - 1) for line in diagram.lines]
    return dict(d=diagram, blocks=blocks, lines=lines, banner=banner,
                params=[(name, python(value), doc) for name, value, doc in diagram.params],
                inputs=[(name, python(value)) for name, value in diagram.inputs],
                integrators=[variables[b.name] for b in diagram.blocks if b.kind == "integrator"])


def _files(model: Model) -> dict[str, str | bytes]:
    context = bdsim_context(build_diagram(model), TARGET.banner(model, ".py"))
    return {f"{model.name}_bdsim.py": render_template("bdsim/diagram.py.j2", **context)}


TARGET = Target("bdsim", "the POG scheme as a bdsim block-diagram script (Python)", _files,
                         {".py": COMMENT}, frozenset(keyword.kwlist), "Python")
