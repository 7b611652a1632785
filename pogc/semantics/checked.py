"""The records `check` produces: every name resolved, every value a sympy expression.

Nothing here refers to the syntax tree: the chains are kept as names and
sections with their spans, so later stages need no AST node.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from types import MappingProxyType

import sympy as sp

from pogc.ground.diagnostics import Span
from pogc.ground.kinds import KINDS, Kind
from pogc.semantics.expressions import UserFunction, Value, as_numbers, is_matrix


@dataclass(frozen=True)
class Dim:
    """A size, evaluated to a whole number."""

    name: str
    value: int
    doc: str
    span: Span


@dataclass(frozen=True)
class Param:
    """A parameter: its symbol, its default (in SI units), its sign and its declared unit."""

    name: str
    symbol: sp.Symbol
    default: sp.Expr
    sign: str
    unit: str
    doc: str
    span: Span


@dataclass(frozen=True)
class Input:
    """An external source: its symbols (one per element) and its default."""

    name: str
    dim: int
    kind: str | None
    symbols: tuple[sp.Symbol, ...]
    default: Value
    unit: str
    doc: str
    span: Span

    @property
    def value(self) -> Value:
        return self.symbols[0] if self.dim == 1 else sp.ImmutableMatrix(self.symbols)

    @property
    def default_entries(self) -> tuple[sp.Expr, ...]:
        """The default of each entry, as expressions (of the parameters)."""
        return tuple(self.default) if is_matrix(self.default) else (self.default,)


@dataclass(frozen=True)
class Arg:
    """One checked argument of a block: its value in SI units, where it was written."""

    value: Value
    span: Span


@dataclass(frozen=True)
class Block:
    """A block of the scheme, its arguments checked against its kind."""

    name: str
    kind: str  # a key of `pogc.ground.kinds.KINDS`
    dim: int
    dim_label: str
    symbols: tuple[sp.Symbol, ...]  # the states of blocks whose kind stores one
    args: tuple[tuple[str, Arg], ...]
    state_kind: str | None
    unit: str
    doc: str
    span: Span

    def arg(self, name: str) -> Arg | None:
        return self._args_by_name.get(name)

    def required(self, name: str) -> Arg:
        """An argument `check` made sure the block has (its kind requires it, or a test just saw it)."""
        found = self._args_by_name.get(name)
        assert found is not None, f"block `{self.name}` has no argument `{name}`"
        return found

    @cached_property
    def _args_by_name(self) -> dict[str, Arg]:
        return dict(self.args)

    def values(self) -> dict[str, Value]:
        """The arguments' values by name, for the facts in `pogc.ground.kinds`."""
        return {key: arg.value for key, arg in self.args}

    @property
    def facts(self) -> Kind:
        return KINDS[self.kind]

    @property
    def value(self) -> Value:
        return self.symbols[0] if self.dim == 1 else sp.ImmutableMatrix(self.symbols)


@dataclass(frozen=True)
class Output:
    """An output signal and the expression that computes it."""

    name: str
    value: Value
    unit: str
    doc: str
    span: Span


@dataclass(frozen=True)
class SectionRef:
    """A section as a chain names it."""

    label: str  # "6" or "intake"
    span: Span


@dataclass(frozen=True)
class ChainEnd:
    """A source at one end of a chain: an input, or `0` (a line held at zero)."""

    name: str | None  # None: the zero source
    sign: int
    span: Span  # the whole end, sign included
    name_span: Span | None


@dataclass(frozen=True)
class Placement:
    """A block named in a chain, where it is named."""

    name: str
    span: Span


@dataclass(frozen=True)
class Chain:
    """A chain: its sections, the blocks between them and its two ends."""

    name: str | None
    sections: tuple[SectionRef, ...]  # one more than blocks
    blocks: tuple[Placement, ...]
    left: ChainEnd | None
    right: ChainEnd | None
    power: str = ""  # the power it declares, as written (`chain gas [Pa*kg/s]`), "" for W


@dataclass(frozen=True)
class SectionDoc:
    """A section's documentation."""

    label: str
    doc: str
    span: Span


@dataclass(frozen=True)
class CheckedModel:
    """What check produces: every declaration resolved and checked, nothing of the syntax tree."""

    name: str
    doc: str
    file: str
    dims: tuple[Dim, ...]
    params: tuple[Param, ...]
    inputs: tuple[Input, ...]
    blocks: tuple[Block, ...]
    chains: tuple[Chain, ...]
    section_docs: tuple[SectionDoc, ...]
    outputs: tuple[Output, ...]
    lets: tuple[tuple[str, Value], ...]
    functions: tuple[UserFunction, ...]
    _blocks: Mapping[str, Block] = field(init=False, repr=False, compare=False)
    _inputs: Mapping[str, Input] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_blocks", MappingProxyType({b.name: b for b in self.blocks}))
        object.__setattr__(self, "_inputs", MappingProxyType({i.name: i for i in self.inputs}))

    def block(self, name: str) -> Block:
        return self._blocks[name]

    def input(self, name: str) -> Input:
        return self._inputs[name]

    @property
    def defaults(self) -> dict[sp.Symbol, sp.Expr]:
        return {p.symbol: p.default for p in self.params}

    @cached_property
    def numeric_defaults(self) -> Mapping[sp.Symbol, sp.Expr]:
        """The defaults as Floats, for evaluating an expression at them (`expressions.as_numbers`: why)."""
        return MappingProxyType(as_numbers(self.defaults))
