"""Stage 4, derive: `Graph` -> `StateSpace`, the model `L x' = A x + B u`.

Every section signal is a linear form in the states `x`, the inputs `u` and the
outputs `y` of the static blocks.  Dynamic blocks send their state, sources
their input, connections their gain times the signal they receive.  The static
blocks' outputs are then eliminated by one linear solve, and the summation of
each dynamic block gives its rows of `A` and `B`.  Everything is exact sympy
arithmetic on sparse entries; no whole-matrix `simplify`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from types import MappingProxyType

import sympy as sp
from sympy.polys.matrices import DomainMatrix
from sympy.polys.matrices.exceptions import DMNonInvertibleMatrixError

from pogc.derivation.lower import Element, Graph
from pogc.derivation.products import NEGATIVE_ONE, ONE, ZERO, is_product, product, times, total
from pogc.derivation.sparse import Sparse
from pogc.ground import kinds
from pogc.ground.diagnostics import DiagnosticSink, Span
from pogc.ground.kinds import DispatchTable
from pogc.ground.limits import DEFAULT_LIMITS, Limits, hint
from pogc.ground.order import dependency_order
from pogc.semantics.checked import Block, CheckedModel
from pogc.semantics.expressions import NUMERIC_DIGITS, TIME, is_matrix, substitute

Key = tuple[str, str]  # ("x", block) | ("u", input) | ("y", static block) | ("n", static block with a law)
Form = dict[Key, sp.ImmutableMatrix]

HALF = sp.Rational(1, 2)


@dataclass(frozen=True)
class StateBlock:
    """Where a dynamic block's states sit in `x`."""

    name: str
    offset: int
    dim: int
    left: str
    right: str


@dataclass(frozen=True)
class SectionSignals:
    """The signals of one section, in terms of the states and inputs."""

    label: str
    upper: sp.ImmutableMatrix  # left to right, as a function of x and u
    lower: sp.ImmutableMatrix  # right to left

    @property
    def power(self) -> sp.Expr:
        """Power flowing left to right through the section: upper' lower."""
        return sp.Add(*[a * b for a, b in zip(self.upper, self.lower)])


@dataclass(frozen=True)
class Store:
    """A dynamic block with a stored energy E(q): its state is q, its power variable x = dE/dq."""

    name: str
    offset: int
    energy: sp.Expr  # E(q), in the block's state symbols
    power_variables: tuple[sp.Symbol, ...]  # x_{name}: the symbols A multiplies
    gradient: tuple[sp.Expr, ...]  # dE/dq, entry by entry
    modulation: sp.Expr  # dE/dt through the kinematic states and time: power the modulation brings


@dataclass(frozen=True)
class Resistor:
    """A static block with a law y = f(delta), per element."""

    name: str
    outputs: tuple[sp.Symbol, ...]  # y_{name}: the symbols its output is written as
    deltas: tuple[sp.Expr, ...]  # its input x1 - x2, in power variables, inputs and earlier outputs
    laws: tuple[sp.Expr, ...]  # f, in `kinds.DELTA` (and the states, inputs, time)
    values: tuple[sp.Expr, ...]  # f(delta): the output in power variables, inputs and earlier outputs
    span: Span


@dataclass(frozen=True)
class Nonlinear:
    """What a model with nonlinear blocks adds to `L x' = A x + B u`: `L x' = A x + B u + N`.

    `A` and `B` keep the linear couplings exactly as for a linear model; `x`
    is the vector of power variables (a store with `energy` contributes
    x = dE/dq and its state is q).  `N` collects the outputs of the static
    blocks with a law, each a symbol `y_{block}` whose value `resistors` gives
    in evaluation order (explicit: each depends only on earlier ones), and the
    nonlinear sources.
    """

    stores: tuple[Store, ...]
    resistors: tuple[Resistor, ...]
    N: Sparse  # n x 1: the nonlinear terms of each row, in power variables, inputs and resistor outputs
    sources: tuple[tuple[str, int, sp.Expr], ...]  # (block, row, value): nonlinear sources, by row
    power_variables: tuple[sp.Expr, ...]
    y_extra: tuple[sp.Expr, ...]  # what each source sees through the resistors, added to C x + D u
    block_dissipation: tuple[tuple[str, sp.Expr], ...]  # (block, power it dissipates), every dissipating block
    supplied_terms: tuple[sp.Expr, ...]  # the nonlinear sources' power x' s, then the modulation power

    @cached_property
    def opened(self) -> dict:
        """Each resistor output in power variables, inputs and time (earlier outputs substituted)."""
        values: dict = {}
        for resistor in self.resistors:
            for symbol, value in zip(resistor.outputs, resistor.values):
                values[symbol] = value.xreplace(values)
        return values

    @cached_property
    def gradients(self) -> dict:
        return {x: g for store in self.stores for x, g in zip(store.power_variables, store.gradient)}

    def open(self, value):
        """In power variables, inputs and time: what a discrete-gradient step evaluates at its own x."""
        return sp.sympify(value).xreplace(self.opened)

    def close(self, value):
        """In the states, inputs and time."""
        return self.open(value).xreplace(self.gradients)

    @cached_property
    def dissipated_terms(self) -> tuple[sp.Expr, ...]:
        return tuple(power for _, power in self.block_dissipation)


@dataclass(frozen=True)
class StateSpace:
    """`L x' = A x + B u` (and the nonlinear terms), with its dissipative and skew parts."""

    states: tuple[sp.Symbol, ...]
    inputs: tuple[sp.Symbol, ...]
    blocks: tuple[StateBlock, ...]
    L: Sparse
    A: Sparse
    B: Sparse
    A_s: Sparse
    A_w: Sparse
    energy_terms: tuple[sp.Expr, ...]  # 1/2 x' L x term by term, in the order of the states
    dissipation_terms: tuple[sp.Expr, ...]  # x' A_s x (the storage side: dE/dt = x' A_s x + x' B u), likewise
    y: sp.ImmutableMatrix  # what each source sees: y = C x + D u
    C: Sparse  # B' unless a static block touches a source
    D: Sparse  # the feedthrough, D = D_s + D_w
    D_s: Sparse
    D_w: Sparse
    kinematic: tuple[tuple[sp.Symbol, sp.Expr], ...]
    initial: tuple[sp.Expr, ...]
    kinematic_initial: tuple[sp.Expr, ...]
    # the signals of every section, made when first read (by the report): two sums per section that a
    # derivation, a simulator or a diagram does not need
    section_maker: Callable[[], tuple[SectionSignals, ...]] = field(compare=False, repr=False)
    static_outputs: tuple[tuple[str, sp.ImmutableMatrix], ...]
    nonlinear: Nonlinear | None = None  # None: a linear model, whose books are the quadratic forms above

    @cached_property
    def sections(self) -> tuple[SectionSignals, ...]:
        return self.section_maker()

    # The quadratic forms are kept as terms in the order of the states so that printers can write a
    # sum of 10 000 terms as it is, without sympy's term ordering (quadratic in the number of symbols).
    @cached_property
    def energy(self) -> sp.Expr:
        return sp.Add(*self.energy_terms)

    @cached_property
    def dissipation(self) -> sp.Expr:
        return sp.Add(*self.dissipation_terms)

    @cached_property
    def supplied_terms(self) -> tuple[sp.Expr, ...]:
        """Power the sources deliver, u' y, one term per input entry (and the nonlinear model's own sources)."""
        terms = tuple(a * b for a, b in zip(self.inputs, self.y))
        return terms if self.nonlinear is None else terms + self.nonlinear.supplied_terms

    @cached_property
    def supplied(self) -> sp.Expr:
        return sp.Add(*self.supplied_terms)

    @cached_property
    def feedthrough_terms(self) -> tuple[sp.Expr, ...]:
        """u' (C - B') x + u' D_s u: what the sources deliver beyond x' B u, all of it dissipated at once.

        Empty unless a static block touches a source; then the books are
        u' y = dE/dt + P_d with P_d = -x' A_s x + feedthrough.
        """
        x, u = list(self.power_variables), list(self.inputs)
        if self.nonlinear is not None or not u or (not self.D.nnz() and self.C.same_as(self.B.T)):
            return ()  # a nonlinear model books each static block's power instead (`dissipated_terms`)
        # term by term over the nonzero entries, unexpanded: after an elimination through static
        # blocks the entries are rational functions, and expanding their products can take minutes
        B_T = self.B.T
        cross = [(self.C.get(i, j) - B_T.get(i, j)) * u[i] * x[j]
                 for (i, j) in sorted(set(self.C.entries) | set(B_T.entries))]
        direct = [value * u[i] * u[j] for i, j, value in self.D_s]
        return tuple(term for term in cross + direct if term != 0)

    @cached_property
    def feedthrough(self) -> sp.Expr:
        return sp.Add(*self.feedthrough_terms)

    @cached_property
    def dissipated_terms(self) -> tuple[sp.Expr, ...]:
        """All the power dissipated: -x' A_s x plus the feedthrough's share (a nonlinear model: block by block)."""
        if self.nonlinear is not None:
            return self.nonlinear.dissipated_terms
        return tuple(-term for term in self.dissipation_terms) + self.feedthrough_terms

    @cached_property
    def rows(self) -> tuple[sp.Expr, ...]:
        """The right side of each row of `L x' = A x + B u (+ N)`, in the power variables, the inputs and (a
        nonlinear model) the laws' outputs: what the simulators, the linearisation and the report evaluate."""
        x, u = self.power_variables, self.inputs
        N = self.nonlinear.N if self.nonlinear is not None else None
        # a linear row's terms are products of parameters and one state or input each: `total` and `times`
        # build them without sympy's flatten (the same expressions), a fifth of `gen c` at 25 000 states
        return tuple(total([*[times(v, x[j]) for j, v in a_row], *[times(v, u[j]) for j, v in b_row],
                            *([N.get(i, 0)] if N is not None else [])])
                     for i, (a_row, b_row) in enumerate(zip(self.A.by_row, self.B.by_row)))

    @property
    def power_variables(self) -> tuple[sp.Expr, ...]:
        """What A multiplies: each store's power variable, its state or, for a store with `energy`, x = dE/dq."""
        return self.states if self.nonlinear is None else self.nonlinear.power_variables

    def closed(self, value):
        """An expression of the derivation in the states, inputs and time only (nonlinear symbols replaced)."""
        return value if self.nonlinear is None else self.nonlinear.close(value)

    @cached_property
    def dissipated(self) -> sp.Expr:
        return sp.Add(*self.dissipated_terms)


class _AlgebraicLoop(Exception):
    def __init__(self, element: Element, others: list[Element]):
        self.element = element
        self.others = others


def _symbols(name: str, dim: int) -> tuple[sp.Symbol, ...]:
    """Symbols of the derivation's own (power variables, law outputs): braces keep them apart from model names."""
    if dim == 1:
        return (sp.Symbol(name, real=True),)
    return tuple(sp.Symbol(f"{name}[{k}]", real=True) for k in range(dim))


@lru_cache(maxsize=64)
def _identity(n: int) -> sp.ImmutableMatrix:
    """Immutable, so one per size serves every element: building a sympy matrix costs more than the sums it
    takes part in (a fifth of a ladder's derivation went into identities)."""
    return sp.ImmutableMatrix(sp.eye(n))


def _one_by_one(value: sp.Expr) -> sp.ImmutableMatrix:
    """`ImmutableMatrix([[value]])`, twice as fast (bench/products.py): a scalar block's coefficient as the derivation's
    matrices (sympy's `_new` takes the entries as they are, without reading a nested list's shape)."""
    return sp.ImmutableMatrix._new(1, 1, [sp.sympify(value)], copy=False)


@lru_cache(maxsize=4096)
def _negative(coefficient: sp.ImmutableMatrix) -> sp.ImmutableMatrix:
    """-coefficient, remembered: a model's coefficients repeat (identities, a cell's gains, `cell * N`); entry by
    entry as sympy negates one (`-1*v`), a product without sympy's flatten (`products`)."""
    return sp.ImmutableMatrix._new(coefficient.rows, coefficient.cols, [times(NEGATIVE_ONE, v) for v in coefficient],
                                   copy=False)


def _add_into(total: Form, form: Form, sign: int = 1) -> None:
    for key, coefficient in form.items():
        term = coefficient if sign == 1 else _negative(coefficient)
        total[key] = total[key] + term if key in total else term


def _scaled(gain: sp.MatrixBase, form: Form) -> Form:
    return {key: sp.ImmutableMatrix(gain * coefficient) for key, coefficient in form.items()}


def source_coefficients(block: Block, inputs) -> dict[str, sp.ImmutableMatrix]:
    """The coefficient matrix of each input entering a block's summation (`source = ...`)."""
    source = block.arg("source")
    return kinds.source_coefficients(None if source is None else source.value, block.dim,
                                     [(i.name, i.symbols) for i in inputs])


# What an element sends into the sections beside it, as a linear form: an energy
# store its state, a static block its output, a connection its gain times the
# signal on its other side (`None`: handled by `_signal`, which follows the gain).
SENDS: DispatchTable = DispatchTable("the derivation (what an element sends into its sections)", {
    "dynamic": lambda element, dim: {("x", element.name): _identity(dim)},
    "static": lambda element, dim: {("y", element.name): _identity(dim)},
    "connection": None,
    "gyrator": None,
}, applies_to=lambda kind: kind.in_chain)


@dataclass(frozen=True)
class _Layout:
    """Where each state and input sits in x and u, the variables a form combines, and the static blocks solved:
    what every step after the elimination reads."""

    blocks: tuple[StateBlock, ...]
    n_states: int
    m: int
    state_offsets: Mapping[str, int]
    input_offsets: Mapping[str, int]
    states: tuple[sp.Symbol, ...]  # x
    inputs: tuple[sp.Symbol, ...]  # u
    power_vars: tuple[sp.Symbol, ...]  # what A multiplies: x, or x_{name} for a block with an `energy`
    statics: Mapping[str, Form]


@dataclass(frozen=True)
class _Assembly:
    """The entries of L, A, B and N, collected by `_Deriver._assemble` alone and read by the steps after it."""

    l_entries: dict[tuple[int, int], sp.Expr] = field(default_factory=dict)
    a_entries: dict[tuple[int, int], sp.Expr] = field(default_factory=dict)
    b_entries: dict[tuple[int, int], sp.Expr] = field(default_factory=dict)
    n_terms: dict[int, list[sp.Expr]] = field(default_factory=dict)
    sources: list[tuple[str, int, sp.Expr]] = field(default_factory=list)  # (block, row, value): nonlinear ones
    l_by_block: dict[str, dict[tuple[int, int], sp.Expr]] = field(default_factory=dict)


def _add_entries(target: dict[tuple[int, int], sp.Expr], coefficient: sp.MatrixBase, row0: int, col0: int) -> None:
    for i in range(coefficient.rows):
        for j in range(coefficient.cols):
            value = coefficient[i, j]
            if value != 0:
                key = (row0 + i, col0 + j)
                target[key] = target[key] + value if key in target else value


class _Deriver:
    def __init__(self, graph: Graph, limits: Limits = DEFAULT_LIMITS):
        self.graph = graph
        self.limits = limits
        self.model: CheckedModel = graph.model
        self.sink = DiagnosticSink()
        self.upper_memo: dict[str, Form] = {}
        self.lower_memo: dict[str, Form] = {}
        self.active: set[tuple[str, str]] = set()
        self.smallest_memo: dict[sp.MatrixBase, float | None] = {}
        self.dims = {s.label: s.dim for s in graph.sections}
        self.laws = {b.name for b in self.model.blocks if b.arg("law") is not None}
        self.input_symbols = [s for i in self.model.inputs for s in i.symbols]
        self.output_symbols = {b.name: _symbols(f"y_{{{b.name}}}", b.dim) for b in self.model.blocks
                               if b.name in self.laws}

    # ---- section signals --------------------------------------------------------

    def _own(self, element: Element, dim: int) -> Form:
        if element.is_source:
            if element.name == "0":
                return {}
            identity = _identity(dim)
            return {("u", element.name): identity if element.sign == 1 else _negative(identity)}
        if element.name in self.laws:  # a static block with a law sends its output, kept as a symbol
            return {("n", element.name): _identity(dim)}
        return SENDS[element.kind](element, dim)

    def upper(self, label: str) -> Form:
        """The signal on the upper line of a section: the sum of what its left side sends right."""
        return self._signal(label, "upper")

    def lower(self, label: str) -> Form:
        return self._signal(label, "lower")

    def _signal(self, label: str, line: str) -> Form:
        """The signal on one line of a section: what its own side's elements send, and what each connection
        block there passes on from the section beyond it.  Walked with a stack of its own, not recursion: a
        chain of thousands of connection blocks is thousands of sections deep."""
        memo = self.upper_memo if line == "upper" else self.lower_memo
        stack: list[tuple[str, Element | None]] = [(label, None)]  # (section, the connection it was reached by)
        while stack:
            current, via = stack[-1]
            missing = None if current in memo else next(
                ((e, beyond) for e, beyond in self._connections(current, line) if beyond not in memo), None)
            if missing is None:
                if current not in memo:
                    memo[current] = self._sum(current, line)
                stack.pop()
                if via is not None:
                    self.active.discard((via.id, line))
                continue
            element, beyond = missing
            if (element.id, line) in self.active:
                others = sorted({self.graph.element(e) for e, _ in self.active if e != element.id},
                                key=lambda e: (e.span.line, e.span.column))
                raise _AlgebraicLoop(element, others)
            self.active.add((element.id, line))
            stack.append((beyond, element))
        return memo[label]

    def _connections(self, label: str, line: str) -> Iterator[tuple[Element, str]]:
        """The connection blocks on a section's sending side, each with the section it passes a signal from."""
        section = self.graph.section(label)
        for element_id in (section.left if line == "upper" else section.right):
            element = self.graph.element(element_id)
            if not element.is_source and SENDS[element.kind] is None:
                yield element, element.left_section if line == "upper" else element.right_section

    def _sum(self, label: str, line: str) -> Form:
        """A section's signal once the sections its connection blocks read from are known."""
        section = self.graph.section(label)
        total: Form = {}
        for element_id in (section.left if line == "upper" else section.right):
            element = self.graph.element(element_id)
            if not element.is_source and SENDS[element.kind] is None:
                if line == "upper":
                    _add_into(total, _scaled(element.connection_gain, self.upper_memo[element.left_section]))
                else:
                    _add_into(total, _scaled(element.connection_gain.T, self.lower_memo[element.right_section]))
            else:
                _add_into(total, self._own(element, section.dim))
        return total

    def drive(self, element: Element) -> Form:
        """What a static block receives, upper(left) - lower(right): its delta, before elimination."""
        drive: Form = {}
        _add_into(drive, self.upper(element.left_section))
        _add_into(drive, self.lower(element.right_section), -1)
        return drive

    # ---- static blocks --------------------------------------------------------

    def static_solution(self) -> dict[str, Form]:
        statics = [e for e in self.graph.elements if e.is_elaboration and not e.stores_energy
                   and e.name not in self.laws]
        if not statics:
            return {}
        raw: dict[str, Form] = {}
        for element in statics:
            block = self.model.block(element.name)
            conductance = self.conductance(block)
            raw[element.name] = _scaled(conductance, self.drive(element))
        coupled = any(key[0] == "y" for form in raw.values() for key in form)
        if not coupled:
            return raw
        if len(statics) > self.limits.static_network:
            raise _TooLarge([self.model.block(e.name) for e in statics])
        return self.solve_statics(statics, raw)

    def conductance(self, block: Block) -> sp.ImmutableMatrix:
        left = self.graph.element(block.name).left_section
        try:
            return kinds.conductance(block.values(), block.dim, self.graph.section(left).kind)
        except kinds.ZeroResistance as zero:
            raise _Singular(block, block.required(zero.argument).span, zero.argument) from None

    def solve_statics(self, statics: list[Element], raw: dict[str, Form]) -> dict[str, Form]:
        offsets, total = {}, 0
        for element in statics:
            offsets[element.name] = total
            total += self.model.block(element.name).dim
        other_keys = sorted({key for form in raw.values() for key in form if key[0] != "y"})
        key_offsets, width = {}, 0
        for key in other_keys:
            key_offsets[key] = width
            width += self.key_dim(key)
        system = sp.eye(total)
        rhs = sp.zeros(total, max(width, 1))
        for element in statics:
            row = offsets[element.name]
            for key, coefficient in raw[element.name].items():
                rows, cols = coefficient.shape
                if key[0] == "y":
                    col = offsets[key[1]]
                    system[row:row + rows, col:col + cols] = system[row:row + rows, col:col + cols] - coefficient
                else:
                    col = key_offsets[key]
                    rhs[row:row + rows, col:col + cols] = coefficient
        # Exact arithmetic over the field of rational functions of the parameters: the
        # determinant is zero exactly when the loop is singular, and the solution comes
        # out in canonical form (no nested fractions to cancel afterwards).
        solution = _solve_exactly(system, rhs)
        if solution is None:
            raise _LoopError([self.model.block(e.name) for e in statics])
        result: dict[str, Form] = {}
        for element in statics:
            row, dim = offsets[element.name], self.model.block(element.name).dim
            form: Form = {}
            for key in other_keys:
                col = key_offsets[key]
                block = sp.ImmutableMatrix(solution[row:row + dim, col:col + self.key_dim(key)])
                if any(entry != 0 for entry in block):
                    form[key] = block
            result[element.name] = form
        return result

    def key_dim(self, key: Key) -> int:
        kind, name = key
        if kind == "u":
            return self.model.input(name).dim
        return self.model.block(name).dim  # "x", "y" and "n" are a block's

    def eliminate(self, form: Form, statics: Mapping[str, Form]) -> Form:
        result: Form = {}
        for key, coefficient in form.items():
            if key[0] == "y":
                _add_into(result, _scaled(coefficient, statics[key[1]]))
            else:
                _add_into(result, {key: coefficient})
        return result

    # ---- sources inside a summation ---------------------------------------------

    def source_form(self, block: Block) -> Form:
        return {("u", name): c for name, c in source_coefficients(block, self.model.inputs).items()}

    # ---- checks at the defaults -------------------------------------------------

    def check_energy_coefficient(self, block: Block, matrix: sp.MatrixBase, defaults) -> None:
        argument = block.required("L")
        smallest = self._smallest_at_start(matrix, defaults)
        if smallest is None:
            return
        if math.isnan(smallest):
            self.sink.error("P403", f"energy {'coefficient' if block.dim == 1 else 'matrix'} of `{block.name}` is "
                            "not a finite real number at the defaults", argument.span, "not finite",
                            ["an energy coefficient (inductance, capacity, mass, inertia) is a positive number: "
                             "check the expression and the parameters' values"])
        elif smallest <= 0:
            shown = f"{smallest:g}" if block.dim == 1 else f"has eigenvalue {smallest:g}"
            message = (f"energy coefficient of `{block.name}` is {shown} at the defaults"
                       if block.dim == 1 else f"energy matrix of `{block.name}` {shown} at the defaults")
            self.sink.error("P403", message + "; it must be positive", argument.span, "not positive",
                            ["an energy coefficient (inductance, capacity, mass, inertia) is positive: "
                             "check the sign and the parameter's value"])

    def _smallest_at_start(self, matrix: sp.MatrixBase, defaults) -> float | None:
        """The smallest eigenvalue of an energy matrix where every simulation starts (the defaults, t = 0, the
        initial state); NaN where it is not finite and real there, None where it is not a number there.
        Remembered by the matrix: the cells of `cell * N` share theirs."""
        found = self.smallest_memo.get(matrix, False)
        if found is not False:
            return found
        entry = matrix[0, 0] if matrix.shape == (1, 1) else None
        if entry is not None and entry.is_Symbol and entry not in self.starting_point and entry in defaults \
                and defaults[entry].is_Number:  # a parameter (an inductance, a capacity): its value
            value = float(defaults[entry])
            found = self.smallest_memo[matrix] = value if math.isfinite(value) else math.nan
            return found
        numeric = substitute(matrix, self.starting_point).xreplace(defaults)
        if numeric.free_symbols:
            found = None
        elif not all(_finite_real(entry) for entry in numeric):
            found = math.nan
        else:
            found = _smallest_eigenvalue(numeric)
        self.smallest_memo[matrix] = found
        return found

    def check_starting_values(self) -> None:
        """Every input's default and every initial state is a finite real number at the defaults (P405): each
        simulation starts there, and the generated code writes them as doubles.  Evaluated in Floats
        (`expressions.as_numbers`), an `init` that reads another state once that state's value is known."""
        numbers: dict = {**self.model.numeric_defaults, TIME: sp.Integer(0)}
        rationals: dict = {}  # a number's value is itself, whatever the others are: 0, most often
        for record in self.model.inputs:
            values = [_at(d, numbers, rationals) for d in record.default_entries]
            numbers.update(zip(record.symbols, values))
            if any(not _finite_real(v) for v in values if v.is_number):
                self.sink.error("P405", f"the default of input `{record.name}` is not a finite real number at the "
                                "parameters' defaults", record.span, "not a finite number",
                                ["an input's default is a number a simulation can start from: check the "
                                 "expression and the parameters it reads"])
        pending = [(block, list(zip(block.symbols, _initial_entries(block))))
                   for block in self.model.blocks if block.facts.stores_state]
        for _ in range(len(pending) + 1):
            waiting = []
            for block, entries in pending:
                values = [(s, _at(v, numbers, rationals)) for s, v in entries]
                if any(not v.is_number for _, v in values):
                    waiting.append((block, entries))
                    continue
                numbers.update(values)
                if not all(_finite_real(v) for _, v in values):
                    init = block.arg("init")
                    self.sink.error("P405", f"the initial value of `{block.name}` is not a finite real number at "
                                    "the defaults", init.span if init else block.span, "not a finite number",
                                    ["a simulation starts from it: check the expression and what it reads"])
            if len(waiting) == len(pending):
                break
            pending = waiting
        self.check_nominals()

    def check_nominals(self) -> None:
        """A `nominal` is a positive finite number at the parameters' defaults (P405): a solver's absolute
        tolerance is its relative one times it."""
        numbers = self.model.numeric_defaults
        for block in self.model.blocks:
            nominal = block.arg("nominal")
            if nominal is None:
                continue
            values = per_element(block, "nominal") or []
            numeric = [_at(v, numbers, {}) for v in values]
            if not all(v.is_number and _finite_real(v) and float(v) > 0 for v in numeric):
                self.sink.error("P405", f"the nominal size of `{block.name}` is not a positive finite number at the "
                                "parameters' defaults", nominal.span, "not a positive number",
                                ["`nominal` is the state's typical magnitude (a solver's absolute tolerance is its "
                                 "relative one times it): give it in parameters, as `nominal = 0.05 [kg/s]`"])

    @cached_property
    def starting_point(self) -> dict:
        """t = 0 and every state at its initial value (which may use parameters)."""
        point: dict = {TIME: sp.Integer(0)}
        for block in self.model.blocks:
            if not block.facts.stores_state:
                continue
            point.update(zip(block.symbols, _initial_entries(block)))
        return point

    # ---- the state space ------------------------------------------------------

    def run(self) -> StateSpace:
        try:
            return self._run()
        except _AlgebraicLoop as loop:
            self._loop_error(loop.element, loop.others)
        self.sink.raise_if_any()
        raise AssertionError("unreachable")

    def _run(self) -> StateSpace:
        """The steps, each over what the ones before it gave (nothing is left in a field for a later one)."""
        self.check_starting_values()
        statics = self._solved_statics()
        self.sink.raise_if_any()
        layout = self._layout(statics)
        assembly = self._assemble(layout)
        self.sink.raise_if_any()
        return self._state_space(layout, assembly)

    def _solved_statics(self) -> dict[str, Form]:
        """The static blocks' outputs in the states and inputs; a singular or too large network is reported."""
        try:
            return self.static_solution()
        except _LoopError as loop:
            first, *rest = loop.blocks
            self.sink.error("P401", "algebraic loop that cannot be solved through static block" + (
                "s " if rest else " ") + ", ".join(f"`{b.name}`" for b in loop.blocks), first.span,
                "the static equations are singular",
                ["the outputs of these static blocks are not determined by the states: change a gain or "
                 "a resistance, or add a dynamic block to the loop"], [("also in the loop", b.span) for b in rest])
        except _TooLarge as large:
            self.sink.error("P614", f"{len(large.blocks)} static blocks are coupled in one network, more than the "
                            f"limit of {self.limits.static_network} pogc eliminates symbolically", large.blocks[0].span,
                            "the first of them", ["the exact elimination grows quickly with the network (a bridge "
                                                  "of 11 takes seconds, 16 in series minutes)",
                                                  hint("static_network")])
        except _Singular as singular:
            if singular.argument == "R":
                self.sink.error("P405", f"static block `{singular.block.name}` has zero resistance", singular.span,
                                "zero", ["a zero resistance is a direct connection: remove the block"])
            else:
                self.sink.error("P405", f"static block `{singular.block.name}` has zero conductance where it takes "
                                        "a through variable", singular.span, "zero",
                                ["a zero conductance is an open circuit: remove the branch"])
        return {}

    def _layout(self, statics: dict[str, Form]) -> _Layout:
        blocks: list[StateBlock] = []
        power_variables: list[sp.Symbol] = []
        offset = 0
        for element in self.graph.elements:
            if element.stores_energy:
                block = self.model.block(element.name)
                blocks.append(StateBlock(element.name, offset, block.dim, element.left_section,
                                         element.right_section))
                offset += block.dim
                power_variables.extend(_symbols(f"x_{{{block.name}}}", block.dim) if block.arg("energy") is not None
                                       else block.symbols)
        input_offsets, m = {}, 0
        for model_input in self.model.inputs:
            input_offsets[model_input.name] = m
            m += model_input.dim
        return _Layout(tuple(blocks), offset, m, MappingProxyType({b.name: b.offset for b in blocks}),
                       MappingProxyType(input_offsets),
                       tuple(s for b in blocks for s in self.model.block(b.name).symbols),
                       tuple(s for i in self.model.inputs for s in i.symbols), tuple(power_variables),
                       MappingProxyType(statics))

    def _energy_matrix(self, block: Block) -> sp.ImmutableMatrix:
        """L's block of a dynamic block (checked positive at the defaults); the identity for an `energy` one,
        whose rows are q' = summation."""
        if block.arg("energy") is not None:
            return sp.ImmutableMatrix(_identity(block.dim))
        energy = block.required("L").value
        energy = energy if is_matrix(energy) else _one_by_one(energy)
        self.check_energy_coefficient(block, energy, self.model.numeric_defaults)
        return energy

    def _summation(self, state_block: StateBlock, block: Block) -> Form:
        """What a dynamic block's summation adds up: its two sections, its own resistance, its sources."""
        summation: Form = {}
        _add_into(summation, self.upper(state_block.left))
        _add_into(summation, self.lower(state_block.right), -1)
        resistance = block.arg("R")
        if resistance is not None:
            value = resistance.value
            value = value if is_matrix(value) else _one_by_one(value)
            _add_into(summation, {("x", block.name): sp.ImmutableMatrix(value)}, -1)
        _add_into(summation, self.source_form(block))
        return summation

    def _assemble(self, layout: _Layout) -> _Assembly:
        """L, A and B entry by entry, the nonlinear terms N row by row, the sources that are not linear."""
        assembly = _Assembly()
        for state_block in layout.blocks:
            block = self.model.block(state_block.name)
            base = state_block.offset
            energy = self._energy_matrix(block)
            own = assembly.l_by_block[block.name] = {}
            for i in range(block.dim):
                for j in range(block.dim):
                    if energy[i, j] != 0:
                        own[(base + i, base + j)] = assembly.l_entries[(base + i, base + j)] = energy[i, j]
            for k, value in enumerate(kinds.nonlinear_source(block.values(), self.input_symbols)):
                if value != 0:
                    assembly.n_terms.setdefault(base + k, []).append(value)
                    assembly.sources.append((block.name, base + k, value))
            for (kind, name), coefficient in self.eliminate(self._summation(state_block, block),
                                                            layout.statics).items():
                if kind == "n":
                    for i, term in enumerate(coefficient * sp.ImmutableMatrix(self.output_symbols[name])):
                        if term != 0:
                            assembly.n_terms.setdefault(base + i, []).append(term)
                    continue
                target, col0 = (assembly.a_entries, layout.state_offsets[name]) if kind == "x" else \
                    (assembly.b_entries, layout.input_offsets[name])
                _add_entries(target, coefficient, base, col0)
        return assembly

    def _energy_terms(self, layout: _Layout, assembly: _Assembly, stores: tuple[Store, ...]) -> tuple[sp.Expr, ...]:
        energies = {store.name: store.energy for store in stores}
        terms: list[sp.Expr] = []  # a list: a tuple grown by += copies itself at every block
        for state_block in layout.blocks:  # L is block-diagonal: block by block is the order of the states
            if state_block.name in energies:
                terms.append(energies[state_block.name])
            else:
                terms.extend(_quadratic_terms(assembly.l_by_block[state_block.name], layout.states, HALF))
        return tuple(terms)

    def _kinematic(self) -> tuple[tuple[tuple[sp.Symbol, sp.Expr], ...], tuple[sp.Expr, ...]]:
        """The kinematic states (x' = rate, outside every chain) and their initial values."""
        kinematic: list[tuple[sp.Symbol, sp.Expr]] = []
        initial: list[sp.Expr] = []
        for block in self.model.blocks:
            if not block.facts.in_chain:
                rate = block.required("rate").value
                kinematic.extend(zip(block.symbols, list(rate) if is_matrix(rate) else [rate]))
                initial.extend(_initial_entries(block))
        return tuple(kinematic), tuple(initial)

    def _nonlinear(self, layout: _Layout, assembly: _Assembly, stores: tuple[Store, ...],
                   y_extra: list[sp.Expr]) -> Nonlinear | None:
        """The laws, stores and nonlinear sources, with the energy books of each block; None for a linear model."""
        if not (self.laws or assembly.sources or stores):
            return None
        resistors = self.resistors(layout)
        N = Sparse.of(layout.n_states, 1, {(row, 0): sp.Add(*terms) for row, terms in assembly.n_terms.items()})
        books = self.block_dissipation(layout, resistors)
        supplied = tuple(layout.power_vars[row] * value for _, row, value in assembly.sources) + tuple(
            store.modulation for store in stores if store.modulation != 0)
        return Nonlinear(stores, resistors, N, tuple(assembly.sources), layout.power_vars, tuple(y_extra), books,
                         supplied)

    def _state_space(self, layout: _Layout, assembly: _Assembly) -> StateSpace:
        n, m = layout.n_states, layout.m
        L = Sparse.of(n, n, assembly.l_entries)
        A = Sparse.of(n, n, assembly.a_entries)
        B = Sparse.of(n, m, assembly.b_entries)
        A_s, A_w = _split(n, assembly.a_entries)
        stores = self.stores(layout, kinematic_rates(self.model))
        C, D, y_extra = self.outputs(layout)
        D_s, D_w = _split(m, D.entries)
        y = sp.ImmutableMatrix(m, 1, [sp.Add(*[value * layout.power_vars[j] for j, value in c_row],
                                             *[value * layout.inputs[j] for j, value in d_row], extra)
                                      for c_row, d_row, extra in zip(C.by_row, D.by_row, y_extra)])
        kinematic, kinematic_initial = self._kinematic()
        initial = tuple(value for b in layout.blocks for value in _initial_entries(self.model.block(b.name)))
        def sections() -> tuple[SectionSignals, ...]:
            return tuple(self.section_signals(section.label, layout) for section in self.graph.sections)

        static_outputs = tuple((name, self.to_vector(form, layout, self.model.block(name).dim))
                               for name, form in layout.statics.items())
        nonlinear = self._nonlinear(layout, assembly, stores, y_extra)
        return StateSpace(layout.states, layout.inputs, layout.blocks, L, A, B, A_s, A_w,
                          self._energy_terms(layout, assembly, stores),
                          _quadratic_terms(A_s.entries, layout.power_vars), y, C, D, D_s, D_w, kinematic, initial,
                          kinematic_initial, sections, static_outputs, nonlinear)

    # ---- nonlinear blocks ------------------------------------------------------

    def stores(self, layout: _Layout, rates: dict) -> tuple[Store, ...]:
        found = []
        for state_block in layout.blocks:
            block = self.model.block(state_block.name)
            argument = block.arg("energy")
            if argument is None:
                continue
            energy = argument.value
            gradient = tuple(sp.diff(energy, q) for q in block.symbols)
            modulation = sp.Add(*[sp.diff(energy, theta) * rate for theta, rate in rates.items()
                                  if theta in energy.free_symbols], sp.diff(energy, TIME))
            variables = layout.power_vars[state_block.offset:state_block.offset + block.dim]
            found.append(Store(block.name, state_block.offset, energy, variables, gradient, modulation))
        return tuple(found)

    def resistors(self, layout: _Layout) -> tuple[Resistor, ...]:
        """The static blocks with a law, each after the ones its input depends on; a loop among them is P407."""
        deltas: dict[str, Form] = {}
        for name in [b.name for b in self.model.blocks if b.name in self.laws]:
            element = self.graph.element(name)
            deltas[name] = self.eliminate(self.drive(element), layout.statics)
        order = dependency_order(deltas, lambda name: (key[1] for key in deltas[name] if key[0] == "n"),
                                 lambda start, path: self._law_loop_error(path[path.index(start):]))
        found = []
        for name in order:
            block = self.model.block(name)
            delta = self.to_vector(deltas[name], layout, block.dim)
            law = block.required("law").value
            laws = tuple(law) if is_matrix(law) else (law,) * block.dim
            values = tuple(f.xreplace({kinds.DELTA: d}) for f, d in zip(laws, delta))
            found.append(Resistor(name, self.output_symbols[name], tuple(delta), laws, values, block.span))
        return tuple(found)

    def _law_loop_error(self, members: list[str]) -> None:
        first, *rest = [self.model.block(name) for name in members]
        self.sink.error("P407", "algebraic loop through static block" + ("s " if rest else " ") + ", ".join(
            f"`{b.name}`" for b in [first, *rest]) + " with a law", first.span,
                        "its input depends on its own output",
                        ["pogc solves nonlinear static blocks one after the other: put a dynamic block (a small "
                         "capacity or inertia) between them, or make the other blocks of the loop linear"],
                        [("also in the loop", b.span) for b in rest])
        self.sink.raise_if_any()

    def block_dissipation(self, layout: _Layout, resistors) -> tuple[tuple[str, sp.Expr], ...]:
        """The power each dissipating block takes, from its own signals: delta' y, or x' R x inside a store."""
        powers: dict[str, sp.Expr] = {}
        for resistor in resistors:
            powers[resistor.name] = sp.Add(*[d * y for d, y in zip(resistor.deltas, resistor.outputs)])
        for name, form in layout.statics.items():
            element = self.graph.element(name)
            dim = self.model.block(name).dim
            delta = self.to_vector(self.eliminate(self.drive(element), layout.statics), layout, dim)
            output = self.to_vector(form, layout, dim)
            powers[name] = sp.Add(*[d * y for d, y in zip(delta, output)])
        for state_block in layout.blocks:
            resistance = self.model.block(state_block.name).arg("R")
            if resistance is None:
                continue
            x = sp.ImmutableMatrix(layout.power_vars[state_block.offset:state_block.offset + state_block.dim])
            value = resistance.value if is_matrix(resistance.value) else sp.ImmutableMatrix([[resistance.value]])
            powers[state_block.name] = (x.T * value * x)[0, 0]
        order = [b.name for b in self.model.blocks]
        return tuple((name, powers[name]) for name in sorted(powers, key=order.index) if powers[name] != 0)

    def outputs(self, layout: _Layout) -> tuple[Sparse, Sparse, list[sp.Expr]]:
        """C and D of y = C x + D u: the signal each source sees, times its sign, so that u' y is its power.

        A source on the left end of a chain sees the lower signal of its
        section, one on the right end the upper signal (with the opposite sign:
        it receives what flows right); a `source = ...` term of a dynamic block
        sees that block's state.  Through a static block at the source, y takes
        a part of u itself (D) and C is no longer B'.
        """
        seen: dict[str, Form] = {i.name: {} for i in self.model.inputs}
        for element in self.graph.elements:
            if not element.is_source or element.name == "0":
                continue
            if element.right is not None:  # a left end: its section is on its right
                _add_into(seen[element.name], self.lower(element.right), element.sign)
            else:
                _add_into(seen[element.name], self.upper(element.left_section), -element.sign)
        for state_block in layout.blocks:
            block = self.model.block(state_block.name)
            for name, coefficient in source_coefficients(block, self.model.inputs).items():
                _add_into(seen[name], {("x", block.name): sp.ImmutableMatrix(coefficient.T)})
        c_entries: dict[tuple[int, int], sp.Expr] = {}
        d_entries: dict[tuple[int, int], sp.Expr] = {}
        extra: list[sp.Expr] = [sp.Integer(0)] * layout.m  # through static blocks with a law: their outputs
        for name, form in seen.items():
            row0 = layout.input_offsets[name]
            for (kind, key), coefficient in self.eliminate(form, layout.statics).items():
                if kind == "n":
                    for i, term in enumerate(coefficient * sp.ImmutableMatrix(self.output_symbols[key])):
                        extra[row0 + i] = extra[row0 + i] + term
                    continue
                target, col0 = (c_entries, layout.state_offsets[key]) if kind == "x" else \
                    (d_entries, layout.input_offsets[key])
                _add_entries(target, coefficient, row0, col0)
        return Sparse.of(layout.m, layout.n_states, c_entries), Sparse.of(layout.m, layout.m, d_entries), extra

    def to_vector(self, form: Form, layout: _Layout, dim: int) -> sp.ImmutableMatrix:
        """A form as a vector in the power variables, the inputs and the laws' outputs."""
        # entry by entry rather than with matrix arithmetic, which costs more than the sums for small blocks
        terms: list[list[sp.Expr]] = [[] for _ in range(dim)]
        for (kind, name), coefficient in form.items():
            if kind == "n":
                symbols, start = self.output_symbols[name], 0
            else:
                symbols = layout.power_vars if kind == "x" else layout.inputs
                start = layout.state_offsets[name] if kind == "x" else layout.input_offsets[name]
            for (i, j), value in coefficient.todok().items():
                terms[i].append(value * symbols[start + j])
        return sp.ImmutableMatrix(dim, 1, [sp.Add(*row) for row in terms])

    def section_signals(self, label: str, layout: _Layout) -> SectionSignals:
        dim = self.dims[label]
        upper = self.to_vector(self.eliminate(self.upper(label), layout.statics), layout, dim)
        lower = self.to_vector(self.eliminate(self.lower(label), layout.statics), layout, dim)
        return SectionSignals(label, upper, lower)

    def _loop_error(self, element: Element, others: list[Element]) -> None:
        self.sink.error("P401", f"algebraic loop through connection block `{element.name}`", element.span,
                        "this connection feeds itself",
                        ["a loop made of connection blocks only has no solution in integral causality: put an "
                         "elaboration block in the loop"],
                        [(f"the loop goes through `{other.name}`", other.span) for other in others])


class _LoopError(Exception):
    def __init__(self, blocks: list[Block]):
        self.blocks = blocks


class _TooLarge(Exception):
    def __init__(self, blocks: list[Block]):
        self.blocks = blocks


class _Singular(Exception):
    def __init__(self, block: Block, span: Span, argument: str = "R"):
        self.block = block
        self.span = span
        self.argument = argument


def _solve_exactly(system: sp.Matrix, rhs: sp.Matrix) -> sp.Matrix | None:
    """X with system X = rhs, exactly, each entry a canonical rational function of the parameters (numerator
    and denominator coprime, as the field's arithmetic leaves them); None when the system is singular.

    Fraction-free: each row of [system | rhs] cleared of its denominators, solved over the polynomial ring
    (the adjugate from the characteristic polynomial: no gcd on the way), then one division per entry in
    the field.  LU over the field cancels a gcd at every step, and those grow with the network: ten
    static blocks in one chain took 17 s that way."""
    matrix, right = DomainMatrix.from_Matrix(system).unify(DomainMatrix.from_Matrix(rhs))
    matrix, right = matrix.to_field(), right.to_field()
    field = matrix.domain
    if not (field.is_QQ or field.is_FractionField):  # coefficients beyond rational functions (EX): LU
        if matrix.det() == field.zero:
            return None
        return matrix.lu_solve(right).to_Matrix()
    size = matrix.shape[0]
    _, rows = matrix.hstack(right).clear_denoms_rowwise(convert=True)
    try:
        numerators, denominator = rows[:, :size].solve_den(rows[:, size:], method="charpoly")
    except DMNonInvertibleMatrixError:  # a singular loop
        return None
    scale = field.convert_from(denominator, numerators.domain)
    entries = [[field.convert_from(entry, numerators.domain) / scale for entry in row]
               for row in numerators.to_list()]
    return DomainMatrix(entries, numerators.shape, field).to_Matrix()


def _split(n: int, entries) -> tuple[Sparse, Sparse]:
    """A_s = (A + A')/2 and A_w = (A - A')/2, entry by entry, exactly."""
    symmetric, skew = {}, {}
    for (i, j) in set(entries) | {(j, i) for (i, j) in entries}:
        a, b = entries.get((i, j), ZERO), entries.get((j, i), ZERO)
        if i == j:  # (a + a)/2 is a, (a - a)/2 is 0
            s, w = a, ZERO
        elif b is ZERO or a is ZERO:  # a + 0 and a - 0 are a: one product, not two sums and two products
            s = times(HALF, a if b is ZERO else b)
            w = s if b is ZERO else times(NEGATIVE_ONE, s)
        else:
            s, w = HALF * (a + b), HALF * (a - b)
        # a number or a product of symbols is zero or not as it stands; a sum may be zero only once expanded
        if s != 0 and not is_product(s) and sp.expand(s) == 0:
            s = ZERO
        if w != 0 and not is_product(w) and sp.expand(w) == 0:
            w = ZERO
        if s != 0:
            symmetric[(i, j)] = s
        if w != 0:
            skew[(i, j)] = w
    return Sparse.of(n, n, symmetric), Sparse.of(n, n, skew)


def _quadratic_terms(entries: Mapping, states, scale: sp.Expr = ONE) -> tuple[sp.Expr, ...]:
    """scale x' M x as its terms, one per pair {i, j} in the order of the states.

    The entries (i, j) and (j, i) are added as sympy adds them, so the sum of
    the terms is exactly the `Add` of all the entries.
    """
    terms = []
    for (i, j), value in sorted(entries.items()):
        if i > j and (j, i) in entries:
            continue  # added with (j, i)
        # one product of the factors, as the chain of products would give it (sympy's canonical form)
        pair = (sp.Pow(states[i], 2),) if i == j else (states[i], states[j])
        term = product((scale, value, *pair))
        if term is None:
            term = sp.Mul(value if scale is ONE else scale * value, *pair)
        if i != j and (j, i) in entries:
            term = sp.Add(term, sp.Mul(entries[(j, i)] if scale is ONE else scale * entries[(j, i)], states[j],
                                       states[i]))
        if term != 0:
            terms.append(term)
    return tuple(terms)


def kinematic_rates(model: CheckedModel) -> dict[sp.Symbol, sp.Expr]:
    """Each kinematic state's rate."""
    rates: dict[sp.Symbol, sp.Expr] = {}
    for block in model.blocks:
        if not block.facts.in_chain:
            rate = block.required("rate").value
            rates.update(zip(block.symbols, list(rate) if is_matrix(rate) else [rate]))
    return rates


def derive(graph: Graph, limits: Limits = DEFAULT_LIMITS) -> StateSpace:
    """Derive `L`, `A`, `B` and the energy decomposition of a POG graph."""
    return _Deriver(graph, limits).run()


def per_element(block: Block, argument: str) -> list | None:
    """A per-element argument's value for each element (`init`, `nominal`; the checker has made a vector block's
    scalar a column), or None where the block does not give it."""
    value = block.arg(argument)
    if value is None:
        return None
    return list(value.value) if is_matrix(value.value) else [value.value]


def _initial_entries(block: Block) -> list:
    """A block's initial value per element (0 where it has no `init`)."""
    entries = per_element(block, "init")
    return [sp.Integer(0)] * block.dim if entries is None else entries


def _smallest_eigenvalue(matrix: sp.MatrixBase) -> float:
    """Of a numeric symmetric matrix.  A diagonal one (a scalar block, the engine's cylinders) needs no NumPy,
    so that `pogc check` of most models never imports it (start-up, #11)."""
    size = matrix.shape[0]
    if size <= 64 and all(matrix[i, j] == 0 for i in range(size) for j in range(size) if i != j):
        return min(float(matrix[i, i].evalf()) for i in range(size))
    import numpy as np

    return float(np.min(np.linalg.eigvalsh(np.array(matrix.evalf(), dtype=float))))


def _at(value, numbers: Mapping, rationals: dict) -> sp.Expr:
    """`value` at these numbers, as a Float of `NUMERIC_DIGITS` digits; a rational's remembered in `rationals`."""
    value = sp.sympify(value)
    if not value.is_Rational:
        return value.xreplace(numbers).evalf(NUMERIC_DIGITS)
    found = rationals.get(value)
    if found is None:
        found = rationals[value] = value.evalf(NUMERIC_DIGITS)
    return found


def _finite_real(value: sp.Expr) -> bool:
    try:
        number = complex(value)
    except (TypeError, ValueError, OverflowError):
        return False
    return math.isfinite(number.real) and abs(number.imag) <= 1e-12 * max(abs(number.real), 1e-300)
