"""`pogc lsp`: a Language Server over stdio (pygls), for editors (docs/editors.md).

What `pogc check` says, where the modeller types: diagnostics on open and on
every change (debounced), with the same codes, messages, spans, labels and
hints; hover (a block's state equation too), go to definition, references and
rename across imports, the outline and workspace symbols, completion, code
actions for the hints that have a mechanical fix, and formatting.  The server
reads the document's text as the editor holds it, and the files its imports
name as the editor holds them when they are open, else from disk, read again
only when they change and parsed once per text.  They go through the same
pipeline and limits as the command line: a hostile model gets the same
bounded treatment, and nothing in it runs.  A request whose handler fails
answers with an error; the server goes on.
"""

from __future__ import annotations

import asyncio
import errno
import os
import re
import stat
import sys
from collections import OrderedDict
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from lsprotocol import types
from pygls.exceptions import JsonRpcException
from pygls.lsp.server import LanguageServer

from pogc.compiler.model import Model
from pogc.compiler.pipeline import Imports, check_source
from pogc.front.framing import Frames
from pogc.ground import kinds
from pogc.ground.diagnostics import Diagnostic, PogError, Span, terminal_text
from pogc.ground.limits import DEFAULT_LIMITS, LIMIT_NAMES, Limits
from pogc.ground.reserved import reserved_names
from pogc.ground.resources import library_root
from pogc.report.view import md_code, md_text
from pogc.semantics import navigation
from pogc.semantics.compose import import_places
from pogc.semantics.expressions import BUILTIN_FUNCTIONS
from pogc.semantics.names import why_reserved
from pogc.source import ast
from pogc.source.formatter import format_source
from pogc.source.syntax import Reparser
from pogc.targets.state_space import equations

# Seconds after a change before its document is checked.  None is needed for a burst of keys to be one check:
# a check holds the event loop, the changes that arrive meanwhile are read after it, and each cancels the
# check its predecessor scheduled, so only the last of them is checked.
DEBOUNCE = 0.0
PARSED_KEPT = 64  # parsed texts of imported files kept (each by its name and text)
DISK_KEPT = 256  # files' bytes kept as read from disk
WORKSPACE_FILES = 2_000  # .pog files read for references, rename and workspace symbols, at most
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_.]*")
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_SUGGESTION = re.compile(r"did you mean (.*)\?")
_IMPORT_LINE = re.compile(r'^[ \t]*import[ \t]+"([^"\n]*)"[ \t]+as[ \t]+([A-Za-z_][A-Za-z0-9_]*)', re.MULTILINE)
_LIMIT_HINT = re.compile(r"--limit ([a-z-]+)=N")
_COMMON_UNITS = ("1", "s", "m", "kg", "A", "K", "mol", "N", "Pa", "J", "W", "V", "ohm", "F", "H", "C", "rad",
                 "Hz", "m/s", "m/s^2", "rad/s", "N*m", "N/m", "N*s/m", "kg*m^2", "m^2", "m^3", "m^3/s", "kg/s",
                 "m^3/Pa", "Pa*s/m^3", "Pa*s^2/m^3", "J/kg", "J/(kg*K)", "kPa", "bar", "l", "g", "ms", "min",
                 "mA", "mH", "uF", "rpm", "deg", "degC")
_DECLARED = (ast.DimDecl, ast.ParamDecl, ast.InputDecl, ast.OutputDecl, ast.LetDecl, ast.FnDecl, ast.BlockDecl,
             ast.ChainDecl, ast.SubsystemDecl)
_KIND_OF_WORD = {"dim": types.SymbolKind.Constant, "param": types.SymbolKind.Constant,
                 "input": types.SymbolKind.Variable, "output": types.SymbolKind.Property,
                 "let": types.SymbolKind.Variable, "fn": types.SymbolKind.Function, "block": types.SymbolKind.Class,
                 "chain": types.SymbolKind.Event, "subsystem": types.SymbolKind.Module,
                 "model": types.SymbolKind.Module, "import": types.SymbolKind.Namespace}

def _range(span: Span) -> types.Range:
    return types.Range(types.Position(span.line - 1, span.column - 1),
                       types.Position(span.end_line - 1, span.end_column - 1))


def _path_of(uri: str) -> str:
    from pygls.uris import to_fs_path

    return to_fs_path(uri) or uri


def _fixes(diagnostic: Diagnostic) -> dict:
    """What a code action can do for a diagnostic: the replacements its hints suggest, the limit it names."""
    found: dict = {}
    for hint in diagnostic.hints:
        suggestion = _SUGGESTION.search(hint)
        if suggestion:
            found.setdefault("replace", []).extend(re.findall(r"`([^`]+)`", suggestion.group(1)))
        limit = _LIMIT_HINT.search(hint)
        if limit and limit.group(1) in LIMIT_NAMES:
            found["limit"] = LIMIT_NAMES[limit.group(1)]
    return found


def to_lsp(diagnostic: Diagnostic, path: str, imported_at: types.Range | None = None) -> types.Diagnostic:
    """One of pogc's diagnostics for the document at `path`: its primary span there (or, when it is in a file
    this one imports, the import statement `imported_at`, else the first line, with its own position said in
    the message and given as related information), its labels as related information, its hints after its
    message, the mechanical fixes its hints name as its `data`."""
    here = diagnostic.span is not None and Path(diagnostic.span.file).resolve() == Path(path).resolve()
    where = _range(diagnostic.span) if here and diagnostic.span else (
        imported_at or types.Range(types.Position(0, 0), types.Position(0, 0)))
    # model text (a name, a doc string) in a message is escaped as the command line escapes it
    message = terminal_text(diagnostic.message)
    if diagnostic.span is not None and not here:
        message = f"{terminal_text(diagnostic.span.file)}:{diagnostic.span.line}:{diagnostic.span.column}: {message}"
    if diagnostic.label:
        message += f" ({terminal_text(diagnostic.label)})"
    message += "".join(f"\nhelp: {terminal_text(hint)}" for hint in diagnostic.hints)
    notes = list(diagnostic.notes)
    if diagnostic.span is not None and not here:
        notes.insert(0, ("where the imported file says it", diagnostic.span))
    related = [types.DiagnosticRelatedInformation(types.Location(Path(span.file).resolve().as_uri(), _range(span)),
                                                  terminal_text(note)) for note, span in notes]
    fixes = _fixes(diagnostic)
    if "replace" in fixes and not here:
        del fixes["replace"]  # the span is in another file
    return types.Diagnostic(range=where, message=message, severity=types.DiagnosticSeverity.Error,
                            code=diagnostic.code, source="pogc", related_information=related or None,
                            data=fixes or None)


@dataclass(frozen=True)
class Settings:
    """What `pogc lsp`'s command line says, as for every command: where imports look, how far they may lead,
    the limits."""

    search_path: tuple[str, ...] = ()
    root: str | None = None
    limits: Limits = DEFAULT_LIMITS


@dataclass(frozen=True)
class Checked:
    """One check of a document: its diagnostics, its model when it compiled, the files it read."""

    diagnostics: list[types.Diagnostic]
    model: Model | None
    read: frozenset[str]


def check_document(text: str, path: str, settings: Settings = Settings(), imports: Imports | None = None) -> Checked:
    """What `pogc check` finds in the text of `path` (a model, or a library of subsystems), as LSP records."""
    try:
        found = check_source(text, path, None, settings.limits, settings.search_path, settings.root, units="check",
                             imports=imports)
    except PogError as error:
        read = frozenset(str(Path(f).resolve()) for f in error.sources if not f.startswith("<"))
        imports_at = _import_ranges(text, path, settings.search_path)
        found_lsp: list[types.Diagnostic] = []
        for d in error.diagnostics:
            other = Path(d.span.file).resolve() if d.span is not None else None
            shown = to_lsp(d, path, imports_at.get(str(other)) if other is not None else None)
            # an error in a library placed by 4 instances is one error, said once at its import
            if not any(_same(shown, earlier) for earlier in found_lsp):
                found_lsp.append(shown)
        return Checked(found_lsp, None, read)
    if isinstance(found, Model):
        read = frozenset(str(Path(f).resolve()) for f in found.looked_at if os.path.exists(f))
        return Checked([], found, read)
    return Checked([], None, frozenset())


def _same(a: types.Diagnostic, b: types.Diagnostic) -> bool:
    return (a.code, a.message, a.range) == (b.code, b.message, b.range)


def _import_ranges(text: str, path: str, search_path: tuple[str, ...] = ()) -> dict[str, types.Range]:
    """Each file this document's imports may name, with the range of its import statement: the path resolved
    in each place compose looks (`import_places`: beside the document, the search path, the block library)."""
    found: dict[str, types.Range] = {}
    lines = text.split("\n")
    places = [place for place, _ in import_places(path, search_path, Path(path).parent)]
    for match in _IMPORT_LINE.finditer(text):
        line = text.count("\n", 0, match.start())
        start = len(lines[line]) - len(lines[line].lstrip())
        where = types.Range(types.Position(line, start), types.Position(line, len(lines[line].rstrip())))
        for place in places:
            try:
                found.setdefault(str((place / match.group(1)).resolve()), where)
            except (OSError, RuntimeError, ValueError):
                continue
    return found


def _word_at(text: str, position: types.Position) -> str:
    lines = text.splitlines()
    if position.line >= len(lines):
        return ""
    line = lines[position.line]
    for match in _WORD.finditer(line):
        if match.start() <= position.character <= match.end():
            return match.group()
    return ""


def _source_of(text: str, span: Span) -> str:
    lines = text.splitlines()
    if span.line == span.end_line:
        return lines[span.line - 1][span.column - 1:span.end_column - 1]
    return "\n".join([lines[span.line - 1][span.column - 1:], *lines[span.line:span.end_line - 1],
                      lines[span.end_line - 1][:span.end_column - 1]])


def symbols_of(module: ast.Module | None) -> list[types.DocumentSymbol]:
    """The outline: each declaration, a subsystem's inside it."""
    if module is None:
        return []

    def symbol(declaration, children=()):
        name = declaration.name.id
        detail = getattr(declaration, "doc", "") or None
        return types.DocumentSymbol(name=name, kind=_KIND_OF_WORD[ast.keyword_of(declaration)],
                                    range=_range(declaration.span), selection_range=_range(declaration.name.span),
                                    detail=detail, children=list(children) or None)

    found: list[types.DocumentSymbol] = []
    inside: tuple[ast.SubsystemDecl, list] | None = None  # the statements up to `end` are a subsystem's
    for statement in module.statements:
        if isinstance(statement, ast.SubsystemDecl):
            inside = (statement, [])
        elif isinstance(statement, ast.EndDecl) and inside is not None:
            found.append(symbol(inside[0], inside[1]))
            inside = None
        elif isinstance(statement, _DECLARED) and getattr(statement, "name", None) is not None:
            (inside[1] if inside is not None else found).append(symbol(statement))
    if inside is not None:
        found.append(symbol(inside[0], inside[1]))
    return found


def _snippet(kind: kinds.Kind) -> str:
    """`dynamic(${1:L}, ${2:R})`: the kind's positional arguments as the editor's placeholders."""
    arguments = ", ".join(f"${{{k}:{name}}}" for k, name in enumerate(kind.positional or kind.required, 1))
    return f"{kind.name}({arguments})"


def _subsystem_snippet(name: str, declaration: ast.SubsystemDecl) -> str:
    arguments = ", ".join(f"{p.id} = ${{{k}:{p.id}}}" for k, (p, _, _) in enumerate(declaration.params, 1))
    return f"{name}({arguments})"


def formatting_of(text: str) -> list[types.TextEdit] | None:
    try:
        formatted = format_source(text)
    except PogError:
        return None  # the diagnostics say why
    if formatted == text:
        return []
    lines = text.split("\n")
    end = types.Position(len(lines) - 1, len(lines[-1]))
    return [types.TextEdit(types.Range(types.Position(0, 0), end), formatted)]


def state_rows(model: Model, block: str) -> list[str]:
    """The derived state equations a block's states take part in: its own rows (`L_i*Q_in' = ...`)."""
    # its own state, its elements (`Q_i[2]`), an instance's states (`t1.p`) and a repeated one's (`cell_3.i`)
    own = re.compile(re.escape(block) + r"(\[|\.|_\d+\.|$)")
    mine = [k for k, state in enumerate(model.states) if own.match(state)]
    if not mine:
        return []
    lines = equations(model)
    return [lines[k] for k in mine if k < len(lines)]


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("pogc")
    except PackageNotFoundError:
        return "unknown"


class Files:
    """The texts the server reads: an open document's as the editor holds it, another file's from disk, read
    again only when its size or time changed; each text parsed once (by name and text), and a new text of a
    file only in its statements that changed (`syntax.Reparser`)."""

    def __init__(self, open_text, limits):
        self.open_text = open_text  # resolved path -> the editor's text, or None
        self.limits = limits  # -> the limits now in force
        self.disk: dict[str, tuple[tuple[int, ...], bytes]] = {}
        self.parsed: OrderedDict[tuple[str, str], ast.Module | PogError] = OrderedDict()
        self.reparser = Reparser(limits())  # a keystroke's text: only its changed statements parsed again
        self.last_good: dict[str, ast.Module] = {}  # by name: the last text of it that parsed
        self.reads = 0  # files read from disk (tests count them)

    def read(self, path: Path, most: int) -> bytes:
        """At most `most` bytes of a regular file (a FIFO or a device is never opened: it would block), kept
        while its stamp holds.  The stamp is what the kernel changes on every write, the change time and the
        inode with the size and modification time: a file rewritten with the same size and a restored
        modification time still changes its change time, which no user can set."""
        key = str(path.resolve())
        held = self.open_text(key)
        if held is not None:
            return held.encode("utf-8")[:most]
        status = os.stat(key)
        if not stat.S_ISREG(status.st_mode):
            raise OSError(errno.EINVAL, "not a regular file", key)
        stamp = (status.st_mtime_ns, status.st_ctime_ns, status.st_size, status.st_ino, status.st_dev)
        kept = self.disk.get(key)
        if kept is None or kept[0] != stamp or len(kept[1]) > most:
            # O_NONBLOCK: a regular file swapped for a FIFO between the stat and the open does not block
            handle = os.open(key, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
            with os.fdopen(handle, "rb") as stream:
                if not stat.S_ISREG(os.fstat(stream.fileno()).st_mode):
                    raise OSError(errno.EINVAL, "not a regular file", key)
                self.reads += 1
                kept = (stamp, stream.read(most))
            self.disk[key] = kept
            while len(self.disk) > DISK_KEPT:
                self.disk.pop(next(iter(self.disk)))
        return kept[1][:most]

    def parse(self, text: str, name: str) -> ast.Module:
        key = (name, text)
        found = self.parsed.get(key)
        if found is None:
            if self.reparser.limits != self.limits():
                self.reparser = Reparser(self.limits())
            try:
                found = self.reparser.parse(text, name)
            except PogError as error:
                found = error
            self.parsed[key] = found
            while len(self.parsed) > PARSED_KEPT:
                self.parsed.popitem(last=False)
        self.parsed.move_to_end(key)
        if isinstance(found, PogError):
            raise PogError(found.diagnostics, found.sources, found.omitted)
        self.last_good[name] = found
        return found

    def document(self, text: str, name: str) -> ast.Module | None:
        """A document's module for navigation and completion: its text's, or while it does not parse (half
        typed) the last text of it that did."""
        try:
            return self.parse(text, name)
        except PogError:
            return self.last_good.get(name)

    def imports(self) -> Imports:
        return Imports(self.parse, self.read)

    def module(self, path: str) -> ast.Module | None:
        """A file's module for navigation: its open text or its text on disk; None when it cannot be read."""
        try:
            data = self.read(Path(path), self.limits().source_size + 1)
            if len(data) > self.limits().source_size:
                return None
            return self.document(data.decode("utf-8"), path)
        except (OSError, UnicodeDecodeError):
            return None


class Workspace:
    """The server's view of the files: what an import names, which files a rename or a search reads."""

    def __init__(self, files: Files, settings: Settings):
        self.files = files
        self.settings = settings
        self.roots: list[Path] = []

    def loader(self, decl: ast.ImportDecl, importer: str) -> tuple[str, ast.Module] | None:
        """The file an import names, looked for where compose looks (`import_places`), by the import rule's
        shape (a relative path to a regular `.pog` file inside the region of the place it is found in); only
        parsed, never run."""
        if os.path.isabs(decl.path) or decl.path.startswith("~") or not decl.path.endswith(".pog"):
            return None
        own_region = Path(self.settings.root) if self.settings.root else Path(importer).parent
        for place, region in import_places(importer, self.settings.search_path, own_region):
            candidate = place / decl.path
            try:
                if not candidate.exists():
                    continue
                found = candidate.resolve()
                if not found.is_relative_to(region.resolve()) or not stat.S_ISREG(found.stat().st_mode):
                    return None
            except (OSError, RuntimeError):
                return None
            module = self.files.module(str(found))
            return (str(found), module) if module is not None else None
        return None

    def index(self) -> navigation.Index:
        return navigation.Index(self.loader)

    def occurrences(self, path: str, index: navigation.Index | None = None) -> list[navigation.Occurrence]:
        module = self.files.module(path)
        if module is None:
            return []
        return navigation.occurrences(index or self.index(), path, module)

    def paths(self, open_paths: list[str]) -> list[str]:
        """The files a search reads: the open documents, then the `.pog` files under the workspace's folders,
        the search path and the block library (hidden directories and node_modules left out), at most
        WORKSPACE_FILES of them."""
        found = dict.fromkeys(open_paths)
        library = library_root()
        for root in [*self.roots, *map(Path, self.settings.search_path), *([library] if library else [])]:
            for directory, subdirectories, names in os.walk(root):
                subdirectories[:] = sorted(d for d in subdirectories if not d.startswith(".") and d != "node_modules")
                for name in sorted(names):
                    path = _inside(Path(directory) / name, root) if name.endswith(".pog") else None
                    if path is not None:
                        found.setdefault(path)
                        if len(found) >= WORKSPACE_FILES:
                            return list(found)
        return list(found)


def _inside(path: Path, root: Path) -> str | None:
    """A file a search may read, as the import rule has it: a regular file that stays inside the folder it was
    found under once symbolic links are followed (a link to a file elsewhere is not the workspace's)."""
    try:
        found = path.resolve()
        if found.is_relative_to(root.resolve()) and stat.S_ISREG(found.stat().st_mode):
            return str(found)
    except (OSError, RuntimeError, ValueError):
        pass
    return None


def _location(span: Span, path: str) -> types.Location:
    return types.Location(Path(path).as_uri(), _range(span))


def _fenced(text: str, language: str = "") -> str:
    """A Markdown code block that no run of backticks in the text can close."""
    fence = "`" * max(3, 1 + max((len(run) for run in re.findall(r"`+", text)), default=0))
    return f"{fence}{language}\n{text}\n{fence}"


def _hover_markdown(statement: ast.Statement, text: str, word: str, rows: list[str],
                    notes: Sequence[str] = ()) -> str:
    """The hover of a declaration; the model's text in it (the statement, its unit, its doc) stays text."""
    written = _source_of(text, statement.span) if text else ""
    kind = ast.keyword_of(statement)
    parts = [f"**{kind}** {md_code(word)}"] + ([_fenced(written, "pog")] if written else [])
    unit = getattr(statement, "unit", "")
    if unit:
        parts.append(f"unit: {md_code(unit)}")
    doc = getattr(statement, "doc", "")
    if doc:
        parts.append(md_text(doc))
    parts.extend(notes)
    if rows:
        parts.append("state equation" + ("s" if len(rows) > 1 else "") + ":\n\n" + _fenced("\n".join(rows)))
    return "\n\n".join(parts)


def _kind_hover(word: str) -> str:
    kind = kinds.KINDS[word]
    return f"**block kind** `{word}`\n\n{kind.doc}\n\n```pog\n{kind.example.strip()}\n```"


def _bound_hover(word: str) -> str:
    """`delta` and `q`, the names a kind's argument binds (inside `law`, `energy`): what they stand for."""
    bound = [(kind.name, argument) for kind in kinds.KINDS.values() for argument in kind.arguments
             if argument.binds == word]
    if not bound:
        return ""
    inside = ", ".join(f"`{argument.name}` of `{kind}`" for kind, argument in bound)
    return f"**bound name** `{word}`, inside {inside}\n\n" + md_text(bound[0][1].doc)


def _section_hover(model: Model | None, label: str, top: bool) -> str:
    """A power section: its kind and the blocks on each side, from the document's last check that compiled."""
    label = label.removeprefix("(").removesuffix(")")  # the symbol is named as written, `(2)`
    text = f"**section** `({label})`: a power section, the pair of signals whose product is the power there"
    if model is None or not top:
        return text
    try:
        section = model.graph.section(label)
    except KeyError:
        return text
    sides = [", ".join(f"`{model.graph.element(e).name}`" for e in ids) or "nothing" for ids in
             (section.left, section.right)]
    kind = f"; its upper signal is the {section.kind} one" if section.kind else ""
    return f"{text}{kind}\n\nbetween {sides[0]} (left) and {sides[1]} (right), {section.dim} wide"


def _in_si(model: Model, name: str) -> list[str]:
    """A parameter's default in SI units, where its unit converts (`1 [mH]` is 0.001)."""
    bound = model.value_bounds.get(name)
    record = next((p for p in model.param_records if p.name == name), None)
    if bound is None or record is None or (bound.factor, bound.offset) == (1.0, 0.0):
        return []
    return [f"default in SI units: {float(record.default) * bound.factor + bound.offset:.6g}"]


def _declaration(module: ast.Module, symbol: navigation.Symbol) -> ast.Statement | None:
    for scope, statement in navigation.scoped_statements(module):
        name = getattr(statement, "name", None)
        if (isinstance(name, ast.Name) and name.id == symbol.name and scope == symbol.scope
                and ast.keyword_of(statement) == symbol.kind):
            return statement
        if isinstance(statement, ast.SubsystemDecl) and statement.name.id == symbol.scope:
            for param, default, attribute in statement.params:
                if param.id == symbol.name and symbol.kind == "param":
                    return ast.ParamDecl(param, attribute, default, "", "", param.span)
        if isinstance(statement, ast.ImportDecl) and statement.alias.id == symbol.name and symbol.kind == "import":
            return statement
        if isinstance(statement, ast.NetworkDecl) and symbol.kind == "block" and scope == symbol.scope:
            for item in statement.items:  # a network's element is its block (pogc.network), shown as one
                if isinstance(item, ast.NetworkElement) and item.name.id == symbol.name:
                    return ast.BlockDecl(item.name, item.dims, item.kind, item.args, item.unit, item.doc, item.span,
                                         item.unit_span)
    return None


def _completion_context(text: str, position: types.Position) -> tuple[str, str]:
    """What is being typed: ("import", what is written) inside `import "`, ("unit", ...) inside `[...]` after a
    value, ("member", namespace) after `ns.`, ("kind", ...) after `block NAME:`, ("chain", ...) inside a chain,
    ("constant", ...) in a dim's or a parameter's value, ("expression", ...) in another declaration's value,
    else ("name", ...)."""
    lines = text.splitlines()
    line = lines[position.line][:position.character] if position.line < len(lines) else ""
    written = re.match(r'\s*import\s+"([^"]*)$', line)
    if written:
        return "import", written.group(1)
    member = re.search(r"([A-Za-z_][A-Za-z0-9_]*)\.([A-Za-z0-9_]*)$", line)
    if member:
        return "member", member.group(1)
    if re.match(r"\s*block\s+[A-Za-z_][A-Za-z0-9_]*\s*(\[[^\]]*\])?\s*:\s*[A-Za-z0-9_]*$", line):
        return "kind", ""
    bracket = line.rfind("[")
    if bracket >= 0 and "]" not in line[bracket:] and re.search(r"[\w)\"]\s+$", line[:bracket]):
        return "unit", ""
    declared = re.match(r"\s*(dim|param|let|output|input)\b[^=]*=", line)
    if declared and '"' not in line[declared.end():]:
        return ("constant" if declared.group(1) in ("dim", "param") else "expression"), ""
    before = "\n".join(lines[:position.line] + [line])
    opened = before.rfind("{")
    if re.match(r"\s*chain\b", line) or (opened >= 0 and "}" not in before[opened:]
                                         and re.search(r"\bchain\b[^{}]*$", before[:opened])):
        return "chain", ""
    return "name", ""


_MOST_LISTED = 500  # entries of one folder an import's completion lists
# the semantic token types the server sends, and what each kind of name is sent as
SEMANTIC_TYPES = ("variable", "parameter", "property", "function", "namespace", "event", "enumMember", "type",
                  "macro")
SEMANTIC_MODIFIERS = ("declaration",)
_TOKEN_OF = {"block": "variable", "param": "parameter", "dim": "parameter", "input": "property", "fn": "function",
             "subsystem": "namespace", "import": "namespace", "output": "event", "section": "enumMember",
             "let": "macro"}


def _encoded(found: list[tuple[Span, int, int]]) -> list[int]:
    """Tokens as LSP encodes them: five numbers each, relative to the token before (one-line spans only)."""
    data: list[int] = []
    line = column = 0
    tokens = sorted({(span.line - 1, span.column - 1, span.end_column - span.column, kind, modifiers)
                     for span, kind, modifiers in found
                     if span.line == span.end_line and span.end_column > span.column})
    for this_line, this_column, length, kind, modifiers in tokens:
        if data and (this_line, this_column) == (line, column):
            continue  # one token per place: tokens may not overlap
        data += [this_line - line, this_column - column if this_line == line else this_column, length, kind,
                 modifiers]
        line, column = this_line, this_column
    return data


# what may stand in an expression, by the kind of the name (no block kinds, chains, outputs or the model)
_IN_EXPRESSIONS = ("param", "dim", "input", "block", "let", "fn")
_IN_CONSTANTS = ("param", "dim", "fn")


def _kind_items() -> list[types.CompletionItem]:
    return [types.CompletionItem(label=name, kind=types.CompletionItemKind.Class, detail=kind.doc,
                                 insert_text=_snippet(kind), insert_text_format=types.InsertTextFormat.Snippet)
            for name, kind in sorted(kinds.KINDS.items())]


def _names(table: navigation.FileTable | None, scopes: tuple[str, ...],
           kinds_of: tuple[str, ...] | None) -> list[types.CompletionItem]:
    """The names of these kinds (None: of any) in these scopes: the file's, the subsystem the cursor is in."""
    items: list[types.CompletionItem] = []
    for scope in dict.fromkeys(scopes):
        found = table.scopes.get(scope) if table is not None else None
        for name, symbol in (found.symbols.items() if found is not None else ()):
            if kinds_of is None or symbol.kind in kinds_of:
                kind = (types.CompletionItemKind.Module if symbol.kind in ("import", "subsystem") else
                        types.CompletionItemKind.Function if symbol.kind == "fn" else types.CompletionItemKind.Variable)
                items.append(types.CompletionItem(label=name, kind=kind, detail=symbol.kind))
    return items


def _argument_items(signature: tuple[types.SignatureInformation, list[str]], inside: str
                    ) -> list[types.CompletionItem]:
    """Inside `dynamic(` or `mech.dc_motor(`: its arguments not yet written (`inside`: what follows the `(`),
    as `NAME = `."""
    given = {m.group(1) for piece in _top_level_split(inside)
             if (m := re.match(r"\s*([A-Za-z_][A-Za-z0-9_]*)\s*=", piece))}
    information, names = signature
    docs = [p.documentation for p in information.parameters or ()]
    return [types.CompletionItem(label=f"{name} =", kind=types.CompletionItemKind.Property,
                                 detail=doc if isinstance(doc, str) else None, insert_text=f"{name} = ",
                                 sort_text=f"0{k:03d}")
            for k, (name, doc) in enumerate(zip(names, docs + [None] * len(names))) if name not in given]


def _expression_items(table: navigation.FileTable | None, scopes: tuple[str, str], law: bool,
                      constant: bool = False) -> list[types.CompletionItem]:
    """The names an expression may read: the model's (a constant one's: parameters, dims and fns), `pi` and
    the built-in functions, `t` where time may be read, a law's `delta` and an energy's `q`."""
    items = _names(table, scopes, _IN_CONSTANTS if constant else _IN_EXPRESSIONS)
    items += [types.CompletionItem(label=name, kind=types.CompletionItemKind.Function, detail="built-in")
              for name in sorted(BUILTIN_FUNCTIONS)]
    items.append(types.CompletionItem(label="pi", kind=types.CompletionItemKind.Constant, detail="built-in"))
    if not constant:
        items.append(types.CompletionItem(label="t", kind=types.CompletionItemKind.Variable, detail="time [s]"))
    if law:
        items += [types.CompletionItem(label=name, kind=types.CompletionItemKind.Variable, detail=what)
                  for name, what in (("delta", "a law's input"), ("q", "an energy's state"))]
    return items


def _in_law(inside: str) -> bool:
    """The cursor is in a `law = ...` or an `energy = ...` argument, where `delta` and `q` are bound."""
    return bool(re.match(r"\s*(law|energy)\s*=", _top_level_split(inside)[-1]))


def _enclosing_subsystem(text: str, line: int) -> str:
    """The subsystem whose body holds the line, or "" at the top level."""
    inside = ""
    for written in text.splitlines()[:line + 1]:
        opened = re.match(r"\s*subsystem\s+([A-Za-z_][A-Za-z0-9_]*)", written)
        if opened:
            inside = opened.group(1)
        elif re.match(r"\s*end\b", written):
            inside = ""
    return inside


def _open_call(text: str, position: types.Position) -> tuple[str, str] | None:
    """The call the cursor is inside on its line (`fluid.pipe`, and what is written after its `(`), or None."""
    lines = text.splitlines()
    line = lines[position.line][:position.character] if position.line < len(lines) else ""
    depth = 0
    for k in range(len(line) - 1, -1, -1):
        if line[k] == ")":
            depth += 1
        elif line[k] == "(":
            if depth == 0:
                name = re.search(r"([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)?)\s*$", line[:k])
                return (name.group(1), line[k + 1:]) if name else None
            depth -= 1
    return None


def _top_level_split(inside: str) -> list[str]:
    """What is written after a call's `(`, split at its own commas (not those of a nested call or matrix)."""
    pieces, depth, start = [], 0, 0
    for k, character in enumerate(inside):
        depth += {"(": 1, "[": 1, ")": -1, "]": -1}.get(character, 0)
        if character == "," and depth == 0:
            pieces.append(inside[start:k])
            start = k + 1
    return pieces + [inside[start:]]


class Session:
    """One editor's session: the last check of each document, the caches, the limits now in force."""

    def __init__(self, ls: LanguageServer, settings: Settings):
        self.ls = ls
        self.settings = settings
        self.pending: dict[str, asyncio.Task] = {}
        self.checked: dict[str, Checked] = {}
        self.files = Files(self.open_text, lambda: self.settings.limits)
        self.workspace = Workspace(self.files, settings)

    # ---- documents and diagnostics ----------------------------------------------------

    def text(self, uri: str) -> str:
        return self.ls.workspace.get_text_document(uri).source  # a document never opened: an error response

    @staticmethod
    def path(uri: str) -> str:
        return str(Path(_path_of(uri)).resolve())

    def open_paths(self) -> dict[str, str]:
        return {self.path(uri): uri for uri in self.ls.workspace.text_documents}

    def open_text(self, path: str) -> str | None:
        uri = self.open_paths().get(path)
        return self.text(uri) if uri is not None else None

    def publish(self, uri: str) -> None:
        document = self.ls.workspace.get_text_document(uri)
        try:
            found = check_document(document.source, self.path(uri), self.settings, self.files.imports())
        except Exception as error:  # noqa: BLE001 - said to the editor, and the server goes on
            found = Checked([types.Diagnostic(range=types.Range(types.Position(0, 0), types.Position(0, 0)),
                                              message=f"pogc failed on this file: {type(error).__name__}: {error}",
                                              severity=types.DiagnosticSeverity.Error, source="pogc")], None,
                            frozenset())
        self.checked[uri] = found
        self.ls.text_document_publish_diagnostics(types.PublishDiagnosticsParams(
            uri=uri, diagnostics=found.diagnostics, version=document.version))

    def importers_of(self, uri: str) -> list[str]:
        """The other open documents whose last check read this one: they see its new text."""
        path = self.path(uri)
        return [other for other, seen in self.checked.items() if other != uri and path in seen.read
                and other in self.ls.workspace.text_documents]

    async def later(self, uri: str) -> None:
        await asyncio.sleep(DEBOUNCE)
        self.publish(uri)
        for other in self.importers_of(uri):
            self.publish(other)

    def schedule(self, uri: str) -> None:
        self.forget_finished()
        if uri in self.pending:
            self.pending[uri].cancel()
        self.pending[uri] = asyncio.get_running_loop().create_task(self.later(uri))

    def forget_finished(self) -> None:
        """Drop the finished futures pygls keeps of notifications (each under a fresh id, never removed: 2 MB a
        thousand edits).  A request's is removed when it is answered; a finished one is nobody's."""
        futures = getattr(self.ls.protocol, "_request_futures", None)
        if isinstance(futures, dict) and len(futures) > 64:
            for key in [key for key, future in futures.items() if future.done()]:
                futures.pop(key, None)

    def closed(self, uri: str) -> None:
        self.checked.pop(uri, None)
        self.ls.text_document_publish_diagnostics(types.PublishDiagnosticsParams(uri=uri, diagnostics=[]))

    def initialized(self) -> None:
        roots = [Path(_path_of(folder.uri)) for folder in self.ls.workspace.folders.values()]
        if not roots and self.ls.workspace.root_path:
            roots = [Path(self.ls.workspace.root_path)]
        self.workspace.roots = roots

    # ---- names ----------------------------------------------------------------------

    def under(self, uri: str, position: types.Position) -> tuple[str, navigation.Occurrence | None]:
        self.text(uri)
        path = self.path(uri)
        found = navigation.at(self.workspace.occurrences(path), position.line + 1, position.character + 1)
        return path, found

    def semantic_tokens(self, uri: str) -> types.SemanticTokens:
        """Each name coloured by what it is (`SEMANTIC_TYPES`, `_TOKEN_OF`): states, parameters, inputs, lets,
        functions, subsystems and namespaces, outputs, sections and the block kinds; a declaration marked."""
        self.text(uri)
        path = self.path(uri)
        module = self.files.module(path)
        found = [(o.span, SEMANTIC_TYPES.index(_TOKEN_OF[o.symbol.kind]), int(o.declares))
                 for o in self.workspace.occurrences(path) if o.symbol.kind in _TOKEN_OF and o.span.file == path]
        for _, statement in navigation.scoped_statements(module) if module is not None else ():
            if isinstance(statement, ast.BlockDecl) and statement.kind.id in kinds.KINDS:
                found.append((statement.kind.span, SEMANTIC_TYPES.index("type"), 0))
        return types.SemanticTokens(data=_encoded(found))

    def declaration_of(self, symbol: navigation.Symbol) -> navigation.Occurrence | None:
        return next((o for o in self.workspace.occurrences(symbol.file) if o.symbol == symbol and o.declares), None)

    def uses_of(self, symbol: navigation.Symbol,
                declarations: bool = True) -> Iterator[tuple[str, navigation.Occurrence]]:
        index = self.workspace.index()
        for path in self.workspace.paths(list(self.open_paths())):
            for occurrence in self.workspace.occurrences(path, index):
                if occurrence.symbol == symbol and (declarations or not occurrence.declares):
                    yield path, occurrence

    def hover(self, uri: str, position: types.Position) -> types.Hover | None:
        path, found = self.under(uri, position)
        last = self.checked.get(uri)
        model = last.model if last is not None else None
        if found is None:
            word = _word_at(self.text(uri), position)
            shown = _kind_hover(word) if word in kinds.KINDS else _bound_hover(word)
            return types.Hover(types.MarkupContent(types.MarkupKind.Markdown, shown)) if shown else None
        symbol = found.symbol
        if symbol.kind == "section":
            return types.Hover(types.MarkupContent(types.MarkupKind.Markdown,
                                                   _section_hover(model, symbol.name, not symbol.scope)))
        module = self.files.module(symbol.file)
        statement = _declaration(module, symbol) if module is not None else None
        if statement is None:
            return None
        rows = state_rows(model, symbol.name) if (model is not None and symbol.kind == "block"
                                                   and symbol.file == path and not symbol.scope) else []
        notes = _in_si(model, symbol.name) if (model is not None and symbol.kind == "param" and symbol.file == path
                                               and not symbol.scope) else []
        source = self.open_text(symbol.file)
        if source is None:
            source = self.files.read(Path(symbol.file), self.settings.limits.source_size + 1).decode("utf-8",
                                                                                                     "replace")
        return types.Hover(types.MarkupContent(types.MarkupKind.Markdown,
                                               _hover_markdown(statement, source, symbol.name, rows, notes)))

    def definition(self, uri: str, position: types.Position) -> types.Location | None:
        _, found = self.under(uri, position)
        if found is None:
            return None
        declared = found if found.declares else self.declaration_of(found.symbol)
        return _location(declared.span, found.symbol.file) if declared is not None else None

    def references(self, uri: str, position: types.Position, declarations: bool) -> list[types.Location]:
        _, found = self.under(uri, position)
        if found is None:
            return []
        return [_location(o.span, path) for path, o in self.uses_of(found.symbol, declarations)]

    def prepare_rename(self, uri: str, position: types.Position) -> types.Range | None:
        _, found = self.under(uri, position)
        if found is None or found.symbol.kind in _NOT_RENAMED:
            return None
        return _range(found.span)

    def rename(self, uri: str, position: types.Position, new: str) -> types.WorkspaceEdit:
        """The edits of a rename, or a refusal (a JSON-RPC error with pogc's message) where `pogc check` would
        refuse the renamed model: not a name (P203), a reserved one (P203), one its scope has (P202)."""
        _, found = self.under(uri, position)
        if found is None or found.symbol.kind in _NOT_RENAMED:
            raise Refused("only a declared name can be renamed (not a section label, a kind or a built-in)")
        if not _IDENTIFIER.fullmatch(new):
            raise Refused(f"`{terminal_text(new)}` is not a name: a letter or `_`, then letters, digits and `_`")
        owner = why_reserved(new, reserved_names())
        if owner is not None:
            raise Refused(f"`{new}` is reserved by {owner}: pick another name")
        if new != found.symbol.name and self.taken(found.symbol, new):
            raise Refused(f"`{new}` is already declared where `{found.symbol.name}` is: the renamed model would have "
                          "two of it (P202); pick another name")
        changes: dict[str, list[types.TextEdit]] = {}
        for path, occurrence in self.uses_of(found.symbol):
            changes.setdefault(Path(path).as_uri(), []).append(types.TextEdit(_range(occurrence.span), new))
        return types.WorkspaceEdit(changes=changes)

    def taken(self, symbol: navigation.Symbol, name: str) -> bool:
        """Whether `name` is declared in the scope of `symbol` (or is an import's namespace there)."""
        module = self.files.module(symbol.file)
        if module is None:
            return False
        table = self.workspace.index().table(symbol.file, module)
        scope = table.scopes.get(symbol.scope)
        return (scope is not None and name in scope.symbols) or (not symbol.scope and name in table.aliases)

    def workspace_symbols(self, query: str) -> list[types.SymbolInformation]:
        index = self.workspace.index()
        found = []
        for path in self.workspace.paths(list(self.open_paths())):
            for occurrence in self.workspace.occurrences(path, index):
                symbol = occurrence.symbol
                if occurrence.declares and symbol.kind != "section" and query.lower() in symbol.name.lower():
                    found.append(types.SymbolInformation(
                        location=_location(occurrence.span, path), name=symbol.name,
                        kind=_KIND_OF_WORD.get(symbol.kind, types.SymbolKind.Variable),
                        container_name=symbol.scope or Path(path).name))
        return found

    # ---- completion and code actions ------------------------------------------------------

    def completion(self, uri: str, position: types.Position) -> list[types.CompletionItem]:
        """What may stand where the cursor is (`_completion_context`): a file to import, a unit, a namespace's
        subsystems, a block kind, a call's named arguments and the names its values may read, the names of an
        expression (a constant one in a dim's or a parameter's), or anything a statement may name."""
        text = self.text(uri)
        path = self.path(uri)
        context, written = _completion_context(text, position)
        if context == "unit":
            return [types.CompletionItem(label=unit, kind=types.CompletionItemKind.Unit) for unit in _COMMON_UNITS]
        if context == "import":
            return self.importable(path, written)
        module = self.files.document(text, path)
        index = self.workspace.index()
        table = index.table(path, module) if module is not None else None
        if context == "member":
            return self.members(text, path, written, table)
        scopes = ("", _enclosing_subsystem(text, position.line))
        if context == "kind":
            return _kind_items() + _names(table, scopes, ("subsystem", "import"))
        call = _open_call(text, position) if context != "chain" else None
        signature = self.signature_of(call[0], text, path) if call is not None else None
        if call is not None and signature is not None:
            return _argument_items(signature, call[1]) + _expression_items(table, scopes, _in_law(call[1]))
        if context in ("constant", "expression"):
            return _expression_items(table, scopes, False, constant=context == "constant")
        items: list[types.CompletionItem] = []
        if context == "chain" and module is not None:
            labels = {o.symbol.name for o in navigation.occurrences(index, path, module) if o.symbol.kind == "section"}
            items += [types.CompletionItem(label=label, kind=types.CompletionItemKind.Reference, detail="section")
                      for label in sorted(labels, key=lambda label: (len(label), label))]
            return items + _names(table, scopes, ("block", "input"))
        return items + _kind_items() + _names(table, tuple(table.scopes) if table is not None else (), None)

    def importable(self, path: str, written: str) -> list[types.CompletionItem]:
        """The `.pog` files an import may name from this file: beside it, on the search path, in the library."""
        folder, _, _ = written.rpartition("/")
        seen: dict[str, str] = {}
        itself = Path(path).resolve()
        for place, _ in import_places(path, self.settings.search_path, Path(path).parent):
            base = place / folder if folder else place
            try:
                entries = sorted(base.iterdir())[:_MOST_LISTED]
            except OSError:
                continue
            for entry in entries:
                relative = f"{folder}/{entry.name}" if folder else entry.name
                if entry.name.startswith(".") or relative in seen or entry.resolve() == itself:
                    continue
                if entry.is_dir():
                    seen[relative + "/"] = "folder"
                elif entry.suffix == ".pog":
                    seen[relative] = str(place)
        return [types.CompletionItem(label=name, kind=(types.CompletionItemKind.Folder if where == "folder" else
                                                       types.CompletionItemKind.File), detail=where)
                for name, where in seen.items() if name.startswith(written)]

    def members(self, text: str, path: str, namespace: str,
                table: navigation.FileTable | None) -> list[types.CompletionItem]:
        """After `ns.`: the subsystems of the file imported as `ns` (found by its import statement's text when
        the document, half typed, does not parse)."""
        if table is not None:
            imported = table.aliases.get(namespace, (None, None))[1]
            return self.subsystems_of(imported.file) if imported is not None else []
        for match in _IMPORT_LINE.finditer(text):
            if match.group(2) == namespace:
                where = Span.point(path, 1, 1)
                found = self.workspace.loader(ast.ImportDecl(match.group(1), ast.Name(namespace, where), where), path)
                return self.subsystems_of(found[0]) if found is not None else []
        return []

    def subsystems_of(self, path: str) -> list[types.CompletionItem]:
        module = self.files.module(path)
        return [types.CompletionItem(label=s.name.id, kind=types.CompletionItemKind.Module, detail=s.doc,
                                     insert_text=_subsystem_snippet(s.name.id, s),
                                     insert_text_format=types.InsertTextFormat.Snippet)
                for _, s in (navigation.scoped_statements(module) if module is not None else ())
                if isinstance(s, ast.SubsystemDecl)]

    # ---- signature help ---------------------------------------------------------------------

    def signature_help(self, uri: str, position: types.Position) -> types.SignatureHelp | None:
        """Inside `dynamic(`, `fluid.pipe(` or a local subsystem's `(`: its arguments, the one being typed
        active (the keyword written before the cursor, else the count of commas)."""
        text = self.text(uri)
        call = _open_call(text, position)
        if call is None:
            return None
        name, inside = call
        found = self.signature_of(name, text, self.path(uri))
        if found is None:
            return None
        signature, names = found
        pieces = _top_level_split(inside)
        keyword = re.match(r"\s*([A-Za-z_][A-Za-z0-9_]*)\s*=", pieces[-1])
        active = names.index(keyword.group(1)) if keyword and keyword.group(1) in names else len(pieces) - 1
        return types.SignatureHelp([signature], active_signature=0, active_parameter=min(active, len(names)))

    def signature_of(self, name: str, text: str,
                     path: str) -> tuple[types.SignatureInformation, list[str]] | None:
        """A kind's or a subsystem's signature (each parameter by its offsets in the label) and its names."""
        if name in kinds.KINDS:
            kind = kinds.KINDS[name]
            names, docs, written = list(kind.allowed), [a.doc for a in kind.arguments], list(kind.allowed)
            doc = kind.doc
        else:
            namespace, _, member = name.rpartition(".")
            declaration = self.subsystem_named(member, text, path, namespace)
            if declaration is None:
                return None
            names = [p.id for p, _, _ in declaration.params]
            docs, written, doc = [""] * len(names), [f"{n} = ..." for n in names], declaration.doc
        label, offsets = f"{name}(", []
        for k, piece in enumerate(written):
            label += ", " if k else ""
            offsets.append((len(label), len(label) + len(piece)))
            label += piece
        parameters = [types.ParameterInformation(offset, d or None) for offset, d in zip(offsets, docs)]
        return types.SignatureInformation(label + ")", doc or None, parameters), names

    def subsystem_named(self, name: str, text: str, path: str, namespace: str) -> ast.SubsystemDecl | None:
        """The subsystem `name` of the file imported as `namespace` (or of this document when none)."""
        if namespace:
            found = next((self.workspace.loader(ast.ImportDecl(m.group(1), ast.Name(namespace, Span.point(path, 1, 1)),
                                                               Span.point(path, 1, 1)), path)
                          for m in _IMPORT_LINE.finditer(text) if m.group(2) == namespace), None)
            module = found[1] if found is not None else None
        else:
            module = self.files.document(text, path)
        return next((s for _, s in (navigation.scoped_statements(module) if module is not None else ())
                     if isinstance(s, ast.SubsystemDecl) and s.name.id == name), None)

    def code_actions(self, uri: str, diagnostics: list[types.Diagnostic]) -> list[types.CodeAction | types.Command]:
        actions: list[types.CodeAction | types.Command] = []
        for diagnostic in diagnostics:
            fixes = diagnostic.data if isinstance(diagnostic.data, dict) else {}
            replacements = [r for r in fixes.get("replace", []) if isinstance(r, str)]
            for replacement in replacements:
                actions.append(types.CodeAction(
                    title=f"Replace with `{replacement}`", kind=types.CodeActionKind.QuickFix,
                    diagnostics=[diagnostic], is_preferred=len(replacements) == 1,
                    edit=types.WorkspaceEdit(changes={uri: [types.TextEdit(diagnostic.range, replacement)]})))
            field = fixes.get("limit")
            if isinstance(field, str) and field in LIMIT_NAMES.values():
                raised = getattr(self.settings.limits, field) * 10
                option = field.replace("_", "-")
                # a bare command, not a code action holding one: clients tell the two apart by their keys
                actions.append(types.Command(title=f"Check with --limit {option}={raised} (this session)",
                                             command=LIMIT_COMMAND, arguments=[field, raised]))
        return actions

    def raise_limit(self, arguments: list) -> None:
        field, value = (arguments + [None, None])[:2]
        if field not in LIMIT_NAMES.values() or not isinstance(value, int) or value <= 0:
            raise Refused(f"{LIMIT_COMMAND} takes a limit's name and a positive whole number")
        self.settings = replace(self.settings, limits=replace(self.settings.limits, **{field: value}))
        for uri in list(self.ls.workspace.text_documents):
            self.publish(uri)


class Refused(JsonRpcException):
    """A request pogc refuses, answered with its message (LSP's RequestFailed), never an internal error."""

    CODE = -32803


LIMIT_COMMAND = "pogc.limit"
_NOT_RENAMED = ("section", "model")


def server(settings: Settings = Settings()) -> LanguageServer:
    ls = LanguageServer("pogc", _version(), text_document_sync_kind=types.TextDocumentSyncKind.Full)
    session = Session(ls, settings)
    T = types

    ls.feature(T.INITIALIZED)(lambda params: session.initialized())
    ls.feature(T.TEXT_DOCUMENT_DID_OPEN)(lambda params: session.publish(params.text_document.uri))
    ls.feature(T.TEXT_DOCUMENT_DID_CHANGE)(lambda params: session.schedule(params.text_document.uri))
    ls.feature(T.TEXT_DOCUMENT_DID_SAVE)(lambda params: session.publish(params.text_document.uri))
    ls.feature(T.TEXT_DOCUMENT_DID_CLOSE)(lambda params: session.closed(params.text_document.uri))
    ls.feature(T.TEXT_DOCUMENT_HOVER)(lambda params: session.hover(params.text_document.uri, params.position))
    ls.feature(T.TEXT_DOCUMENT_DEFINITION)(
        lambda params: session.definition(params.text_document.uri, params.position))
    ls.feature(T.TEXT_DOCUMENT_REFERENCES)(lambda params: session.references(
        params.text_document.uri, params.position, params.context.include_declaration))
    ls.feature(T.TEXT_DOCUMENT_PREPARE_RENAME)(
        lambda params: session.prepare_rename(params.text_document.uri, params.position))
    ls.feature(T.TEXT_DOCUMENT_RENAME)(
        lambda params: session.rename(params.text_document.uri, params.position, params.new_name))
    ls.feature(T.WORKSPACE_SYMBOL)(lambda params: session.workspace_symbols(params.query))
    ls.feature(T.TEXT_DOCUMENT_DOCUMENT_SYMBOL)(
        lambda params: symbols_of(session.files.document(session.text(params.text_document.uri),
                                                         session.path(params.text_document.uri))))
    ls.feature(T.TEXT_DOCUMENT_COMPLETION, T.CompletionOptions(trigger_characters=[".", "[", "(", '"', "/"]))(
        lambda params: T.CompletionList(is_incomplete=False,
                                        items=session.completion(params.text_document.uri, params.position)))
    ls.feature(T.TEXT_DOCUMENT_CODE_ACTION, T.CodeActionOptions(code_action_kinds=[T.CodeActionKind.QuickFix]))(
        lambda params: session.code_actions(params.text_document.uri, list(params.context.diagnostics)))
    ls.command(LIMIT_COMMAND)(lambda *arguments: session.raise_limit(_flat(arguments)))
    ls.feature(T.TEXT_DOCUMENT_SIGNATURE_HELP, T.SignatureHelpOptions(trigger_characters=["(", ","]))(
        lambda params: session.signature_help(params.text_document.uri, params.position))
    ls.feature(T.TEXT_DOCUMENT_FORMATTING)(
        lambda params: formatting_of(session.text(params.text_document.uri)))
    ls.feature(T.TEXT_DOCUMENT_SEMANTIC_TOKENS_FULL,
               T.SemanticTokensLegend(token_types=list(SEMANTIC_TYPES), token_modifiers=list(SEMANTIC_MODIFIERS)))(
        lambda params: session.semantic_tokens(params.text_document.uri))
    return ls


def _flat(arguments: tuple) -> list:
    """A command's arguments, however pygls passes them (one list, or each on its own)."""
    if len(arguments) == 1 and isinstance(arguments[0], list):
        return list(arguments[0])
    return list(arguments)


def main(settings: Settings = Settings()) -> int:
    # pygls reads whole frames only: a client's wrong Content-Length costs one message, not the session
    server(settings).start_io(Frames(sys.stdin.buffer), sys.stdout.buffer)  # type: ignore[arg-type]
    return 0
