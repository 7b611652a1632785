"""pogc: a compiler for Power-Oriented Graphs (POG) models.

    >>> import pogc
    >>> engine = pogc.load("models/engine.pog", n=6)
    >>> engine.L, engine.A, engine.B
    >>> files = pogc.generate(engine, ["c"])                    # {path: text}
    >>> run = pogc.simulate(engine, "python", 0.1, 1e-5, "midpoint")
    >>> runs = pogc.simulate_batch(engine, "c", 0.1, 1e-5, "rk4", [{"R_t": 0.3}, {"R_t": 0.6}])
    >>> report = pogc.analyse(engine, run)                     # with the run's energy books
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from .language.diagnostics import Diagnostic, PogError, Span

if TYPE_CHECKING:
    from .model import Model
    from .pipeline import analyse, compile_source, generate, load, simulate, simulate_batch

# The compiler (sympy, lark) is imported when the API is first touched, not with the package: a warm
# `pogc simulate` (pogc.launch) runs from the cache with none of it.
_LAZY = {"Model": "model", **{name: "pipeline" for name in ("analyse", "compile_source", "generate", "load",
                                                            "simulate", "simulate_batch")}}


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module 'pogc' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_LAZY[name]}", __name__), name)
    globals()[name] = value
    return value


__all__ = ["Diagnostic", "Model", "PogError", "Span", "analyse", "compile_source", "generate", "load", "simulate",
           "simulate_batch"]
