"""How long the C compiler takes over a large model's generated library, with its long functions cut into parts
(pogc.targets.chunks) and, as the baseline in the same run, whole.

The model is bench/derive_ladder.py's LC ladder.  For each size: `pogc gen --target c`'s library (`NAME.c`,
`NAME_run.c`) built as pogc's runtime builds it (`gcc -std=c99 -O2 -Wall -Wextra -Wpedantic -Werror -shared
-fPIC`), its wall time and peak memory; then the same with the parts joined back (`chunks.MOST` past any
function's length), up to `--baseline-most` states (it grows much faster).

    python bench/c_compile.py                          # 1 562, 3 125, 6 250, 12 500 states; whole up to 6 250
    python bench/c_compile.py 25000 --baseline-most 0  # one size, no baseline
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))
from support.networks import lc_ladder  # noqa: E402

import pogc  # noqa: E402
from pogc.ground.limits import DEFAULT_LIMITS  # noqa: E402
from pogc.running.simulation import C_FLAGS  # noqa: E402
from pogc.targets import chunks  # noqa: E402


def build(folder: Path, files: dict[str, str], name: str) -> tuple[float, float]:
    for file, text in files.items():
        (folder / file).write_text(text)
    command = ["gcc", *C_FLAGS, "-shared", "-fPIC", "-o", str(folder / f"lib{name}.so"), str(folder / f"{name}.c"),
               str(folder / f"{name}_run.c"), "-lm"]
    start = time.perf_counter()
    process = subprocess.Popen(command)
    _, status, usage = os.wait4(process.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{' '.join(command)} failed")
    return time.perf_counter() - start, usage.ru_maxrss / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("sizes", type=int, nargs="*", default=[1562, 3125, 6250, 12500])
    parser.add_argument("--baseline-most", type=int, default=6250, help="build the whole functions up to here")
    args = parser.parse_args()
    print(f"{'states':>7} {'parts [s]':>10} {'MiB':>6} {'whole [s]':>10} {'MiB':>6} {'whole/parts':>11}")
    previous = None
    for n in args.sizes:
        limits = dataclasses.replace(DEFAULT_LIMITS, states=max(DEFAULT_LIMITS.states, n),
                                     statements=max(DEFAULT_LIMITS.statements, 8 * n),
                                     dimension=max(DEFAULT_LIMITS.dimension, n))
        model = pogc.compile_source(lc_ladder(n), "ladder.pog", limits=limits)
        with tempfile.TemporaryDirectory() as scratch:
            parts = build(Path(scratch), pogc.generate(model, ["c"]), model.name)
            whole = None
            if n <= args.baseline_most:
                saved, chunks.MOST = chunks.MOST, 10 ** 9
                try:
                    whole = build(Path(scratch), pogc.generate(model, ["c"]), model.name)
                finally:
                    chunks.MOST = saved
        ratio = f"{whole[0] / parts[0]:>11.2f}" if whole else f"{'':>11}"
        shown = f"{whole[0]:>10.2f} {whole[1]:>6.0f}" if whole else f"{'-':>10} {'-':>6}"
        growth = f"  (x{parts[0] / previous:.2f} from the size before)" if previous else ""
        print(f"{n:>7} {parts[0]:>10.2f} {parts[1]:>6.0f} {shown} {ratio}{growth}", flush=True)
        previous = parts[0]


if __name__ == "__main__":
    main()
