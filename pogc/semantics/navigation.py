"""What each name of a `.pog` file stands for: every declaration and every use of it, across imports.

The language server's go to definition, find references, rename and
workspace symbols read this (docs/editors.md).  It works on the parsed
module, before composition: a use is the text the modeller wrote, so each
occurrence is the span of the characters that name the declaration (in
`fluid.pipe`, `pipe` names the subsystem of the imported file and `fluid`
the import).  Resolution follows the language's scopes: a subsystem's body
sees its parameters and its own declarations, then the file's; a function's
arguments and a comprehension's index are local and are not symbols.

Nothing here reads a file: imports are resolved by the caller's `Loader`,
which also decides what a hostile import may reach (the server passes one
that applies the command line's rule).
"""

from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace

from pogc.ground.diagnostics import Span
from pogc.semantics.expressions import BUILTIN_CONSTANTS, BUILTIN_FUNCTIONS
from pogc.source import ast


@dataclass(frozen=True)
class Symbol:
    """A declaration: the file it is in, the subsystem it is inside ("" at the top), its name and kind."""

    file: str
    scope: str
    name: str
    kind: str  # the word that declares it: param, block, subsystem, section, import, model, ...


@dataclass(frozen=True)
class Occurrence:
    symbol: Symbol
    span: Span  # the characters that name the symbol
    declares: bool


# what an import resolves to: (the imported file's key, its module), or None when it cannot be read
Loader = Callable[[ast.ImportDecl, str], "tuple[str, ast.Module] | None"]

def part_span(name: ast.Name, index: int) -> Span:
    """The span of the `index`-th dot-separated part of a (one-line) name."""
    parts = name.id.split(".")
    start = name.span.column + sum(len(p) + 1 for p in parts[:index])
    return Span(name.span.file, name.span.line, start, name.span.line, start + len(parts[index]))


@dataclass
class _Scope:
    """The names one scope declares: the file's top, or a subsystem's body."""

    symbols: dict[str, Symbol] = field(default_factory=dict)
    kinds: dict[str, ast.Name] = field(default_factory=dict)  # a block's kind, to follow `instance.member`
    sections: dict[str, Symbol] = field(default_factory=dict)


@dataclass
class FileTable:
    """A parsed file's scopes: "" for its top, each subsystem's name for its body; its imports."""

    file: str
    scopes: dict[str, _Scope]
    aliases: dict[str, tuple[Symbol, FileTable | None]]
    statements: tuple[tuple[str, ast.Statement], ...]  # each statement with the scope it is in


def scoped_statements(module: ast.Module) -> Iterator[tuple[str, ast.Statement]]:
    """Each statement with the name of the subsystem it is inside ("" outside any)."""
    inside = ""
    for statement in module.statements:
        if isinstance(statement, ast.SubsystemDecl):
            yield "", statement
            inside = statement.name.id
            continue
        if isinstance(statement, ast.EndDecl):
            inside = ""
        yield inside, statement


class Index:
    """The tables of the files reached from one file, each built once per `Index` (a file's imports once)."""

    def __init__(self, loader: Loader, depth: int = 16):
        self.loader = loader
        self.depth = depth
        self.tables: dict[str, FileTable] = {}

    def table(self, key: str, module: ast.Module, depth: int = 0) -> FileTable:
        if key in self.tables:
            return self.tables[key]
        scopes: dict[str, _Scope] = {"": _Scope()}
        table = FileTable(key, scopes, {}, tuple(scoped_statements(module)))
        self.tables[key] = table  # before its imports: a cycle of imports ends here
        for scope, statement in table.statements:
            own = scopes.setdefault(scope, _Scope())
            if isinstance(statement, ast.SubsystemDecl):
                inner = scopes.setdefault(statement.name.id, _Scope())
                for param, _, _ in statement.params:
                    inner.symbols.setdefault(param.id, Symbol(key, statement.name.id, param.id, "param"))
            if isinstance(statement, ast.ImportDecl):
                symbol = Symbol(key, "", statement.alias.id, "import")
                found = self.loader(statement, key) if depth < self.depth else None
                imported = self.table(found[0], found[1], depth + 1) if found is not None else None
                table.aliases.setdefault(statement.alias.id, (symbol, imported))
                own.symbols.setdefault(statement.alias.id, symbol)
            name = getattr(statement, "name", None)
            if isinstance(name, ast.Name):
                own.symbols.setdefault(name.id, Symbol(key, scope, name.id, ast.keyword_of(statement)))
                if isinstance(statement, ast.BlockDecl):
                    own.kinds.setdefault(name.id, statement.kind)
            if isinstance(statement, ast.NetworkDecl):  # each element is a block of the model (pogc.network)
                for item in statement.items:
                    if isinstance(item, ast.NetworkElement):
                        own.symbols.setdefault(item.name.id, Symbol(key, scope, item.name.id, "block"))
        return table


def _sections_of(statement: ast.Statement) -> tuple[ast.SectionRef, ...]:
    if isinstance(statement, ast.ChainDecl):
        return statement.sections
    if isinstance(statement, (ast.SectionDecl, ast.PortDecl)):
        return (statement.section,)
    return ()


def _names_in(expression: ast.Expr, bound: frozenset[str]) -> Iterator[ast.Name]:
    """The free names of an expression (a function's callee included), without recursion: it may be hostile."""
    stack: list[tuple[ast.Expr, frozenset[str]]] = [(expression, bound)]
    while stack:
        node, local = stack.pop()
        if isinstance(node, ast.Name):
            if node.id not in local:
                yield node
            continue
        if isinstance(node, ast.Call):
            yield node.function
        if isinstance(node, ast.Comprehension):
            stack.append((node.count, local))
            stack.append((node.body, local | {node.index.id}))
            continue
        stack.extend((child, local) for child in ast.operands(node))


# the suffix of a copy's name: `cell_4`, `cell_first`, `cell_last` of `cell * N`
_COPY = re.compile(r"_(?:[1-9][0-9]*|first|last)$")


class _Resolver:
    def __init__(self, index: Index, table: FileTable):
        self.index = index
        self.table = table

    def lookup(self, scope: str, name: str) -> Symbol | None:
        for where in ((scope, "") if scope else ("",)):
            found = self.table.scopes.get(where, _Scope()).symbols.get(name)
            if found is not None:
                return found
        return None

    def subsystem(self, scope: str, kind: ast.Name) -> tuple[Symbol, FileTable] | None:
        """The subsystem a block's kind names (`pipe` here or `fluid.pipe` imported), with its file's table."""
        parts = kind.id.split(".")
        if len(parts) == 1:
            symbol = self.lookup(scope, parts[0])
            return (symbol, self.table) if symbol is not None and symbol.kind == "subsystem" else None
        if len(parts) == 2 and parts[0] in self.table.aliases:
            imported = self.table.aliases[parts[0]][1]
            if imported is not None:
                symbol = imported.scopes[""].symbols.get(parts[1])
                if symbol is not None and symbol.kind == "subsystem":
                    return symbol, imported
        return None

    def name(self, scope: str, name: ast.Name) -> Iterator[Occurrence]:
        """The occurrences in one written name: `x`, `fluid.pipe`, `intake.throttle.A`."""
        parts = name.id.split(".")
        if len(parts) == 1 or name.span.line != name.span.end_line:
            if len(parts) == 1 and name.id not in BUILTIN_CONSTANTS:
                symbol = self.lookup(scope, name.id)
                span = name.span
                if symbol is None:  # a copy of a repeated block, `c_4`: its base is the block's name
                    base = _COPY.sub("", name.id)
                    symbol = self.lookup(scope, base)
                    symbol = symbol if symbol is not None and symbol.kind == "block" and base != name.id else None
                    span = replace(span, end_column=span.column + len(base))
                if symbol is not None:
                    yield Occurrence(symbol, span, False)
            return
        if parts[0] in self.table.aliases and self.lookup(scope, parts[0]) == self.table.aliases[parts[0]][0]:
            alias, imported = self.table.aliases[parts[0]]
            yield Occurrence(alias, part_span(name, 0), False)
            member = imported.scopes[""].symbols.get(parts[1]) if imported is not None else None
            if member is not None:
                yield Occurrence(member, part_span(name, 1), False)
            return
        # an instance's member: follow each part into the subsystem the previous one instantiates
        table, where = self.table, scope
        for index, part in enumerate(parts):
            resolver = _Resolver(self.index, table)
            symbol = resolver.lookup(where, part) if index == 0 else table.scopes.get(where, _Scope()).symbols.get(part)
            span = part_span(name, index)
            if symbol is None and index == 0:  # `cell_4.v`, `cell_last.v`: a copy of the repeated `cell`
                base = _COPY.sub("", part)
                symbol = resolver.lookup(where, base)
                symbol = symbol if symbol is not None and symbol.kind == "block" and base != part else None
                part, span = base, replace(span, end_column=span.column + len(base))  # a rename keeps `_4`
            if symbol is None:
                return
            yield Occurrence(symbol, span, False)
            kind = table.scopes.get(symbol.scope, _Scope()).kinds.get(part)
            target = resolver.subsystem(symbol.scope, kind) if kind is not None else None
            if target is None:
                return
            where, table = target[0].name, target[1]

    def occurrences(self) -> Iterator[Occurrence]:
        for scope, statement in self.table.statements:
            yield from self.statement(scope, statement)

    def statement(self, scope: str, statement: ast.Statement) -> Iterator[Occurrence]:
        name = getattr(statement, "name", None)
        if isinstance(statement, ast.ImportDecl):
            yield Occurrence(self.table.aliases[statement.alias.id][0], statement.alias.span, True)
        elif isinstance(name, ast.Name):
            own = self.table.scopes[scope].symbols.get(name.id)
            if own is not None and own.kind == ast.keyword_of(statement):
                yield Occurrence(own, name.span, True)
        if isinstance(statement, ast.SubsystemDecl):
            for param, default, _ in statement.params:
                yield Occurrence(Symbol(self.table.file, statement.name.id, param.id, "param"), param.span, True)
                yield from self.expression("", default)
        for section in _sections_of(statement):
            yield self.section(scope, section)
        if isinstance(statement, ast.FnDecl):
            yield from self.expression(scope, statement.body, frozenset(p.id for p in statement.params))
            return
        if isinstance(statement, ast.BlockDecl):
            yield from self.block(scope, statement)
            return
        if isinstance(statement, ast.NetworkDecl):
            yield from self.network(scope, statement)
        if isinstance(statement, ast.ChainDecl):
            for placed in statement.blocks:
                yield from self.name(scope, placed.name if isinstance(placed, ast.Repeated) else placed)
            for end in (statement.left, statement.right):
                if end is not None and end.name is not None:
                    yield from self.name(scope, end.name)
        if not isinstance(statement, ast.SubsystemDecl):
            for expression in ast.expressions_of(statement):
                yield from self.expression(scope, expression)

    def network(self, scope: str, network: ast.NetworkDecl) -> Iterator[Occurrence]:
        """An element declares its block; a source placed between nodes uses its input (the arguments are
        the statement's expressions, read below)."""
        for item in network.items:
            if isinstance(item, ast.NetworkElement):
                own = self.table.scopes[scope].symbols.get(item.name.id)
                if own is not None and own.kind == "block":
                    yield Occurrence(own, item.name.span, True)
            elif isinstance(item, ast.NetworkSource):
                yield from self.name(scope, item.name)

    def block(self, scope: str, block: ast.BlockDecl) -> Iterator[Occurrence]:
        if block.dims is not None:
            yield from self.expression(scope, block.dims)
        target = self.subsystem(scope, block.kind)
        if target is not None and "." in block.kind.id:
            yield from self.name(scope, block.kind)  # the namespace and the subsystem
        elif target is not None:
            yield Occurrence(target[0], block.kind.span, False)
        for argument in block.args:
            if argument.keyword is not None and target is not None:
                param = target[1].scopes.get(target[0].name, _Scope()).symbols.get(argument.keyword.id)
                if param is not None and param.kind == "param":
                    yield Occurrence(param, argument.keyword.span, False)
            yield from self.expression(scope, argument.value)

    def expression(self, scope: str, expression: ast.Expr, bound: frozenset[str] = frozenset()) -> Iterator[Occurrence]:
        for name in _names_in(expression, bound):
            if name.id not in BUILTIN_FUNCTIONS:
                yield from self.name(scope, name)

    def section(self, scope: str, section: ast.SectionRef) -> Occurrence:
        sections = self.table.scopes.setdefault(scope, _Scope()).sections
        first = section.label not in sections
        symbol = sections.setdefault(section.label, Symbol(self.table.file, scope, f"({section.label})", "section"))
        return Occurrence(symbol, section.span, first)


def occurrences(index: Index, key: str, module: ast.Module) -> list[Occurrence]:
    """Every declaration and use of a name in one file, in the order written (a section's first use declares it)."""
    table = index.table(key, module)
    for scope in table.scopes.values():
        scope.sections.clear()
    return list(_Resolver(index, table).occurrences())


def at(found: list[Occurrence], line: int, column: int) -> Occurrence | None:
    """The occurrence under a (1-based) position."""
    for occurrence in found:
        span = occurrence.span
        if span.line == line and span.column <= column <= span.end_column:
            return occurrence
    return None
