"""The language server's latency where a modeller feels it: from a `didChange` to its `publishDiagnostics`.

A warm `pogc lsp` (started once, the document opened once) gets 50 edits of models/engine_full.pog, each a
new value of one parameter, one at a time; each edit's time runs from sending it to the diagnostics of its
version arriving (the server's debounce included).  The baseline, measured in the same run: a cold
`pogc check` of the same file, the whole process, 5 times.  Prints the medians and their ratio.

    python bench/lsp_latency.py
"""

from __future__ import annotations

import asyncio
import statistics
import subprocess
import sys
import time
from pathlib import Path

from lsprotocol import types
from pygls.lsp.client import LanguageClient

ROOT = Path(__file__).resolve().parent.parent
MODEL = ROOT / "models" / "engine_full.pog"
EDITS = 50


async def server_latencies() -> list[float]:
    client = LanguageClient("bench", "1")
    arrived: dict[int, float] = {}
    waiting: dict[int, asyncio.Future] = {}

    @client.feature(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
    def diagnostics(params: types.PublishDiagnosticsParams) -> None:
        if params.version is not None and params.version in waiting:
            arrived[params.version] = time.perf_counter()
            waiting.pop(params.version).set_result(list(params.diagnostics))

    await client.start_io(sys.executable, "-m", "pogc", "lsp")
    await client.initialize_async(types.InitializeParams(capabilities=types.ClientCapabilities()))
    client.initialized(types.InitializedParams())
    text = MODEL.read_text()
    uri = MODEL.resolve().as_uri()
    loop = asyncio.get_running_loop()
    waiting[1] = loop.create_future()
    client.text_document_did_open(types.DidOpenTextDocumentParams(types.TextDocumentItem(uri, "pog", 1, text)))
    assert await waiting[1] == [] if 1 in waiting else True
    times = []
    for version in range(2, EDITS + 2):
        edited = text.replace("positive = 31000", f"positive = {31000 + version}")
        assert edited != text
        waiting[version] = loop.create_future()
        sent = time.perf_counter()
        client.text_document_did_change(types.DidChangeTextDocumentParams(
            types.VersionedTextDocumentIdentifier(uri=uri, version=version),
            [types.TextDocumentContentChangeWholeDocument(text=edited)]))
        found = await waiting[version]
        assert found == [], found
        times.append(arrived[version] - sent)
    await client.shutdown_async(None)
    client.exit(None)
    await client.stop()
    return times


def cold_checks(rounds: int = 5) -> list[float]:
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "pogc", "check", str(MODEL)], check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    return times


def main() -> None:
    warm = asyncio.run(server_latencies())
    cold = cold_checks()
    median_warm, median_cold = statistics.median(warm), statistics.median(cold)
    print(f"engine_full, {EDITS} edits: didChange -> publishDiagnostics median {median_warm * 1e3:.0f} ms "
          f"(min {min(warm) * 1e3:.0f}, max {max(warm) * 1e3:.0f}); cold `pogc check` median "
          f"{median_cold * 1e3:.0f} ms; ratio warm/cold {median_warm / median_cold:.2f}")


if __name__ == "__main__":
    main()
