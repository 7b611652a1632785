"""pogc: a compiler for Power-Oriented Graphs (POG) models.

    >>> import pogc
    >>> engine = pogc.load("models/engine.pog", n=6)
    >>> engine.L, engine.A, engine.B
    >>> files = pogc.generate(engine, ["c"])                    # {path: text}
    >>> run = pogc.simulate(engine, "python", 0.1, 1e-5, "midpoint")
    >>> runs = pogc.simulate_batch(engine, "c", 0.1, 1e-5, "rk4", [{"R_t": 0.3}, {"R_t": 0.6}])
    >>> report = pogc.analyse(engine, run)                     # with the run's energy books
    >>> point = pogc.equilibrium(engine)                       # and pogc.linearize, sweep, fit, scheme

Every verb of the command line is a function here (`pogc.pipeline`: compile and generate;
`pogc.api`: everything done with a compiled model), each returning a record.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from . import commands
from .language.diagnostics import Diagnostic, PogError, Span

if TYPE_CHECKING:
    from .api import (
        analyse,
        equilibrium,
        fit,
        linearize,
        linearize_symbolic,
        scheme,
        simulate,
        simulate_batch,
        sweep,
    )
    from .model import Model
    from .pipeline import compile_source, generate, load

# The compiler (sympy, lark) and NumPy are imported when the API is first touched, not with the package: a
# warm `pogc simulate` (pogc.launch) runs from the cache with none of it.
_LAZY = {"Model": "pogc.model", **{name: "pogc.pipeline" for name in ("compile_source", "generate", "load")},
         **{name: "pogc.api" for name in ("analyse", "equilibrium", "fit", "linearize", "linearize_symbolic",
                                          "scheme", "simulate", "simulate_batch", "sweep")}}


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module 'pogc' has no attribute {name!r}")
    value = getattr(commands.load(_LAZY[name]), name)
    globals()[name] = value
    return value


__all__ = ["Diagnostic", "Model", "PogError", "Span", "analyse", "compile_source", "equilibrium", "fit", "generate",
           "linearize", "linearize_symbolic", "load", "scheme", "simulate", "simulate_batch", "sweep"]
