"""Stage 1b, compose: `ast.Module` (with imports, subsystems, instances, `cell * N`) -> a flat `ast.Module`.

A subsystem is a piece of scheme with parameters and two ports (its left and
right boundary sections).  `block p: pipe(L = 2)` is an instance: composing
replaces it by the subsystem's statements with every name prefixed `p.` (a
block named `self` takes the instance's own name), its parameters declared
as `p.L` (a `param` when its value is a constant of the parameters, so
`--set p.L=...` reaches it; else a `let`), its inner sections labelled
`p.LABEL`, and its ports wired to the two sections between which the
instance is placed in a chain.  `cell * N` places N copies `cell_1` ...
`cell_N` in series, joined by sections `cell_1|cell_2`, ...  Imports bring
another file's subsystems under a namespace: `import "lib/pipes.pog" as
pipes`, `block p: pipes.pipe(...)`.

Every statement keeps its span, so a later error points into the file that
holds it; the texts of the imported files travel with the result for the
rendering of errors.  Nothing here evaluates a model's text: names are
renamed in the syntax tree, and a repetition count is a number or a `dim`.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from pogc.ground.diagnostics import Diagnostic, DiagnosticSink, PogError, Span
from pogc.ground.limits import DEFAULT_LIMITS, Limits, hint
from pogc.ground.order import dependency_order
from pogc.ground.resources import library_root
from pogc.network.lower import lower_networks
from pogc.semantics.expressions import (
    BUILTIN_CONSTANTS,
    BUILTIN_FUNCTIONS,
    EvalError,
    Poisoned,
    Scope,
    evaluate,
    fail,
    free_names,
)
from pogc.semantics.values import override_number
from pogc.source import ast

SEARCH_PATH_VARIABLE = "POGC_PATH"
MAX_DEPTH = 32  # nesting of instances: deeper is a recursive subsystem
BODY_STATEMENTS = (ast.ParamDecl, ast.LetDecl, ast.FnDecl, ast.BlockDecl, ast.ChainDecl, ast.SectionDecl,
                   ast.OutputDecl, ast.DimDecl, ast.PortDecl)


@dataclass(frozen=True)
class Subsystem:
    """A subsystem as compose uses it: its declaration, its ports and the file scope it sees."""

    decl: ast.SubsystemDecl
    ports: tuple[ast.PortDecl, ...]
    scope: FileScope  # the file it is declared in: what its instances of other subsystems resolve to


@dataclass
class FileScope:
    """What one file declares for compose: its subsystems and its import aliases."""

    file: str
    subsystems: dict[str, Subsystem] = field(default_factory=dict)  # local names and `alias.name`
    aliases: dict[str, ast.ImportDecl] = field(default_factory=dict)


@dataclass(frozen=True)
class PortKind:
    """A port's declared kind, to check against the section it was wired to once kinds are known."""

    section: str  # the outer section's label
    kind: str  # across or through: the kind of the section's upper-line signal
    port: ast.PortDecl
    instance: ast.BlockDecl


@dataclass(frozen=True)
class Composed:
    """The flat module, the sources read, the port kinds and instances to check later."""

    module: ast.Module
    sources: Mapping[str, str]  # every file read, by the name its spans carry
    port_kinds: tuple[PortKind, ...] = ()
    instances: tuple[tuple[str, str], ...] = ()  # (instance, subsystem), outermost first
    # every path an import looked at, found or not, in order: what a warm run checks is unchanged
    looked_at: tuple[str, ...] = ()


Parser = Callable[[str, str], ast.Module]
Reader = Callable[[Path, int], bytes]  # (an admitted file, at most how many bytes) -> its bytes


class _Composer:
    def __init__(self, parser: Parser, search_path: tuple[str, ...], overrides: Mapping[str, object],
                 limits: Limits, root: Path, read: Reader | None = None):
        self.parse = parser
        self.read = read or read_bytes
        self.search_path = search_path
        self.root = root  # where the model's own relative imports may lead (docs/trust.md)
        self.regions: dict[str, Path] = {}  # each imported file's region, by the name its spans carry
        self.overrides = overrides
        self.limits = limits
        self.sink = DiagnosticSink()
        self.sources: dict[str, str] = {}
        self.loaded: dict[str, FileScope] = {}  # by resolved path
        self.loading: list[tuple[str, ast.ImportDecl | None]] = []
        self.port_kinds: list[PortKind] = []
        self.instances: list[tuple[str, str]] = []
        self.looked_at: dict[str, None] = {}

    # ---- files and imports ---------------------------------------------------------------

    def file_scope(self, module: ast.Module, library: bool) -> tuple[FileScope, list[ast.Statement]]:
        scope = FileScope(module.file)
        top: list[ast.Statement] = []
        body: list[ast.Statement] | None = None
        header: ast.SubsystemDecl | None = None
        for statement in module.statements:
            if isinstance(statement, ast.SubsystemDecl):
                if header is not None:
                    self.sink.error("P209", "a subsystem inside a subsystem", statement.span, "nested",
                                    ["close the first one with `end`; a subsystem may use another as a block"],
                                    [("this subsystem is still open", header.span)])
                    continue
                header, body = statement, []
            elif isinstance(statement, ast.EndDecl):
                if header is None or body is None:
                    self.sink.error("P209", "`end` without a subsystem", statement.span, "nothing to end")
                    continue
                self.define(scope, ast.replaced(header, body=tuple(body)))
                header, body = None, None
            elif body is not None:
                if isinstance(statement, BODY_STATEMENTS):
                    body.append(statement)
                else:
                    word = ast.keyword_of(statement)
                    self.sink.error("P209", f"`{word}` cannot be inside a subsystem", statement.span,
                                    "not allowed here", ["a subsystem holds params, lets, fns, blocks, chains, "
                                                         "sections, outputs and ports; sources come in through "
                                                         "its ports, inputs through its parameters"])
            elif isinstance(statement, ast.PortDecl):
                self.sink.error("P209", "`port` outside a subsystem", statement.span, "no subsystem here",
                                ["a port is a boundary section of a subsystem: declare it between "
                                 "`subsystem NAME(...)` and `end`"])
            elif isinstance(statement, ast.ImportDecl):
                self.import_file(scope, statement)
            elif library:
                self.sink.error("P209", "an imported file holds subsystems and imports only", statement.span,
                                "not in a library", [f"move this statement into the model that imports "
                                                     f"`{module.file}`, or into a subsystem"])
            else:
                top.append(statement)
        if header is not None:
            self.sink.error("P209", f"subsystem `{header.name.id}` has no `end`", header.span, "never closed",
                            ["close it with a line `end` after its last statement"])
        return scope, top

    def define(self, scope: FileScope, decl: ast.SubsystemDecl) -> None:
        name = decl.name
        if "." in name.id:
            self.sink.error("P203", f"`{name.id}`: a subsystem's name has no dot", name.span, "dotted name")
            return
        if name.id in scope.subsystems:
            self.sink.error("P202", f"subsystem `{name.id}` is declared twice", name.span, "declared again here",
                            ["rename one of them"], [("first declared", scope.subsystems[name.id].decl.name.span)])
            return
        ports = tuple(s for s in decl.body if isinstance(s, ast.PortDecl))
        for port in ports:
            if port.kind is not None and port.kind.id not in ("across", "through"):
                self.sink.error("P206", f"a port is `across` or `through`, not `{port.kind.id}`", port.kind.span,
                                "not a kind", ["the kind of the signal on the section's upper line"])
        if len(ports) != 2:
            self.sink.error("P209", f"subsystem `{name.id}` has {len(ports)} port{'s' if len(ports) != 1 else ''}; "
                                    "it needs two", decl.span, "two ports",
                            ["declare its left and right boundary sections with `port (a)` and `port (b)`: an "
                             "instance sits between two sections of a chain, like a block"])
            return
        scope.subsystems[name.id] = Subsystem(decl, ports, scope)

    def places(self, importer: str) -> list[tuple[Path, Path]]:
        return import_places(importer, self.search_path, self.regions.get(importer, self.root))

    def resolve(self, decl: ast.ImportDecl, importer: str) -> tuple[Path, Path] | None:
        """The file an import names and the region it was found in; None, with the error recorded, when there is
        none (P501) or the rule refuses it (P211).  The rule (docs/trust.md): a relative path, to a regular
        `.pog` file that stays, symbolic links followed, inside the region of the place it was found in.
        Nothing is read here, and a refused file is never read: no byte of it can reach a message."""
        path = decl.path
        if os.path.isabs(path) or path.startswith("~"):
            self.refuse(decl, f"`{path}`: it is an absolute path", "import by a path relative to the importing file, "
                        "or put the library's directory on the search path with --path DIR")
            return None
        for directory, region in self.places(importer):
            candidate = directory / path
            self.looked_at[str(candidate)] = None
            try:
                if not os.path.lexists(candidate):
                    continue
                found, inside = candidate.resolve(), region.resolve()
                mode = found.stat().st_mode
            except (OSError, RuntimeError) as error:  # a name too long, a loop of links
                self.sink.error("P501", f"cannot import `{path}`: {getattr(error, 'strerror', None) or error}",
                                decl.span, "unreadable")
                return None
            if not found.is_relative_to(inside):
                self.refuse(decl, f"`{path}`: it leads outside `{region}`, where imports of this file may look",
                            "keep imported files inside the model's directory tree, or widen it with --root DIR "
                            "or add the directory with --path DIR")
            elif not stat.S_ISREG(mode):
                self.refuse(decl, f"`{path}`: it is not a regular file", "import a `.pog` file")
            elif found.suffix != ".pog":
                self.refuse(decl, f"`{path}`: it is not a `.pog` file", "import a model library, a file ending in .pog")
            else:
                return candidate, region
            return None
        where = ", ".join(self.search_path) or "none"
        self.sink.error("P501", f"cannot import `{path}`: no such file", decl.span, "not found",
                        [f"the path is relative to `{importer}`, then the --path directories ({where}), "
                         f"${SEARCH_PATH_VARIABLE} and pogc's block library (`lib/fluid.pog`, `lib/mechanical.pog`)"])
        return None

    def refuse(self, decl: ast.ImportDecl, why: str, advice: str) -> None:
        self.sink.error("P211", f"cannot import {why}", decl.span, "refused", [advice])

    def import_file(self, scope: FileScope, decl: ast.ImportDecl) -> None:
        alias = decl.alias.id
        if "." in alias:
            self.sink.error("P203", f"`{alias}`: a namespace has no dot", decl.alias.span, "dotted name")
            return
        if alias in scope.aliases:
            self.sink.error("P202", f"the namespace `{alias}` is imported twice", decl.alias.span,
                            "imported again here", ["give each import its own name after `as`"],
                            [("first imported", scope.aliases[alias].alias.span)])
            return
        resolved = self.resolve(decl, scope.file)
        if resolved is None:
            return
        found, region = resolved
        key = str(found.resolve())
        open_files = [k for k, _ in self.loading]
        if key in open_files:
            start = open_files.index(key)
            cycle = self.loading[start:]
            notes = [(f"`{Path(k).name}` is imported here", d.span) for k, d in cycle[1:] if d is not None]
            names = " → ".join([Path(k).name for k, _ in cycle] + [Path(key).name])
            self.sink.error("P210", f"import cycle: {names}", decl.span, "closes the cycle",
                            ["move what both files need into a third one that imports neither"], notes)
            return
        if key not in self.loaded and len(self.loading) > self.limits.import_depth:
            self.sink.error("P613", f"`{decl.path}` is imported {len(self.loading)} files deep, deeper than the "
                                    f"limit of {self.limits.import_depth:_}", decl.span, "too deep",
                            ["import the libraries side by side from one file rather than each from the last",
                             hint("import_depth")])
            return
        if key not in self.loaded:
            try:
                data = self.read(found, self.limits.source_size + 1)
                if len(data) > self.limits.source_size:
                    self.sink.error("P601", f"`{decl.path}` is larger than the limit of {self.limits.source_size:_} "
                                            "bytes", decl.span, "too large", [hint("source_size")])
                    return
                text = data.decode("utf-8").removeprefix("\ufeff")  # a byte-order mark is not text
            except (OSError, UnicodeDecodeError) as error:
                reason = error.strerror if isinstance(error, OSError) and error.strerror else "not UTF-8 text"
                self.sink.error("P501", f"cannot import `{decl.path}`: {reason}", decl.span, "unreadable")
                return
            display = os.path.relpath(found)
            self.regions[display] = region
            self.sources[display] = text
            try:
                module = lower_networks(self.parse(text, display))
            except PogError as error:
                self.sink.items.extend(error.diagnostics)
                self.sources.update(error.sources)
                return
            self.loading.append((key, decl))
            try:
                library, _ = self.file_scope(module, library=True)
            finally:
                self.loading.pop()
            self.loaded[key] = library
        scope.aliases[alias] = decl
        for name, subsystem in self.loaded[key].subsystems.items():
            if "." not in name:
                scope.subsystems[f"{alias}.{name}"] = subsystem

    # ---- instances ------------------------------------------------------------------------

    def expand(self, statements: list[ast.Statement], scope: FileScope, depth: int = 0) -> list[ast.Statement]:
        """The statements with every repetition unrolled and every instance replaced by its statements."""
        statements = self.unroll(statements)
        instances = {s.name.id: s for s in statements
                     if isinstance(s, ast.BlockDecl) and s.kind.id in scope.subsystems}
        seen: dict[str, ast.BlockDecl] = {}
        for statement in statements:  # an instance's name declared again: `check` would see only one of them
            if isinstance(statement, ast.BlockDecl):
                first = seen.setdefault(statement.name.id, statement)
                if first is not statement and statement.name.id in instances:
                    self.sink.error("P202", f"`{statement.name.id}` is declared twice", statement.name.span,
                                    "declared again here", ["rename one of them"],
                                    [("first declared", first.name.span)])
        placements = self.placements(statements, instances)
        constants = {s.name.id for s in statements if isinstance(s, (ast.ParamDecl, ast.DimDecl))}
        expansions: dict[str, list[ast.Statement]] = {}
        for statement in statements:
            # the instance itself: a block of the same name (declared twice) is `check`'s P202
            if (isinstance(statement, ast.BlockDecl) and statement.name.id in placements
                    and instances[statement.name.id] is statement):
                if depth >= MAX_DEPTH:
                    self.sink.error("P210", f"instances nested deeper than {MAX_DEPTH}: a subsystem that "
                                            "contains itself", statement.span, "recursive",
                                    ["a subsystem cannot be an instance of itself, directly or not"])
                    continue
                expansions[statement.name.id] = self.instance(
                    statement, scope.subsystems[statement.kind.id], placements[statement.name.id], depth, constants)
        spines = {name: _spine(body, placements[name]) for name, body in expansions.items()}
        # an instance's other chains (parallel branches) follow the chain it sits in, for the layout
        branches = {name: [s for s in body if isinstance(s, ast.ChainDecl) and s is not spines[name]]
                    for name, body in expansions.items()}
        result: list[ast.Statement] = []
        for statement in statements:
            if isinstance(statement, ast.BlockDecl) and instances.get(statement.name.id) is statement:
                result.extend(s for s in expansions.get(statement.name.id, ())
                              if not isinstance(s, ast.ChainDecl))
            elif isinstance(statement, ast.ChainDecl):
                pieces = self.split(statement, instances, spines)
                result.extend(pieces)
                for block in statement.blocks:
                    if isinstance(block, ast.Name):
                        result.extend(branches.get(block.id, ()))
            else:
                result.append(statement)
        return result

    # ---- the size of an expansion, before it happens ---------------------------------------------

    def bound(self, top: list[ast.Statement], scope: FileScope) -> None:
        """P602 at the first top-level instance (or repetition) whose expansion takes the model past the
        statement limit, found from the subsystem graph before anything expands: a size multiplies down the
        tree (`cell * N` included), so subsystems that each place two of the one below grow as 2^depth."""
        sizes: dict[int, int] = {}
        factors = self.repetitions(top)
        total = sum(1 for s in top if not isinstance(s, ast.BlockDecl))
        for statement in top:
            if not isinstance(statement, ast.BlockDecl):
                continue
            total += factors.get(statement.name.id, 1) * self.size_of(statement, scope, sizes, ())
            if total > self.limits.statements:
                self.sink.error("P602", f"`{statement.name.id}` takes the model past {total:_} statements once its "
                                        f"instances are expanded, more than the limit of {self.limits.statements:_}",
                                statement.span, "expands too far", [hint("statements")])
                return

    def size_of(self, block: ast.BlockDecl, scope: FileScope, sizes: dict[int, int], open_: tuple[int, ...]) -> int:
        """The statements one block expands to: 1, or its subsystem's body with every instance in it expanded."""
        subsystem = scope.subsystems.get(block.kind.id)
        if subsystem is None:
            return 1
        key = id(subsystem)
        if key in open_:
            return 1  # a subsystem that contains itself: the expansion reports it (P210)
        if key not in sizes:
            body = [s for s in subsystem.decl.body if not isinstance(s, ast.PortDecl)]
            factors = self.repetitions(body)
            size = len(subsystem.decl.params) + sum(1 for s in body if not isinstance(s, ast.BlockDecl))
            size += sum(factors.get(s.name.id, 1) * self.size_of(s, subsystem.scope, sizes, open_ + (key,))
                        for s in body if isinstance(s, ast.BlockDecl))
            sizes[key] = size
        return sizes[key]

    def repetitions(self, statements) -> dict[str, int]:
        """The copies `cell * N` places of each repeated block; a count that is not yet valid counts once (the
        expansion reports it, so its error is not given twice)."""
        found: dict[str, int] = {}
        for chain in (s for s in statements if isinstance(s, ast.ChainDecl)):
            for block in chain.blocks:
                if isinstance(block, ast.Repeated):
                    before = len(self.sink.items)
                    count = self.count(block.count, statements)
                    del self.sink.items[before:]
                    found[block.name.id] = count if count is not None else 1
        return found

    def placements(self, statements, instances) -> dict[str, tuple[ast.SectionRef, ast.SectionRef]]:
        found: dict[str, tuple[ast.SectionRef, ast.SectionRef]] = {}
        spans: dict[str, Span] = {}
        for chain in (s for s in statements if isinstance(s, ast.ChainDecl)):
            for k, block in enumerate(chain.blocks):
                assert isinstance(block, ast.Name)
                if block.id not in instances:
                    continue
                if block.id in found:
                    self.sink.error("P303", f"instance `{block.id}` is placed twice", block.span, "placed again",
                                    ["an instance is one piece of the scheme: declare another one"],
                                    [("first placed", spans[block.id])])
                    continue
                found[block.id] = (chain.sections[k], chain.sections[k + 1])
                spans[block.id] = block.span
        for name, decl in instances.items():
            if name not in found:
                self.sink.error("P303", f"instance `{name}` is never placed in a chain", decl.name.span, "unused",
                                [f"place it between two sections, as in `chain {{ (1) {name} (2) }}`"])
        return found

    def split(self, chain: ast.ChainDecl, instances, spines) -> list[ast.ChainDecl]:
        """A chain with its instances in place: an instance with a spine (one inner chain from its left port to
        its right one) is spliced in, any other cuts the chain, its ports taking those sections."""
        pieces: list[ast.ChainDecl] = []
        sections: list[ast.SectionRef] = [chain.sections[0]]
        blocks: list[ast.Name | ast.Repeated] = []
        left = chain.left
        for k, block in enumerate(chain.blocks):
            assert isinstance(block, ast.Name)
            spine = spines.get(block.id)
            if spine is not None:
                blocks.extend(spine.blocks)
                sections.extend(spine.sections[1:-1])
                sections.append(chain.sections[k + 1])
            elif block.id in instances:
                pieces.append(ast.replaced(chain, left=left, sections=tuple(sections), blocks=tuple(blocks),
                                           right=None))
                sections, blocks, left = [chain.sections[k + 1]], [], None
            else:
                blocks.append(block)
                sections.append(chain.sections[k + 1])
        pieces.append(ast.replaced(chain, left=left, sections=tuple(sections), blocks=tuple(blocks), right=chain.right))
        kept = [p for p in pieces if p.blocks or p.left is not None or p.right is not None]
        return [ast.replaced(p, name=chain.name if k == 0 else None) for k, p in enumerate(kept)]

    def unroll(self, statements: list[ast.Statement]) -> list[ast.Statement]:
        """`cell * N` as N copies of `cell`'s declaration in series."""
        repeated = {b.name.id: b for s in statements if isinstance(s, ast.ChainDecl)
                    for b in s.blocks if isinstance(b, ast.Repeated)}
        if not repeated:
            return statements
        decls = {s.name.id: s for s in statements if isinstance(s, ast.BlockDecl)}
        counts: dict[str, int] = {}
        for name, use in repeated.items():
            if name not in decls:
                self.sink.error("P201", f"unknown block `{name}`", use.name.span, "not declared",
                                ["declare it with `block` first"])
                continue
            count = self.count(use.count, statements)
            if count is not None:
                counts[name] = count
        result: list[ast.Statement] = []
        for statement in statements:
            if isinstance(statement, ast.BlockDecl) and statement.name.id in repeated:
                for k in range(1, counts.get(statement.name.id, 0) + 1):
                    numbered = ast.replaced(statement.name, id=f"{statement.name.id}_{k}")
                    result.append(ast.replaced(statement, name=numbered))
            elif isinstance(statement, ast.ChainDecl):
                result.append(self.unrolled_chain(statement, counts))
            else:
                result.append(statement)
        declared = {found for s in result if (found := _declared(s)) is not None}
        aliases = {f"{name}_{which}": f"{name}_{k}" for name, count in counts.items()
                   for which, k in (("first", 1), ("last", count)) if f"{name}_{which}" not in declared}
        return [_Copies(aliases, self.sink).statement(s, {}) if isinstance(s, _ALIASED) else s for s in result]

    def unrolled_chain(self, chain: ast.ChainDecl, counts: dict[str, int]) -> ast.ChainDecl:
        sections: list[ast.SectionRef] = [chain.sections[0]]
        blocks: list[ast.Name | ast.Repeated] = []
        for k, block in enumerate(chain.blocks):
            if not isinstance(block, ast.Repeated):
                blocks.append(block)
                sections.append(chain.sections[k + 1])
                continue
            n = counts.get(block.name.id, 0)
            for copy in range(1, n + 1):
                name = f"{block.name.id}_{copy}"
                blocks.append(ast.Name(name, block.name.span))
                sections.append(chain.sections[k + 1] if copy == n else
                                 ast.SectionRef(f"{name}|{block.name.id}_{copy + 1}", block.span))
        return ast.replaced(chain, sections=tuple(sections), blocks=tuple(blocks))

    def count(self, node: ast.Expr, statements) -> int | None:
        """A repetition count: a whole number >= 1 of numbers and dims (which `--set` may change)."""
        dims = {s.name.id: s for s in statements if isinstance(s, ast.DimDecl)}
        known: dict[str, object] = {}  # each dim's value, computed after the dims it reads (`dependency_order`)

        def resolve(name: ast.Name):
            if name.id not in dims:
                raise fail("P304", f"a repetition count is a number or a `dim`, and `{name.id}` is neither",
                           name.span, "not a dim", ["declare `dim N = ...` and repeat `cell * N`"])
            if name.id not in known:  # in a cycle, or after one of its dims failed
                raise fail("P207", f"`{name.id}` is defined in terms of itself", dims[name.id].name.span,
                           "circular definition", ["break the cycle with a numeric value"])
            return known[name.id]

        def value_of(name: str):
            if name in self.overrides:  # never sympify: an override string from the API is not code
                try:
                    return override_number(self.overrides[name], self.limits)
                except (ValueError, ZeroDivisionError) as why:
                    raise fail("P502", f"the value given for `{name}` is not usable: {why}",
                               dims[name].name.span, "set here",
                               ["a dim is a whole number such as `3` or `20`"]) from None
            return evaluate(dims[name].value, scope)

        def reads(name: str) -> set[str]:
            return set() if name in self.overrides else {n for n in free_names(dims[name].value) if n in dims}
        scope = Scope(resolve, lambda: list(dims), limits=self.limits)
        cyclic: set[str] = set()
        try:
            for name in dependency_order(sorted(n for n in free_names(node) if n in dims), reads,
                                         lambda start, path: cyclic.update(path[path.index(start):])):
                if name not in cyclic:
                    known[name] = value_of(name)
            value = evaluate(node, scope)
        except EvalError as error:
            self.sink.items.append(error.diagnostic)
            return None
        except Poisoned:
            return None
        if not getattr(value, "is_Integer", False) or value < 1:
            self.sink.error("P304", f"a repetition count must be a whole number of at least 1, not `{value}`",
                            node.span, "not a count")
            return None
        if value > self.limits.dimension:
            self.sink.error("P608", f"the repetition count {value} is more than the limit of "
                                    f"{self.limits.dimension:_}", node.span, "too many copies",
                            ["raise it with `--limit dimension=N`"])
            return None
        return int(value)

    def instance(self, decl: ast.BlockDecl, subsystem: Subsystem, where, depth: int,
                 constants: set[str]) -> list[ast.Statement]:
        """The statements of one instance, renamed into its namespace, its ports wired to `where`."""
        prefix = decl.name.id
        header = subsystem.decl
        self.instances.append((prefix, decl.kind.id))
        signature = {name.id: value for name, value, _ in header.params}
        given: dict[str, ast.Expr] = {}
        init: ast.Argument | None = None
        for argument in decl.args:
            if argument.keyword is None:
                self.sink.error("P205", f"the arguments of subsystem `{header.name.id}` are named",
                                argument.span, "positional",
                                [f"its parameters are {', '.join(signature) or 'none'}: write `NAME = VALUE`"])
                continue
            if argument.keyword.id == "init" and "init" not in signature:
                init = argument  # the initial state of the subsystem's own block, `self`
                continue
            if argument.keyword.id not in signature:
                self.sink.error("P206", f"subsystem `{header.name.id}` has no parameter `{argument.keyword.id}`",
                                argument.keyword.span, "unknown parameter",
                                [f"its parameters are {', '.join(signature) or 'none'}"],
                                [("declared here", header.span)])
                continue
            given[argument.keyword.id] = argument.value
        body = [s for s in header.body if not isinstance(s, ast.PortDecl)]
        local = set(signature) | {name for name in map(_declared, body) if name is not None}
        for statement in body:
            declared = _declared(statement)
            if declared is not None and "." in declared:
                self.sink.error("P203", f"`{declared}`: names declared in a subsystem have no dot",
                                statement.span, "dotted name")
        rename = _Renamer(prefix, local, header.name.id, self.sink)
        ports = {port.section.label: section for port, section in zip(subsystem.ports, where)}
        for port, section in zip(subsystem.ports, where):
            if port.kind is not None and port.kind.id in ("across", "through"):
                self.port_kinds.append(PortKind(section.label, port.kind.id, port, decl))
        statements: list[ast.Statement] = []
        constants = set(constants)
        for name, default, sign in header.params:
            target = ast.Name(f"{prefix}.{name.id}", name.span)
            # `C: positive = 1 [m^3/Pa]`: the parameter's unit, which a value given without one is written in
            unit, unit_span = (default.unit, default.unit_span) if isinstance(default, ast.Quantity) else ("", None)
            if isinstance(default, ast.Quantity):
                default = default.value
            about = f"parameter `{name.id}` of `{prefix}`"
            if name.id in given:
                # the value given, an expression of the outer scope, stands for the parameter (a `let`): the
                # derivation shows the caller's symbols, and `--set` reaches the caller's parameters
                statements.append(ast.LetDecl(target, given[name.id], about, given[name.id].span, unit, unit_span))
                continue
            value = rename.expr(default)
            if self.is_constant(value, constants):  # its own parameter: `--set p.L=...` reaches it
                constants.add(target.id)
                statements.append(ast.ParamDecl(target, sign, value, unit, about, decl.span, unit_span))
            else:
                statements.append(ast.LetDecl(target, value, about, decl.span, unit, unit_span))
        own = [s for s in body if isinstance(s, ast.BlockDecl) and s.name.id == "self"]
        if init is not None and not own:
            self.sink.error("P206", f"`init` sets the state of a subsystem's own block, and `{header.name.id}` has "
                                    "none", init.span, "no block `self`",
                            ["name the block the instance stands for `self`, or give the initial state as a "
                             "parameter of the subsystem"], [("declared here", header.span)])
        for statement in body:
            renamed = rename.statement(statement, ports)
            if isinstance(renamed, ast.BlockDecl):
                renamed = self.as_part_of(renamed, decl)
                if init is not None and renamed.name.id == prefix:
                    renamed = ast.replaced(renamed, args=tuple(a for a in renamed.args if a.keyword is None
                                                          or a.keyword.id != "init") + (init,))
            statements.append(renamed)
        return self.expand(statements, subsystem.scope, depth + 1)

    @staticmethod
    def as_part_of(block: ast.BlockDecl, instance: ast.BlockDecl) -> ast.BlockDecl:
        """An instance `p[n]` makes its blocks vectors of n; its own block (`self`) takes its unit and doc."""
        if instance.dims is not None and block.dims is None:
            block = ast.replaced(block, dims=instance.dims)
        if block.name.id == instance.name.id:
            # the unit's span goes with it: an error in the instance's unit points at the instance's text
            unit, unit_span = (instance.unit, instance.unit_span) if instance.unit else (block.unit, block.unit_span)
            block = ast.replaced(block, unit=unit, unit_span=unit_span, doc=instance.doc or block.doc,
                            name=ast.replaced(block.name, span=instance.name.span))
        return block

    def is_constant(self, value: ast.Expr, constants: set[str]) -> bool:
        """A value `check` takes as a parameter's default: numbers, params and dims, built-in functions."""
        stack = [value]
        while stack:
            node = stack.pop()
            if isinstance(node, ast.Call) and node.function.id not in BUILTIN_FUNCTIONS:
                return False
            if isinstance(node, ast.Name) and node.id not in constants and node.id not in BUILTIN_CONSTANTS:
                return False
            if isinstance(node, ast.Comprehension):
                return False
            stack.extend(ast.operands(node))
        return True


class _Renamer:
    """A subsystem's statements in an instance's namespace: its own names prefixed, ports mapped."""

    def __init__(self, prefix: str, local: set[str], subsystem: str, sink: DiagnosticSink):
        self.prefix = prefix
        self.local = local
        self.subsystem = subsystem
        self.sink = sink

    def name(self, name: ast.Name) -> ast.Name:
        if name.id == "self":
            return ast.replaced(name, id=self.prefix)
        return ast.replaced(name, id=f"{self.prefix}.{name.id}")

    def reference(self, name: ast.Name, bound: frozenset[str]) -> ast.Name:
        if name.id in bound or name.id in BUILTIN_CONSTANTS or name.id in BUILTIN_FUNCTIONS:
            return name
        if name.id in self.local or name.id == "self":
            return self.name(name)
        self.sink.error("P201", f"unknown name `{name.id}` in subsystem `{self.subsystem}`", name.span,
                        "not declared in the subsystem",
                        ["a subsystem sees its own parameters, blocks, lets and fns only: pass the value in as a "
                         "parameter"])
        return name

    def expr(self, node: ast.Expr, bound: frozenset[str] = frozenset()) -> ast.Expr:
        # iterative over the tree: a hostile subsystem may nest deeply
        if isinstance(node, ast.Name):
            return self.reference(node, bound)
        if isinstance(node, ast.Number):
            return node
        if isinstance(node, ast.Unary):
            return ast.replaced(node, operand=self.expr(node.operand, bound))
        if isinstance(node, ast.Binary):
            return self.binary(node, bound)
        if isinstance(node, ast.Call):
            function = node.function
            renamed = function if function.id in BUILTIN_FUNCTIONS else self.reference(function, bound)
            return ast.replaced(node, function=renamed, args=tuple(self.expr(a, bound) for a in node.args))
        if isinstance(node, ast.MatrixLiteral):
            return ast.replaced(node, rows=tuple(tuple(self.expr(e, bound) for e in row) for row in node.rows))
        if isinstance(node, ast.Comprehension):
            return ast.replaced(node, body=self.expr(node.body, bound | {node.index.id}),
                           count=self.expr(node.count, bound))
        if isinstance(node, ast.Quantity):
            return ast.replaced(node, value=self.expr(node.value, bound))
        raise TypeError(node)

    def binary(self, node: ast.Binary, bound: frozenset[str]) -> ast.Expr:
        links = [node]
        while isinstance(links[-1].left, ast.Binary) and ast.continues_chain(links[-1], links[-1].left):
            links.append(links[-1].left)
        value = self.expr(links[-1].left, bound)
        for link in reversed(links):
            value = ast.replaced(link, left=value, right=self.expr(link.right, bound))
        return value

    def section(self, ref: ast.SectionRef, ports) -> ast.SectionRef:
        if ref.label in ports:
            return ports[ref.label]
        return ast.replaced(ref, label=f"{self.prefix}.{ref.label}")

    def statement(self, statement: ast.Statement, ports) -> ast.Statement:
        if isinstance(statement, (ast.ParamDecl, ast.LetDecl, ast.DimDecl, ast.OutputDecl)):
            return ast.replaced(statement, name=self.name(statement.name), value=self.expr(statement.value))
        if isinstance(statement, ast.FnDecl):
            bound = frozenset(p.id for p in statement.params)
            return ast.replaced(statement, name=self.name(statement.name), body=self.expr(statement.body, bound))
        if isinstance(statement, ast.BlockDecl):
            args = []
            for argument in statement.args:
                # a law's `delta` and an energy's `q` are the block's own, not the subsystem's
                bound = frozenset({"delta", "q"}) if argument.keyword is not None and \
                    argument.keyword.id in ("law", "energy") else frozenset()
                if argument.keyword is not None and argument.keyword.id == "state":
                    args.append(argument)
                else:
                    args.append(ast.replaced(argument, value=self.expr(argument.value, bound)))
            kind = statement.kind  # a kind, or a subsystem resolved in the subsystem's own file
            return ast.replaced(statement, name=self.name(statement.name), kind=kind, args=tuple(args),
                           dims=self.expr(statement.dims) if statement.dims is not None else None)
        if isinstance(statement, ast.ChainDecl):
            blocks = tuple(self.name(b) if isinstance(b, ast.Name) else ast.replaced(b, name=self.name(b.name))
                           for b in statement.blocks)
            return ast.replaced(statement, name=self.name(statement.name) if statement.name else None,
                           sections=tuple(self.section(s, ports) for s in statement.sections), blocks=blocks)
        if isinstance(statement, ast.SectionDecl):
            return ast.replaced(statement, section=self.section(statement.section, ports))
        raise TypeError(statement)


class _Copies(_Renamer):
    """`cell_last.v` and `cell_first.v` as the copies `cell * N` placed, `cell_8.v` and `cell_1.v`: a name of
    the last copy that does not change with N (`--set N=3`).  Declared names, sections and the other
    references stay as they are."""

    def __init__(self, aliases: Mapping[str, str], sink: DiagnosticSink):
        super().__init__("", set(), "", sink)
        self.aliases = aliases

    def name(self, name: ast.Name) -> ast.Name:
        return name

    def reference(self, name: ast.Name, bound: frozenset[str]) -> ast.Name:
        head, dot, rest = name.id.partition(".")
        found = self.aliases.get(head) if name.id not in bound else None
        return name if found is None else ast.replaced(name, id=found + dot + rest)

    def section(self, ref: ast.SectionRef, ports) -> ast.SectionRef:
        return ref


# the statements whose expressions may name a copy of a repetition
_ALIASED = (ast.ParamDecl, ast.LetDecl, ast.DimDecl, ast.OutputDecl, ast.FnDecl, ast.BlockDecl)


def _spine(body: list[ast.Statement], where) -> ast.ChainDecl | None:
    """The instance's chain from its left port to its right one, with no sources: spliced into the outer chain."""
    left, right = where
    for statement in body:
        if (isinstance(statement, ast.ChainDecl) and statement.left is None and statement.right is None
                and statement.sections[0].label == left.label and statement.sections[-1].label == right.label
                and statement.name is None):
            return statement
    return None


def _declared(statement: ast.Statement) -> str | None:
    if isinstance(statement, (ast.ParamDecl, ast.LetDecl, ast.DimDecl, ast.OutputDecl, ast.FnDecl,
                              ast.BlockDecl)):
        return statement.name.id
    return None


def import_places(importer: str, search_path: Sequence[str], own_region: Path) -> list[tuple[Path, Path]]:
    """Where an import of `importer` looks, in order, each with the region it must stay inside: the importing
    file's directory (within `own_region`, the region that file was admitted under: the compilation root for
    the model), each `--path` and `$POGC_PATH` directory, and the block library (each its own region)."""
    own = Path(importer).parent if importer and not importer.startswith("<") else Path(".")
    variable = os.environ.get(SEARCH_PATH_VARIABLE, "")
    directories = [Path(d) for d in list(search_path) + [d for d in variable.split(os.pathsep) if d]]
    library = library_root()
    places = [(own, own_region)] + [(d, d) for d in directories]
    return places + ([(library, library)] if library is not None else [])


def read_bytes(path: Path, most: int) -> bytes:
    """At most `most` bytes of an imported file, as compose reads them unless told otherwise."""
    with open(path, "rb") as stream:
        return stream.read(most)


def compose(module: ast.Module, parser: Parser, search_path: tuple[str, ...] = (),
            overrides: Mapping[str, object] | None = None, limits: Limits = DEFAULT_LIMITS,
            root: str | None = None, read: Reader | None = None) -> Composed:
    """The module with its imports, subsystems, instances and repetitions expanded into plain statements.

    `root`: the directory the model's own relative imports may lead into (default: the model file's directory;
    the working directory for text without a file).  `read`: how an imported file's bytes are read, once the
    import rule admitted it (the language server gives the editor's text of an open file, and caches).  A
    `network` becomes its blocks and chains first (`pogc.network`), in this file and in every imported one."""
    module = lower_networks(module)
    if not any(isinstance(s, (ast.ImportDecl, ast.SubsystemDecl, ast.PortDecl, ast.EndDecl)) for s in
               module.statements) and not any(isinstance(b, ast.Repeated) for s in module.statements
                                              if isinstance(s, ast.ChainDecl) for b in s.blocks):
        return Composed(module, {})  # nothing to compose: the same module, untouched
    if root is None:
        root = str(Path(module.file).parent) if module.file and not module.file.startswith("<") else "."
    composer = _Composer(parser, search_path, overrides or {}, limits, Path(root), read)
    composer.loading.append((str(Path(module.file).resolve()), None))
    try:
        scope, top = composer.file_scope(module, library=False)
    except RecursionError:  # an import chain within a raised `import-depth` that Python's stack cannot hold
        raise PogError([Diagnostic("P613", "the imports are nested deeper than Python's stack allows", None,
                                   hints=("import the libraries side by side from one file rather than each "
                                          "from the last, or lower `--limit import-depth`",))]) from None
    for statement in top:
        name = _declared(statement) if not isinstance(statement, ast.InputDecl) else statement.name.id
        if name is not None and "." in name:
            composer.sink.error("P203", f"`{name}`: a dotted name belongs to an instance; declare plain names",
                                statement.span, "dotted name")
    if not composer.sink.items:
        composer.bound(top, scope)
    statements = composer.expand(top, scope) if not composer.sink.items else top
    if composer.sink.items:
        raise PogError(composer.sink.items, composer.sources)
    return Composed(ast.replaced(module, statements=tuple(statements)), composer.sources, tuple(composer.port_kinds),
                    tuple(composer.instances), tuple(composer.looked_at))


def check_port_kinds(composed: Composed, section_kind: Callable[[str], str | None]) -> None:
    """A port declared across or through, wired to a section that carries the other kind: P309 (both files)."""
    sink = DiagnosticSink()
    for port in composed.port_kinds:
        found = section_kind(port.section)
        if found is not None and found != port.kind:
            sink.error("P309", f"port ({port.port.section.label}) of `{port.instance.kind.id}` takes an {port.kind} "
                               f"variable, but instance `{port.instance.name.id}` is wired to section "
                               f"({port.section}), which carries a {found} one", port.instance.span,
                       "the other kind here", ["turn one kind into the other with a block between them (an "
                                               "elaboration block or a gyrator), or use another subsystem"],
                       [(f"declared {port.kind}", port.port.span)])
    sink.raise_if_any()

