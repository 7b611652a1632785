"""How pogc's records show themselves where IPython's formatters are not: the `_repr_html_`, `_repr_latex_`
and `_repr_markdown_` protocol pandas and sympy use, which marimo, Quarto, VS Code's notebook renderers and
`display()` read.

The records (a `Model`, a `Trajectory`, a `Report`) live below the layer of their views
(`pogc/front/notebook.py`).  Each of their `_repr_*_` methods asks `shown(VIEW, record)`; the package
(`pogc/__init__.py`) says once where the views are (`set_views`), so nothing below `front` imports them, and
nothing is imported until a record is shown (a `pogc check` pays for none of it).
"""

from __future__ import annotations

from collections.abc import Callable

_VIEWS: list[Callable[[], object]] = []  # the loader of the views module, as the package set it


def set_views(loader: Callable[[], object]) -> None:
    _VIEWS[:] = [loader]


def shown(view: str, record: object) -> str | None:
    """The record as the view `view` of the views module shows it (None before the package said where)."""
    if not _VIEWS:
        return None
    return getattr(_VIEWS[0](), view)(record)
