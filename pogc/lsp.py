"""`pogc lsp`: a Language Server over stdio (pygls), for editors (docs/editors.md).

What `pogc check` says, where the modeller types: diagnostics on open and on
every change (debounced), with the same codes, messages, spans, labels and
hints; hover, go to definition, the outline, completion and formatting.  The
server reads the document's text as the editor holds it, and the files its
imports name from disk, through the same pipeline and limits as the command
line: a hostile model gets the same bounded treatment, and nothing in it runs.
A request whose handler fails answers with an error; the server goes on.
"""

from __future__ import annotations

import asyncio
import re
from dataclasses import dataclass
from pathlib import Path

from lsprotocol import types
from pygls.lsp.server import LanguageServer

from . import kinds
from .language import ast
from .language.diagnostics import Diagnostic, PogError, Span, terminal_text
from .language.formatter import format_source
from .language.syntax import parse
from .limits import DEFAULT_LIMITS, Limits
from .pipeline import check_source

DEBOUNCE = 0.05  # seconds after the last change before a document is checked again (a burst of keys is one check)
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_.]*")
_DECLARED = (ast.DimDecl, ast.ParamDecl, ast.InputDecl, ast.OutputDecl, ast.LetDecl, ast.FnDecl, ast.BlockDecl,
             ast.ChainDecl, ast.SubsystemDecl)
_SYMBOL_KINDS = {ast.DimDecl: types.SymbolKind.Constant, ast.ParamDecl: types.SymbolKind.Constant,
                 ast.InputDecl: types.SymbolKind.Variable, ast.OutputDecl: types.SymbolKind.Property,
                 ast.LetDecl: types.SymbolKind.Variable, ast.FnDecl: types.SymbolKind.Function,
                 ast.BlockDecl: types.SymbolKind.Class, ast.ChainDecl: types.SymbolKind.Event,
                 ast.SubsystemDecl: types.SymbolKind.Module}
_WORDS = {ast.DimDecl: "dim", ast.ParamDecl: "param", ast.InputDecl: "input", ast.OutputDecl: "output",
          ast.LetDecl: "let", ast.FnDecl: "fn", ast.BlockDecl: "block", ast.ChainDecl: "chain",
          ast.SubsystemDecl: "subsystem"}


def _range(span: Span) -> types.Range:
    return types.Range(types.Position(span.line - 1, span.column - 1),
                       types.Position(span.end_line - 1, span.end_column - 1))


def _path_of(uri: str) -> str:
    from pygls.uris import to_fs_path

    return to_fs_path(uri) or uri


def to_lsp(diagnostic: Diagnostic, path: str) -> types.Diagnostic:
    """One of pogc's diagnostics for the document at `path`: its primary span there (or the file's first line
    when it is in a file this one imports, whose position is then said in the message), its labels as related
    information, its hints after its message."""
    here = diagnostic.span is not None and Path(diagnostic.span.file).resolve() == Path(path).resolve()
    where = _range(diagnostic.span) if here and diagnostic.span else types.Range(types.Position(0, 0),
                                                                                  types.Position(0, 0))
    # model text (a name, a doc string) in a message is escaped as the command line escapes it
    message = terminal_text(diagnostic.message)
    if diagnostic.span is not None and not here:
        message = f"{terminal_text(diagnostic.span.file)}:{diagnostic.span.line}:{diagnostic.span.column}: {message}"
    if diagnostic.label:
        message += f" ({terminal_text(diagnostic.label)})"
    message += "".join(f"\nhelp: {terminal_text(hint)}" for hint in diagnostic.hints)
    related = [types.DiagnosticRelatedInformation(types.Location(Path(span.file).resolve().as_uri(), _range(span)),
                                                  terminal_text(note)) for note, span in diagnostic.notes]
    return types.Diagnostic(range=where, message=message, severity=types.DiagnosticSeverity.Error,
                            code=diagnostic.code, source="pogc", related_information=related or None)


@dataclass(frozen=True)
class Settings:
    """What `pogc lsp`'s command line says, as for every command: where imports look, how far they may lead,
    the limits."""

    search_path: tuple[str, ...] = ()
    root: str | None = None
    limits: Limits = DEFAULT_LIMITS


def diagnostics_of(text: str, path: str, settings: Settings = Settings()) -> list[types.Diagnostic]:
    """What `pogc check` finds in the text of `path` (a model, or a library of subsystems), as LSP records."""
    try:
        check_source(text, path, None, settings.limits, settings.search_path, settings.root, units="check")
    except PogError as error:
        return [to_lsp(d, path) for d in error.diagnostics]
    return []


def _module(text: str, path: str) -> ast.Module | None:
    try:
        return parse(text, path)
    except PogError:
        return None


def _declarations(module: ast.Module):
    """Every declaration with a name, subsystems' bodies included."""
    for statement in module.statements:
        if isinstance(statement, _DECLARED) and getattr(statement, "name", None) is not None:
            yield statement
        if isinstance(statement, ast.SubsystemDecl):
            for inner in statement.body:
                if isinstance(inner, _DECLARED) and getattr(inner, "name", None) is not None:
                    yield inner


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


def hover_text(text: str, path: str, word: str) -> str | None:
    """Markdown for the declaration of `word`: its statement as written, its unit and its doc string."""
    module = _module(text, path)
    if module is None:
        return None
    for declaration in _declarations(module):
        if declaration.name.id == word:
            written = _source_of(text, declaration.span)
            parts = [f"**{_WORDS[type(declaration)]}** `{word}`", f"```pog\n{written}\n```"]
            unit = getattr(declaration, "unit", "")
            if unit:
                parts.append(f"unit: `{unit}`")
            doc = getattr(declaration, "doc", "")
            if doc:
                parts.append(doc)
            return "\n\n".join(parts)
    if word in kinds.KINDS:
        kind = kinds.KINDS[word]
        return f"**block kind** `{word}`\n\n{kind.doc}\n\n```pog\n{kind.example.strip()}\n```"
    return None


def definition_of(text: str, path: str, word: str) -> types.Location | None:
    """Where `word` is declared: in the document, or a subsystem of an imported file (`fluid.volume`)."""
    module = _module(text, path)
    if module is None:
        return None
    for declaration in _declarations(module):
        if declaration.name.id == word:
            return types.Location(Path(path).resolve().as_uri(), _range(declaration.name.span))
    namespace, _, member = word.partition(".")
    for statement in module.statements:
        if isinstance(statement, ast.ImportDecl) and statement.alias.id == namespace and member:
            imported = (Path(path).parent / statement.path).resolve()
            try:
                other = parse(imported.read_text(encoding="utf-8"), str(imported))
            except (OSError, UnicodeDecodeError, PogError):
                return None
            for declaration in _declarations(other):
                if isinstance(declaration, ast.SubsystemDecl) and declaration.name.id == member:
                    return types.Location(imported.as_uri(), _range(declaration.name.span))
    return None


def symbols_of(text: str, path: str) -> list[types.DocumentSymbol]:
    """The outline: each declaration, a subsystem's inside it."""
    module = _module(text, path)
    if module is None:
        return []

    def symbol(declaration, children=()):
        name = declaration.name.id
        detail = getattr(declaration, "doc", "") or None
        return types.DocumentSymbol(name=name, kind=_SYMBOL_KINDS[type(declaration)], range=_range(declaration.span),
                                    selection_range=_range(declaration.name.span), detail=detail,
                                    children=list(children) or None)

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


def completions_of(text: str, path: str) -> list[types.CompletionItem]:
    """Block kinds (with their arguments as a snippet), the names the document declares, its namespaces."""
    items = [types.CompletionItem(label=name, kind=types.CompletionItemKind.Class, detail=kind.doc,
                                  insert_text=_snippet(kind), insert_text_format=types.InsertTextFormat.Snippet)
             for name, kind in sorted(kinds.KINDS.items())]
    module = _module(text, path)
    if module is not None:
        for declaration in _declarations(module):
            items.append(types.CompletionItem(label=declaration.name.id, kind=types.CompletionItemKind.Variable,
                                              detail=_WORDS[type(declaration)]))
        for statement in module.statements:
            if isinstance(statement, ast.ImportDecl):
                items.append(types.CompletionItem(label=statement.alias.id, kind=types.CompletionItemKind.Module,
                                                  detail=f'import "{statement.path}"'))
    return items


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


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("pogc")
    except PackageNotFoundError:
        return "unknown"


def server(settings: Settings = Settings()) -> LanguageServer:
    ls = LanguageServer("pogc", _version(), text_document_sync_kind=types.TextDocumentSyncKind.Full)
    pending: dict[str, asyncio.Task] = {}

    def publish(uri: str) -> None:
        document = ls.workspace.get_text_document(uri)
        try:
            found = diagnostics_of(document.source, _path_of(uri), settings)
        except Exception as error:  # noqa: BLE001 - said to the editor, and the server goes on
            found = [types.Diagnostic(range=types.Range(types.Position(0, 0), types.Position(0, 0)),
                                      message=f"pogc failed on this file: {type(error).__name__}: {error}",
                                      severity=types.DiagnosticSeverity.Error, source="pogc")]
        ls.text_document_publish_diagnostics(types.PublishDiagnosticsParams(uri=uri, diagnostics=found,
                                                                            version=document.version))

    async def later(uri: str) -> None:
        await asyncio.sleep(DEBOUNCE)
        publish(uri)

    @ls.feature(types.TEXT_DOCUMENT_DID_OPEN)
    def did_open(params: types.DidOpenTextDocumentParams) -> None:
        publish(params.text_document.uri)

    @ls.feature(types.TEXT_DOCUMENT_DID_CHANGE)
    def did_change(params: types.DidChangeTextDocumentParams) -> None:
        uri = params.text_document.uri
        if uri in pending:
            pending[uri].cancel()
        pending[uri] = asyncio.get_running_loop().create_task(later(uri))

    @ls.feature(types.TEXT_DOCUMENT_DID_SAVE)
    def did_save(params: types.DidSaveTextDocumentParams) -> None:
        publish(params.text_document.uri)

    @ls.feature(types.TEXT_DOCUMENT_DID_CLOSE)
    def did_close(params: types.DidCloseTextDocumentParams) -> None:
        ls.text_document_publish_diagnostics(types.PublishDiagnosticsParams(uri=params.text_document.uri,
                                                                            diagnostics=[]))

    def text_and_path(uri: str) -> tuple[str, str]:
        return ls.workspace.get_text_document(uri).source, _path_of(uri)

    @ls.feature(types.TEXT_DOCUMENT_HOVER)
    def hover(params: types.HoverParams) -> types.Hover | None:
        text, path = text_and_path(params.text_document.uri)
        found = hover_text(text, path, _word_at(text, params.position))
        return types.Hover(types.MarkupContent(types.MarkupKind.Markdown, found)) if found else None

    @ls.feature(types.TEXT_DOCUMENT_DEFINITION)
    def definition(params: types.DefinitionParams) -> types.Location | None:
        text, path = text_and_path(params.text_document.uri)
        return definition_of(text, path, _word_at(text, params.position))

    @ls.feature(types.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
    def document_symbols(params: types.DocumentSymbolParams) -> list[types.DocumentSymbol]:
        return symbols_of(*text_and_path(params.text_document.uri))

    @ls.feature(types.TEXT_DOCUMENT_COMPLETION, types.CompletionOptions(trigger_characters=["."]))
    def completion(params: types.CompletionParams) -> types.CompletionList:
        return types.CompletionList(is_incomplete=False, items=completions_of(*text_and_path(params.text_document.uri)))

    @ls.feature(types.TEXT_DOCUMENT_FORMATTING)
    def formatting(params: types.DocumentFormattingParams) -> list[types.TextEdit] | None:
        return formatting_of(ls.workspace.get_text_document(params.text_document.uri).source)

    return ls


def main(settings: Settings = Settings()) -> int:
    server(settings).start_io()
    return 0
