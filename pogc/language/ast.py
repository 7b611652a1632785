"""The abstract syntax of a `.pog` file: frozen dataclasses, each with its span.

Built by `pogc.language.syntax` from lark's parse tree; nothing here knows about sympy.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

from .diagnostics import Span

# ---- expressions -----------------------------------------------------------

@dataclass(frozen=True)
class Number:
    value: Fraction
    text: str
    span: Span


@dataclass(frozen=True)
class Name:
    id: str
    span: Span


@dataclass(frozen=True)
class Unary:
    op: str  # "-" or "+" or "'" (transpose)
    operand: Expr
    span: Span


@dataclass(frozen=True)
class Binary:
    op: str  # + - * / ^
    left: Expr
    right: Expr
    span: Span


@dataclass(frozen=True)
class Call:
    function: Name
    args: tuple[Expr, ...]
    span: Span


@dataclass(frozen=True)
class MatrixLiteral:
    rows: tuple[tuple[Expr, ...], ...]
    span: Span


@dataclass(frozen=True)
class Comprehension:
    body: Expr
    index: Name
    count: Expr
    span: Span


Expr = Number | Name | Unary | Binary | Call | MatrixLiteral | Comprehension


# ---- declarations ------------------------------------------------------------

@dataclass(frozen=True)
class ModelDecl:
    name: Name
    doc: str
    span: Span


@dataclass(frozen=True)
class DimDecl:
    name: Name
    value: Expr
    doc: str
    span: Span


@dataclass(frozen=True)
class ParamDecl:
    name: Name
    attribute: Name | None  # positive | nonnegative | real
    value: Expr
    unit: str
    doc: str
    span: Span


@dataclass(frozen=True)
class InputDecl:
    name: Name
    dims: Expr | None
    attribute: Name | None  # across | through
    value: Expr | None
    unit: str
    doc: str
    span: Span


@dataclass(frozen=True)
class OutputDecl:
    name: Name
    value: Expr
    unit: str
    doc: str
    span: Span


@dataclass(frozen=True)
class LetDecl:
    name: Name
    value: Expr
    doc: str
    span: Span


@dataclass(frozen=True)
class FnDecl:
    name: Name
    params: tuple[Name, ...]
    body: Expr
    doc: str
    span: Span


@dataclass(frozen=True)
class Argument:
    keyword: Name | None  # None for a positional argument
    value: Expr
    span: Span


@dataclass(frozen=True)
class BlockDecl:
    name: Name
    dims: Expr | None
    kind: Name
    args: tuple[Argument, ...]
    unit: str
    doc: str
    span: Span


@dataclass(frozen=True)
class SectionRef:
    label: str  # "6" or "s_intake"
    span: Span


@dataclass(frozen=True)
class EndSource:
    sign: int  # +1 or -1
    name: Name | None  # None: the zero source (an open end held at zero)
    span: Span


@dataclass(frozen=True)
class ChainDecl:
    name: Name | None
    left: EndSource | None
    sections: tuple[SectionRef, ...]  # len(blocks) + 1 of them
    blocks: tuple[Name, ...]
    right: EndSource | None
    span: Span


@dataclass(frozen=True)
class SectionDecl:
    section: SectionRef
    doc: str
    span: Span


Statement = (ModelDecl | DimDecl | ParamDecl | InputDecl | OutputDecl | LetDecl | FnDecl
             | BlockDecl | ChainDecl | SectionDecl)


@dataclass(frozen=True)
class Module:
    file: str
    statements: tuple[Statement, ...]
