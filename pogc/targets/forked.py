"""A model's targets rendered in processes forked from the one that compiled it (`pogc gen --jobs N`).

Each target's files depend on the model alone, so targets can be rendered
side by side.  A forked worker inherits the compiled model (a large one is
gigabytes of sympy objects, which pickling to a fresh interpreter would cost
more than rendering); only a target's name goes to a worker and only its
files come back, in the order `generate` gives them, so the files are the
same bytes as one process writes.  Each worker holds its own copy of the
pages of the model it touches (CPython's reference counts write to every
object read), so memory grows with the number of workers.  Where the system
cannot fork, or there is one target or one job, this is `generate`.
"""

from __future__ import annotations

import concurrent.futures
import gc
import multiprocessing
import signal

from pogc.compiler.model import Model
from pogc.targets import Files, generate, render_checked, target_list

# The model the workers render: set in the parent just before they are forked, so that each inherits it.
_MODEL: Model | None = None


def can_fork() -> bool:
    return "fork" in multiprocessing.get_all_start_methods()


def generate_forked(model: Model, targets, jobs: int) -> Files:
    """`generate(model, targets)`, the targets rendered by up to `jobs` forked workers."""
    global _MODEL
    names = target_list(targets)
    if jobs <= 1 or len(names) <= 1 or not can_fork():
        return generate(model, targets)
    _MODEL = model
    try:
        context = multiprocessing.get_context("fork")
        with concurrent.futures.ProcessPoolExecutor(max_workers=min(jobs, len(names)), mp_context=context,
                                                    initializer=_start_worker) as pool:
            rendered = [pool.submit(_render, name) for name in names]
            files: Files = {}
            for future in rendered:
                files.update(future.result())
            return files
    finally:
        _MODEL = None


def _start_worker() -> None:
    """A worker ignores Ctrl-C (the parent stops the pool, and no worker prints a traceback), and leaves the
    objects it inherited out of its collector's passes, which would write to (copy) every page of them."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    gc.freeze()


def _render(name: str) -> Files:
    assert _MODEL is not None, "a forked worker renders the model its parent set"
    return render_checked(_MODEL, name)  # P508 made here, where the model is, and sent back pickled
