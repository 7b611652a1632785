"""#48 items 7, 10 and 11: the editor knows where the cursor is (completion by context), colours names by what
they are (semantic tokens), and follows a copy of a repetition (`cell_4.v`, `cell_last.v`)."""

import asyncio
import sys
from pathlib import Path

import pytest

pytest.importorskip("pygls")
pytest_lsp = pytest.importorskip("pytest_lsp")
from lsprotocol import types  # noqa: E402
from pytest_lsp import ClientServerConfig, LanguageClient, client_capabilities  # noqa: E402

from pogc.front.lsp import SEMANTIC_TYPES  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent

MODEL = """model drive "a library motor on a shaft"
import "lib/mechanical.pog" as mech
dim N = 3
param R: positive = 1.2 [ohm]  "armature resistance"
param k: positive = 2
input V: across = 12 [V]
fn sq(x) = x * x
block motor: mech.dc_motor(R_a = R)
block w: dynamic(1e-3, state = across) [rad/s]
block f: static(law = k * delta) [N*m]
chain shaft { V -> (1) motor (2) w (3) f (4) <- 0 }
output speed = w [rad/s]
"""

LADDER = """model lad "a ladder, its last cell named whatever N is"
import "lib/fluid.pog" as fluid
analogy [A] = [m^3/s]
dim N = 8
input V: across = 1 [V]
subsystem lc(L: positive = 1e-3, C: positive = 1e-6) "one LC section"
    port (a)
    port (b)
    block i: fluid.pipe(L = L) [A]  "series current"
    block v: fluid.volume(C = C) [V]  "shunt voltage"
    chain { (a) i (m) v (b) }
end
block cell: lc(L = 1e-3, C = 1e-4)
block load: fluid.restriction(R = 3)
chain { V -> (1) cell * N (2) load (3) <- 0 }
output v_4 = cell_4.v [V]
output v_end = cell_last.v [V]
"""


@pytest.fixture
def folder(tmp_path):
    (tmp_path / "lib").mkdir()
    for name in ("mechanical.pog", "fluid.pog"):
        (tmp_path / "lib" / name).write_text((ROOT / "models" / "lib" / name).read_text())
    (tmp_path / "drive.pog").write_text(MODEL)
    (tmp_path / "lad.pog").write_text(LADDER)
    return tmp_path


@pytest_lsp.fixture(config=ClientServerConfig(server_command=[sys.executable, "-m", "pogc", "lsp"]))
async def client(lsp_client: LanguageClient, folder):
    params = types.InitializeParams(capabilities=client_capabilities("neovim"), root_uri=folder.as_uri(),
                                    workspace_folders=[types.WorkspaceFolder(folder.as_uri(), "ws")])
    await lsp_client.initialize_session(params)
    yield
    await lsp_client.shutdown_session()


async def _open(client: LanguageClient, path: Path, text: str) -> str:
    uri = path.resolve().as_uri()
    client.text_document_did_open(types.DidOpenTextDocumentParams(types.TextDocumentItem(uri, "pog", 1, text)))
    await asyncio.wait_for(client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS), 60)
    return uri


def _end_of(text: str, needle: str) -> types.Position:
    """Where the cursor is after typing `needle` (its first occurrence)."""
    end = text.index(needle) + len(needle)
    return types.Position(text.count("\n", 0, end), end - (text.rfind("\n", 0, end) + 1))


async def _labels(client: LanguageClient, uri: str, text: str, needle: str) -> set[str]:
    found = await client.text_document_completion_async(types.CompletionParams(types.TextDocumentIdentifier(uri),
                                                                               _end_of(text, needle)))
    items = found.items if isinstance(found, types.CompletionList) else found
    return {item.label for item in items or ()}


@pytest.mark.asyncio
async def test_completion_offers_what_may_stand_where_the_cursor_is(client: LanguageClient, folder):
    uri = await _open(client, folder / "drive.pog", MODEL)
    # a parameter's default: constants, no kinds, chains, states, inputs or the model
    default = await _labels(client, uri, MODEL, "param k: positive = ")
    assert {"R", "N", "sq", "pi", "sqrt"} <= default
    assert not default & {"dynamic", "shaft", "drive", "w", "V", "t", "delta", "speed"}
    # an output's value: states, inputs and time too
    value = await _labels(client, uri, MODEL, "output speed = ")
    assert {"w", "V", "R", "t", "sin"} <= value and not value & {"dynamic", "shaft", "drive", "delta"}
    # a law: its delta besides the names
    law = await _labels(client, uri, MODEL, "static(law = ")
    assert {"delta", "k", "t", "pi", "tanh"} <= law and not law & {"dynamic", "shaft"}
    # inside a library subsystem's call: its parameters as named arguments, those not yet given
    call = await _labels(client, uri, MODEL, "mech.dc_motor(R_a = R")
    assert {"L_a =", "K_m =", "J ="} <= call and "R_a =" not in call
    assert not call & {"A =", "Phi ="}  # another subsystem's
    # after a kind: its arguments
    kind = await _labels(client, uri, MODEL, "dynamic(")
    assert {"L =", "R =", "state =", "init ="} <= kind
    # a block's kind
    assert {"dynamic", "static", "connection"} <= await _labels(client, uri, MODEL, "block w: ")


@pytest.mark.asyncio
async def test_completion_inside_an_import_lists_the_files_it_may_name(client: LanguageClient, folder):
    text = 'model m\nimport "lib/'
    uri = await _open(client, folder / "m.pog", text)
    assert {"lib/fluid.pog", "lib/mechanical.pog"} <= await _labels(client, uri, text, 'import "lib/')
    text = 'model m\nimport "'
    uri = await _open(client, folder / "n.pog", text)
    beside = await _labels(client, uri, text, 'import "')
    assert {"lib/", "drive.pog", "lad.pog"} <= beside and "n.pog" not in beside  # not the file itself


def _decoded(data: list[int], text: str) -> dict[tuple[int, str], str]:
    """(line, the token's text) -> its type, from LSP's relative encoding."""
    lines = text.splitlines()
    found, line, column = {}, 0, 0
    for k in range(0, len(data), 5):
        delta_line, delta_column, length, kind, _ = data[k:k + 5]
        line += delta_line
        column = column + delta_column if delta_line == 0 else delta_column
        found[(line, lines[line][column:column + length])] = SEMANTIC_TYPES[kind]
    return found


@pytest.mark.asyncio
async def test_semantic_tokens_colour_states_parameters_inputs_and_kinds_apart(client: LanguageClient, folder):
    uri = await _open(client, folder / "drive.pog", MODEL)
    tokens = await client.text_document_semantic_tokens_full_async(
        types.SemanticTokensParams(types.TextDocumentIdentifier(uri)))
    found = _decoded(tokens.data, MODEL)
    assert found[(3, "R")] == "parameter" and found[(7, "R")] == "parameter"
    assert found[(5, "V")] == "property" and found[(10, "V")] == "property"
    assert found[(8, "w")] == "variable" and found[(11, "w")] == "variable"
    assert found[(8, "dynamic")] == "type" and found[(6, "sq")] == "function"
    assert found[(7, "mech")] == "namespace" and found[(7, "dc_motor")] == "namespace"
    assert found[(11, "speed")] == "event"


@pytest.mark.asyncio
async def test_hover_and_definition_follow_a_copy_of_a_repetition(client: LanguageClient, folder):
    uri = await _open(client, folder / "lad.pog", LADDER)
    assert list(client.diagnostics[uri]) == []
    ident = types.TextDocumentIdentifier(uri)
    for needle in ("cell_4.v", "cell_last.v"):
        line = next(k for k, row in enumerate(LADDER.splitlines()) if needle in row)
        column = LADDER.splitlines()[line].index(needle)
        copy = await client.text_document_hover_async(types.HoverParams(ident, types.Position(line, column + 2)))
        assert copy is not None and "**block** `cell`" in copy.contents.value, needle
        member = await client.text_document_hover_async(
            types.HoverParams(ident, types.Position(line, column + len(needle) - 1)))
        assert member is not None and "shunt voltage" in member.contents.value, needle
        there = await client.text_document_definition_async(
            types.DefinitionParams(ident, types.Position(line, column + len(needle) - 1)))
        assert there is not None and there.range.start.line == 9  # `block v:` inside the subsystem
    # a rename of the repeated block keeps each copy's suffix
    edit = await client.text_document_rename_async(types.RenameParams(ident, _end_of(LADDER, "block ce"), "stage"))
    changed = LADDER.splitlines()
    for change in sorted(edit.changes[uri], key=lambda e: (e.range.start.line, e.range.start.character),
                         reverse=True):
        row = changed[change.range.start.line]
        changed[change.range.start.line] = (row[:change.range.start.character] + change.new_text
                                            + row[change.range.end.character:])
    assert "output v_4 = stage_4.v [V]" in changed and "output v_end = stage_last.v [V]" in changed
