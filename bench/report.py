"""What the report's identity checks cost, against the derivation of the same model, measured in this run.

    python bench/report.py

For the bridge of static blocks (tests/models/bridge.pog) and an RC ladder of
200 states: the time to compile (parse → derive, the baseline), the time of
`pogc.analyse` (the report's structure: books, identities, passivity, modes),
their ratio, and the size of the text report (how readable its terms are,
in one number).  For the bridge, also the check the report used before —
`cancel(expand(element terms - dissipated))` — stopped after `--old-limit`
seconds if it has not finished.
"""

from __future__ import annotations

import argparse
import multiprocessing
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))


def _old_check(path: str, done) -> None:
    import sympy as sp

    import pogc
    from pogc.report.analysis import _dissipations

    model = pogc.load(path)
    start = time.perf_counter()
    total = sp.Add(*[d.expression for d in _dissipations(model)])
    sp.cancel(sp.expand(total - model.dissipated))
    done.value = time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--old-limit", type=float, default=120.0)
    args = parser.parse_args()
    from support.networks import rc_ladder

    import pogc

    cases = {"bridge (tests/models/bridge.pog)": (ROOT / "tests/models/bridge.pog").read_text(),
             "RC ladder, 200 states": rc_ladder(200)}
    from pogc.report.view import render_report

    print(f"{'model':34s} {'compile s':>10s} {'analyse s':>10s} {'analyse / compile':>18s} {'text report kB':>15s}")
    for name, text in cases.items():
        start = time.perf_counter()
        model = pogc.compile_source(text, "bench.pog")
        compiled = time.perf_counter() - start
        start = time.perf_counter()
        report = pogc.analyse(model)
        analysed = time.perf_counter() - start
        size = len(render_report(report, "text", "pogc report").encode()) / 1000
        print(f"{name:34s} {compiled:10.2f} {analysed:10.2f} {analysed / compiled:18.2f} {size:15.0f}")
    done = multiprocessing.Value("d", -1.0)
    process = multiprocessing.Process(target=_old_check, args=(str(ROOT / "tests/models/bridge.pog"), done))
    process.start()
    process.join(args.old_limit)
    if process.is_alive():
        process.terminate()
        print(f"\nthe former check, cancel(expand(...)), on the bridge: not done after {args.old_limit:g} s")
    else:
        print(f"\nthe former check, cancel(expand(...)), on the bridge: {done.value:.2f} s")


if __name__ == "__main__":
    main()
