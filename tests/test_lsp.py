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
    await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    return uri, list(client.diagnostics[uri])


@pytest.mark.asyncio
async def test_every_shipped_model_opens_without_a_diagnostic(client: LanguageClient):
    for path in sorted(MODELS.glob("*.pog")) + sorted((MODELS / "lib").glob("*.pog")):
        _, found = await _opened(client, path)
        assert found == [], (path.name, found)


@pytest.mark.asyncio
async def test_an_invalid_model_gets_the_diagnostics_pogc_check_prints(client: LanguageClient):
    for path in INVALID[:12]:
        _, found = await _opened(client, path)
        checked = subprocess.run([sys.executable, "-m", "pogc", "check", "--error-format", "json", str(path)],
                                 capture_output=True, text=True)
        expected = json.loads(checked.stderr)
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
        await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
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

    completion = await client.text_document_completion_async(types.CompletionParams(
        types.TextDocumentIdentifier(uri), types.Position(use, len(lines[use]) - 1)))
    labels = {item.label for item in completion.items}
    assert {"dynamic", "static", "connection", "L0", "cell", "fluid"} <= labels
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
