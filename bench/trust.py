"""What hostile inputs cost now: syntax-error recovery, large files, the limits' refusals.

    python bench/trust.py

Each figure is measured in this run.  Recovery is linear if 100 000 bad lines
take about ten times what 10 000 take (the ratio printed); a file at the size
limit is parsed in bounded memory (the peak of a fresh process, printed in MB);
every refusal of a limit comes before the work it refuses, so each takes
about as long as compiling a small model (the baseline, also printed).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BASE = """model m
param R: positive = 2 [Ohm] "r"
input V: across = 1 [V] "v"
block i: dynamic(1, R, state = through) [A] "i"
chain { V -> (1) i (2) <- 0 }
"""

# Run in a fresh interpreter each, so that the peak memory is that of the one case.
_PROBE = """
import json, resource, sys, time
sys.path.insert(0, {root!r})
import pogc
text = open(sys.argv[1], encoding="utf-8").read()
start = time.perf_counter()
try:
    pogc.compile_source(text, "bench.pog")
    verdict = "ok"
except pogc.PogError as error:
    verdict = error.diagnostics[0].code + (f" (+{{error.omitted}} counted)" if error.omitted else "")
seconds = time.perf_counter() - start
print(json.dumps({{"verdict": verdict, "seconds": seconds,
                  "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}}))
"""


def measure(text: str, scratch: Path) -> dict:
    path = scratch / "case.pog"
    path.write_text(text, encoding="utf-8")
    out = subprocess.run([sys.executable, "-c", _PROBE.format(root=str(ROOT)), str(path)], capture_output=True,
                         text=True, check=True, timeout=600).stdout
    return json.loads(out)


def main() -> None:
    import tempfile

    cases = {
        "baseline: a small valid model": BASE,
        "10 000 bad lines": "model m\n" + "param = = =\n" * 10_000,
        "100 000 bad lines": "model m\n" + "param = = =\n" * 100_000,
        "a 3.9 MB doc string (under the size limit)": 'model m "' + "x" * 3_900_000 + '"\n' + BASE[8:],
        "a 10 MB doc string (over it)": 'model m "' + "x" * 10_000_000 + '"\n' + BASE[8:],
        "sum of 5000 terms": BASE + "output o = " + " + ".join(["R"] * 5000) + " * i\n",
        "dim n = 10^9": BASE + "dim n = 10^9\nlet s = ones(n)\n",
        "10^10^10": BASE + "let s = 10^10^10\n",
        "1e100000000": BASE + "let s = 1e100000000\n",
        "10 000 unary minus signs": BASE + "let s = " + "-" * 10_000 + "R\n",
    }
    results = {}
    with tempfile.TemporaryDirectory() as scratch:
        for name, text in cases.items():
            results[name] = measure(text, Path(scratch))
    base = results["baseline: a small valid model"]["seconds"]
    print(f"{'case':46s} {'verdict':24s} {'seconds':>9s} {'x baseline':>11s} {'peak MB':>8s}")
    for name, r in results.items():
        print(f"{name:46s} {r['verdict']:24s} {r['seconds']:9.3f} {r['seconds'] / base:11.1f} {r['peak_mb']:8.0f}")
    ratio = results["100 000 bad lines"]["seconds"] / results["10 000 bad lines"]["seconds"]
    print(f"\nrecovery: 100 000 bad lines take {ratio:.1f}x what 10 000 take (linear: about 10)")


if __name__ == "__main__":
    main()
