"""Printers shared by the targets and the report: expressions as a person reads them, or as sympy reads them back."""

from __future__ import annotations

import sympy as sp
from sympy.printing.str import StrPrinter


class _ParseablePrinter(StrPrinter):
    """sympy's str printer, but every symbol comes out in a form `sympy.sympify` reads back."""

    def _print_Symbol(self, expr):
        return expr.name if expr.name.isidentifier() else f"Symbol('{expr.name}')"

    def _print_Dummy(self, expr):
        return expr.name


def expr_text(expr) -> str:
    return _ParseablePrinter({"order": None}).doprint(expr)


class _ReadablePrinter(StrPrinter):
    def _print_Dummy(self, expr):
        return expr.name


def readable(expr) -> str:
    return _ReadablePrinter().doprint(expr)



def named_factor(block, named) -> tuple[sp.Expr, str, bool] | None:
    """`block == factor * M` (or `M'`) for a named matrix `M`: (factor, name, transposed)."""
    for name, value in named:
        for transposed in (False, True):
            candidate = value.T if transposed else value
            if candidate.shape != block.shape:
                continue
            pivot = next((k for k, v in enumerate(candidate) if v != 0), None)
            if pivot is None:
                continue
            factor = sp.cancel(block[pivot] / candidate[pivot])
            if all(sp.expand(b - factor * c) == 0 for b, c in zip(block, candidate)):
                return factor, name, transposed
    return None


