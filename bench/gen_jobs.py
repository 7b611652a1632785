"""`pogc gen --target all` of a large ladder in one process and with `--jobs`, in turns, in one run.

The flat LC ladder of bench/derive_ladder.py (n states), generated for every
target into a fresh directory by whole `pogc gen` processes: first with
`--jobs 1` (the baseline), then with each `--jobs` given.  Each line prints the
wall time, the largest resident memory of one process (the parent or a
worker) and the largest sum over the process and its workers, sampled from
/proc every 0.1 s (Linux), and checks that the files are the baseline's bytes.

    python bench/gen_jobs.py 25000            # --jobs 1 against --jobs 2
    python bench/gen_jobs.py 100000 2 3
"""

from __future__ import annotations

import filecmp
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from derive_ladder import limit_options  # noqa: E402
from support.networks import lc_ladder  # noqa: E402

PAGE = os.sysconf("SC_PAGE_SIZE")


def _tree(root: int) -> list[int]:
    """The process and its descendants, from /proc."""
    parents: dict[int, list[int]] = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as stat:
                    parent = int(stat.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            parents.setdefault(parent, []).append(int(entry))
    found, todo = [], [root]
    while todo:
        pid = todo.pop()
        found.append(pid)
        todo.extend(parents.get(pid, []))
    return found


def _resident(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/statm") as statm:
            return int(statm.read().split()[1]) * PAGE
    except (OSError, IndexError, ValueError):
        return 0


def run(command: list[str]) -> tuple[float, float, float]:
    """Wall seconds, the largest one process's MiB, the largest sum's MiB."""
    start = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    one = total = 0
    while process.poll() is None:
        sizes = [_resident(pid) for pid in _tree(process.pid)]
        one, total = max(one, max(sizes, default=0)), max(total, sum(sizes))
        time.sleep(0.1)
    wall = time.perf_counter() - start
    if process.returncode:
        raise SystemExit(f"{' '.join(command)} failed:\n{process.stderr.read().decode()}")  # type: ignore[union-attr]
    return wall, one / 2 ** 20, total / 2 ** 20


def main() -> None:
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 25000
    jobs = [int(j) for j in sys.argv[2:]] or [2]
    with tempfile.TemporaryDirectory() as scratch:
        model = Path(scratch) / "ladder.pog"
        model.write_text(lc_ladder(n))
        print(f"{n} states, `pogc gen --target all`:")
        baseline = None
        for count in [1, *jobs]:
            out = Path(scratch) / f"jobs{count}"
            wall, one, total = run([sys.executable, "-m", "pogc", "gen", str(model), "--target", "all",
                                    "--jobs", str(count), "-o", str(out), *limit_options(n)])
            if baseline is None:
                baseline = out
            else:
                names = sorted(p.name for p in baseline.iterdir())
                assert names == sorted(p.name for p in out.iterdir())
                _, differ, errors = filecmp.cmpfiles(baseline, out, names, shallow=False)
                assert not differ and not errors, differ + errors
            print(f"  --jobs {count}: {wall:7.2f} s   one process {one:7.0f} MiB   all of them {total:7.0f} MiB")


if __name__ == "__main__":
    main()
