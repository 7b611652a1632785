"""The long fuzzing run: many hostile inputs, each with a time and a memory bound.

    python bench/fuzz.py --cases 100000 --minutes 70 --jobs 2 --out /tmp/pogc-fuzz
    python bench/fuzz.py --only netlist --cases 20000 --jobs 2 --out /tmp/pogc-fuzz-netlists

Case k is `tests/support/fuzzing.any_case(k)`: for 7 seeds in 10 a model text
(`case(random.Random(k))`), for 2 a command line of any command with hostile
option values (`option_case`, run in the worker's process as `pogc ARGV`), and for
1 in 10 one of the other surfaces, 1 in 50 each: keyword overrides of `pogc.load`
(`override_case`), a mutated netlist or POG Modeler scheme for `pogc import`
(`netlist_case`), language-server frames of the wrong length (`frames_case`), a
unit string in a model and on `--set` (`units_case`), and a damaged run card
(`cards_case`, tests/support/fuzzing_surfaces.py); any finding is reproduced from
its seed alone.  Each worker process runs cases in turn and
reports, per case, the verdict (ok, a clean error, a crash), the seconds it
took and the peak memory of the process after it; a case that pushes the peak
past `--memory-mb` or runs past `--budget` seconds is a finding too, and its
worker is replaced by a fresh one.  Every `--simulate-every`-th case that
compiles is also simulated briefly with the Python simulator, and every
tenth of those with the C one.  Findings are written to `--out` as
`seed-K.pog` with `seed-K.txt` (what happened); the summary goes to stdout.

The suite's bounded version is tests/test_fuzz.py; docs/trust.md has the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import signal
import subprocess
import sys
import threading
import time
from collections import Counter
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT))


KINDS = ("model", "options", "overrides", "netlist", "frames", "units", "cards")


class _Overtime(Exception):
    pass


def _on_alarm(signum, frame):
    raise _Overtime()


def _peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: kB


def worker(seeds: list[int], budget: float, memory_mb: float, simulate_every: int) -> None:
    """Run the cases of `seeds`, one JSON line each on stdout; exit after a case that broke a bound."""
    import shutil
    import tempfile

    from support.fuzzing import any_case, run_case, run_netlist_case, run_option_case, run_override_case
    from support.fuzzing_surfaces import run_cards_case, run_frames_case, run_units_case

    # a safety net well above the bound, so a runaway case cannot take the machine with it
    limit = int(4 * memory_mb * 2**20) + 2**31
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    signal.signal(signal.SIGALRM, _on_alarm)
    compiled = 0
    scratch = Path(tempfile.mkdtemp(prefix="pogc-fuzz-"))  # where a command line's outputs go
    for seed in seeds:
        kind, payload = any_case(seed)
        before = _peak_mb()
        signal.setitimer(signal.ITIMER_REAL, 3 * budget)  # past this the case is stopped, and counted as overtime
        start = time.monotonic()
        try:
            if kind == "options":
                outputs = scratch / str(seed)
                outputs.mkdir()
                outcome = run_option_case(payload, str(outputs))
                shutil.rmtree(outputs, ignore_errors=True)
            elif kind == "overrides":
                outcome = run_override_case(*payload)
            elif kind == "netlist":
                outcome = run_netlist_case(*payload)
            elif kind == "frames":
                outcome = run_frames_case(payload, seed)
            elif kind == "units":
                outcome = run_units_case(*payload)
            elif kind == "cards":
                outcome = run_cards_case(payload, seed)
            else:
                outcome = run_case(payload)
                targets: tuple[str, ...] = ()
                if outcome.verdict == "ok":
                    compiled += 1
                    if compiled % simulate_every == 0:
                        targets = ("python", "c") if compiled % (10 * simulate_every) == 0 else ("python",)
                if targets:
                    outcome = run_case(payload, generate=False, simulate=targets)
            verdict, detail, seconds = outcome.verdict, outcome.detail, time.monotonic() - start
        except _Overtime:
            verdict, detail, seconds = "overtime", f"stopped after {3 * budget:g} s", time.monotonic() - start
        except MemoryError:
            verdict, detail, seconds = "memory", "MemoryError under the address-space limit", time.monotonic() - start
        finally:
            signal.setitimer(signal.ITIMER_REAL, 0)
        peak = _peak_mb()
        if verdict not in ("overtime", "memory"):
            if seconds > budget:
                verdict, detail = "overtime", f"{seconds:.1f} s (budget {budget:g} s)"
            elif peak > memory_mb and peak > before:
                verdict, detail = "memory", f"peak {peak:.0f} MB (bound {memory_mb:g} MB)"
        print(json.dumps({"seed": seed, "kind": kind, "verdict": verdict, "seconds": round(seconds, 4),
                          "peak_mb": round(peak), "detail": detail}), flush=True)
        if verdict in ("overtime", "memory"):
            return  # the process is no longer a clean measurement


def _spawn(seeds: list[int], args) -> subprocess.Popen:
    command = [sys.executable, __file__, "--worker", "--budget", str(args.budget), "--memory-mb", str(args.memory_mb),
               "--simulate-every", str(args.simulate_every)]
    process = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert process.stdin is not None
    process.stdin.write(" ".join(map(str, seeds)))
    process.stdin.close()
    return process


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cases", type=int, default=100_000, help="stop after this many cases")
    parser.add_argument("--minutes", type=float, default=None, help="stop after this long, even if cases remain")
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--budget", type=float, default=10.0, help="seconds per case")
    parser.add_argument("--memory-mb", type=float, default=1024.0, help="peak memory per case")
    parser.add_argument("--simulate-every", type=int, default=20, help="simulate every N-th case that compiles")
    parser.add_argument("--chunk", type=int, default=500, help="cases handed to a worker at a time")
    parser.add_argument("--out", type=Path, default=Path("fuzz-findings"))
    parser.add_argument("--only", choices=KINDS, default=None,
                        help="run only the cases of one kind (their seeds as in the mixed run)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker([int(s) for s in sys.stdin.read().split()], args.budget, args.memory_mb, args.simulate_every)
        return 0
    return run(args)


def run(args) -> int:
    """Hand chunks of seeds to `--jobs` workers (one thread each watches one), replacing workers that stop."""
    from support.fuzzing import any_case

    args.out.mkdir(parents=True, exist_ok=True)
    deadline = time.monotonic() + 60 * args.minutes if args.minutes else float("inf")
    pending = list(range(args.first_seed + args.cases - 1, args.first_seed - 1, -1))  # popped from the end
    if args.only:
        pending = [seed for seed in _seeds_of(args.only, args.first_seed, args.cases)][::-1]
    lock = threading.Lock()
    counts: Counter[str] = Counter()
    kinds: Counter[str] = Counter()
    totals = {"done": 0, "slowest": 0.0, "peak": 0.0}
    start = time.monotonic()

    def record(entry: dict) -> None:
        with lock:
            counts[entry["verdict"]] += 1
            kinds[f"{entry.get('kind', 'model')} {entry['verdict']}"] += 1
            totals["done"] += 1
            totals["slowest"] = max(totals["slowest"], entry.get("seconds", 0.0))
            totals["peak"] = max(totals["peak"], entry.get("peak_mb", 0.0))
            if totals["done"] % 5000 == 0:
                _progress(totals["done"], counts, start)
        if entry["verdict"] not in ("ok", "error"):
            _keep(args.out, entry, any_case(entry["seed"]))

    def job() -> None:
        while time.monotonic() < deadline:
            with lock:
                seeds = [pending.pop() for _ in range(min(args.chunk, len(pending)))]
            if not seeds:
                return
            process = _spawn(seeds, args)
            seen: set[int] = set()
            assert process.stdout is not None
            for line in process.stdout:
                entry = json.loads(line)
                seen.add(entry["seed"])
                record(entry)
                if time.monotonic() > deadline:
                    process.kill()
                    break
            process.wait()
            rest = [s for s in seeds if s not in seen]
            if rest and process.returncode not in (0, -signal.SIGKILL):
                # the interpreter itself died inside a case: that case is a finding
                record({"seed": rest[0], "verdict": "died", "detail": f"exit {process.returncode}"})
                rest = rest[1:]
            with lock:
                pending.extend(reversed(rest))

    threads = [threading.Thread(target=job) for _ in range(args.jobs)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    elapsed = time.monotonic() - start
    findings = sum(v for k, v in counts.items() if k not in ("ok", "error"))
    print(json.dumps({"cases": totals["done"], "seconds": round(elapsed),
                      "cases_per_second": round(totals["done"] / elapsed, 1), "verdicts": dict(counts),
                      "by_kind": dict(sorted(kinds.items())),
                      "slowest_case_s": totals["slowest"], "peak_memory_mb": totals["peak"], "findings": findings,
                      "budget_s": args.budget, "memory_bound_mb": args.memory_mb}, indent=2))
    return 1 if findings else 0


def _seeds_of(kind: str, first: int, count: int) -> list[int]:
    """The first `count` seeds from `first` whose case is of `kind` (the mixed run's own seeds)."""
    from support.fuzzing import kind_of

    found: list[int] = []
    seed = first
    while len(found) < count:
        if kind_of(seed) == kind:
            found.append(seed)
        seed += 1
    return found


def _progress(done: int, counts: Counter, start: float) -> None:
    sys.stderr.write(f"{done} cases in {time.monotonic() - start:.0f} s: {dict(counts)}\n")


def _keep(out: Path, record: dict, found: tuple[str, object]) -> None:
    stem = out / f"seed-{record['seed']}"
    kind, payload = found
    if kind == "model":
        stem.with_suffix(".pog").write_text(str(payload), encoding="utf-8", errors="surrogatepass")
    else:
        record = {**record, "input": repr(payload)}
    stem.with_suffix(".txt").write_text(json.dumps(record, indent=2) + "\n", encoding="utf-8")
    sys.stderr.write(f"finding: seed {record['seed']}: {record['verdict']}\n")


if __name__ == "__main__":
    raise SystemExit(main())
