"""The playground's latency in the browser, against the language server's on the same machine and in the same run.

Headless Chromium (Debian's) opens the built playground (`web/build.py`, served on the loopback with every
other request refused) and measures:

* load: from opening the page to its first diagnostics (Pyodide started, the wheels unpacked, pogc imported,
  the first example checked), ROUNDS fresh browsers;
* keystrokes: models/engine_full.pog typed into the editor, then 40 keystrokes, each a new value of one
  parameter (a digit typed after `positive = 31000`, then removed), each timed from the key to its
  diagnostics on the page, with the page's pause before a check (150 ms) and without it (`?debounce=0`,
  what `pogc lsp` does);
* the baseline: `pogc lsp`'s `didChange` -> `publishDiagnostics` on the same edits (bench/lsp_latency.py).

    python bench/playground_latency.py                 # builds the playground into a temporary folder
    python bench/playground_latency.py --dist web/dist # one built already
"""

from __future__ import annotations

import argparse
import asyncio
import functools
import http.server
import json
import statistics
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))
import lsp_latency  # noqa: E402  (the language server's figure, measured the same way)

MODEL = ROOT / "models" / "engine_full.pog"
MARKER = "positive = 31000"
KEYSTROKES = 40


class Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:
        pass


def serve(folder: Path) -> tuple[http.server.ThreadingHTTPServer, str]:
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(Quiet, directory=str(folder)))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, f"http://127.0.0.1:{server.server_address[1]}/"


def browser(url: str) -> dict:
    done = subprocess.run(["node", str(ROOT / "web" / "test" / "browser.mjs"), "latency", url, str(MODEL), MARKER,
                           str(KEYSTROKES)], capture_output=True, text=True, timeout=1200, cwd=ROOT / "web")
    if done.returncode != 0:
        raise SystemExit(done.stderr[-3000:])
    result = json.loads(done.stdout)
    if result["blocked"] or result["errors"] or result["diagnostics"]:
        raise SystemExit(f"the page reached the network, failed or found errors: {result}")
    return result


def line(label: str, values: list[float]) -> str:
    return (f"| {label} | {statistics.median(values):.0f} ms | {min(values):.0f} | {max(values):.0f} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--dist", type=Path, help="a built playground (default: build one now)")
    parser.add_argument("--rounds", type=int, default=3, help="fresh page loads")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as scratch:
        dist = args.dist
        if dist is None:
            dist = Path(scratch) / "dist"
            subprocess.run([sys.executable, str(ROOT / "web" / "build.py"), "-o", str(dist)], check=True,
                           stdout=subprocess.DEVNULL)
        server, url = serve(dist)
        paused = [browser(url) for _ in range(args.rounds)]
        immediate = browser(url + "?debounce=0")
        server.shutdown()
    lsp = [1000 * t for t in asyncio.run(lsp_latency.server_latencies())]
    loads = [1000 * r["firstDiagnostic"] for r in paused + [immediate]]
    keys = [t for r in paused for t in r["keystrokes"]]
    print(f"engine_full, {KEYSTROKES} keystrokes per page; {args.rounds + 1} page loads\n")
    print("| | median | min | max |\n|---|---:|---:|---:|")
    print(line("page load → first diagnostics", loads))
    print(line("keystroke → diagnostics, the page's 150 ms pause", keys))
    print(line("keystroke → diagnostics, no pause (`?debounce=0`)", immediate["keystrokes"]))
    print(line("of which pogc's check in Pyodide", immediate["python"]))
    print(line("`pogc lsp`: didChange → publishDiagnostics (bench/lsp_latency.py)", lsp))
    ratio = statistics.median(immediate["keystrokes"]) / statistics.median(lsp)
    print(f"\nbrowser (no pause) / language server: {ratio:.2f}")


if __name__ == "__main__":
    main()
