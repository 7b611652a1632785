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

import math
import re
from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp
from sympy.printing.c import C99CodePrinter
from sympy.printing.jscode import JavascriptCodePrinter
from sympy.printing.numpy import NumPyPrinter
from sympy.printing.precedence import PRECEDENCE
from sympy.printing.pycode import PythonCodePrinter

from pogc.compiler.model import Model
from pogc.derivation.sparse import Sparse
from pogc.ground import methods
from pogc.ground.writer import CSV_BOOKS, header_with_units
from pogc.semantics.expressions import TIME, is_matrix, substitute
from pogc.semantics.names import identifier
from pogc.targets.printers import sum_text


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
    csv_header: str  # the header row of the CSV the generated program writes, with units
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
    param_signs: tuple[str, ...]  # positive, nonnegative or real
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
    nominal: tuple[str, ...] = ()  # each state's typical size (float literals): what the adaptive atol scales
    dense_most: int = methods.DENSE_MOST

    @property
    def sparse(self) -> bool:
        """Past `methods.DENSE_MOST` states: sparse matrices (Python), no dense implicit step (C)."""
        return self.n_z > self.dense_most


def _float_literal(value: sp.Expr) -> str:
    number = float(value)
    text = repr(number)
    return text if ("." in text or "e" in text or "inf" in text or "nan" in text) else text + ".0"


def _symbol_map(model: Model, language: str) -> dict[sp.Basic, str]:
    """The generated code's variable for each of the model's symbols."""
    mapping: dict[sp.Basic, str] = {}
    for k, symbol in enumerate(model.z):
        mapping[symbol] = f"z[{k}]"
    for k, symbol in enumerate(model.space.inputs):
        mapping[symbol] = f"u[{k}]"
    for k, param in enumerate(model.param_records):
        mapping[param.symbol] = f"p->{identifier(param.name)}" if language == "c" else f"p[{k}]"
    mapping[TIME] = "t"
    nonlinear = model.space.nonlinear
    for store in nonlinear.stores if nonlinear is not None else ():
        for k, variable in enumerate(store.power_variables):
            mapping[variable] = f"e[{store.offset + k}]"
    return mapping


class _Naming:
    """A code printer that writes a named expression as its name, at print time.

    The names are the generated code's variables for the model's symbols
    (`z[0]`, `p->R`) and the temporaries of `_reduce`; substituting them while
    printing, rather than rebuilding each expression with them first, is what
    keeps generation linear and lean on a large model.  A printer's parts that
    rebuild a subexpression (a quotient, a sign taken out) may meet a node that
    was not in the expression: only the temporaries computed before the one
    being printed are used for it, so no name is read before it is set; printing
    a value instead of its name is the same number.
    """

    names: dict  # expression -> (the temporary's place, or -1 for a symbol; the name)
    parts: dict  # see `_Reduced.parts`
    _format_code: Callable[[list[str]], list[str]]  # the code printer's
    _before: float = math.inf  # temporaries usable where the text goes: those with a smaller place
    _atoms: dict  # atom -> its text

    def text(self, expression: sp.Basic, place: float = math.inf) -> str:
        """`expression` as code where the temporaries before `place` are set; strict, as `doprint`.  An atom
        (a number, a symbol: most entries of L, A and B) is printed once, as no temporary stands for one."""
        atom = isinstance(expression, sp.Atom)
        if atom and (found := self._atoms.get(expression)) is not None:
            return found
        self._not_supported: set = set()
        self._number_symbols: set = set()
        self._before = place
        text = "\n".join(self._format_code(self._print(expression).splitlines()))
        if atom:
            self._atoms[expression] = text
        return text

    def _name(self, expr) -> str | None:
        if isinstance(expr, sp.Basic) and (found := self.names.get(expr)) is not None and found[0] < self._before:
            return found[1]
        return None

    def _print(self, expr, **kwargs) -> str:
        name = self._name(expr)
        return name if name is not None else super()._print(expr, **kwargs)  # type: ignore[misc]

    def parenthesize(self, item, level, strict=False) -> str:
        name = self._name(item)
        return name if name is not None else super().parenthesize(item, level, strict)  # type: ignore[misc]

    def _part(self, expr) -> tuple[str, frozenset] | None:
        """The name of the shared sum or product of some of `expr`'s operands, and those operands."""
        found = self.parts.get(expr)
        if found is None:
            return None
        name = self._name(found[0])
        return None if name is None else (name, found[1])

    def _print_Add(self, expr, order=None) -> str:
        part = self._part(expr)
        if part is None:
            return super()._print_Add(expr, order)  # type: ignore[misc]
        rest = sp.Add(*(a for a in expr.args if a not in part[1]))
        return part[0] if rest == 0 else f"{self._print(rest)} + {part[0]}"

    def _print_Mul(self, expr) -> str:
        # sympy's printers write a factor with a negative power in the denominator, rebuilt with the
        # opposite power, where its name would no longer be found: the named factors are kept apart
        part = self._part(expr)
        shared = part[1] if part is not None else frozenset()
        named = [] if part is None else [part[0]]
        rest = []
        for factor in expr.args:
            if factor in shared:
                continue
            name = self._name(factor)
            if name is None:
                rest.append(factor)
            else:
                named.append(name)
        if not named:
            return super()._print_Mul(expr)  # type: ignore[misc]
        # the number apart too: sympy would spread it over a sum among the factors (2*(a + b) is 2*a + 2*b),
        # a new sum whose shared parts are no longer found
        number = sp.Mul(*(f for f in rest if f.is_Number))
        others = sp.Mul(*(f for f in rest if not f.is_Number))
        pieces = named if others == 1 else [self.parenthesize(others, PRECEDENCE["Mul"]), *named]
        if number == -1:
            return "-" + "*".join(pieces)
        return "*".join(pieces if number == 1 else [self._print(number), *pieces])


class _DoubleArithmetic:
    """What the C and JavaScript printers write alike, so that their simulators do the same arithmetic: a
    constant as its double, an integer past the language's exact ones as a double, a negative power as the
    quotient it is (`pow(x, -1.0/2.0)` is a libm call that `1.0/sqrt(x)` is not)."""

    LARGEST_INTEGER = 2 ** 31

    def _print_NumberSymbol(self, expr) -> str:
        return repr(float(expr))  # the shortest literal that reads back as the same double

    _print_Pi = _print_NumberSymbol
    _print_Exp1 = _print_NumberSymbol

    def _print_Integer(self, expr) -> str:
        if abs(int(expr)) >= self.LARGEST_INTEGER:
            return _float_literal(expr)
        return super()._print_Integer(expr)  # type: ignore[misc]

    def _print_Pow(self, expr) -> str:
        if expr.exp.is_Rational and expr.exp.is_negative:
            return f"(1.0/{self.parenthesize(sp.Pow(expr.base, -expr.exp), PRECEDENCE['Mul'])})"  # type: ignore[attr-defined]
        return super()._print_Pow(expr)  # type: ignore[misc]


class _PortableC99(_DoubleArithmetic, _Naming, C99CodePrinter):
    """C99 without the `M_PI`-style macros, which strict C99 (`-std=c99`) does not define; past an int's range a
    C integer constant is an error (`1e19` as `10000000000000000000`): a double."""

    def _print_Or(self, expr) -> str:
        # `a && b || c` is right C, but -Wparentheses (in -Wall, an error under -Werror) asks for `(a && b) || c`
        return " || ".join(f"({self._print(a)})" if isinstance(a, sp.And) else self.parenthesize(a, PRECEDENCE["Or"])
                           for a in expr.args)


class _Python(_Naming, PythonCodePrinter):
    pass


class _NumPy(_Naming, NumPyPrinter):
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


class _JavaScript(_DoubleArithmetic, _Naming, JavascriptCodePrinter):
    """ECMAScript's Math, written as the C printer writes the same expression, libm apart."""

    LARGEST_INTEGER = 2 ** 53  # past a double's integers: the double the C code has

    def _print_Piecewise(self, expr) -> str:
        # one line, nested: (c1) ? (a) : ((c2) ? (b) : (z)); without a `True` branch sympy's refusal, as in C
        if expr.args[-1].cond != sp.true:
            return super()._print_Piecewise(expr)
        pieces = list(expr.args)
        text = self._print(pieces.pop().expr)
        for value, condition in reversed(pieces):
            text = f"(({self._print(condition)}) ? ({self._print(value)}) : ({text}))"
        return text

    def _print_Or(self, expr) -> str:
        return " || ".join(f"({self._print(a)})" for a in expr.args)

    def _print_And(self, expr) -> str:
        return " && ".join(f"({self._print(a)})" for a in expr.args)


# Sums and products are printed in the order of their arguments (sympy's canonical order, the same on
# every run), not sorted again by the printer: sorting each sum by its monomials was a third of the time.
_SETTINGS = {"strict": True, "order": "none"}


def _printer(language: str, names: dict, parts: dict) -> _Naming:
    printer: _Naming
    if language == "c":
        printer = _PortableC99({**_SETTINGS, "math_macros": {}})
    elif language == "js":
        printer = _JavaScript(dict(_SETTINGS))
    elif language == "numpy":
        printer = _NumPy({**_SETTINGS, "fully_qualified_modules": True})
    else:
        printer = _Python({**_SETTINGS, "fully_qualified_modules": True})
    printer.names, printer.parts, printer._atoms = names, parts, {}
    return printer


@dataclass(frozen=True)
class Terms:
    """A sum to be printed term by term in this order (the quadratic forms; see `printers.sum_text`)."""

    terms: tuple[sp.Expr, ...]


@dataclass(frozen=True)
class _Reduced:
    """A block's expressions and the subexpressions they share, before printing."""

    temporaries: tuple[tuple[str, sp.Expr], ...]  # in the order they are computed
    expressions: tuple[sp.Expr, ...]
    spans: tuple[tuple[int, int, bool], ...]  # per expression: first entry, count, is a Terms
    parts: dict  # a sum or product -> (the shared sum or product of some of its operands, those operands)
    prefix: str = "_c"  # of its temporaries' names


# The temporaries' prefix per block: `L` is printed in the same function as `f` (the rhs), so its
# temporaries need names of their own.
_PREFIX = {"L": "_l"}


def _worth_naming(node: sp.Basic) -> bool:
    """A value a temporary may hold: a number-valued expression that costs more than its name to write."""
    if not isinstance(node, sp.Expr):  # a condition, a piecewise pair, a tuple
        return False
    return not (node.is_Mul and len(node.args) == 2 and node.args[0] == -1 and node.args[1].is_Atom)


def _walk(expressions) -> tuple[dict, list]:
    """How often each compound subexpression occurs, and every one in an order where each follows its own.

    Each distinct value is entered once (met again, it is only counted): linear
    in the size of the expressions as a graph.  A subexpression found only
    inside a repeated one is computed once, inside it, and is not repeated.
    """
    counts: dict = {}
    order: list = []
    for root in expressions:
        stack: list = [(root, False)]
        while stack:
            node, entered = stack.pop()
            if entered:
                order.append(node)
            elif node in counts:
                counts[node] += 1
                if not isinstance(node, sp.Expr):  # a condition or a piecewise pair is never named: what it
                    stack.extend((arg, False) for arg in node.args if not arg.is_Atom)  # holds may be
            else:
                counts[node] = 1
                stack.append((node, True))
                stack.extend((arg, False) for arg in reversed(node.args) if not arg.is_Atom)
    return counts, order


def _operands(node: sp.Basic) -> frozenset:
    return frozenset(a for a in node.args if not a.is_Number)


# An operand in more sums (or products) than this does not make them candidates to share with one another:
# the search stays linear when one parameter is in every row of a large model.
_PARTNERS = 64


def _shared_operands(order: list) -> dict:
    """Sums and products that share two or more operands with another: each with the operands it shares.

    `a*b*x` and `a*b*y` share `a*b`, which neither contains as a subexpression.
    Candidates are found through an index of the operands, each product taking
    the largest set it shares with another; a set is kept where at least two
    took it.
    """
    chosen: dict = {}
    for kind in (sp.Add, sp.Mul):
        nodes = [node for node in order if type(node) is kind]
        operand_sets = [_operands(node) for node in nodes]
        holders: dict = {}
        for k, operands in enumerate(operand_sets):
            if len(operands) >= 2:
                for operand in operands:
                    holders.setdefault(operand, []).append(k)
        for k, operands in enumerate(operand_sets):
            if len(operands) < 2:
                continue
            partners = {j for operand in operands if len(holders[operand]) <= _PARTNERS for j in holders[operand]}
            best: frozenset = frozenset()
            for j in sorted(partners - {k}):
                common = operands & operand_sets[j]
                if len(common) > max(len(best), 1):
                    best = common
            if best:
                chosen[nodes[k]] = (kind, best)
    takers: dict = {}
    for kind_and_set in chosen.values():
        takers[kind_and_set] = takers.get(kind_and_set, 0) + 1
    return {node: found for node, found in chosen.items() if takers[found] >= 2}


def _reduce(expressions: list, inline, prefix: str = "_c") -> _Reduced:
    """Common subexpression elimination over every expression (a `Terms` counts as its terms)."""
    spans: list[tuple[int, int, bool]] = []
    flat: list[sp.Expr] = []
    for expression in expressions:
        parts = expression.terms if isinstance(expression, Terms) else (expression,)
        spans.append((len(flat), len(parts), isinstance(expression, Terms)))
        flat.extend(inline(sp.sympify(e)) for e in parts)
    counts, order = _walk([e for e in flat if not e.is_Atom])
    shared = _shared_operands(order)
    values: list[sp.Expr] = []
    placed: set = set()
    pieces: dict = {}
    for node in order:  # each shared set just before the first sum or product that has it, each after its own
        if node in shared:
            kind, operands = shared[node]
            value = kind(*operands)
            pieces[node] = (value, operands)
            if value not in placed:
                placed.add(value)
                values.append(value)
        if counts[node] > 1 and _worth_naming(node) and node not in placed:
            placed.add(node)
            values.append(node)
    return _Reduced(tuple((f"{prefix}{k}", value) for k, value in enumerate(values)), tuple(flat), tuple(spans),
                    pieces, prefix)


# The most terms a sum is printed with in one expression outside C.  Python's compiler recurses once per
# operator of `a + b + ...` (a sum of 12 500 terms overflows its stack); past this the sum is accumulated in
# temporaries of SUM_MOST terms each, in its order, so it rounds as the one expression would.  (The C
# target's long sums are cut by `chunks`, after printing.)
SUM_MOST = 200


def _print(block: _Reduced, language: str, mapping: dict) -> Code:
    names = {**{symbol: (-1, name) for symbol, name in mapping.items()},
             **{value: (k, name) for k, (name, value) in enumerate(block.temporaries)}}
    printer = _printer(language, names, block.parts)
    flat = block.expressions
    partials: list[tuple[str, str]] = []
    results = []
    for start, count, is_sum in block.spans:
        if not is_sum:
            results.append(printer.text(flat[start]))
        elif language == "c" or count <= SUM_MOST:
            results.append(sum_text(flat[start:start + count], printer.text))
        else:
            results.append(_accumulated(flat[start:start + count], printer.text, f"{block.prefix}_s", partials))
    temporaries = [(name, printer.text(value, k)) for k, (name, value) in enumerate(block.temporaries)]
    read = tuple(results) + tuple(text for _, text in partials)  # the partial sums read temporaries too
    return Code(_used(temporaries, read) + tuple(partials), tuple(results))


def _accumulated(terms, print_term, stem: str, partials: list[tuple[str, str]]) -> str:
    """A long sum as partial sums of `SUM_MOST` terms, each the previous one plus the next terms (appended to
    `partials`, named `stem` and a number); the last partial sum plus the last terms is returned."""
    total = ""
    for first in range(0, len(terms), SUM_MOST):
        text = sum_text(terms[first:first + SUM_MOST], print_term)
        if total:
            text = total + (" - " + text[1:] if text.startswith("-") else " + " + text)
        if first + SUM_MOST >= len(terms):
            return text
        total = f"{stem}{len(partials)}"
        partials.append((total, text))
    return "0"  # no terms at all


_NAME = re.compile(r"(?<![\w>.])_[a-z]\d+\b")  # a temporary, not a parameter `p->_c1`


def _used(temporaries: list[tuple[str, str]], results: tuple[str, ...]) -> tuple[tuple[str, str], ...]:
    """The temporaries the results read, directly or through one another (C compilers reject the rest).

    A printer may write a shared subexpression out again where it rebuilds the
    expression around it (see `_Naming`): its temporary is then left unread.
    """
    wanted = {name for text in results for name in _NAME.findall(text)}
    kept = []
    for name, value in reversed(temporaries):
        if name in wanted:
            kept.append((name, value))
            wanted.update(_NAME.findall(value))
    return tuple(reversed(kept))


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
    """Everything a template for `language` (`c`, `python`, `numpy` or `js`) needs."""
    return specs_for(model, language)[0]


def specs_for(model: Model, *languages: str) -> tuple[SimulatorSpec, ...]:
    """`spec_for` each language; the shared subexpressions are found once for all of them."""
    space = model.space
    l_entries, l_values = _entries(space.L)
    a_entries, a_values = _entries(space.A)
    b_entries, b_values = _entries(space.B)
    s_entries, s_values = _entries(space.A_s)
    blocks = {**blocks_of(model), "L": l_values, "A": a_values, "B": b_values, "A_s": s_values}
    symbol_maps = {language: "c" if language == "c" else "python" for language in languages}
    wanted = [name for name in blocks if any(name not in _UNUSED.get(m, ()) for m in symbol_maps.values())]
    reduced = {name: _reduce(blocks[name], model.inline, _PREFIX.get(name, "_c")) for name in wanted}
    specs = []
    for language, symbols in symbol_maps.items():
        mapping = _symbol_map(model, symbols)
        code = {name: _print(block, language, mapping) for name, block in reduced.items()
                if name not in _UNUSED.get(symbols, ())}
        specs.append(_spec(model, code, l_entries, a_entries, b_entries, s_entries))
    return tuple(specs)


def code_for(model: Model, expressions: list, language: str, prefix: str) -> Code:
    """Code of more expressions of the model's symbols, as a block of `spec_for` (a target's own function)."""
    symbols = "c" if language == "c" else "python"
    return _print(_reduce(expressions, model.inline, prefix), language, _symbol_map(model, symbols))


def output_names(model: Model) -> tuple[str, ...]:
    """y_<input> for y = C x + D u, then the model's named outputs (a vector's entries as name[k])."""
    outputs = [f"y_{name}" for name in model.inputs]
    for output in model.outputs:
        dim = output.value.shape[0] if is_matrix(output.value) else 1
        outputs.extend([output.name] if dim == 1 else [f"{output.name}[{k}]" for k in range(dim)])
    return tuple(outputs)


BOOK_UNITS = ("J", "W", "W", "J", "J")  # E, P_diss, P_in, W_in, W_diss


def column_units(model: Model) -> tuple[str, ...]:
    """The unit of each column of a trajectory (t, the states, `output_names`, the energy books), "" where the
    model gives none: a state is in its block's unit, an output in its own; the books are in J and W when the
    model writes units and every chain carries watts."""
    outputs = ["" for _ in model.inputs]
    for output in model.outputs:
        outputs.extend([output.unit] * (output.value.shape[0] if is_matrix(output.value) else 1))
    books = BOOK_UNITS if model.unit_table.energies_in_joules else ("",) * len(BOOK_UNITS)
    return (("s" if model.unit_table.units else ""),) + tuple(
        model.unit(name) for name in model.states + model.kinematic_states) + tuple(outputs) + books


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
        param_signs=tuple(p.sign for p in model.param_records),
        input_defaults=input_defaults,
        outputs=outputs,
        csv_header=header_with_units(("t",) + model.states + model.kinematic_states + outputs + CSV_BOOKS,
                                     column_units(model)),
        n_states=len(model.states), n_z=len(model.states) + len(model.kinematic_states),
        l_diagonal=all(e.row == e.col for e in l_entries),
        l_entries=tuple(l_entries), a_entries=tuple(a_entries), b_entries=tuple(b_entries),
        a_sym_entries=tuple(s_entries), code=code, nonlinear=model.space.nonlinear is not None,
        stores=tuple(StoreSpec(store.offset, len(store.gradient), k)
                     for k, store in enumerate(model.space.nonlinear.stores)) if model.space.nonlinear else (),
        nominal=tuple(_float_literal(size) for size in model.nominal_sizes), dense_most=methods.DENSE_MOST)
