"""The block kinds of the language, as one table of facts.

Every stage reads a block's behaviour from here instead of comparing kind
names: which arguments it takes and in what shape, whether it stores a state,
whether it sits in a chain, whether it swaps the across and through variables,
its conductance and its source terms.  Code that must do something different
per kind (the derivation's signal, the report's dissipation term, a drawing)
keeps a `DispatchTable`; a kind missing from one is a clear error naming the table
and the kind, never a silent omission, and `tests/test_kinds.py` checks every
kind against every table, target and the report.

Adding a kind: one `Kind` entry below (with an `example` model that uses it),
then an entry in each `DispatchTable` the tests name.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

import sympy as sp

from pogc.ground.diagnostics import Diagnostic, PogError

# The roles a kind can play in the scheme.
ELABORATION = "elaboration"  # a summation and a transfer function between two sections
CONNECTION = "connection"  # a gain between two sections, storing and dissipating nothing
AUXILIARY = "auxiliary"  # not placed in a chain (kinematic states)

# Not a block kind: the element a chain's end source becomes in the POG graph.
SOURCE = "source"

# How an argument is brought to its canonical shape by `check`.
SQUARE = "square"  # DIM x DIM: a scalar means c*I, a vector a diagonal, a matrix must be symmetric
# DIM x DIM likewise, but any square matrix: a store's internal `R` whose skew part redistributes energy among
# its entries (a rotating frame's cross-coupling, a gyroscopic term); only its symmetric part dissipates
SQUARE_ANY = "square, any"
PER_ELEMENT = "per-element"  # DIM x 1: a scalar is repeated
GAIN = "gain"  # as written: the section dimensions follow from it
SIGNAL_KIND = "signal-kind"  # the word `across` or `through`
LAW = "law"  # an expression of a name the block binds (`delta`, `q`): a scalar, or a vector for DIM x 1

# The symbol a static block's `law` is written in: the block's own input, `x1 - x2`.  Not a name
# a model can spell (names are ASCII), so it never meets a parameter of the same name.
DELTA = sp.Symbol("Δ", real=True)


@dataclass(frozen=True)
class Argument:
    """One argument a block kind takes: its shape, and what it binds."""

    name: str
    shape: str
    doc: str
    binds: str = ""  # LAW: the local name it binds (`delta` to DELTA, `q` to the block's state)


@dataclass(frozen=True)
class Kind:
    """The facts of one block kind."""

    name: str
    doc: str  # one line, shown in hints
    role: str  # ELABORATION, CONNECTION or AUXILIARY
    arguments: tuple[Argument, ...]
    positional: tuple[str, ...]  # the order of positional arguments
    required: tuple[str, ...]
    exactly_one_of: tuple[str, ...] = ()  # e.g. a static block's R or G
    stores_state: bool = False  # it names a state symbol per element (usable in expressions)
    stores_energy: bool = False  # its state enters x with an energy coefficient L
    swaps: bool = False  # across and through are exchanged between its two sections
    example: str = ""  # a small model that uses the kind, for the kind x target tests

    @property
    def in_chain(self) -> bool:
        return self.role != AUXILIARY

    @property
    def is_elaboration(self) -> bool:
        return self.role == ELABORATION

    @property
    def is_connection(self) -> bool:
        return self.role == CONNECTION

    @property
    def allowed(self) -> tuple[str, ...]:
        return tuple(a.name for a in self.arguments)

    def argument(self, name: str) -> Argument:
        return next(a for a in self.arguments if a.name == name)


_EXAMPLE_HEAD = '''model {name} "example of the `{kind}` kind"
param a: positive = 2
input V: across = 1
'''

KINDS: dict[str, Kind] = {}


def register(kind: Kind) -> Kind:
    """Add a kind to the language (tests use this to add a throw-away one)."""
    if kind.name in KINDS:
        raise ValueError(f"block kind `{kind.name}` is already registered")
    KINDS[kind.name] = kind
    return kind


def unregister(name: str) -> None:
    KINDS.pop(name)


register(Kind(
    "dynamic", "dynamic elaboration block: L x' = x1 - x2 - R x, or q' = x1 - x2 - R x with x = dE/dq",
    ELABORATION,
    (Argument("L", SQUARE, "energy coefficient"),
     Argument("energy", LAW, "stored energy E(q) of the energy variable q", binds="q"),
     Argument("R", SQUARE_ANY, "internal resistance"),
     Argument("init", PER_ELEMENT, "initial state"), Argument("state", SIGNAL_KIND, "kind of the stored variable"),
     Argument("source", PER_ELEMENT, "source inside the summation"),
     Argument("nominal", PER_ELEMENT, "typical size of the state, for solvers' absolute tolerances")),
    positional=("L", "R"), required=(), exactly_one_of=("L", "energy"), stores_state=True, stores_energy=True,
    swaps=True,
    example=_EXAMPLE_HEAD.format(name="dynamic_example", kind="dynamic")
    + "block i: dynamic(a, 1, state = through, source = V)\nblock v: dynamic(1, state = across)\n"
      "chain { V -> (1) i (2) v (3) <- 0 }\n"))

register(Kind(
    "static", "static elaboration block: y = (x1 - x2) / R, or y = f(delta) with delta = x1 - x2", ELABORATION,
    (Argument("R", SQUARE, "resistance"), Argument("G", SQUARE, "conductance"),
     Argument("law", LAW, "characteristic y = f(delta) of the block's input delta", binds="delta")),
    positional=("R",), required=(), exactly_one_of=("R", "G", "law"), swaps=True,
    example=_EXAMPLE_HEAD.format(name="static_example", kind="static")
    + "block r: static(a)\nblock g: static(G = a)\nblock v: dynamic(1, state = across)\n"
      "chain { V -> (1) r (2) v (3) <- 0 }\nchain { (2) g (4) <- 0 }\n"))

register(Kind(
    "connection", "connection block: x2 = K x1, y1 = K' y2", CONNECTION,
    (Argument("K", GAIN, "gain"),), positional=("K",), required=("K",),
    example=_EXAMPLE_HEAD.format(name="connection_example", kind="connection")
    + "block i: dynamic(a, 1, state = through)\nblock k: connection(a)\nblock v: dynamic(1, state = across)\n"
      "chain { V -> (1) i (2) k (3) v (4) <- 0 }\n"))

register(Kind(
    "gyrator", "connection block that swaps across and through variables", CONNECTION,
    (Argument("K", GAIN, "gain"),), positional=("K",), required=("K",), swaps=True,
    example=_EXAMPLE_HEAD.format(name="gyrator_example", kind="gyrator")
    + "block i: dynamic(a, 1, state = through)\nblock k: gyrator(a)\nblock w: dynamic(1, state = through)\n"
      "chain { V -> (1) i (2) k (3) w (4) <- 0 }\n"))

register(Kind(
    "kinematic", "kinematic state that stores no energy: x' = rate", AUXILIARY,
    (Argument("rate", PER_ELEMENT, "rate of the state"), Argument("init", PER_ELEMENT, "initial state"),
     Argument("nominal", PER_ELEMENT, "typical size of the state, for solvers' absolute tolerances")),
    positional=("rate",), required=("rate",), stores_state=True,
    example=_EXAMPLE_HEAD.format(name="kinematic_example", kind="kinematic")
    + "block i: dynamic(a, 1, state = through)\nblock theta: kinematic(i)\nblock k: connection(cos(theta))\n"
      "block v: dynamic(1, state = across)\nchain { V -> (1) i (2) k (3) v (4) <- 0 }\n"))


# ---- facts computed from a block's arguments ---------------------------------------


class ZeroResistance(Exception):
    """A static block whose gain would be the inverse of zero (or of a singular matrix).

    `argument` says which: `R = 0` where the block takes an across variable is
    a direct connection; `G = 0` where it takes a through one, an open circuit.
    """

    def __init__(self, argument: str = "R"):
        super().__init__(argument)
        self.argument = argument


def as_square(value, dim: int) -> sp.ImmutableMatrix:
    """A coefficient (scalar c meaning c*I, or a matrix) as a DIM x DIM matrix."""
    if isinstance(value, sp.MatrixBase):
        return sp.ImmutableMatrix(value)
    return sp.ImmutableMatrix(sp.eye(dim) * value)


def conductance(arguments: Mapping[str, object], dim: int, takes: str | None = None) -> sp.ImmutableMatrix:
    """The gain of a static block, from what it receives to what it sends: `y = gain (x1 - x2)`.

    `R` and `G` are the physical resistance and conductance, whichever way the
    block is turned.  A block that receives an across variable (a pressure
    difference) sends a through one (a flow): the gain is `G`, or `R⁻¹`.  One
    that receives a through variable (a current difference, at a shunt) sends an
    across one: the gain is `R`, or `G⁻¹`.  `takes` is the kind the block receives,
    known from the declared kinds; unknown, the block is read the first way.
    """
    through = takes == "through"
    if ("G" in arguments) != through:  # G across-in, or R through-in: the value is the gain itself
        return as_square(arguments["G" if "G" in arguments else "R"], dim)
    value = arguments["R" if "R" in arguments else "G"]
    if isinstance(value, sp.MatrixBase):
        if value.det() == 0:
            raise ZeroResistance("R" if "R" in arguments else "G")
        return sp.ImmutableMatrix(value.inv())
    if value == 0:
        raise ZeroResistance("R" if "R" in arguments else "G")
    return as_square(1 / value, dim)  # type: ignore[operator]


def source_coefficients(source, dim: int, inputs) -> dict[str, sp.ImmutableMatrix]:
    """The coefficient matrix of each input in a `source = ...` term, by input name.

    `inputs` are (name, symbols) pairs.  Only a source linear in the inputs
    has coefficients (see `source_is_linear`); any other is a nonlinear term.
    """
    if source is None or not source_is_linear(source, [s for _, symbols in inputs for s in symbols]):
        return {}
    entries = list(source) if isinstance(source, sp.MatrixBase) else [source]
    found = {}
    for name, symbols in inputs:
        coefficient = sp.ImmutableMatrix(dim, len(symbols), lambda i, j: sp.diff(entries[i], symbols[j]))
        if any(c != 0 for c in coefficient):
            found[name] = coefficient
    return found


def source_is_linear(source, inputs) -> bool:
    """A `source = ...` that is a sum of inputs times coefficients free of inputs: it becomes columns of B.

    Any other source (a constant, a function of the states or of time, a
    product of inputs) is a nonlinear term of the summation.
    """
    wanted = set(inputs)
    entries = list(source) if isinstance(source, sp.MatrixBase) else [source]
    if all(entry == 0 for entry in entries):
        return True
    for entry in entries:
        if entry == 0:
            continue
        if not sp.sympify(entry).free_symbols & wanted:
            return False  # no input in it: a constant, or a function of the states or of time (no diff needed)
        coefficients = []
        for u in inputs:  # the first coefficient that holds an input settles it (a big source is slow to diff)
            coefficient = sp.diff(entry, u)
            if coefficient.free_symbols & wanted:
                return False
            coefficients.append(coefficient)
        if not any(c != 0 for c in coefficients):
            return False
        if sp.expand(entry - sum((c * u for c, u in zip(coefficients, inputs)), sp.Integer(0))) != 0:
            return False
    return True


def nonlinear_source(arguments: Mapping[str, object], inputs) -> tuple[sp.Expr, ...]:
    """A block's `source = ...` entry by entry when it is a nonlinear term of N (empty when it is linear)."""
    source = arguments.get("source")
    if source is None or source_is_linear(source, inputs):
        return ()
    return tuple(source) if isinstance(source, sp.MatrixBase) else (source,)


def is_nonlinear(arguments: Mapping[str, object], inputs) -> bool:
    """A block that takes the nonlinear path of the derivation (`law`, `energy`, or a nonlinear source)."""
    return "law" in arguments or "energy" in arguments or bool(nonlinear_source(arguments, inputs))


# ---- per-kind rules of one stage or back end ---------------------------------------------

Rule = TypeVar("Rule")
TABLES: list[DispatchTable] = []


class UnsupportedKind(Exception):
    """A stage or back end met a block kind it has no rule for."""

    def __init__(self, owner: str, kind_name: str, what: str = "block kind"):
        super().__init__(f"{owner} has no rule for {what} `{kind_name}`")
        self.owner = owner
        self.kind_name = kind_name
        self.what = what

    def at_first_block(self, blocks: Sequence[Any]) -> PogError:
        """The user's error: one P508 at the first of the model's blocks (checked ones) of this kind."""
        block = next((b for b in blocks if b.kind == self.kind_name), None)
        where = f"block `{block.name}` is of kind `{self.kind_name}`, but " if block else ""
        return PogError([Diagnostic("P508", f"{where}{self}", block.span if block else None,
                                    "no rule for this kind" if block else "",
                                    hints=("this is a gap in pogc, not in the model: please report it; "
                                           "docs/design.md says which tables a kind needs",))])


@dataclass
class DispatchTable(Generic[Rule]):
    """What one stage or back end does for each name it meets (sqlglot's TRANSFORMS): each block kind, or each
    primitive of the block diagram (`over="diagram block"`); a missing one raises `UnsupportedKind`.  The tables
    over block kinds are listed in `TABLES`, which tests/test_kinds.py holds to every kind they apply to."""

    owner: str  # e.g. "the report's dissipation table"
    rules: dict[str, Rule] = field(default_factory=dict)
    applies_to: Callable[[Kind], bool] = lambda kind: True  # kinds this table must cover
    over: str = "block kind"

    def __post_init__(self) -> None:
        if self.over == "block kind":
            TABLES.append(self)

    def __getitem__(self, kind_name: str) -> Rule:
        try:
            return self.rules[kind_name]
        except KeyError:
            raise UnsupportedKind(self.owner, kind_name, self.over) from None

    def __contains__(self, kind_name: str) -> bool:
        return kind_name in self.rules

    def teach(self, kind_name: str, rule: Rule) -> None:
        self.rules[kind_name] = rule

    def forget(self, kind_name: str) -> None:
        self.rules.pop(kind_name, None)
