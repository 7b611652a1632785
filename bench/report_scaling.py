"""The report of a growing LC ladder: its time per doubling of the states (#50).

`pogc.analyse` and the HTML report, timed at each size, with the ratio to the size before (2.0 is linear,
4.0 quadratic); the model is compiled outside the time.  With `--tree DIR` the same is measured with the pogc
of another checkout (`git worktree add DIR REV`), in a process of its own, side by side.

    python bench/report_scaling.py 100 200 400 800
    python bench/report_scaling.py 100 200 400 800 --tree /tmp/base
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def ladder(n: int) -> str:
    """n LC sections in one chain: 2n states (the scaling tests' ladder)."""
    lines = ["model ladder", "param L0: positive = 1e-3", "param C0: positive = 1e-4", "param R0: positive = 0.05",
             "input V: across = 1"]
    sections = ["V -> (s0)"]
    for k in range(n):
        lines += [f"block i{k}: dynamic(L0, R0, state = through)", f"block v{k}: dynamic(C0, state = across)"]
        sections.append(f"i{k} (a{k}) v{k} (s{k + 1})")
    lines.append("chain { " + " ".join(sections) + " <- 0 }")
    return "\n".join(lines) + "\n"


def measure(sizes: list[int]) -> list[float]:
    import pogc
    from pogc.report.view import render_report

    seconds = []
    for n in sizes:
        model = pogc.compile_source(ladder(n), "ladder.pog")
        start = time.perf_counter()
        render_report(pogc.analyse(model), "html", "pogc report")
        seconds.append(time.perf_counter() - start)
    return seconds


def _table(label: str, sizes: list[int], seconds: list[float]) -> None:
    print(f"{label}:")
    for k, (n, s) in enumerate(zip(sizes, seconds)):
        ratio = f"{s / seconds[k - 1]:.2f}" if k else "-"
        print(f"  {2 * n:6d} states  {s:8.2f} s  ratio {ratio}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("sizes", nargs="+", type=int, help="LC sections (2 states each)")
    parser.add_argument("--tree", help="another checkout of pogc, measured in a process of its own")
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)  # the other tree's answer
    args = parser.parse_args()
    if args.json:
        print(json.dumps(measure(args.sizes)))
        return
    if args.tree:
        environment = {**os.environ, "PYTHONPATH": str(Path(args.tree).resolve())}
        found = subprocess.run([sys.executable, __file__, *map(str, args.sizes), "--json"], env=environment,
                               capture_output=True, text=True, check=True, cwd=args.tree)
        _table(f"the tree at {args.tree}", args.sizes, json.loads(found.stdout))
    sys.path.insert(0, str(ROOT))
    _table("this tree", args.sizes, measure(args.sizes))


if __name__ == "__main__":
    main()
