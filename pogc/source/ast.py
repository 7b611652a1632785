"""The abstract syntax of a `.pog` file: frozen dataclasses, each with its span.

Built by `pogc.source.syntax` from lark's parse tree; nothing here knows about sympy.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Any, TypeVar

from pogc.ground.diagnostics import Span

# ---- expressions -----------------------------------------------------------

Node = TypeVar("Node")


def replaced(node: Node, **changes: Any) -> Node:
    """`dataclasses.replace` for a syntax node, without its cost: it reads the class's fields and calls
    `__init__` each time, and composing a `cell * N` copies every node of a cell.  A node is a frozen dataclass
    with nothing but its fields in its `__dict__` (no `__post_init__`, no cached value), so a copy of that
    with the changes is the node `replace` would build; a name that is not a field is refused as it would be."""
    fields = type(node).__dataclass_fields__  # type: ignore[attr-defined]
    for name in changes:
        if name not in fields:
            raise TypeError(f"{type(node).__name__} has no field {name!r}")
    copy = object.__new__(type(node))
    copy.__dict__.update(node.__dict__)
    copy.__dict__.update(changes)
    return copy


@dataclass(frozen=True)
class Number:
    """A number literal: its exact value and its text as written."""

    value: Fraction
    text: str
    span: Span


@dataclass(frozen=True)
class Name:
    """A name as written: `R`, `fluid.orifice`, `t1.p`."""

    id: str
    span: Span


@dataclass(frozen=True)
class Unary:
    """`-x`, `+x`, `x'` (transpose) or `not x`."""

    op: str  # "-" or "+" or "'" (transpose) or "not"
    operand: Expr
    span: Span


@dataclass(frozen=True)
class Binary:
    """`left op right`: arithmetic, a comparison, `and` or `or`."""

    op: str  # + - * / ^, a comparison (< <= > >= == !=), `and` or `or`
    left: Expr
    right: Expr
    span: Span


@dataclass(frozen=True)
class Call:
    """`f(a, b)`: a built-in or user function called with its arguments."""

    function: Name
    args: tuple[Expr, ...]
    span: Span


@dataclass(frozen=True)
class MatrixLiteral:
    """`[a, b; c, d]`: the rows of a matrix."""

    rows: tuple[tuple[Expr, ...], ...]
    span: Span


@dataclass(frozen=True)
class Comprehension:
    """`[body for index in range(count)]`: a vector built element by element."""

    body: Expr
    index: Name
    count: Expr
    span: Span


@dataclass(frozen=True)
class Quantity:
    """A value written in a unit, `2.5 [l]`: a named argument's (`volume(V = 2.5 [l])`) or a subsystem
    parameter's default.  Its value is converted into SI units where it is evaluated."""

    value: Expr
    unit: str
    unit_span: Span
    span: Span


Expr = Number | Name | Unary | Binary | Call | MatrixLiteral | Comprehension | Quantity

# A left operand with the same precedence continues the chain `a + b - c + ...`
# rather than nesting: the evaluator folds such a chain in a loop, so a sum of
# a thousand terms is as shallow as a sum of two.
CHAINED = {"+": "+-", "-": "+-", "*": "*/", "/": "*/"}


def operands(node: Expr) -> tuple[Expr, ...]:
    """The direct sub-expressions of an expression node."""
    if isinstance(node, Unary):
        return (node.operand,)
    if isinstance(node, Binary):
        return (node.left, node.right)
    if isinstance(node, Call):
        return node.args
    if isinstance(node, MatrixLiteral):
        return tuple(e for row in node.rows for e in row)
    if isinstance(node, Comprehension):
        return (node.body, node.count)
    if isinstance(node, Quantity):
        return (node.value,)
    return ()


def continues_chain(parent: Expr, child: Expr) -> bool:
    return (isinstance(parent, Binary) and isinstance(child, Binary) and child is parent.left
            and parent.op in CHAINED and child.op in CHAINED[parent.op])


def measure(node: Expr) -> tuple[int, int]:
    """(number of nodes, nesting depth) of an expression, without recursion: the tree may be hostile."""
    size = 0
    deepest = 0
    stack: list[tuple[Expr, int]] = [(node, 1)]
    while stack:
        current, depth = stack.pop()
        size += 1
        deepest = max(deepest, depth)
        for child in operands(current):
            stack.append((child, depth if continues_chain(current, child) else depth + 1))
    return size, deepest


# ---- declarations ------------------------------------------------------------

@dataclass(frozen=True)
class ModelDecl:
    """`model NAME "DOC"`: the model's name."""

    name: Name
    doc: str
    span: Span


@dataclass(frozen=True)
class DimDecl:
    """`dim NAME = VALUE`: a size (of vectors and matrices, and of repetitions)."""

    name: Name
    value: Expr
    doc: str
    span: Span


@dataclass(frozen=True)
class ParamDecl:
    """`param NAME: ATTRIBUTE = VALUE [UNIT] "DOC"`: a parameter, overridable from outside."""

    name: Name
    attribute: Name | None  # positive | nonnegative | real
    value: Expr
    unit: str
    doc: str
    span: Span
    unit_span: Span | None = None  # where the unit is written (for its errors)


@dataclass(frozen=True)
class InputDecl:
    """`input NAME[DIMS]: ATTRIBUTE = VALUE [UNIT]`: an external source and its default."""

    name: Name
    dims: Expr | None
    attribute: Name | None  # across | through
    value: Expr | None
    unit: str
    doc: str
    span: Span
    unit_span: Span | None = None  # where the unit is written (for its errors)


@dataclass(frozen=True)
class OutputDecl:
    """`output NAME = VALUE [UNIT]`: a signal computed from the states and inputs."""

    name: Name
    value: Expr
    unit: str
    doc: str
    span: Span
    unit_span: Span | None = None  # where the unit is written (for its errors)


@dataclass(frozen=True)
class LetDecl:
    """`let NAME = VALUE [UNIT]`: a named expression, inlined where used."""

    name: Name
    value: Expr
    doc: str
    span: Span
    unit: str = ""
    unit_span: Span | None = None


@dataclass(frozen=True)
class AnalogyDecl:
    """`analogy [A] = [m^3/s]`: in this model the base unit on the left stands for the unit on the right."""

    base: str
    base_span: Span
    meaning: str
    meaning_span: Span
    doc: str
    span: Span


@dataclass(frozen=True)
class FnDecl:
    """`fn NAME(PARAMS) = BODY`: a user function, inlined where called."""

    name: Name
    params: tuple[Name, ...]
    body: Expr
    doc: str
    span: Span


@dataclass(frozen=True)
class Argument:
    """One argument of a block or an instance: `VALUE` or `KEYWORD = VALUE`."""

    keyword: Name | None  # None for a positional argument
    value: Expr
    span: Span


@dataclass(frozen=True)
class BlockDecl:
    """`block NAME[DIMS]: KIND(ARGS) [UNIT] "DOC"`: a block of the scheme."""

    name: Name
    dims: Expr | None
    kind: Name
    args: tuple[Argument, ...]
    unit: str
    doc: str
    span: Span
    unit_span: Span | None = None  # where the unit is written (for its errors)


@dataclass(frozen=True)
class SectionRef:
    """A power section as a chain names it: `(6)` or `(s_intake)`."""

    label: str  # "6" or "s_intake"
    span: Span


@dataclass(frozen=True)
class EndSource:
    """A chain's end: an input with its sign, or `0` (an open end held at zero)."""

    sign: int  # +1 or -1
    name: Name | None  # None: the zero source (an open end held at zero)
    span: Span


@dataclass(frozen=True)
class ChainDecl:
    """`chain NAME [POWER] { SOURCE -> (s) block (s) ... <- SOURCE }`: blocks in series, and their sections."""

    name: Name | None
    left: EndSource | None
    sections: tuple[SectionRef, ...]  # len(blocks) + 1 of them
    blocks: tuple[Name | Repeated, ...]  # `compose` leaves only names
    right: EndSource | None
    span: Span
    power: str = ""  # the unit of the power its sections carry, when not W (`chain gas [Pa*kg/s]`)
    power_span: Span | None = None


@dataclass(frozen=True)
class SectionDecl:
    """`section (LABEL) "DOC"`: a section's documentation."""

    section: SectionRef
    doc: str
    span: Span


@dataclass(frozen=True)
class ImportDecl:
    """`import "PATH" as ALIAS`: another file's subsystems, under a namespace."""

    path: str
    alias: Name
    span: Span


@dataclass(frozen=True)
class SubsystemDecl:
    """`subsystem NAME(PARAMS) "DOC" ... end`: a reusable part, with its parameters and body."""

    name: Name
    params: tuple[tuple[Name, Expr, Name | None], ...]  # each with its default and its sign (`positive`)
    doc: str
    span: Span
    body: tuple[Statement, ...] = ()  # the statements up to its `end` (grouped by `compose`)


@dataclass(frozen=True)
class PortDecl:
    """`port (LABEL): KIND`: a subsystem's section that an instance connects outside."""

    section: SectionRef
    kind: Name | None
    doc: str
    span: Span


@dataclass(frozen=True)
class EndDecl:
    """`end`: closes a subsystem."""

    span: Span


@dataclass(frozen=True)
class Repeated:
    """`NAME * COUNT` in a chain: COUNT copies of a two-port block in series."""

    name: Name
    count: Expr
    span: Span


# ---- networks ----------------------------------------------------------------

@dataclass(frozen=True)
class Terminals:
    """`(P, Q)`: the two nodes an element or a port sits between; its across is `v(P) - v(Q)` and its
    through flows from P to Q through it.  `0` is the reference node."""

    positive: Name
    negative: Name
    span: Span


@dataclass(frozen=True)
class NetworkNode:
    """`node NAME[DIM] "DOC"`: a node that holds DIM nodes, one for each of DIM parallel branches."""

    name: Name
    dims: Expr
    doc: str
    span: Span


@dataclass(frozen=True)
class NetworkElement:
    """`NAME[DIM]: KIND(ARGS) (P, Q) [(P2, Q2)] [UNIT] "DOC"`: an element between nodes (a two-port: two pairs)."""

    name: Name
    dims: Expr | None
    kind: Name
    args: tuple[Argument, ...]
    ports: tuple[Terminals, ...]
    unit: str
    doc: str
    span: Span
    unit_span: Span | None = None


@dataclass(frozen=True)
class NetworkSource:
    """`NAME (P, Q) "DOC"`: an input placed between two nodes: an across source sets `v(P) - v(Q)`, a through
    source drives its through from P to Q."""

    name: Name
    terminals: Terminals
    doc: str
    span: Span


@dataclass(frozen=True)
class NetworkPort:
    """`(LABEL) (P, Q) "DOC"`: in a subsystem, one of its ports placed between two nodes: what the outside
    sends into the port drives the network there, as a source would."""

    section: SectionRef
    terminals: Terminals
    doc: str
    span: Span


NetworkItem = NetworkNode | NetworkElement | NetworkSource | NetworkPort


@dataclass(frozen=True)
class NetworkDecl:
    """`network NAME [POWER] "DOC" { ITEMS }`: a physical network; `pogc.network` makes it blocks and chains."""

    name: Name
    items: tuple[NetworkItem, ...]
    doc: str
    span: Span
    power: str = ""
    power_span: Span | None = None


Statement = (ModelDecl | DimDecl | ParamDecl | InputDecl | OutputDecl | LetDecl | FnDecl | AnalogyDecl
             | BlockDecl | ChainDecl | SectionDecl | ImportDecl | SubsystemDecl | PortDecl | EndDecl
             | NetworkDecl)


@dataclass(frozen=True)
class Module:
    """A parsed file: its statements in order."""

    file: str
    statements: tuple[Statement, ...]


_KEYWORDS: dict[type, str] = {ModelDecl: "model", DimDecl: "dim", ParamDecl: "param", InputDecl: "input",
                              OutputDecl: "output", LetDecl: "let", FnDecl: "fn", AnalogyDecl: "analogy",
                              BlockDecl: "block", ChainDecl: "chain", SectionDecl: "section", ImportDecl: "import",
                              SubsystemDecl: "subsystem", PortDecl: "port", EndDecl: "end", NetworkDecl: "network"}


def keyword_of(statement: Statement) -> str:
    """The word a statement opens with: `param`, `block`, `subsystem`, ..."""
    return _KEYWORDS[type(statement)]


def expressions_of(statement: Statement) -> tuple[Expr, ...]:
    """The expressions a statement holds, for the checks that bound them."""
    if isinstance(statement, (DimDecl, ParamDecl, OutputDecl, LetDecl)):
        return (statement.value,)
    if isinstance(statement, InputDecl):
        return tuple(e for e in (statement.dims, statement.value) if e is not None)
    if isinstance(statement, FnDecl):
        return (statement.body,)
    if isinstance(statement, BlockDecl):
        return tuple(e for e in (statement.dims,) if e is not None) + tuple(a.value for a in statement.args)
    if isinstance(statement, SubsystemDecl):
        return tuple(value for _, value, _ in statement.params)
    if isinstance(statement, ChainDecl):
        return tuple(b.count for b in statement.blocks if isinstance(b, Repeated))
    if isinstance(statement, NetworkDecl):
        return tuple(e for item in statement.items for e in _network_expressions(item))
    return ()


def _network_expressions(item: NetworkItem) -> tuple[Expr, ...]:
    if isinstance(item, NetworkNode):
        return (item.dims,)
    if isinstance(item, NetworkElement):
        return tuple(e for e in (item.dims,) if e is not None) + tuple(a.value for a in item.args)
    return ()
