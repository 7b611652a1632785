"""The block diagram shared by the simulink, xcos and bdsim targets: `Model` -> `Diagram`.

The POG scheme as a Gain / Integrator / Sum block diagram, backend-neutral:
each diagram target prints its `PRIMITIVES` through a table of its own.
Per dynamic elaboration block: a Sum with the scheme's signs, a Gain
`L^-1`, an Integrator with its initial condition and a Gain `R` in feedback.
Per static block: a Sum and a Gain `G`.  Per connection block: a Gain `K`
forward and a Gain `K'` backward; a modulated gain `K(theta)` becomes Fcn
blocks for its entries, multiplied into the signal (Product) and summed.
Sources are Constants holding the input's name, a workspace variable.
Signals are vectors where the blocks are.  Positions follow the scheme: left
to right in section order, the upper line above the lower one, each chain
below the one before.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any

import sympy as sp

from pogc.compiler.model import Model
from pogc.ground.kinds import DELTA, DispatchTable
from pogc.ground.reserved import fresh_name
from pogc.semantics.expressions import TIME, is_matrix
from pogc.semantics.names import identifier

# The diagram's own block kinds; every diagram target has a rule for each.  `port_in` and `port_out` are a
# subsystem's boundary (see `nest`): a target that nests the diagram prints them, a flat one never sees them.
PRIMITIVES = ("constant", "clock", "sum", "gain", "integrator", "fcn", "mux", "product", "switch", "outport")
PORTS = ("port_in", "port_out")


@dataclass(frozen=True)
class Block:
    """One block of the diagram (a Simulink block, an Xcos cell, a bdsim block)."""

    name: str
    kind: str  # one of PRIMITIVES
    inputs: int
    width: int  # width of the output signal (outports: of the input)
    value: Any = None  # constant: expression; gain: matrix; integrator: initial vector; fcn: expression
    # switch: its inputs are (the value if true, the condition as 1 or 0, the value if false): an `if`
    signs: str = ""  # sum: one sign per input ("" for a single input: the sum of its elements)
    args: tuple[sp.Symbol, ...] = ()  # fcn: the scalar signals muxed into its input u, in order
    position: tuple[int, int, int, int] = (0, 0, 30, 30)  # left, top, right, bottom (pixels, y down)
    label: str = ""
    group: str = ""  # the (dotted) instance whose subsystem holds it; "" the top level (see `instance_groups`)
    unit: str = ""  # an integrator's: its state's declared unit, which the tools show on its signal


@dataclass(frozen=True)
class Line:
    source: str
    source_port: int  # 1-based
    target: str
    target_port: int  # 1-based


@dataclass(frozen=True)
class Diagram:
    name: str
    source: str
    blocks: tuple[Block, ...]
    lines: tuple[Line, ...]
    params: tuple[tuple[str, sp.Expr, str], ...]  # name, default, doc
    inputs: tuple[tuple[str, sp.Expr], ...]  # input name and its default value
    outputs: tuple[tuple[str, str, int], ...]  # outport, state name, width
    groups: tuple[tuple[str, str], ...] = ()  # (instance, subsystem) of each group, outermost first

    def block(self, name: str) -> Block:
        return next(b for b in self.blocks if b.name == name)


Signal = tuple[str, int, int]  # block, port, sign


@dataclass(frozen=True)
class ElementRule:
    """How one POG block kind becomes diagram blocks.

    `output` makes the block that carries the element's output (an Integrator,
    a Gain) and `finish` wires its inputs once every output exists; a kind
    with neither is a gain between its sections (K forward, K' backward).
    """

    output: Callable[[_Builder, object, object], None] | None = None
    finish: Callable[[_Builder, object], None] | None = None

    @property
    def is_gain(self) -> bool:
        return self.output is None


class _Builder:
    def __init__(self, model: Model, conditionals: str = "inline"):
        assert conditionals in CONDITIONALS, conditionals
        self.model = model
        self.conditionals = conditionals
        self.branches: dict[tuple, tuple[str, int]] = {}  # see `branch`
        self.path: tuple[str, int] | None = None  # while a branch is built: the signal that it is taken (`switch`)
        self.blocks: list[Block] = []
        self.lines: list[Line] = []
        self.names: set[str] = {b.name for b in model.blocks} | {f"u_{i.name}" for i in model.input_records}
        self.built: set[str] = set()
        self.pending: list = []  # elaboration blocks whose inner structure is still to be built
        self.upper_memo: dict[str, tuple[str, int]] = {}
        self.lower_memo: dict[str, tuple[str, int]] = {}
        self.column: dict[str, int] = {}
        self.row: dict[str, int] = {}
        self.dynamic_symbols = set(model.z) | {TIME}
        # what a nonlinear block's Fcn reads as signals: the inputs too (a law may use an input, such as a
        # throttle area), so that the law follows the source block rather than the input's default
        self.signal_symbols = self.dynamic_symbols | set(model.space.inputs)
        self.sends: dict[str, tuple[str, int]] = {}  # an element whose output is not its own block
        self.dims = {s.label: s.dim for s in model.sections}
        self.initial = dict(zip(model.z, model.z_initial))
        self._layout()

    # ---- layout -------------------------------------------------------------------

    def _layout(self) -> None:
        for index, chain in enumerate(self.model.chains):
            start = self.column.get(chain[0], 0)
            for k, label in enumerate(chain):
                self.column.setdefault(label, start + k)
                self.row.setdefault(label, index)

    def place(self, section: str, level: int, shift: int = 0) -> tuple[int, int, int, int]:
        """A block near a section: level 0 the upper line, 1 the element itself, 2 the lower line."""
        x = 60 + 260 * self.column.get(section, 0) + 70 * shift
        y = 60 + 420 * self.row.get(section, 0) + 120 * level
        return (x, y, x + 40, y + 40)

    # ---- blocks and lines -------------------------------------------------------------

    def unique(self, name: str) -> str:
        return fresh_name(name, self.names)

    def add(self, block: Block) -> str:
        self.blocks.append(block)
        return block.name

    def connect(self, source: tuple[str, int], target: str, port: int) -> None:
        self.lines.append(Line(source[0], source[1], target, port))

    def combine(self, signals: list[Signal], width: int, name: str, position) -> tuple[str, int] | None:
        """One signal from several signed ones: the signal itself, or a Sum."""
        if not signals:
            return None
        if len(signals) == 1 and signals[0][2] == 1:
            return signals[0][:2]
        block = self.add(Block(self.unique(name), "sum", len(signals), width,
                               signs="".join("+" if s == 1 else "-" for _, _, s in signals), position=position))
        for port, (source, source_port, _) in enumerate(signals, 1):
            self.connect((source, source_port), block, port)
        return (block, 1)

    def zero(self, width: int, position) -> tuple[str, int]:
        value = sp.zeros(width, 1) if width > 1 else sp.Integer(0)
        return (self.add(Block(self.unique("zero"), "constant", 0, width, value, position=position)), 1)

    # ---- the scheme's signals ---------------------------------------------------------------

    def upper(self, label: str) -> tuple[str, int]:
        if label not in self.upper_memo:
            section = self.model.section(label)
            signals = [self.forward(self.model.element(e), label) for e in section.left]
            found = self.combine([s for s in signals if s is not None], section.dim, f"upper_{label}",
                                 self.place(label, 0))
            self.upper_memo[label] = found or self.zero(section.dim, self.place(label, 0))
        return self.upper_memo[label]

    def lower(self, label: str) -> tuple[str, int]:
        if label not in self.lower_memo:
            section = self.model.section(label)
            signals = [self.backward(self.model.element(e), label) for e in section.right]
            found = self.combine([s for s in signals if s is not None], section.dim, f"lower_{label}",
                                 self.place(label, 2))
            self.lower_memo[label] = found or self.zero(section.dim, self.place(label, 2))
        return self.lower_memo[label]

    def forward(self, element, label: str) -> Signal | None:
        if element.is_source:
            return None if element.name == "0" else (*self.source(element.name), element.sign)
        if not ELEMENTS[element.kind].is_gain:
            return (*self.element_output(element), 1)
        return (*self.gain(element, element.gain, self.upper(element.left), f"{element.name}_fwd",
                           self.place(element.right, 0, -1)), 1)

    def backward(self, element, label: str) -> Signal | None:
        if element.is_source:
            return None if element.name == "0" else (*self.source(element.name), element.sign)
        if not ELEMENTS[element.kind].is_gain:
            return (*self.element_output(element), 1)
        return (*self.gain(element, element.gain.T, self.lower(element.right), f"{element.name}_bwd",
                           self.place(element.left, 2, 1)), 1)

    def source(self, name: str) -> tuple[str, int]:
        block = f"u_{name}"
        if block not in self.built:
            model_input = self.model.input(name)
            self.built.add(block)
            value = model_input.value
            self.add(Block(block, "constant", 0, model_input.dim, value, position=(10, 10, 40, 40),
                           label=model_input.doc))
        return (block, 1)

    def element_output(self, element) -> tuple[str, int]:
        # dynamic and static blocks are built when first needed; their output feeds both sides
        if element.name in self.built:
            return self.sends.get(element.name, (element.name, 1))
        self.built.add(element.name)
        output = ELEMENTS[element.kind].output
        assert output is not None, f"`{element.name}` is a gain, not built"
        output(self, element, self.model.block(element.name))
        self.pending.append(element)
        return self.sends.get(element.name, (element.name, 1))

    def integrator_output(self, element, block) -> None:
        # the model's initial state: an `init` that reads another state's is resolved there
        values = [self.model.inline(self.initial[s]) for s in block.symbols]
        value: Any = sp.Matrix(values) if block.dim > 1 else values[0]
        self.add(Block(element.name, "integrator", 1, block.dim, value,
                       position=self.place(element.left, 1, 2), label=block.doc))
        store = self.model.store(block.name)
        if store is not None:  # the integrator holds q; the block sends x = dE/dq
            self.sends[element.name] = self.functions(
                [self.model.inline(g) for g in store.gradient], f"{element.name}_x", self.place(element.left, 1, 3))

    def conductance_output(self, element, block) -> None:
        if block.arg("law") is not None:  # wired in `finish_static`, once delta exists
            self.sends[element.name] = (self.unique(f"{element.name}_law"), 1)
            return
        G = self.model.conductance(block)
        value = G[0, 0] if block.dim == 1 else G
        self.add(Block(element.name, "gain", 1, block.dim, value,
                       position=self.place(element.left, 1, 2), label=block.doc))

    # ---- gains --------------------------------------------------------------------------

    def gain(self, element, K: sp.MatrixBase, signal: tuple[str, int], name: str, position) -> tuple[str, int]:
        K = sp.Matrix(K)
        rows, cols = K.shape
        value = K[0, 0] if K.shape == (1, 1) else K
        if not (K.free_symbols & self.dynamic_symbols):
            block = self.add(Block(self.unique(name), "gain", 1, rows, self.model.inline(sp.Matrix(K)) if
                                   is_matrix(value) else self.model.inline(value), position=position,
                                   label=f"{element.name}: {'K' if name.endswith('fwd') else 'K^T'}"))
            self.connect(signal, block, 1)
            return (block, 1)
        return self.modulated(K, signal, name, position)

    def modulated(self, K: sp.Matrix, signal: tuple[str, int], name: str, position) -> tuple[str, int]:
        """y = K(z, t) x: an Fcn per entry, a Product with x, a Sum of the elements, per row."""
        rows, cols = K.shape
        row_outputs = []
        for i in range(rows):
            entries = [self.model.inline(K[i, j]) for j in range(cols)]
            fcns = [self.fcn(e, f"{name}_k{i}_{j}", position) for j, e in enumerate(entries)]
            if cols > 1:
                mux = self.add(Block(self.unique(f"{name}_row{i}"), "mux", cols, cols, position=position))
                for port, f in enumerate(fcns, 1):
                    self.connect(f, mux, port)
                gains = (mux, 1)
            else:
                gains = fcns[0]
            product = self.add(Block(self.unique(f"{name}_prod{i}"), "product", 2, cols, position=position))
            self.connect(gains, product, 1)
            self.connect(signal, product, 2)
            if cols > 1:
                total = self.add(Block(self.unique(f"{name}_sum{i}"), "sum", 1, 1, signs="", position=position))
                self.connect((product, 1), total, 1)
                row_outputs.append((total, 1))
            else:
                row_outputs.append((product, 1))
        if rows == 1:
            return row_outputs[0]
        mux = self.add(Block(self.unique(f"{name}_out"), "mux", rows, rows, position=position))
        for port, output in enumerate(row_outputs, 1):
            self.connect(output, mux, port)
        return (mux, 1)

    def fcn(self, expression: sp.Expr, name: str, position) -> tuple[str, int]:
        """A scalar function of the states, time and inputs: an Fcn fed by a Mux of the scalars it uses (an
        input is its source block's signal, so a kinematic rate reading the throttle follows the throttle
        the diagram is driven with, not its default)."""
        return self.function(expression, name, position, {}, None, self.signal_symbols)

    def scalar(self, symbol: sp.Symbol, position) -> tuple[str, int]:
        if symbol == TIME:
            if "clock" not in self.built:
                self.built.add("clock")
                self.names.add("clock")
                self.add(Block("clock", "clock", 0, 1, position=(10, 60, 40, 90)))
            return ("clock", 1)
        if symbol.name in self.model.kinematic_states:
            return (symbol.name, 1)
        if symbol in self.input_symbols:
            name, index = self.input_symbols[symbol]
            output = self.source(name)
            if self.model.input(name).dim == 1:
                return output
            return self.select(output, index, self.model.input(name).dim, f"u_{name}_{index}", position)
        block = self._owners.get(symbol)
        if block is None:
            raise AssertionError(symbol)
        self.element_output(self.model.element(block.name))
        output = (block.name, 1)  # the integrator: a store with `energy` sends another signal
        if block.dim == 1:
            return output
        index = block.symbols.index(symbol)
        selector = self.unique(f"{block.name}_{index}")
        self.add(Block(selector, "gain", 1, 1, sp.Matrix([[1 if k == index else 0 for k in range(block.dim)]]),
                       position=position))
        self.connect(output, selector, 1)
        return (selector, 1)

    def select(self, signal: tuple[str, int], index: int, width: int, name: str, position) -> tuple[str, int]:
        selector = self.unique(name)
        self.add(Block(selector, "gain", 1, 1, sp.Matrix([[1 if k == index else 0 for k in range(width)]]),
                       position=position))
        self.connect(signal, selector, 1)
        return (selector, 1)

    @cached_property
    def input_symbols(self) -> dict:
        return {symbol: (i.name, k) for i in self.model.input_records for k, symbol in enumerate(i.symbols)}

    def functions(self, expressions: list, name: str, position, given=None, block_name: str | None = None):
        """Scalar functions of signals as one signal: an Fcn per entry (Mux-ed for a vector).

        `given` maps symbols that are no model value (a law's delta) to the
        signal carrying them.
        """
        given = given or {}
        outputs = [self.function(e, f"{name}_{k}" if len(expressions) > 1 else name, position, given,
                                 block_name if len(expressions) == 1 else None) for k, e in enumerate(expressions)]
        if len(outputs) == 1:
            return outputs[0]
        mux = self.add(Block(block_name or self.unique(name), "mux", len(outputs), len(outputs), position=position))
        for port, output in enumerate(outputs, 1):
            self.connect(output, mux, port)
        return (mux, 1)

    def function(self, expression: sp.Expr, name: str, position, given, block_name: str | None,
                 signals: set | None = None):
        """An Fcn of the signals it reads (`signals`, the states, time and inputs by default; `given` maps
        the symbols that are no model value, a law's delta, to their signals), or a Constant of none."""
        if self.conditionals == "switch" and expression.has(sp.Piecewise):
            given = dict(given)
            expression = self.lift_conditionals(expression, name, position, given, signals)
        if self.path is not None and _has_domain(expression):
            given = dict(given)
            on_path = sp.Symbol("pogc_path", real=True)
            given[on_path] = self.path
            expression = guard(expression, on_path, self._signals(given, signals))
        symbols = expression.free_symbols & self._signals(given, signals)
        if not symbols:
            return (self.add(Block(block_name or self.unique(name), "constant", 0, 1, expression,
                                   position=position)), 1)
        args = tuple(sorted(symbols, key=lambda s: s.name))
        block = self.add(Block(block_name or self.unique(name), "fcn", 1, 1, expression, args=args,
                               position=position))
        sources = [given[s] if s in given else self.scalar(s, position) for s in args]
        if len(sources) == 1:
            self.connect(sources[0], block, 1)
        else:
            mux = self.add(Block(self.unique(f"{name}_in"), "mux", len(sources), len(sources), position=position))
            for port, source in enumerate(sources, 1):
                self.connect(source, mux, port)
            self.connect((mux, 1), block, 1)
        return (block, 1)

    def lift_conditionals(self, expression: sp.Expr, name: str, position, given: dict, signals) -> sp.Expr:
        """`expression` with each `if` (a Piecewise) read from a Switch block, innermost first.

        A Fcn that holds `(c)*(a) + (!(c))*(b)` evaluates both branches, and the
        one not taken may be out of its domain (`sqrt` of a negative, an `exp`
        that overflows): 0*NaN is NaN.  A Switch passes the taken branch only.
        Each branch and condition is a Fcn of its own, guarded (`guard`) by the
        signal that says whether it is on the taken path: a tool whose Fcn stops
        on a value that is not finite (Xcos's EXPRESSION) evaluates it too.
        `given` gains the Switch's output as the signal of a new symbol that
        stands for the `if`.
        """
        lifted: dict[sp.Basic, sp.Symbol] = {}

        def lift(node):
            if not node.args or not node.has(sp.Piecewise):
                return node
            if node in lifted:
                return lifted[node]
            if not isinstance(node, sp.Piecewise):
                return node.func(*(lift(a) for a in node.args))
            symbol = sp.Symbol(f"pogc_if{len(given)}", real=True)  # no model name starts with `pogc`
            given[symbol] = self.switch(node, f"{name}_if{len(lifted)}", position, given, signals)
            lifted[node] = symbol
            return symbol

        return lift(expression)

    def switch(self, node: sp.Piecewise, name: str, position, given: dict, signals) -> tuple[str, int]:
        """The value of a Piecewise as Switch blocks: the first pair whose condition holds, else the last.

        Pair k is on the path where the path to the `if` is, its condition holds and
        no condition before it does; condition k is evaluated on the path where no
        condition before it holds (its own domain may need that)."""
        pairs = list(node.args)
        outer = self.path
        tests: list[tuple[str, int]] = []
        for k, (_, condition) in enumerate(pairs[:-1]):
            self.path = self.path_signal(outer, [], tests, f"{name}_on{k}c", position)
            if condition.free_symbols & self._signals(given, signals):
                tests.append(self.branch(condition, f"{name}_cond{k}", position, given, signals))
            else:  # of parameters only: a Constant of 1 or 0, whose inline branches are both finite
                tests.append((self.add(Block(self.unique(f"{name}_cond{k}"), "constant", 0, 1,
                                             sp.Piecewise((1, condition), (0, True)), position=position)), 1))
        values = []
        for k, (value, _) in enumerate(pairs):
            self.path = self.path_signal(outer, tests[k:k + 1], tests[:k], f"{name}_on{k}", position)
            values.append(self.branch(value, f"{name}_then{k}" if k < len(pairs) - 1 else f"{name}_else",
                                      position, given, signals))
        self.path = outer
        taken = values[-1]
        for k in range(len(pairs) - 2, -1, -1):
            block = self.add(Block(self.unique(f"{name}_{k}" if k else name), "switch", 3, 1, position=position))
            for port, source in enumerate((values[k], tests[k], taken), 1):
                self.connect(source, block, port)
            taken = (block, 1)
        return taken

    def path_signal(self, outer, holding, failing, name: str, position) -> tuple[str, int] | None:
        """1 where `outer` (None: everywhere) and each of `holding` are 1 and each of `failing` is 0, else 0:
        the product of the signals, or the one signal itself."""
        factors = ([outer] if outer is not None else []) + list(holding)
        if not factors and not failing:
            return None
        if len(factors) == 1 and not failing:
            return factors[0]
        symbols = [sp.Symbol(f"pogc_on{k}", real=True) for k in range(len(factors) + len(failing))]
        value = sp.Mul(*symbols[:len(factors)]) * sp.Mul(*(1 - s for s in symbols[len(factors):]))
        return self.function(value, name, position, dict(zip(symbols, factors + list(failing))), None, set())

    def branch(self, expression, name: str, position, given: dict, signals) -> tuple[str, int]:
        """A branch's or condition's signal, made once for each value of the same signals on the same path
        (a law's `if`s often repeat a condition, such as the direction of a flow)."""
        key = (expression, frozenset(given.items()), None if signals is None else frozenset(signals), self.path)
        if key not in self.branches:
            self.branches[key] = self.function(expression, name, position, given, None, signals)
        return self.branches[key]

    def _signals(self, given: dict, signals) -> set:
        return (self.signal_symbols if signals is None else signals) | set(given)

    @cached_property
    def _owners(self) -> dict:
        """The block storing each energy state (a dict: a linear search per symbol is quadratic)."""
        owners = {}
        for state_block in self.model.state_blocks:
            block = self.model.block(state_block.name)
            owners.update({symbol: block for symbol in block.symbols})
        return owners

    # ---- the elaboration blocks' inner structure ------------------------------------------

    def finish_dynamic(self, element) -> None:
        block = self.model.block(element.name)
        dim = block.dim
        signals: list[Signal] = [(*self.upper(element.left), 1), (*self.lower(element.right), -1)]
        resistance = block.arg("R")
        if resistance is not None and resistance.value != 0:
            feedback = self.add(Block(self.unique(f"{element.name}_R"), "gain", 1, dim, resistance.value,
                                      position=self.place(element.left, 2, 2), label="R"))
            self.connect(self.element_output(element), feedback, 1)
            signals.append((feedback, 1, -1))
        nonlinear_source = self.model.nonlinear_source(block)
        if nonlinear_source:
            signals.append((*self.functions([self.model.inline(v) for v in nonlinear_source],
                                            f"{element.name}_src", self.place(element.left, 0, 2)), 1))
        for name, coefficient in self.model.sources_of(block).items():
            gain = self.add(Block(self.unique(f"{element.name}_src_{name}"), "gain", 1, dim,
                                  coefficient[0, 0] if coefficient.shape == (1, 1) else coefficient,
                                  position=self.place(element.left, 0, 2)))
            self.connect(self.source(name), gain, 1)
            signals.append((gain, 1, 1))
        total = self.add(Block(self.unique(f"{element.name}_sum"), "sum", len(signals), dim,
                               signs="".join("+" if s == 1 else "-" for _, _, s in signals),
                               position=self.place(element.left, 1, 0)))
        for port, (source_block, source_port, _) in enumerate(signals, 1):
            self.connect((source_block, source_port), total, port)
        if block.arg("energy") is not None:  # q' is the summation itself
            self.connect((total, 1), element.name, 1)
            return
        energy = block.required("L").value
        inverse = sp.Matrix(energy).inv() if is_matrix(energy) else 1 / energy
        gain = self.add(Block(self.unique(f"{element.name}_invL"), "gain", 1, dim, inverse,
                              position=self.place(element.left, 1, 1), label="1/L"))
        self.connect((total, 1), gain, 1)
        self.connect((gain, 1), element.name, 1)

    def finish_static(self, element) -> None:
        block = self.model.block(element.name)
        total = self.add(Block(self.unique(f"{element.name}_sum"), "sum", 2, block.dim, signs="+-",
                               position=self.place(element.left, 1, 1)))
        self.connect(self.upper(element.left), total, 1)
        self.connect(self.lower(element.right), total, 2)
        law = block.arg("law")
        if law is None:
            self.connect((total, 1), element.name, 1)
            return
        laws = list(law.value) if is_matrix(law.value) else [law.value] * block.dim
        position = self.place(element.left, 1, 2)
        deltas = [(total, 1)] if block.dim == 1 else [
            self.select((total, 1), k, block.dim, f"{element.name}_delta{k}", position) for k in range(block.dim)]
        expressions = [self.model.inline(f).xreplace({DELTA: _delta(k)}) for k, f in enumerate(laws)]
        self.functions(expressions, f"{element.name}_law", position,
                       {_delta(k): deltas[k] for k in range(block.dim)}, self.sends[element.name][0])

    def build(self) -> Diagram:
        model = self.model
        for element in model.elements:
            if not element.is_source and not ELEMENTS[element.kind].is_gain:
                self.element_output(element)
        for name in model.kinematic_states:
            self.built.add(name)
            symbol = model.z[len(model.states) + model.kinematic_states.index(name)]
            self.add(Block(name, "integrator", 1, 1, model.inline(self.initial[symbol]),
                           position=(10, 110, 40, 140)))
        done: set[str] = set()
        while len(done) < len(self.pending):
            for element in list(self.pending):
                if element.id in done:
                    continue
                done.add(element.id)
                finish = ELEMENTS[element.kind].finish
                assert finish is not None, f"`{element.name}` was built, so its kind finishes"
                finish(self, element)
        for name, rate in model.kinematic.items():
            self.connect(self.fcn(model.inline(rate), f"{name}_rate", (10, 160, 40, 190)), name, 1)
        outputs = []
        for state_block in model.state_blocks:
            outport = self.add(Block(self.unique(f"out_{state_block.name}"), "outport", 1, state_block.dim,
                                     position=self.place(state_block.left, 3, 2)))
            self.connect((state_block.name, 1), outport, 1)
            outputs.append((outport, state_block.name, state_block.dim))
        for name in model.kinematic_states:
            outport = self.add(Block(self.unique(f"out_{name}"), "outport", 1, 1, position=(10, 200, 40, 230)))
            self.connect((name, 1), outport, 1)
            outputs.append((outport, name, 1))
        params = tuple((p.name, p.default, p.doc) for p in model.param_records)
        inputs = tuple((i.name, i.default) for i in model.input_records)
        groups = instance_groups(model)
        blocks = tuple(replace(b, group=group_of(b.name, groups),
                               unit=model.unit(b.name) if b.kind == "integrator" else "") if b.kind != "outport"
                       else b for b in self.blocks)
        return _as_identifiers(Diagram(model.name, model.file, blocks, tuple(self.lines), params, inputs,
                                       tuple(outputs), tuple((name, groups[name]) for name in groups)))


ELEMENTS: DispatchTable[ElementRule] = DispatchTable("the block diagram", {
    "dynamic": ElementRule(_Builder.integrator_output, _Builder.finish_dynamic),
    "static": ElementRule(_Builder.conductance_output, _Builder.finish_static),
    "connection": ElementRule(),
    "gyrator": ElementRule(),
}, applies_to=lambda kind: kind.in_chain)


def instance_groups(model: Model) -> dict[str, str]:
    """The instances that become a subsystem of the diagram (a Simulink SubSystem, an Xcos superblock): those
    of two blocks or more, by dotted name, outermost first, with their subsystem's name.  A one-block
    instance (the library's `self` elements: the engine's volumes and pipes) stays a block of its parent."""
    counts: dict[str, int] = {}
    for block in model.blocks:
        parts = block.name.split(".")
        for k in range(1, len(parts)):
            prefix = ".".join(parts[:k])
            counts[prefix] = counts.get(prefix, 0) + 1
    return {name: subsystem for name, subsystem in model.instances if counts.get(name, 0) >= 2}


def group_of(name: str, groups: dict[str, str]) -> str:
    """The innermost group whose blocks' names `name` (a diagram block's, before identifiers) starts with."""
    parts = name.split(".")
    for k in range(len(parts) - 1, 0, -1):
        prefix = ".".join(parts[:k])
        if prefix in groups:
            return prefix
    return ""


def diagram_name(name: str) -> str:
    """A name as the diagram languages' identifiers: `cell_1.i` as `cell_1_i`, a vector kinematic state's
    element `air[0]` as `air_0` (Scilab reads `x_air[0]` as an index)."""
    return identifier(name).replace("[", "_").replace("]", "")


def _as_identifiers(diagram: Diagram) -> Diagram:
    """An instance's dotted names (`cell_1.i`) and a vector kinematic state's elements (`air[0]`) as the
    identifiers the diagram languages take (`cell_1_i`, `air_0`): workspace variables, context variables,
    block names.  A model with neither is returned as it is."""
    names = [b.name for b in diagram.blocks] + [n for n, _, _ in diagram.params] + [n for n, _ in diagram.inputs]
    if not any("." in name or "[" in name for name in names):
        return diagram
    identifier = diagram_name

    def value(v):
        if v is None or not isinstance(v, (sp.Basic, sp.MatrixBase)):
            return v
        dotted = {s: sp.Symbol(identifier(s.name), **s.assumptions0) for s in v.free_symbols
                  if isinstance(s, sp.Symbol) and ("." in s.name or "[" in s.name)}
        return v.xreplace(dotted) if dotted else v

    blocks = tuple(replace(b, name=identifier(b.name), value=value(b.value),
                           args=tuple(value(a) for a in b.args)) for b in diagram.blocks)
    lines = tuple(replace(line, source=identifier(line.source), target=identifier(line.target))
                  for line in diagram.lines)
    params = tuple((identifier(n), value(d), doc) for n, d, doc in diagram.params)
    inputs = tuple((identifier(n), value(d)) for n, d in diagram.inputs)
    outputs = tuple((identifier(o), identifier(state), width) for o, state, width in diagram.outputs)
    return replace(diagram, blocks=blocks, lines=lines, params=params, inputs=inputs, outputs=outputs)


@dataclass(frozen=True)
class Level:
    """One level of a nested diagram: the top, or an instance's subsystem (a Simulink SubSystem, an Xcos
    superblock).  Its `blocks` are the diagram's blocks of that group and its boundary, `port_in` blocks
    first and `port_out` blocks last (each `value` its port number); a line's end may be a nested level's
    `name`, its port then the level's port."""

    path: str  # the instance, dotted ("" for the top)
    name: str  # its block's name in the parent (an identifier)
    subsystem: str
    blocks: tuple[Block, ...]
    levels: tuple[Level, ...]
    lines: tuple[Line, ...]
    inputs: int
    outputs: int
    position: tuple[int, int, int, int] = (0, 0, 90, 40)  # of its block in the parent


@dataclass
class _Open:
    path: str
    name: str
    subsystem: str
    parent: str | None
    blocks: list[Block]
    lines: list[Line]
    inports: dict[tuple[str, int], int]
    outports: dict[tuple[str, int], int]


def nest(diagram: Diagram, shared_outputs: bool = True) -> Level:
    """The diagram as levels, one per group (`Diagram.groups`): each line that crosses a boundary leaves
    through a `port_out` of every level it leaves and enters through a `port_in` of every level it enters
    (one port per signal and level, however many blocks inside use it).  With `shared_outputs=False` a
    signal leaves through a port of its own for each line (Xcos: a superblock's output port holds one link;
    fan-out is a SPLIT block a regular block's port gets on import, but a superblock's does not)."""
    names = {b.name for b in diagram.blocks}
    levels = {"": _Open("", diagram.name, "", None, [], [], {}, {})}
    for path, subsystem in diagram.groups:
        parent = max((p for p in levels if p and path.startswith(p + ".")), key=len, default="")
        name = identifier(path)
        levels[path] = _Open(path, name + "_sub" if name in names else name, subsystem, parent, [], [], {}, {})
    group = {b.name: b.group for b in diagram.blocks}
    for block in diagram.blocks:
        levels[block.group].blocks.append(block)
    ports_in: dict[str, list[Block]] = {path: [] for path in levels}

    def chain(path: str) -> list[str]:
        found = [path]
        parent = levels[path].parent
        while parent is not None:
            found.append(parent)
            parent = levels[parent].parent
        return found[::-1]

    for index, line in enumerate(diagram.lines):
        key = (line.source, line.source_port)
        out_key = key if shared_outputs else (line.source, index)
        up, down = chain(group[line.source]), chain(group[line.target])
        common = 0
        while common < min(len(up), len(down)) and up[common] == down[common]:
            common += 1
        signal = key
        for path in reversed(up[common:]):  # out of the source's levels, the innermost first
            level = levels[path]
            if out_key not in level.outports:
                level.outports[out_key] = len(level.outports) + 1
                port = Block(f"{level.name}_out{level.outports[out_key]}", "port_out", 1, 0,
                             level.outports[out_key])
                level.blocks.append(port)
                level.lines.append(Line(*signal, port.name, 1))
            signal = (level.name, level.outports[out_key])
        for path in down[common:]:  # into the target's levels, the outermost first
            level = levels[path]
            if key not in level.inports:
                level.inports[key] = len(level.inports) + 1
                ports_in[path].append(Block(f"{level.name}_in{level.inports[key]}", "port_in", 0, 0,
                                            level.inports[key]))
                assert level.parent is not None, "the top level takes no input port"
                levels[level.parent].lines.append(Line(*signal, level.name, level.inports[key]))
            signal = (f"{level.name}_in{level.inports[key]}", 1)
        levels[down[-1]].lines.append(Line(*signal, line.target, line.target_port))

    def close(path: str) -> Level:
        level = levels[path]
        children = tuple(close(p) for p in levels if levels[p].parent == path)
        inner = [b.position for b in level.blocks] + [c.position for c in children]
        left = min((p[0] for p in inner), default=100)
        top = min((p[1] for p in inner), default=100)
        right = max((p[2] for p in inner), default=200)
        placed = [replace(b, position=(left - 80, top + 40 * k, left - 50, top + 40 * k + 14))
                  for k, b in enumerate(ports_in[path])]
        k_out = 0
        for block in level.blocks:
            if block.kind == "port_out":
                block = replace(block, position=(right + 50, top + 40 * k_out, right + 80, top + 40 * k_out + 14))
                k_out += 1
            placed.append(block)
        height = 20 + 20 * max(len(level.inports), len(level.outports), 1)
        return Level(path, level.name, level.subsystem, tuple(placed), children, tuple(level.lines),
                     len(level.inports), len(level.outports), (left, top, left + 90, top + height))

    return close("")


def _delta(k: int) -> sp.Symbol:
    """The input of a law's element k, as a symbol of its Fcn (not a name a model can spell)."""
    return sp.Symbol(f"Δ{k}", real=True)


def build_diagram(model: Model, conditionals: str = "inline") -> Diagram:
    """The model's block diagram, its `if`s as `conditionals` says (see `CONDITIONALS`)."""
    return _Builder(model, conditionals).build()


# How a diagram holds an `if`, for its target's semantics.  A Fcn that holds `(c)*(a) + (!(c))*(b)` evaluates
# both branches, and the one not taken may be out of its domain (`sqrt` of a negative, an `exp` that
# overflows): 0*NaN is NaN.
CONDITIONALS = {
    "inline": "the Fcn's own conditional, for a target whose expressions are lazy (Python's `a if c else b`)",
    "switch": "a Switch block, whose branches are Fcn blocks of their own, each kept finite where it is not "
              "taken (`_Builder.lift_conditionals`)",
}

# operations with a domain, and the argument each is given where its branch is not taken
_NEUTRAL = {sp.log: 1, sp.acosh: 1, sp.exp: 0, sp.sinh: 0, sp.cosh: 0, sp.asin: 0, sp.acos: 0, sp.atanh: 0}


class Guard(sp.Function):
    """`Guard(x, on, neutral)`: `x` where the signal `on` is 1, `neutral` where it is 0, printed
    `(on)*(x) + (1 - (on))*(neutral)`: exactly `x` (x*1 + 0) or exactly `neutral` (for a finite x).  Not a
    Piecewise, which sympy folds outwards (`sqrt(if(c, x, 1))` is `if(c, sqrt(x), 1)` to it)."""

    nargs = 3
    is_real = True


def _restricted_power(node) -> bool:
    return isinstance(node, sp.Pow) and not (node.exp.is_Integer and node.exp > 0)


def _has_domain(expression) -> bool:
    return any(_restricted_power(n) or type(n) in _NEUTRAL for n in sp.preorder_traversal(expression))


def guard(expression, on: sp.Symbol, signals: set):
    """`expression` with each operation that has a domain given `Guard(argument, on, neutral)`: its own
    argument where `on` is 1, a point of its domain where it is 0 (1 for a power's base that is not raised
    to a positive whole number, a divisor or a logarithm's argument; 0 for an exponential's or an inverse
    sine's).  So, off its path, every operation of a branch is finite (its inputs are finite signals).  An
    argument of parameters only is left as it is: it does not change along a run."""

    def walk(node):
        if not node.args or isinstance(node, Guard):
            return node
        args = [walk(a) for a in node.args]
        if not args[0].free_symbols & signals:
            return node.func(*args)
        if _restricted_power(node):
            return sp.Pow(Guard(args[0], on, sp.Integer(1)), args[1])
        if type(node) in _NEUTRAL:
            return node.func(Guard(args[0], on, sp.Integer(_NEUTRAL[type(node)])))
        return node.func(*args)

    return walk(expression)


def guard_text(printer, expr: Guard) -> str:
    """A printer's text of a Guard, in the operators every diagram tool's expressions share."""
    value, on, neutral = (printer._print(a) for a in expr.args)
    return f"(({on})*({value}) + (1 - ({on}))*({neutral}))"
