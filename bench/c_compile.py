"""How long the C compiler takes over a large model's generated library, with its long functions cut into parts
in files of their own (pogc.targets.chunks) and, as the baseline in the same run, whole.

The model is bench/derive_ladder.py's LC ladder.  For each size: `pogc gen --target c`'s library (`NAME.c`, its
parts' files `NAME_part*.c`, `NAME_run.c`) built as pogc's runtime builds it (`toolchain.build_program`: `gcc
-std=c99 -O2 -Wall -Wextra -Wpedantic -Werror -fPIC -c` on each file, as many at once as there are cores, then
the link), its wall time, the compilers' CPU time and the largest compiler's peak memory; then the same with the
functions whole (`chunks.MOST` past any function's length), up to `--baseline-most` states (it grows much
faster).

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
from pogc.targets.chunks import unit_sources  # noqa: E402

BUILD = """import resource, sys
from pathlib import Path
from pogc.ground import toolchain
folder, name, flags, sources = Path(sys.argv[1]), sys.argv[2], sys.argv[3].split(), sys.argv[4:]
toolchain.build_program("gcc", tuple(flags), sources, folder / f"lib{name}.so", True, folder, "the ladder", "")
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
"""


def build(folder: Path, files: dict[str, str], name: str) -> tuple[float, float, float]:
    """Wall time, CPU time and the largest compiler's peak memory, the build in a small process of its own:
    a process forked from this one starts with its memory (2 GB at 100 000 states), which would count."""
    for file, text in files.items():
        (folder / file).write_text(text)
    sources = [s for file in (f"{name}.c", f"{name}_run.c") for s in unit_sources(file, files)]
    start = time.perf_counter()
    process = subprocess.Popen([sys.executable, "-c", BUILD, str(folder), name, " ".join(C_FLAGS), *sources],
                               env={**os.environ, "PYTHONPATH": str(ROOT)}, stdout=subprocess.PIPE, text=True)
    printed = process.stdout.read() if process.stdout else ""
    _, status, usage = os.wait4(process.pid, 0)  # the process and the compilers it waited for
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"building {name} failed")
    return time.perf_counter() - start, usage.ru_utime + usage.ru_stime, int(printed.split()[-1]) / 1024


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("sizes", type=int, nargs="*", default=[1562, 3125, 6250, 12500])
    parser.add_argument("--baseline-most", type=int, default=6250, help="build the whole functions up to here")
    parser.add_argument("--most", type=int, default=chunks.MOST, help="terms per part (chunks.MOST)")
    parser.add_argument("--file-most", type=int, default=chunks.FILE_MOST, help="terms per file (chunks.FILE_MOST)")
    args = parser.parse_args()
    chunks.MOST, chunks.FILE_MOST = args.most, args.file_most
    print(f"{'states':>7} {'files':>5} {'parts [s]':>10} {'CPU [s]':>8} {'MiB':>6} {'whole [s]':>10} {'CPU [s]':>8} "
          f"{'whole/parts':>11}")
    previous = None
    for n in args.sizes:
        limits = dataclasses.replace(DEFAULT_LIMITS, states=max(DEFAULT_LIMITS.states, n),
                                     statements=max(DEFAULT_LIMITS.statements, 8 * n),
                                     dimension=max(DEFAULT_LIMITS.dimension, n),
                                     source_size=max(DEFAULT_LIMITS.source_size, 128 * n))
        model = pogc.compile_source(lc_ladder(n), "ladder.pog", limits=limits)
        with tempfile.TemporaryDirectory() as scratch:
            files = pogc.generate(model, ["c"])
            parts = build(Path(scratch), files, model.name)
            count = len(unit_sources(f"{model.name}.c", files))
            whole = None
            if n <= args.baseline_most:
                saved, chunks.MOST = chunks.MOST, 10 ** 9
                try:
                    whole = build(Path(tempfile.mkdtemp(dir=scratch)), pogc.generate(model, ["c"]), model.name)
                finally:
                    chunks.MOST = saved
        ratio = f"{whole[0] / parts[0]:>11.2f}" if whole else f"{'':>11}"
        shown = f"{whole[0]:>10.2f} {whole[1]:>8.1f}" if whole else f"{'-':>10} {'-':>8}"
        growth = f"  (x{parts[0] / previous:.2f} from the size before)" if previous else ""
        print(f"{n:>7} {count:>5} {parts[0]:>10.2f} {parts[1]:>8.1f} {parts[2]:>6.0f} {shown} {ratio}{growth}",
              flush=True)
        previous = parts[0]


if __name__ == "__main__":
    main()
