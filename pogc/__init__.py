"""pogc: a compiler for Power-Oriented Graphs (POG) models.

    >>> import pogc
    >>> engine = pogc.load("models/engine.pog", n=6)
    >>> engine.L, engine.A, engine.B
    >>> files = pogc.generate(engine, ["c"])                    # {path: text}
    >>> run = pogc.simulate(engine, "python", 0.1, 1e-5, "midpoint")
    >>> runs = pogc.simulate_batch(engine, "c", 0.1, 1e-5, "rk4", [{"R_t": 0.3}, {"R_t": 0.6}])
    >>> report = pogc.analyse(engine, run)                     # with the run's energy books
    >>> point = pogc.equilibrium(engine)                       # and pogc.linearize, sweep, fit, scheme

Every verb of the command line is a function here (`pogc.compiler.pipeline`: compile; `pogc.targets`: generate;
`pogc.front.api`: everything done with a compiled model), each returning a record.
"""

from __future__ import annotations

import functools
import sys
import types
from typing import TYPE_CHECKING

from pogc.front import commands, moved
from pogc.ground import display
from pogc.ground.diagnostics import Diagnostic, PogError, Span

if TYPE_CHECKING:
    from pogc.compiler.model import Model
    from pogc.compiler.pipeline import compile_source, load
    from pogc.front.api import (
        analyse,
        equilibrium,
        fit,
        import_network,
        invert,
        linearize,
        linearize_symbolic,
        reduce,
        scheme,
        simulate,
        simulate_batch,
        sweep,
        transfer,
        transform,
    )
    from pogc.targets import generate

# The compiler (sympy, lark) and NumPy are imported when the API is first touched, not with the package: a
# warm `pogc simulate` (pogc.front.launch) runs from the cache with none of it.
_LAZY = {"Model": "pogc.compiler.model", "generate": "pogc.targets",
         **{name: "pogc.compiler.pipeline" for name in ("compile_source", "load")},
         **{name: "pogc.front.api" for name in ("analyse", "equilibrium", "fit", "import_network", "invert",
                                          "linearize", "linearize_symbolic", "reduce", "scheme", "simulate",
                                          "simulate_batch", "sweep", "transfer", "transform")}}


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module 'pogc' has no attribute {name!r}")
    value = getattr(commands.load(_LAZY[name]), name)
    if isinstance(value, types.FunctionType):
        value = _under_sympy_defaults(value)
    globals()[name] = value
    return value


def _under_sympy_defaults(verb):
    """`verb` run with sympy's global `evaluate` and `distribute` as sympy starts them: a caller inside
    `with sympy.evaluate(False):` (a notebook's, for display) would otherwise get a model built of
    unevaluated expressions, and other files (the printers' own settings are `printers.OWN_SETTINGS`)."""
    @functools.wraps(verb)
    def call(*args, **kwargs):
        from sympy.core.parameters import distribute, evaluate  # here: `import pogc` loads no sympy

        with evaluate(True), distribute(True):
            return verb(*args, **kwargs)
    return call


def __dir__() -> list[str]:
    """What `pogc.<TAB>` completes: the lazy API's names too, before any of them was used (#48)."""
    return sorted({*globals(), *_LAZY})


def register_notebook_display(shell) -> None:
    """Show models and runs rich in IPython's `shell` (a Jupyter kernel): a `Model` as HTML (its scheme, its
    state equations, its parameters) and LaTeX, a `Trajectory` as a table and a plot, a `Report` as its HTML
    page and as Markdown (pogc/notebook.py).  By type name, so nothing is imported until one is shown; done
    when pogc is imported into a running IPython."""
    formatters = shell.display_formatter.formatters

    def view(name: str):
        return lambda value: getattr(commands.load("pogc.front.notebook"), name)(value)
    formatters["text/html"].for_type_by_name("pogc.compiler.model", "Model", view("model_html"))
    formatters["text/latex"].for_type_by_name("pogc.compiler.model", "Model", view("model_latex"))
    formatters["text/html"].for_type_by_name("pogc.running.runtime", "Trajectory", view("trajectory_html"))
    formatters["text/html"].for_type_by_name("pogc.report.analysis", "Report", view("report_html"))
    formatters["text/markdown"].for_type_by_name("pogc.report.analysis", "Report", view("report_markdown"))


def _in_ipython() -> None:
    ipython = sys.modules.get("IPython")
    shell = ipython.get_ipython() if ipython is not None and hasattr(ipython, "get_ipython") else None
    if shell is not None and getattr(shell, "display_formatter", None) is not None:
        register_notebook_display(shell)


moved.install()
# `_repr_html_` and its kin on the records, for the notebook front ends that are not IPython (#48)
display.set_views(lambda: commands.load("pogc.front.notebook"))
_in_ipython()

__all__ = ["Diagnostic", "Model", "PogError", "Span", "analyse", "compile_source", "equilibrium", "fit", "generate",
           "import_network", "invert", "linearize", "linearize_symbolic", "load", "reduce", "scheme", "simulate",
           "simulate_batch", "sweep", "transfer", "transform"]
