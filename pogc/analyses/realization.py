"""A state space `L z' = A z + B u` written back as a `.pog` scheme that derives exactly it (docs/operations.md).

The congruent transformation, the reduction and the inversion (`pogc.analyses.congruence`) give matrices;
every target and command takes a model, so those matrices are made a POG again, built so that the
derivation's chain rule (docs/language.md, "Blocks") gives them back entry for entry:

* each state a dynamic block with `L = L_ii` and `R` the rest of `-A_ii`, between a section on its left
  (`(NAME_in)`) and one on its right (`(NAME_out)`), when `L` is diagonal;
* each pair `i < j` joined through `(i_out) ... (j_in)`: a connection of gain `k = (A_ji - A_ij)/2` (the
  redistribution: `A_ji += k`, `A_ij -= k`) and a static block of conductance `g = (A_ij + A_ji)/2` beside it
  (`A_ij += g`, `A_ji += g`, `-g` on both diagonals, which the blocks' `R` gives back);
* each input on a section of its own, `(u)`, with one connection of gain `B_iu` to each state it reaches;
* with a full `L` (coupled stores, a general `T`), one vector block `x[n]` holding `L`, and `R = -A` whose
  skew part redistributes among its entries.

Kinds are not declared on the realised blocks, so the kind check has nothing to compare (a state of the
result may mix domains), and the static blocks read `y = G Δ`.  Every name is an identifier checked by
`Names`, every doc string goes through `pog_string`, every number is written exactly.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from decimal import Decimal, localcontext

import sympy as sp

from pogc.ground.diagnostics import Diagnostic, PogError
from pogc.ground.reserved import fresh_name
from pogc.importing.circuit import comment_text, pog_string
from pogc.importing.expressions import number_text
from pogc.source.formatter import format_source


@dataclass(frozen=True)
class StateEntry:
    name: str  # an identifier
    unit: str
    doc: str
    initial: sp.Expr


@dataclass(frozen=True)
class InputEntry:
    name: str
    symbols: tuple[sp.Symbol, ...]
    defaults: tuple[sp.Expr, ...]
    unit: str
    doc: str


@dataclass(frozen=True)
class OutputEntry:
    name: str
    values: tuple[sp.Expr, ...]  # one entry: a scalar output
    unit: str
    doc: str


@dataclass(frozen=True)
class KinematicEntry:
    symbol: sp.Symbol
    rate: sp.Expr
    initial: sp.Expr
    unit: str
    doc: str


@dataclass(frozen=True)
class ParamEntry:
    symbol: sp.Symbol
    default: sp.Expr
    sign: str
    unit: str
    doc: str


@dataclass(frozen=True)
class Realizable:
    """A linear state space with everything a `.pog` file declares around it, ready to be written."""

    name: str
    doc: str
    notes: tuple[str, ...]  # the header's comment lines: what made it
    params: tuple[ParamEntry, ...]
    inputs: tuple[InputEntry, ...]
    states: tuple[StateEntry, ...]
    symbols: tuple[sp.Symbol, ...]  # the states' symbols in L, A, B and the expressions
    L: sp.ImmutableMatrix
    A: sp.ImmutableMatrix
    B: sp.ImmutableMatrix  # columns: the inputs' symbols in order
    kinematic: tuple[KinematicEntry, ...]
    outputs: tuple[OutputEntry, ...]
    # A parameter or an input in a unit other than SI's is written by name and read as `L/1000` (its value in
    # mH, the equations in H): each such symbol -> (symbol - offset) / factor, so that the text reads back.
    unconverted: tuple[tuple[sp.Symbol, sp.Expr], ...] = ()
    vector_name: str = "x"  # the one block of a realisation whose L is not diagonal


class Unwritable(Exception):
    """An expression the language cannot write (a function it has no name for)."""


_FUNCTIONS = {sp.sin: "sin", sp.cos: "cos", sp.tan: "tan", sp.asin: "asin", sp.acos: "acos", sp.atan: "atan",
              sp.sinh: "sinh", sp.cosh: "cosh", sp.tanh: "tanh", sp.exp: "exp", sp.log: "log", sp.Abs: "abs",
              sp.sign: "sign", sp.atan2: "atan2"}
_SUM, _PRODUCT, _POWER, _ATOM = 1, 2, 3, 4


def _rational_text(value: sp.Rational) -> tuple[str, int]:
    """Exactly: a decimal where it has one (`0.025`), else `p/q`."""
    p, q = int(value.p), int(value.q)
    rest = q
    for factor in (2, 5):
        while rest % factor == 0:
            rest //= factor
    if rest == 1:
        with localcontext() as context:
            context.prec = len(str(abs(p))) + len(str(q)) + 5
            text = number_text(Decimal(p) / Decimal(q))
        return text, (_SUM if text.startswith("-") else _ATOM)
    return f"{p}/{q}", _SUM if p < 0 else _PRODUCT


class ExpressionWriter:
    """sympy -> `.pog` expression text, each symbol by the name it is given."""

    def __init__(self, names: Mapping[sp.Symbol, str]) -> None:
        self.names = names

    def text(self, expr) -> str:
        return self._write(sp.sympify(expr))[0]

    def _wrapped(self, expr, weaker_than: int) -> str:
        text, strength = self._write(expr)
        return f"({text})" if strength < weaker_than else text

    def _write(self, expr) -> tuple[str, int]:
        if expr.is_Integer:
            return str(int(expr)), _SUM if expr < 0 else _ATOM
        if expr.is_Rational:
            return _rational_text(expr)
        if expr.is_Float:
            return self._write(sp.Rational(repr(float(expr))))
        if expr is sp.pi:
            return "pi", _ATOM
        if expr is sp.E:
            return "exp(1)", _ATOM
        if expr.is_Symbol:
            if expr not in self.names:
                raise Unwritable(f"the symbol `{expr}`")
            return self.names[expr], _ATOM
        if expr.is_Add:
            return self._sum(expr), _SUM
        if expr.is_Mul:
            return self._product(expr)
        if expr.is_Pow:
            return self._power(expr)
        if isinstance(expr, (sp.Min, sp.Max)):
            word = "min" if isinstance(expr, sp.Min) else "max"
            args = sorted(expr.args, key=sp.default_sort_key)
            text = self.text(args[0])
            for arg in args[1:]:
                text = f"{word}({text}, {self.text(arg)})"
            return text, _ATOM
        function = _FUNCTIONS.get(expr.func)
        if function is None:
            raise Unwritable(f"`{expr.func}`")
        return f"{function}({', '.join(self.text(a) for a in expr.args)})", _ATOM

    def _sum(self, expr) -> str:
        pieces = []
        for k, term in enumerate(sp.Add.make_args(expr)):  # sympy's own order: the same text each run
            negative = term.could_extract_minus_sign()
            body = self._wrapped(-term if negative else term, _PRODUCT)
            pieces.append((("-" if k == 0 else "- ") if negative else ("" if k == 0 else "+ ")) + body)
        return " ".join(pieces)

    def _product(self, expr) -> tuple[str, int]:
        if expr.could_extract_minus_sign():
            return "-" + self._wrapped(-expr, _PRODUCT), _SUM
        top, bottom = [], []
        for factor in sp.Mul.make_args(expr):
            if factor.is_Pow and factor.exp.is_Rational and factor.exp < 0:
                bottom.append(factor.base ** -factor.exp)
            elif factor.is_Rational and factor.p == 1 and factor.q != 1:
                bottom.append(sp.Integer(factor.q))
            else:
                top.append(factor)
        text = " * ".join(self._wrapped(f, _PRODUCT) for f in top) if top else "1"
        for factor in bottom:
            text += " / " + self._wrapped(factor, _POWER)
        return text, _PRODUCT

    def _power(self, expr) -> tuple[str, int]:
        base, exponent = expr.args
        if exponent == sp.Rational(1, 2):
            return f"sqrt({self.text(base)})", _ATOM
        if exponent.is_Rational and exponent < 0:
            return "1 / " + self._wrapped(base ** -exponent, _POWER), _PRODUCT
        return f"{self._wrapped(base, _ATOM)}^{self._wrapped(exponent, _ATOM)}", _POWER

    def matrix(self, matrix: sp.MatrixBase) -> str:
        rows = [", ".join(self.text(matrix[i, j]) for j in range(matrix.cols)) for i in range(matrix.rows)]
        return "[" + "; ".join(rows) + "]"


def _tidy(value: sp.Expr) -> sp.Expr:
    return sp.Integer(0) if sp.cancel(value) == 0 else value


def _unit(unit: str) -> str:
    return f" [{unit}]" if unit else ""


def _doc(doc: str) -> str:
    return f" {pog_string(doc)}" if doc else ""


def _fail(message: str, hint: str) -> PogError:
    return PogError([Diagnostic("P821", message, None, hints=(hint,))])


class _Writer:
    def __init__(self, form: Realizable) -> None:
        self.form = form
        self.taken = {p.symbol.name for p in form.params} | {i.name for i in form.inputs} | \
            {s.name for s in form.states} | {k.symbol.name for k in form.kinematic} | {o.name for o in form.outputs}
        self.vector = not sp.Matrix(form.L).is_diagonal()
        names: dict[sp.Symbol, str] = {p.symbol: p.symbol.name for p in form.params}
        for entry in form.inputs:
            if len(entry.symbols) == 1:
                names[entry.symbols[0]] = entry.name
            else:
                for k, symbol in enumerate(entry.symbols):
                    names[symbol] = self._select(entry.name, k, len(entry.symbols))
        for kinematic in form.kinematic:
            names[kinematic.symbol] = kinematic.symbol.name
        self.block = self.fresh(form.vector_name)
        for k, (symbol, state) in enumerate(zip(form.symbols, form.states)):
            names[symbol] = self._select(self.block, k, len(form.states)) if self.vector else state.name
        names[sp.Symbol("t")] = "t"
        self.write = ExpressionWriter(names)
        self.unconverted = dict(form.unconverted)
        self.chains: list[str] = []

    @staticmethod
    def _select(vector: str, k: int, n: int) -> str:
        """Entry k of a vector, as the language writes it: a row of zeros and a one times the vector."""
        return "([" + ", ".join("1" if j == k else "0" for j in range(n)) + f"] * {vector})"

    def fresh(self, stem: str) -> str:
        return fresh_name(stem, self.taken)

    def expression(self, value) -> str:
        return self._written(self.write.text, sp.sympify(value))

    def matrix(self, value: sp.MatrixBase) -> str:
        return self._written(self.write.matrix, sp.Matrix(value))

    def _written(self, write, value) -> str:
        try:
            return write(value.xreplace(self.unconverted))
        except Unwritable as unwritable:
            raise _fail(f"the result cannot be written as a .pog model: it holds {unwritable}",
                        "the language writes + - * / ^, its built-in functions and `pi`") from None

    def text(self) -> str:
        form = self.form
        lines = [f"# {comment_text(note)}" for note in form.notes]
        lines += ["", f"model {form.name} {pog_string(form.doc or form.name)}", ""]
        for p in form.params:
            sign = f": {p.sign}" if p.sign else ""
            lines.append(f"param {p.symbol.name}{sign} = {self.expression(p.default)}{_unit(p.unit)}{_doc(p.doc)}")
        lines.append("")
        for entry in form.inputs:
            size = f"[{len(entry.symbols)}]" if len(entry.symbols) > 1 else ""
            default = (self.expression(entry.defaults[0]) if len(entry.defaults) == 1 else
                       self.matrix(sp.Matrix(entry.defaults)))
            lines.append(f"input {entry.name}{size} = {default}{_unit(entry.unit)}{_doc(entry.doc)}")
        lines.append("")
        lines += self.vector_blocks() if self.vector else self.scalar_blocks()
        for kinematic in form.kinematic:
            lines.append(f"block {kinematic.symbol.name}: kinematic(rate = {self.expression(kinematic.rate)}, "
                         f"init = {self.expression(kinematic.initial)}){_unit(kinematic.unit)}{_doc(kinematic.doc)}")
        lines.append("")
        lines += self.chains
        if form.outputs:
            lines.append("")
        for output in form.outputs:
            value = (self.expression(output.values[0]) if len(output.values) == 1 else
                     self.matrix(sp.Matrix(output.values)))
            lines.append(f"output {output.name} = {value}{_unit(output.unit)}{_doc(output.doc)}")
        return format_source("\n".join(lines) + "\n", f"{form.name}.pog")

    def input_branches(self, target_section) -> tuple[list[str], set[int]]:
        """Each input on its section, a connection of gain B_iu to each state it reaches; and which those are."""
        form, lines, fed = self.form, [], set()
        column = 0
        for entry in form.inputs:
            width = len(entry.symbols)
            gains = sp.Matrix(form.B[:, column:column + width])
            column += width
            section = self.fresh(f"{entry.name}_in")
            reached = [i for i in range(gains.rows) if any(g != 0 for g in gains[i, :])]
            if self.vector and reached:
                reached = [0]
            fed.update(reached)
            for i in reached:
                gain = gains if self.vector else gains[i, :]
                block = self.fresh(f"{entry.name}_to_{'x' if self.vector else form.states[i].name}")
                lines.append(f"block {block}: connection({self.gain(gain)}){_doc(f'how {entry.name} enters')}")
                source = f"{entry.name} -> " if i == reached[0] else ""  # the source once: its branches share it
                self.chains.append(f"chain {{ {source}({section}) {block} ({target_section(i)}) }}")
        return lines, fed

    def gain(self, value: sp.MatrixBase) -> str:
        return self.expression(value[0, 0]) if value.shape == (1, 1) else self.matrix(value)

    def vector_blocks(self) -> list[str]:
        form = self.form
        n = len(form.states)
        left, right = self.fresh(f"{self.block}_in"), self.fresh(f"{self.block}_out")
        initial = sp.Matrix([s.initial for s in form.states])
        resistance = -sp.Matrix(form.A)
        listing = ", ".join(f"{s.name}" for s in form.states)
        arguments = f"L = {self.matrix(sp.Matrix(form.L))}"
        if any(v != 0 for v in resistance):
            arguments += f", R = {self.matrix(resistance)}"
        if any(v != 0 for v in initial):
            arguments += f", init = {self.matrix(initial)}"
        lines = [f"block {self.block}[{n}]: dynamic({arguments}){_doc(f'the states {listing}')}"]
        lines += self.input_branches(lambda i: left)[0]
        self.chains.insert(0, f"chain {{ ({left}) {self.block} ({right}) <- 0 }}")
        return lines

    def scalar_blocks(self) -> list[str]:
        form = self.form
        n = len(form.states)
        A = sp.Matrix(form.A)
        sections = [(self.fresh(f"{s.name}_in"), self.fresh(f"{s.name}_out")) for s in form.states]
        couplings = []  # (i, j, skew gain, conductance)
        for i in range(n):
            for j in range(i + 1, n):
                skew, conductance = _tidy((A[j, i] - A[i, j]) / 2), _tidy((A[i, j] + A[j, i]) / 2)
                if skew != 0 or conductance != 0:
                    couplings.append((i, j, skew, conductance))
        lines = []
        fed_left, fed_right = set(), set()
        for i, state in enumerate(form.states):
            resistance = -A[i, i] - sum((g for a, b, _, g in couplings if i in (a, b)), sp.Integer(0))
            resistance = _tidy(resistance)
            arguments = self.expression(form.L[i, i])
            if resistance != 0:
                arguments += f", R = {self.expression(resistance)}"
            if state.initial != 0:
                arguments += f", init = {self.expression(state.initial)}"
            lines.append(f"block {state.name}: dynamic({arguments}){_unit(state.unit)}{_doc(state.doc)}")
        for i, j, skew, conductance in couplings:
            a, b = form.states[i].name, form.states[j].name
            if skew != 0:
                block = self.fresh(f"{a}_{b}")
                lines.append(f"block {block}: connection({self.expression(skew)})"
                             f"{_doc(f'energy redistributed between {a} and {b}')}")
                self.chains.append(f"chain {{ ({sections[i][1]}) {block} ({sections[j][0]}) }}")
            if conductance != 0:
                block = self.fresh(f"{a}_{b}_dissipation")
                lines.append(f"block {block}: static(G = {self.expression(conductance)})"
                             f"{_doc(f'dissipation coupling {a} and {b}')}")
                self.chains.append(f"chain {{ ({sections[i][1]}) {block} ({sections[j][0]}) }}")
            fed_right.add(i)
            fed_left.add(j)
        branches, reached = self.input_branches(lambda i: sections[i][0])
        lines += branches
        own = []
        for i, state in enumerate(form.states):
            start = "" if (i in fed_left or i in reached) else "0 -> "
            end = "" if i in fed_right else " <- 0"
            own.append(f"chain {{ {start}({sections[i][0]}) {state.name} ({sections[i][1]}){end} }}")
        self.chains[:0] = own
        return lines


def pog_text(form: Realizable) -> str:
    """The state space as a `.pog` model, laid out by `pogc fmt`."""
    return _Writer(form).text()

