"""The language server's memory over an editing session (#47 item 4): a `pogc lsp` gets 6 000 `didChange` of
models/rlc.pog alternating two texts, through the raw client of tests/support/rawlsp.py; every 1 000 edits a
request waits for the server to catch up and the server's resident memory is read (Linux /proc).  The
baseline is the first mark, in the same run: a bounded session stays within a few MB of it.

    python bench/lsp_memory.py [--edits 6000]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))


def resident_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS")


def main() -> int:
    from support.rawlsp import RawServer

    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--edits", type=int, default=6000)
    args = parser.parse_args()
    path = ROOT / "models" / "rlc.pog"
    text = path.read_text()
    other = text.replace("param R: positive = 10", "param R: positive = 11")
    server = RawServer()
    uri = server.open(path, text)
    marks = []
    for k in range(args.edits):
        server.send({"jsonrpc": "2.0", "method": "textDocument/didChange", "params": {
            "textDocument": {"uri": uri, "version": k + 2}, "contentChanges": [{"text": other if k % 2 else text}]}})
        if k % 1000 == 999:
            server.request("textDocument/documentSymbol", {"textDocument": {"uri": uri}}, timeout=600)
            marks.append(resident_mb(server.process.pid))
    server.close()
    print("resident MB every 1 000 edits:", " ".join(f"{m:.0f}" for m in marks))
    print(f"growth over the session: {marks[-1] - marks[0]:+.1f} MB ({marks[-1] / marks[0]:.3f} x the first mark)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
