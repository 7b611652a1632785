"""pogc: a compiler for Power-Oriented Graphs (POG) models.

    >>> import pogc
    >>> engine = pogc.load("models/engine.pog", n=6)
    >>> engine.L, engine.A, engine.B
"""

from .language.diagnostics import Diagnostic, PogError, Span
from .model import Model
from .pipeline import compile_source, load

__all__ = ["Diagnostic", "Model", "PogError", "Span", "compile_source", "load"]
