"""`pogc lsp` against a careless or hostile editor and workspace (#47 items 1-6): frames of the wrong length,
files outside the workspace through links, FIFOs, a long editing session, a rename onto a taken name, a file
rewritten behind the cache's back.  Through a raw JSON-RPC client (tests/support/rawlsp.py), below pygls's
own, since the framing bugs are there."""

from __future__ import annotations

import json
import os
import sys
import threading
from pathlib import Path

import pytest
from conftest import ROOT

pytest.importorskip("pygls")
from support.rawlsp import Chunked, RawServer, frame  # noqa: E402

from pogc.front import framing  # noqa: E402
from pogc.front.lsp import Files, Settings, server  # noqa: E402

SMALL = 'model m  "Ω, a character of two bytes"\nblock x: dynamic(1)\nchain { 0 -> (1) x (2) <- 0 }\n'


def _symbols(server_: RawServer, uri: str) -> list[str]:
    answer = server_.request("textDocument/documentSymbol", {"textDocument": {"uri": uri}})
    return [s["name"] for s in answer["result"]]


@pytest.mark.parametrize("framing_error", [{"delta": 10}, {"delta": -10}, {"in_characters": True}])
def test_a_frame_of_the_wrong_length_costs_nothing_and_the_server_answers_after_it(tmp_path, framing_error):
    path = tmp_path / "m.pog"
    path.write_text(SMALL)
    lsp = RawServer()
    uri = path.resolve().as_uri()
    lsp.send({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {"textDocument": {
        "uri": uri, "languageId": "pog", "version": 1, "text": SMALL}}}, **framing_error)
    assert _symbols(lsp, uri) == ["x"]  # the misframed didOpen was read, and the next request answered
    assert "read as it is" in lsp.close()


def test_a_huge_length_is_dropped_without_its_memory_and_the_session_goes_on(tmp_path):
    path = tmp_path / "m.pog"
    path.write_text(SMALL)
    lsp = RawServer()
    lsp.write(b"Content-Length: 99999999999999\r\n\r\n" + b'{"jsonrpc": "2.0", "method": "x"}')
    uri = lsp.open(path)
    assert _symbols(lsp, uri) == ["x"]
    assert "above the bound" in lsp.close()


def test_garbage_between_frames_is_dropped_and_named():
    lsp = RawServer()
    lsp.write(b"no header here\r\n\r\n")
    lsp.write(b"Content-Length: 12\r\n\r\nnot json at all\r\n")
    answer = lsp.request("workspace/symbol", {"query": "zzz_nothing"})
    assert answer["result"] == []
    err = lsp.close()
    assert "not JSON: dropped" in err and "without a Content-Length header: dropped" in err


def test_frames_split_anywhere_and_joined_anyhow_read_as_written():
    """The reader alone: every message whole, however the bytes arrive."""
    messages = [{"jsonrpc": "2.0", "id": k, "method": "m", "params": {"text": "Content-Length: 5\\r\\n" * k}}
                for k in range(5)]
    data = b"".join(frame(m) for m in messages)
    for size in (1, 7, 64, len(data)):
        stream = Chunked(data, size)
        frames = framing.Frames(stream, log=lambda text: None)
        read = []
        while (line := frames.readline()) != b"":
            if line == b"\r\n":
                read.append(json.loads(frames.read()))
        assert read == messages, size


def _workspace(tmp_path: Path) -> Path:
    root = tmp_path / "workspace"
    root.mkdir()
    (root / "own.pog").write_text("model own\nblock inside_block: dynamic(1)\n"
                                  "chain { 0 -> (1) inside_block (2) <- 0 }\n")
    return root


def test_a_link_to_a_file_outside_the_workspace_is_not_searched(tmp_path):
    root = _workspace(tmp_path)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "secret.pog").write_text("model secret\nblock secret_block: dynamic(1)\n"
                                          "chain { 0 -> (1) secret_block (2) <- 0 }\n")
    (root / "link.pog").symlink_to(elsewhere / "secret.pog")
    lsp = RawServer(root)
    names = {s["name"] for s in lsp.request("workspace/symbol", {"query": "block"})["result"]}
    lsp.close()
    assert "inside_block" in names and "secret_block" not in names


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX FIFOs")
def test_a_fifo_named_like_a_model_in_the_workspace_does_not_hang_the_search(tmp_path):
    root = _workspace(tmp_path)
    os.mkfifo(root / "x.pog")
    lsp = RawServer(root)
    names = {s["name"] for s in lsp.request("workspace/symbol", {"query": "block"}, timeout=60)["result"]}
    assert "inside_block" in names
    assert lsp.request("workspace/symbol", {"query": "own"}, timeout=60)["result"]  # and the next one too
    lsp.close()


def test_a_rename_onto_a_name_the_scope_has_is_refused_with_pogcs_message(tmp_path):
    path = tmp_path / "rlc.pog"
    path.write_text((ROOT / "models" / "rlc.pog").read_text())
    lsp = RawServer(tmp_path)
    uri = lsp.open(path)
    line = next(k for k, text in enumerate(path.read_text().split("\n")) if text.startswith("param R"))
    answer = lsp.request("textDocument/rename", {"textDocument": {"uri": uri}, "position": {"line": line,
                                                                                          "character": 6},
                                                 "newName": "L"})
    lsp.close()
    error = answer["error"]
    assert error["code"] == -32803 and "`L` is already declared" in error["message"]
    assert "Traceback" not in json.dumps(error)


def test_an_editing_session_keeps_no_more_than_its_caches(tmp_path):
    """Thousands of edits, alternating two texts: what the server holds stays bounded (pygls kept a future of
    every notification)."""
    text = (ROOT / "models" / "rlc.pog").read_text()
    other = text.replace("= 10 ", "= 11 ")
    r_in, w_in = os.pipe()
    r_out, w_out = os.pipe()
    ls = server(Settings())
    thread = threading.Thread(target=lambda: ls.start_io(framing.Frames(os.fdopen(r_in, "rb", buffering=0)),
                                                         os.fdopen(w_out, "wb")), daemon=True)
    thread.start()
    threading.Thread(target=lambda: [None for _ in iter(lambda: os.read(r_out, 1 << 16), b"")], daemon=True).start()
    os.write(w_in, frame({"jsonrpc": "2.0", "id": 1, "method": "initialize", "params": {"capabilities": {}}}))
    os.write(w_in, frame({"jsonrpc": "2.0", "method": "initialized", "params": {}}))
    uri = (tmp_path / "rlc.pog").as_uri()
    os.write(w_in, frame({"jsonrpc": "2.0", "method": "textDocument/didOpen", "params": {"textDocument": {
        "uri": uri, "languageId": "pog", "version": 1, "text": text}}}))
    for k in range(600):
        os.write(w_in, frame({"jsonrpc": "2.0", "method": "textDocument/didChange", "params": {
            "textDocument": {"uri": uri, "version": k + 2}, "contentChanges": [{"text": other if k % 2 else text}]}}))
    os.write(w_in, frame({"jsonrpc": "2.0", "id": 2, "method": "shutdown"}))
    os.write(w_in, frame({"jsonrpc": "2.0", "method": "exit"}))
    os.close(w_in)
    thread.join(120)
    assert len(ls.protocol._request_futures) <= 100


def test_a_file_rewritten_with_its_size_and_time_restored_is_read_again(tmp_path):
    path = tmp_path / "lib.pog"
    path.write_text("model a\n")
    files = Files(lambda p: None, lambda: Settings().limits)
    assert files.read(path, 1000) == b"model a\n"
    stamp = os.stat(path)
    path.write_text("model b\n")  # same size
    os.utime(path, ns=(stamp.st_atime_ns, stamp.st_mtime_ns))  # and the same modification time
    assert files.read(path, 1000) == b"model b\n"


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="POSIX FIFOs")
def test_the_servers_reader_never_opens_a_fifo(tmp_path):
    os.mkfifo(tmp_path / "x.pog")
    files = Files(lambda p: None, lambda: Settings().limits)
    with pytest.raises(OSError):
        files.read(tmp_path / "x.pog", 1000)
    assert files.module(str(tmp_path / "x.pog")) is None


if sys.platform == "win32":  # pragma: no cover - the reader's pauses are POSIX's select
    pytestmark = pytest.mark.skip("POSIX only")
