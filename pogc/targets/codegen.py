"""What the simulator targets share: `Model` -> `SimulatorSpec`, plain strings and tuples for the templates.

Every expression of the state space is printed here with sympy's code printers
(C99, Python `math`, NumPy), in strict mode so that anything they cannot
print is an error rather than a comment in the output, after common
subexpression elimination.  The templates only iterate what this builds.

Variables in the generated code: `z` is the simulation state (the energy states
`x` followed by the kinematic states), `u` the inputs, `p` the parameters, `t`
the time.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.pycode import PythonCodePrinter

from ..language.expressions import TIME, is_matrix, substitute
from ..language.names import identifier
from ..language.sparse import Sparse
from ..model import Model
from .printers import sum_text


@dataclass(frozen=True)
class Code:
    """Expressions after cse: temporaries to compute first, then one result per entry."""

    temporaries: tuple[tuple[str, str], ...]
    results: tuple[str, ...]


@dataclass(frozen=True)
class Entry:
    row: int
    col: int
    index: int  # position of the value in the block's results


@dataclass(frozen=True)
class SimulatorSpec:
    model: str
    doc: str
    source: str
    states: tuple[str, ...]
    kinematic: tuple[str, ...]
    inputs: tuple[str, ...]
    params: tuple[str, ...]
    param_defaults: tuple[str, ...]  # as float literals
    param_units: tuple[str, ...]
    param_docs: tuple[str, ...]
    input_defaults: tuple[str, ...]
    outputs: tuple[str, ...]  # y_<input> for y = B'x, then the model's named outputs
    n_states: int
    n_z: int
    l_diagonal: bool
    l_entries: tuple[Entry, ...]
    a_entries: tuple[Entry, ...]
    b_entries: tuple[Entry, ...]
    a_sym_entries: tuple[Entry, ...]
    code: dict  # block name -> Code, for one language
    nonlinear: bool = False  # a nonlinear model: the implicit steps use Newton (`_implicit_blocks`)
    stores: tuple[StoreSpec, ...] = ()  # its stores with `energy`


def _float_literal(value: sp.Expr) -> str:
    number = float(value)
    text = repr(number)
    return text if ("." in text or "e" in text or "inf" in text or "nan" in text) else text + ".0"


def _symbol_map(model: Model, language: str) -> dict:
    mapping = {}
    for k, symbol in enumerate(model.z):
        mapping[symbol] = sp.Symbol(f"z[{k}]", real=True)
    for k, symbol in enumerate(model.space.inputs):
        mapping[symbol] = sp.Symbol(f"u[{k}]", real=True)
    for k, param in enumerate(model.param_records):
        mapping[param.symbol] = sp.Symbol(f"p->{identifier(param.name)}" if language == "c" else f"p[{k}]",
                                          real=True)
    mapping[TIME] = sp.Symbol("t", real=True)
    nonlinear = model.space.nonlinear
    for store in nonlinear.stores if nonlinear is not None else ():
        for k, variable in enumerate(store.power_variables):
            mapping[variable] = sp.Symbol(f"e[{store.offset + k}]", real=True)
    return mapping


class _PortableC99(C99CodePrinter):
    """C99 without the `M_PI`-style macros, which strict C99 (`-std=c99`) does not define."""

    def _print_NumberSymbol(self, expr) -> str:
        return repr(float(expr))  # the shortest literal that reads back as the same double

    _print_Pi = _print_NumberSymbol
    _print_Exp1 = _print_NumberSymbol


class _NumPy(NumPyPrinter):
    """NumPy with `min`/`max` as nested `numpy.minimum`/`numpy.maximum` (sympy's own needs `functools`)."""

    def _fold(self, expr, function: str) -> str:
        args = [self._print(a) for a in expr.args]
        text = args[-1]
        for arg in reversed(args[:-1]):
            text = f"numpy.{function}({arg}, {text})"
        return text

    def _print_Min(self, expr) -> str:
        return self._fold(expr, "minimum")

    def _print_Max(self, expr) -> str:
        return self._fold(expr, "maximum")


def _printer(language: str):
    if language == "c":
        return _PortableC99({"strict": True, "math_macros": {}})
    if language == "numpy":
        return _NumPy({"strict": True, "fully_qualified_modules": True})
    return PythonCodePrinter({"strict": True, "fully_qualified_modules": True})


@dataclass(frozen=True)
class Terms:
    """A sum to be printed term by term in this order (the quadratic forms; see `printers.sum_text`)."""

    terms: tuple[sp.Expr, ...]


@dataclass(frozen=True)
class _Reduced:
    """A block's expressions after cse, before printing: the same for every language of one symbol map."""

    temporaries: tuple[tuple[sp.Symbol, sp.Expr], ...]
    reduced: tuple[sp.Expr, ...]
    spans: tuple[tuple[int, int, bool], ...]  # per expression: first reduced entry, count, is a Terms


# The temporaries' prefix per block: `L` is printed in the same function as `f` (the rhs), so its
# temporaries need names of their own.
_PREFIX = {"L": "_l"}


def _reduce(expressions: list, mapping: dict, inline, prefix: str = "_c") -> _Reduced:
    """cse over every expression (a `Terms` counts as its terms)."""
    spans: list[tuple[int, int, bool]] = []
    flat: list[sp.Expr] = []
    for expression in expressions:
        parts = expression.terms if isinstance(expression, Terms) else (expression,)
        spans.append((len(flat), len(parts), isinstance(expression, Terms)))
        flat.extend(inline(sp.sympify(e)).xreplace(mapping) for e in parts)
    # cse never names an atom (a number, a symbol), so only the rest is handed to it: the same result,
    # without cse's per-expression cost on the many plain entries of a large model
    compound = [k for k, e in enumerate(flat) if not e.is_Atom]
    temporaries, found = sp.cse([flat[k] for k in compound], symbols=sp.numbered_symbols(prefix),
                                optimizations=None, order="none")
    reduced = list(flat)
    for k, value in zip(compound, found):
        reduced[k] = value
    return _Reduced(tuple(temporaries), tuple(reduced), tuple(spans))


def _print(block: _Reduced, language: str) -> Code:
    printer = _printer(language)
    reduced = block.reduced
    results = tuple(sum_text(reduced[start:start + count], printer.doprint) if is_sum else printer.doprint(
        reduced[start]) for start, count, is_sum in block.spans)
    return Code(tuple((str(name), printer.doprint(value)) for name, value in block.temporaries), results)


def _entries(matrix: Sparse) -> tuple[list[Entry], list]:
    entries: list[Entry] = []
    values: list[sp.Expr] = []
    for i, j, value in matrix.nonzeros:
        entries.append(Entry(i, j, len(values)))
        values.append(value)
    return entries, values


def blocks_of(model: Model) -> dict[str, list]:
    """The expressions of each generated function, in terms of the model's symbols."""
    space = model.space
    # a nonlinear model's rows in the states: x = dE/dq and the laws' outputs substituted
    f = [space.closed(row) for row in space.rows]
    rates = [rate for _, rate in space.kinematic]
    y = [space.closed(value) for value in space.y]
    named = []
    for output in model.outputs:
        named.extend(list(output.value) if is_matrix(output.value) else [output.value])
    initial = [substitute(v, model.input_defaults) for v in model.z_initial]
    blocks = {
        "f": f + rates,
        "outputs": y + named,
        "power": [Terms(tuple(space.closed(term) for term in terms))
                  for terms in (space.energy_terms, space.dissipated_terms, space.supplied_terms)],
        "initial": initial,
    }
    if model.has_feedthrough:  # the midpoint rule adds it, at the midpoint, to what it supplies and dissipates
        blocks["feedthrough"] = [Terms(space.feedthrough_terms)]
    if space.nonlinear is not None:
        blocks.update(_implicit_blocks(model))
    return blocks


def _implicit_blocks(model: Model) -> dict[str, list]:
    """What the implicit steps of a nonlinear model evaluate (see simulators.md, "Nonlinear models").

    `f_open` and `power_open` take the power variables of the stores with
    `energy` as an argument `e` (the laws' outputs substituted), so that one
    step can evaluate them at the midpoint's gradient or at a discrete
    gradient; `energies` is each such store's E, `gradients` its dE/dq.
    """
    space = model.space
    nonlinear = space.nonlinear
    assert nonlinear is not None
    f = [nonlinear.open(row) for row in space.rows]
    return {
        "f_open": f + [rate for _, rate in space.kinematic],
        "power_open": [Terms(tuple(nonlinear.open(term) for term in terms))
                       for terms in (space.dissipated_terms, space.supplied_terms)],
        "energies": [store.energy for store in nonlinear.stores],
        "gradients": [g for store in nonlinear.stores for g in store.gradient],
    }


@dataclass(frozen=True)
class StoreSpec:
    offset: int  # its first state in z
    dim: int
    index: int  # its place in `energies`


# Blocks a language's templates do not print: the C library computes x' A_s x from A (see model.c.j2).
_UNUSED = {"c": frozenset({"A_s"})}


def spec_for(model: Model, language: str) -> SimulatorSpec:
    """Everything a template for `language` (`c`, `python` or `numpy`) needs."""
    return specs_for(model, language)[0]


def specs_for(model: Model, *languages: str) -> tuple[SimulatorSpec, ...]:
    """`spec_for` each language; cse runs once for the languages that share a symbol map (python, numpy)."""
    space = model.space
    l_entries, l_values = _entries(space.L)
    a_entries, a_values = _entries(space.A)
    b_entries, b_values = _entries(space.B)
    s_entries, s_values = _entries(space.A_s)
    blocks = {**blocks_of(model), "L": l_values, "A": a_values, "B": b_values, "A_s": s_values}
    reduced: dict[str, dict[str, _Reduced]] = {}
    specs = []
    for language in languages:
        symbols = "c" if language == "c" else "python"
        if symbols not in reduced:
            mapping = _symbol_map(model, symbols)
            reduced[symbols] = {name: _reduce(values, mapping, model.inline, _PREFIX.get(name, "_c"))
                                for name, values in blocks.items()
                                if name not in _UNUSED.get(symbols, ())}
        code = {name: _print(block, language) for name, block in reduced[symbols].items()}
        specs.append(_spec(model, code, l_entries, a_entries, b_entries, s_entries))
    return tuple(specs)


def output_names(model: Model) -> tuple[str, ...]:
    """y_<input> for y = C x + D u, then the model's named outputs (a vector's entries as name[k])."""
    outputs = tuple(f"y_{name}" for name in model.inputs)
    for output in model.outputs:
        dim = output.value.shape[0] if is_matrix(output.value) else 1
        outputs += (output.name,) if dim == 1 else tuple(f"{output.name}[{k}]" for k in range(dim))
    return outputs


def _spec(model: Model, code: dict, l_entries, a_entries, b_entries, s_entries) -> SimulatorSpec:
    outputs = output_names(model)
    input_defaults = tuple(_float_literal(d) for d in model.numeric_input_defaults.values())
    return SimulatorSpec(
        model=model.name, doc=model.doc, source=model.file,
        states=model.states, kinematic=model.kinematic_states, inputs=model.inputs,
        params=tuple(p.name for p in model.param_records),
        param_defaults=tuple(_float_literal(p.default) for p in model.param_records),
        param_units=tuple(p.unit for p in model.param_records),
        param_docs=tuple(p.doc for p in model.param_records),
        input_defaults=input_defaults,
        outputs=outputs,
        n_states=len(model.states), n_z=len(model.states) + len(model.kinematic_states),
        l_diagonal=all(e.row == e.col for e in l_entries),
        l_entries=tuple(l_entries), a_entries=tuple(a_entries), b_entries=tuple(b_entries),
        a_sym_entries=tuple(s_entries), code=code, nonlinear=model.space.nonlinear is not None,
        stores=tuple(StoreSpec(store.offset, len(store.gradient), k)
                     for k, store in enumerate(model.space.nonlinear.stores)) if model.space.nonlinear else ())
