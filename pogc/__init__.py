"""pogc: a compiler for Power-Oriented Graphs (POG) models.

    >>> import pogc
    >>> engine = pogc.load("models/engine.pog", n=6)
    >>> engine.L, engine.A, engine.B
    >>> files = pogc.generate(engine, ["c"])                    # {path: text}
    >>> run = pogc.simulate(engine, "python", 0.1, 1e-5, "midpoint")
    >>> runs = pogc.simulate_batch(engine, "c", 0.1, 1e-5, "rk4", [{"R_t": 0.3}, {"R_t": 0.6}])
    >>> report = pogc.analyse(engine, run)                     # with the run's energy books
"""

from .language.diagnostics import Diagnostic, PogError, Span
from .model import Model
from .pipeline import analyse, compile_source, generate, load, simulate, simulate_batch

__all__ = ["Diagnostic", "Model", "PogError", "Span", "analyse", "compile_source", "generate", "load", "simulate",
           "simulate_batch"]
