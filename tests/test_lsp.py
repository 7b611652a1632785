"""`pogc lsp` driven as an editor drives it: a subprocess over stdio, through pytest-lsp's client."""

import asyncio
import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("pygls")
pytest_lsp = pytest.importorskip("pytest_lsp")
from lsprotocol import types  # noqa: E402
from pytest_lsp import ClientServerConfig, LanguageClient, client_capabilities  # noqa: E402

import pogc  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
INVALID = sorted((ROOT / "tests" / "invalid").glob("*.pog"))


@pytest_lsp.fixture(config=ClientServerConfig(server_command=[sys.executable, "-m", "pogc", "lsp"]))
async def client(lsp_client: LanguageClient):
    await lsp_client.initialize_session(types.InitializeParams(capabilities=client_capabilities("neovim")))
    yield
    await lsp_client.shutdown_session()


async def _opened(client: LanguageClient, path: Path, text: str | None = None, version: int = 1):
    """Open a document and wait for its diagnostics."""
    uri = path.resolve().as_uri()
    client.text_document_did_open(types.DidOpenTextDocumentParams(types.TextDocumentItem(
        uri=uri, language_id="pog", version=version, text=path.read_text() if text is None else text)))
    await asyncio.wait_for(client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS), 60)
    return uri, list(client.diagnostics[uri])


async def _until(condition, seconds: float = 60) -> None:
    """Wait until the client's state says so: notifications that arrive together are not each awaited."""
    for _ in range(int(seconds / 0.05)):
        if condition():
            return
        await asyncio.sleep(0.05)
    raise AssertionError("the server did not answer in time")


@pytest.mark.asyncio
async def test_every_shipped_model_opens_without_a_diagnostic(client: LanguageClient):
    for path in sorted(MODELS.glob("*.pog")) + sorted((MODELS / "lib").glob("*.pog")):
        _, found = await _opened(client, path)
        assert found == [], (path.name, found)


@pytest.mark.asyncio
async def test_an_invalid_model_gets_the_diagnostics_pogc_check_prints(client: LanguageClient):
    checks = {path: subprocess.Popen([sys.executable, "-m", "pogc", "check", "--error-format", "json", str(path)],
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
              for path in INVALID}  # every one, the command line's runs side by side with the server's
    assert len(INVALID) > 20
    for path in INVALID:
        _, found = await _opened(client, path)
        expected = json.loads(checks[path].communicate(timeout=120)[1])
        assert [d.code for d in found] == [e["code"] for e in expected], path.name
        for got, want in zip(found, expected):
            assert got.message.startswith(want["message"]) and got.source == "pogc"
            if "line" in want and Path(want["file"]).resolve() == path.resolve():
                assert (got.range.start.line, got.range.start.character) == (want["line"] - 1, want["column"] - 1)
            assert len(got.related_information or []) == len(want["labels"])


@pytest.mark.asyncio
async def test_an_edit_into_an_error_and_back_is_followed(client: LanguageClient):
    path = MODELS / "rlc.pog"
    uri, found = await _opened(client, path)
    assert found == []
    good = path.read_text()
    bad = good.replace("block v: dynamic(C, state = across)", "block v: dynamic(Cx, state = across)")
    for version, text, codes in ((2, bad, ["P201"]), (3, good, [])):
        client.text_document_did_change(types.DidChangeTextDocumentParams(
            types.VersionedTextDocumentIdentifier(uri=uri, version=version),
            [types.TextDocumentContentChangeWholeDocument(text=text)]))
        await asyncio.wait_for(client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS), 60)
        assert [d.code for d in client.diagnostics[uri]] == codes
    assert bad != good


@pytest.mark.asyncio
async def test_hover_definition_outline_completion_and_formatting(client: LanguageClient):
    path = MODELS / "ladder.pog"
    text = path.read_text()
    uri, _ = await _opened(client, path)
    lines = text.splitlines()
    use = next(k for k, row in enumerate(lines) if row.startswith("block cell:"))
    column = lines[use].index("L0)") if "L0)" in lines[use] else lines[use].index("L0")
    hover = await client.text_document_hover_async(types.HoverParams(types.TextDocumentIdentifier(uri),
                                                                     types.Position(use, column)))
    assert "**param** `L0`" in hover.contents.value and "inductance per section" in hover.contents.value
    assert "[H]" in hover.contents.value

    here = await client.text_document_definition_async(types.DefinitionParams(
        types.TextDocumentIdentifier(uri), types.Position(use, column)))
    declared = next(k for k, row in enumerate(lines) if row.startswith("param L0"))
    assert here.uri == uri and here.range.start.line == declared

    inside = next(k for k, row in enumerate(lines) if "fluid.pipe" in row)
    there = await client.text_document_definition_async(types.DefinitionParams(
        types.TextDocumentIdentifier(uri), types.Position(inside, lines[inside].index("fluid.pipe") + 7)))
    library = (MODELS / "lib" / "fluid.pog").resolve()
    assert there.uri == library.as_uri()
    assert library.read_text().splitlines()[there.range.start.line].startswith("subsystem pipe(")

    outline = await client.text_document_document_symbol_async(types.DocumentSymbolParams(
        types.TextDocumentIdentifier(uri)))
    names = [s.name for s in outline]
    assert {"N", "L0", "V", "lc", "cell", "load", "line"} <= set(names)
    assert {c.name for c in next(s for s in outline if s.name == "lc").children} >= {"i", "v"}

    # inside the instance's call: the names its values may read, not the block kinds (#48 item 10)
    completion = await client.text_document_completion_async(types.CompletionParams(
        types.TextDocumentIdentifier(uri), types.Position(use, len(lines[use]) - 1)))
    labels = {item.label for item in completion.items}
    assert {"L0", "cell", "N"} <= labels and not labels & {"dynamic", "static", "line"}
    # after `block cell: `: the kinds, the subsystems and the namespaces
    completion = await client.text_document_completion_async(types.CompletionParams(
        types.TextDocumentIdentifier(uri), types.Position(use, lines[use].index(":") + 2)))
    labels = {item.label for item in completion.items}
    assert {"dynamic", "static", "connection", "lc", "fluid"} <= labels and "L0" not in labels
    dynamic = next(item for item in completion.items if item.label == "dynamic")
    assert dynamic.insert_text.startswith("dynamic(${1:")

    edits = await client.text_document_formatting_async(types.DocumentFormattingParams(
        types.TextDocumentIdentifier(uri), types.FormattingOptions(tab_size=4, insert_spaces=True)))
    assert not edits  # the shipped model is formatted already
    messy = text.replace("dim N = 8", "dim   N=8")
    client.text_document_did_change(types.DidChangeTextDocumentParams(
        types.VersionedTextDocumentIdentifier(uri=uri, version=2),
        [types.TextDocumentContentChangeWholeDocument(text=messy)]))
    edits = await client.text_document_formatting_async(types.DocumentFormattingParams(
        types.TextDocumentIdentifier(uri), types.FormattingOptions(tab_size=4, insert_spaces=True)))
    assert len(edits) == 1 and edits[0].new_text == text


@pytest.mark.asyncio
async def test_a_hostile_model_is_bounded_and_a_failing_request_leaves_the_server_up(client: LanguageClient, tmp_path):
    hostile = tmp_path / "hostile.pog"
    text = "model h\nparam p = 1\nlet x = " + "(" * 5000 + "1" + ")" * 5000 + "\n"  # nested past the limit
    hostile.write_text(text)
    _, found = await _opened(client, hostile)
    assert found and all(d.source == "pogc" for d in found)  # a positioned limit, not a hang or a crash
    uri = (MODELS / "rlc.pog").resolve().as_uri()
    from pygls.exceptions import JsonRpcException

    with pytest.raises(JsonRpcException):  # the handler fails: a document that was never opened, nor exists
        await asyncio.wait_for(client.text_document_hover_async(types.HoverParams(
            types.TextDocumentIdentifier(uri + "-never-opened"), types.Position(10**6, 0))), 10)
    _, found = await _opened(client, MODELS / "rlc.pog")
    assert found == []


PARTS = '''# Parts for the language server's tests.

subsystem tank(C: positive = 1 [m^3/Pa]) "a tank: C p' = q_in - q_out"
    port (a): through  "inflow"
    port (b): across   "pressure"
    block p: dynamic(C, state = across) [Pa]  "pressure"
    chain { (a) p (b) }
end
'''

PLANT = '''model plant "a pipe filling a tank through a restriction"

import "parts.pog" as parts
import "lib/fluid.pog" as fluid

param C1: positive = 2 [m^3/Pa]  "tank capacity"
param R1: positive = 3 [Pa*s/m^3]  "outlet"

input P: across = 1 [Pa]  "supply pressure"

block inlet: fluid.pipe(L = 1, R = 1) [m^3/s]  "supply pipe"
block t1:    parts.tank(C = C1)                 "the tank"
block out:   fluid.restriction(R = R1)          "outlet"

chain { P -> (1) inlet (2) t1 (3) out (4) <- 0 }

output level = t1.p [Pa]  "tank pressure"
'''


@pytest.fixture
def two_files(tmp_path):
    (tmp_path / "parts.pog").write_text(PARTS)
    (tmp_path / "plant.pog").write_text(PLANT)
    return tmp_path


def _at(text: str, needle: str, offset: int = 0, occurrence: int = 0) -> types.Position:
    """The position of the `occurrence`-th `needle` in `text`, `offset` characters into it."""
    start = -1
    for _ in range(occurrence + 1):
        start = text.index(needle, start + 1)
    line = text.count("\n", 0, start)
    return types.Position(line, start - (text.rfind("\n", 0, start) + 1) + offset)


def _spans(locations) -> set[tuple[str, int, int]]:
    return {(Path(_path_of_uri(loc.uri)).name, loc.range.start.line, loc.range.start.character) for loc in locations}


def _path_of_uri(uri: str) -> str:
    from pygls.uris import to_fs_path

    return to_fs_path(uri)


async def _open_workspace(client: LanguageClient, folder: Path):
    uri, found = await _opened(client, folder / "plant.pog")
    assert found == []
    return uri


@pytest_lsp.fixture(config=ClientServerConfig(server_command=[sys.executable, "-m", "pogc", "lsp"]))
async def workspace_client(lsp_client: LanguageClient, two_files):
    params = types.InitializeParams(capabilities=client_capabilities("neovim"), root_uri=two_files.as_uri(),
                                    workspace_folders=[types.WorkspaceFolder(two_files.as_uri(), "ws")])
    await lsp_client.initialize_session(params)
    yield
    await lsp_client.shutdown_session()


@pytest.mark.asyncio
async def test_references_and_definitions_cross_the_import(workspace_client: LanguageClient, two_files):
    client, folder = workspace_client, two_files
    uri = await _open_workspace(client, folder)
    plant = uri
    ident = types.TextDocumentIdentifier(plant)

    # the subsystem `tank` of parts.pog: its declaration and its use in plant.pog
    where = _at(PLANT, "parts.tank", 7)
    found = await client.text_document_references_async(types.ReferenceParams(
        text_document=ident, position=where,
        context=types.ReferenceContext(include_declaration=True)))
    assert _spans(found) == {("parts.pog", 2, 10), ("plant.pog", 11, 19)}
    there = await client.text_document_definition_async(types.DefinitionParams(ident, where))
    assert Path(_path_of_uri(there.uri)).name == "parts.pog" and there.range.start.line == 2

    # the subsystem's parameter `C`, named in the instance's argument list
    found = await client.text_document_references_async(types.ReferenceParams(
        text_document=ident, position=_at(PLANT, "C = C1"),
        context=types.ReferenceContext(include_declaration=True)))
    assert _spans(found) == {("parts.pog", 2, 15), ("parts.pog", 5, 21), ("plant.pog", 11, 24)}

    # an instance's dotted name: `t1.p` is the block `p` of the tank, `t1` the instance
    there = await client.text_document_definition_async(types.DefinitionParams(ident, _at(PLANT, "t1.p", 3)))
    assert Path(_path_of_uri(there.uri)).name == "parts.pog" and there.range.start.line == 5
    found = await client.text_document_references_async(types.ReferenceParams(
        text_document=ident, position=_at(PLANT, "t1.p", 0),
        context=types.ReferenceContext(include_declaration=False)))
    assert _spans(found) == {("plant.pog", 14, 27), ("plant.pog", 16, 15)}  # the chain, the output

    # workspace symbols: the files of the workspace folder and the block library
    symbols = await client.workspace_symbol_async(types.WorkspaceSymbolParams(query="tank"))
    assert {(s.name, Path(_path_of_uri(s.location.uri)).name) for s in symbols} >= {("tank", "parts.pog")}
    symbols = await client.workspace_symbol_async(types.WorkspaceSymbolParams(query="restriction"))
    assert any(Path(_path_of_uri(s.location.uri)).name == "fluid.pog" for s in symbols)


def _applied(text: str, edits) -> str:
    lines = text.split("\n")
    for edit in sorted(edits, key=lambda e: (e.range.start.line, e.range.start.character), reverse=True):
        start, end = edit.range.start, edit.range.end
        assert start.line == end.line
        row = lines[start.line]
        lines[start.line] = row[:start.character] + edit.new_text + row[end.character:]
    return "\n".join(lines)


@pytest.mark.asyncio
async def test_rename_across_two_files_keeps_the_model_compiling(workspace_client: LanguageClient, two_files):
    client, folder = workspace_client, two_files
    uri = await _open_workspace(client, folder)
    ident = types.TextDocumentIdentifier(uri)
    edit = await client.text_document_rename_async(types.RenameParams(ident, _at(PLANT, "C = C1"), "capacity"))
    by_file = {Path(_path_of_uri(u)).name: edits for u, edits in edit.changes.items()}
    assert set(by_file) == {"parts.pog", "plant.pog"} and len(by_file["parts.pog"]) == 2
    for name, edits in by_file.items():
        (folder / name).write_text(_applied((folder / name).read_text(), edits))
    assert "tank(capacity: positive" in (folder / "parts.pog").read_text()
    assert "parts.tank(capacity = C1)" in (folder / "plant.pog").read_text()
    checked = subprocess.run([sys.executable, "-m", "pogc", "check", str(folder / "plant.pog")],
                             capture_output=True, text=True)
    assert checked.returncode == 0, checked.stderr

    from pygls.exceptions import JsonRpcException

    for bad in ("if", "switch", "pogc_t"):  # what pogc check refuses (P203): refused, nothing edited
        with pytest.raises(JsonRpcException):
            await client.text_document_rename_async(types.RenameParams(ident, _at(PLANT, "R1", 0), bad))
    refused = await client.text_document_prepare_rename_async(types.PrepareRenameParams(ident, _at(PLANT, "(2)", 1)))
    assert refused is None  # a section label is not renamed


@pytest.mark.asyncio
async def test_hover_shows_a_blocks_state_equation_and_completion_knows_the_context(workspace_client: LanguageClient,
                                                                                    two_files):
    client, folder = workspace_client, two_files
    uri = await _open_workspace(client, folder)
    ident = types.TextDocumentIdentifier(uri)
    hover = await client.text_document_hover_async(types.HoverParams(ident, _at(PLANT, "inlet", 1, occurrence=1)))
    assert "**block** `inlet`" in hover.contents.value and "supply pipe" in hover.contents.value
    assert "state equation" in hover.contents.value and "inlet' =" in hover.contents.value
    hover = await client.text_document_hover_async(types.HoverParams(ident, _at(PLANT, "parts.tank", 8)))
    assert "**subsystem** `tank`" in hover.contents.value and "a tank" in hover.contents.value

    # after `fluid.`: the library's subsystems, each with its parameters as a snippet
    text = PLANT.replace("block out:   fluid.restriction", "block out:   fluid.")
    client.text_document_did_change(types.DidChangeTextDocumentParams(
        types.VersionedTextDocumentIdentifier(uri=uri, version=2),
        [types.TextDocumentContentChangeWholeDocument(text)]))
    line = text.splitlines().index(next(r for r in text.splitlines() if r.startswith("block out:")))
    column = text.splitlines()[line].index("fluid.") + len("fluid.")
    found = await client.text_document_completion_async(types.CompletionParams(ident, types.Position(line, column)))
    pipe = next(item for item in found.items if item.label == "pipe")
    assert pipe.insert_text.startswith("pipe(L = ${1:L}")
    assert {"volume", "restriction"} <= {i.label for i in found.items}

    # inside a unit: units; inside a chain: its section labels
    row = text.splitlines().index(next(r for r in text.splitlines() if r.startswith("param C1")))
    column = text.splitlines()[row].index("[") + 1
    found = await client.text_document_completion_async(types.CompletionParams(ident, types.Position(row, column)))
    assert {"Pa", "m^3/s", "kg"} <= {i.label for i in found.items}
    row = text.splitlines().index(next(r for r in text.splitlines() if r.startswith("chain")))
    found = await client.text_document_completion_async(types.CompletionParams(ident, types.Position(row, 12)))
    assert {"(1)", "(4)", "inlet"} <= {i.label for i in found.items}
    assert "dynamic" not in {i.label for i in found.items}  # a chain places blocks, not kinds


@pytest.mark.asyncio
async def test_code_actions_fix_a_misspelt_name(client: LanguageClient, tmp_path):
    path = tmp_path / "rlc.pog"
    good = (MODELS / "rlc.pog").read_text()
    bad = good.replace("dynamic(C, state = across)", "dynamic(Cc, state = across)")
    path.write_text(bad)
    uri, found = await _opened(client, path)
    assert [d.code for d in found] == ["P201"]
    actions = await client.text_document_code_action_async(types.CodeActionParams(
        types.TextDocumentIdentifier(uri), found[0].range, types.CodeActionContext(diagnostics=found)))
    fix = next(a for a in actions if a.title == "Replace with `C`")
    fixed = _applied(bad, fix.edit.changes[uri])
    assert fixed == good


@pytest_lsp.fixture(config=ClientServerConfig(
    server_command=[sys.executable, "-m", "pogc", "lsp", "--limit", "states=1"]))
async def limited_client(lsp_client: LanguageClient):
    await lsp_client.initialize_session(types.InitializeParams(capabilities=client_capabilities("neovim")))
    yield
    await lsp_client.shutdown_session()


@pytest.mark.asyncio
async def test_a_code_action_raises_a_limit_for_the_session(limited_client: LanguageClient):
    client = limited_client
    uri, found = await _opened(client, MODELS / "rlc.pog")
    assert found and "--limit states=N" in found[0].message
    actions = await client.text_document_code_action_async(types.CodeActionParams(
        types.TextDocumentIdentifier(uri), found[0].range, types.CodeActionContext(diagnostics=found)))
    raise_it = next(a for a in actions if isinstance(a, types.Command))
    assert list(raise_it.arguments) == ["states", 10] and "--limit states=10" in raise_it.title
    await client.workspace_execute_command_async(types.ExecuteCommandParams(raise_it.command, raise_it.arguments))
    await _until(lambda: not client.diagnostics[uri])  # the server re-checks its documents before it answers


@pytest.mark.asyncio
async def test_an_edit_of_an_open_library_reaches_the_model_that_imports_it(workspace_client: LanguageClient,
                                                                            two_files):
    client, folder = workspace_client, two_files
    uri = await _open_workspace(client, folder)
    library, _ = await _opened(client, folder / "parts.pog")
    broken = PARTS.replace("dynamic(C, state", "dynamic(Cx, state")
    client.text_document_did_change(types.DidChangeTextDocumentParams(
        types.VersionedTextDocumentIdentifier(uri=library, version=2),
        [types.TextDocumentContentChangeWholeDocument(broken)]))
    await _until(lambda: [d.code for d in client.diagnostics.get(uri, [])] == ["P201"])  # after the library's own
    assert [d.code for d in client.diagnostics[library]] == ["P201"]
    assert "parts.pog" in client.diagnostics[uri][0].message
    assert (folder / "parts.pog").read_text() == PARTS  # the editor's text, not the file's


def test_imports_are_read_and_parsed_once_per_version(two_files):
    from pogc.front.lsp import Files, Settings, check_document

    held: dict[str, str] = {}
    files = Files(held.get, lambda: Settings().limits)
    plant = str(two_files / "plant.pog")
    parsed = []
    parse = files.parse
    files.parse = lambda text, name: parsed.append(name) or parse(text, name)  # type: ignore[method-assign]
    for edit in range(3):  # three keystrokes in the model
        found = check_document(PLANT.replace("= 2 [m^3/Pa]", f"= {2 + edit} [m^3/Pa]"), plant, Settings(),
                               files.imports())
        assert found.diagnostics == [] and found.model is not None
    assert files.reads == 2  # parts.pog and lib/fluid.pog, once each
    imported = [name for name in parsed if name != plant]
    assert len(imported) == 6 and len({k for k in files.parsed if k[0] != plant}) == 2  # asked each time, parsed once
    (two_files / "parts.pog").write_text(PARTS.replace("a tank:", "a tank, changed:"))
    held[str((two_files / "parts.pog").resolve())] = PARTS  # now open in the editor: its text wins
    check_document(PLANT, plant, Settings(), files.imports())
    assert files.reads == 2


def test_a_hover_keeps_model_text_as_text_and_names_only_the_blocks_own_rows():
    from pogc.front.lsp import _hover_markdown, state_rows
    from pogc.source.syntax import parse

    text = 'param p = 1 [m`s]  "doc ``` <img src=x onerror=1> **bold** [link](http://x)"\n'
    statement = parse(text, "x.pog").statements[0]
    shown = _hover_markdown(statement, text, "p", [])
    fences = [line for line in shown.splitlines() if line.startswith("```")]
    assert fences[0] == "````pog" and fences[-1] == "````"  # longer than the doc's own run of three
    doc = shown.split("\n\n")[-1]
    assert "<img" not in doc and "\\*\\*bold\\*\\*" in doc and "\\[link\\]" in doc
    assert "unit: `m's`" in shown

    model = pogc.load(MODELS / "engine.pog")
    assert [row.split(" = ")[0] for row in state_rows(model, "Q_i")] == [
        f"L_i*Q_i[{k}]'" for k in range(4)]  # the valves' rows, not Q_in's
    assert len(state_rows(model, "Q_in")) == 1 and state_rows(model, "Q") == []
    ladder = pogc.load(MODELS / "ladder.pog")
    assert len(state_rows(ladder, "cell")) == 16  # a repeated instance's states, cell_1.i ... cell_8.v


@pytest.mark.asyncio
async def test_an_error_in_a_library_placed_four_times_is_one_diagnostic_at_its_import(
        workspace_client: LanguageClient, two_files):
    """#48 item 12: the error of an open library's subsystem was shown once per instance, four times at 1:1;
    it is one diagnostic on the import statement, with the library's own position as related information."""
    client, folder = workspace_client, two_files
    four = PLANT.replace("block t1:    parts.tank(C = C1)                 \"the tank\"",
                         "\n".join([f"block t{k}: parts.tank(C = C1)" for k in range(1, 5)]
                                   + [f"block r{k}: fluid.restriction(R = R1)" for k in range(1, 4)]))
    four = four.replace("chain { P -> (1) inlet (2) t1 (3) out (4) <- 0 }",
                        "chain { P -> (1) inlet (2) t1 (3) r1 (4) t2 (5) r2 (6) t3 (7) r3 (8) t4 (9) out (10) <- 0 }")
    (folder / "parts.pog").write_text(PARTS.replace("dynamic(C, state", "dynamic(Cx, state"))
    uri, found = await _opened(client, folder / "plant.pog", four)
    assert [d.code for d in found] == ["P201"], [d.message for d in found]
    (diagnostic,) = found
    assert diagnostic.range.start == _at(four, 'import "parts.pog"')
    assert any(Path(_path_of_uri(r.location.uri)).name == "parts.pog" and r.location.range.start.line == 5
               for r in diagnostic.related_information or [])


@pytest.mark.asyncio
async def test_signature_help_inside_a_kind_and_a_library_subsystem(workspace_client: LanguageClient, two_files):
    """#48 item 11, in part: inside `dynamic(` and `fluid.pipe(`, the arguments, the one being typed active."""
    client, folder = workspace_client, two_files
    typing = PLANT.replace('block out:   fluid.restriction(R = R1)          "outlet"',
                           'block out:   fluid.restriction(R = R1)          "outlet"\n'
                           "block half: dynamic(1, state = \nblock p2: fluid.pipe(L = 1, R")
    uri, _ = await _opened(client, folder / "plant.pog", typing)
    ident = types.TextDocumentIdentifier(uri)
    end_of = {text: _at(typing, text, len(text)) for text in ("dynamic(1, state = ", "fluid.pipe(L = 1, R")}
    help_at = client.text_document_signature_help_async
    kind = await help_at(types.SignatureHelpParams(ident, end_of["dynamic(1, state = "]))
    (signature,) = kind.signatures
    labels = [signature.label[start:end] for start, end in (p.label for p in signature.parameters)]
    assert signature.label.startswith("dynamic(") and "state" in labels
    assert labels[kind.active_parameter] == "state"  # the keyword being typed, not the second position
    pipe = await help_at(types.SignatureHelpParams(ident, end_of["fluid.pipe(L = 1, R"]))
    (signature,) = pipe.signatures
    labels = [signature.label[start:end] for start, end in (p.label for p in signature.parameters)]
    assert labels == ["L = ...", "R = ..."] and pipe.active_parameter == 1
    outside = await help_at(types.SignatureHelpParams(ident, types.Position(0, 0)))
    assert outside is None


@pytest.mark.asyncio
async def test_hover_on_a_section_a_bound_name_and_a_parameter_in_a_converting_unit(client: LanguageClient,
                                                                                    tmp_path):
    """#48 item 11, in part: hover on `(2)`, on `delta` in a law, and a parameter's default in SI units."""
    text = ("model m\nparam L: positive = 100 [mH]  \"inductance\"\nparam k: positive = 2\n"
            "block i: dynamic(L, state = through) [A]\nblock r: static(law = k * delta) [V]\n"
            "chain { 0 -> (1) i (2) r (3) <- 0 }\n")
    path = tmp_path / "m.pog"
    path.write_text(text)
    uri, found = await _opened(client, path, text)
    assert found == []
    ident = types.TextDocumentIdentifier(uri)

    async def hover(needle: str, offset: int = 0) -> str:
        shown = await client.text_document_hover_async(types.HoverParams(ident, _at(text, needle, offset)))
        assert shown is not None, needle
        return shown.contents.value

    section = await hover("(2)", 1)
    assert "**section** `(2)`" in section and "`i` (left)" in section and "`r` (right)" in section
    assert "bound name** `delta`" in await hover("delta")
    assert "default in SI units: 0.1" in await hover("param L", 6)
