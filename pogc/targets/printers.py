"""Printers shared by the targets and the report: expressions as a person reads them, or as sympy reads them back."""

from __future__ import annotations

import re

import sympy as sp
from sympy.printing.str import StrPrinter

# What every printer of pogc is given, over sympy's global settings: another library in the process may set
# those (lcapy's import sets `order` to 'lex', and `1 - cos(x)` printed as `-cos(x) + 1`), and generated files do
# not depend on what else was imported.
OWN_SETTINGS = {"order": None}


class _ParseablePrinter(StrPrinter):
    """sympy's str printer, with every symbol and function written as its key in a symbol table.

    Read back with `state_space.read_expression(text, table)` (which runs nothing), a key is the model's
    own symbol whatever its name: `I`, `E`, `N`, `S` or `gamma` are not taken
    for sympy's objects, and `Q_i[0]` (not an identifier) has a key of its own.
    Euler's number is written `exp(1)`, so a model symbol `E` cannot be confused with it.
    """

    def __init__(self, keys: dict[str, str]):
        super().__init__({"order": None})
        self.keys = keys

    def _print_Symbol(self, expr):
        return self.keys.get(expr.name, expr.name)

    def _print_Dummy(self, expr):
        return self.keys.get(expr.name, expr.name)

    def _print_Exp1(self, expr):
        return "exp(1)"

    def _print_Function(self, expr):
        name = type(expr).__name__
        if name in self.keys:
            return f"{self.keys[name]}({', '.join(self._print(a) for a in expr.args)})"
        return super()._print_Function(expr)


# Names sympy's parser itself calls while it reads (numbers become `Integer(2)`): a model symbol may not
# stand in for them, so such a name is written under another key.
_PARSER_NAMES = frozenset({"Integer", "Rational", "Float", "Symbol", "Function", "Number"})


def symbol_keys(names) -> dict[str, str]:
    """A distinct identifier for each name: the name itself when it is one, else a spelling of it that is."""
    keys: dict[str, str] = {}
    taken = {n for n in names if n.isidentifier()} | _PARSER_NAMES
    for name in names:
        if name.isidentifier() and name not in _PARSER_NAMES:
            keys[name] = name
            continue
        key = re.sub(r"\W", "_", name)
        key = key if key[:1].isalpha() or key[:1] == "_" else "_" + key
        while key in taken:
            key += "_"
        taken.add(key)
        keys[name] = key
    return keys


def expr_text(expr, keys: dict[str, str] | None = None) -> str:
    return _ParseablePrinter(keys or {}).doprint(expr)


class _ReadablePrinter(StrPrinter):
    def _print_Dummy(self, expr):
        return expr.name


def readable(expr) -> str:
    parts = product_parts(expr)
    if parts is not None:
        negative, numerator, denominator = parts
        return ("-" if negative else "") + "*".join(numerator or ["1"]) + over(denominator)
    return _ReadablePrinter(dict(OWN_SETTINGS)).doprint(expr)


def over(denominator: list[str]) -> str:
    """The division by a denominator's factors, as sympy's str printer writes it (none: nothing)."""
    if not denominator:
        return ""
    return "/" + denominator[0] if len(denominator) == 1 else "/(" + "*".join(denominator) + ")"


def product_parts(expr) -> tuple[bool, list[str], list[str]] | None:
    """A product of a rational number and symbols' nonzero integer powers (`-R2*x2**2`, `L0*x0**2/2`), as
    sympy's str printer writes it: (its sign, the numerator's factors, the denominator's), each factor's text
    in the printer's order (the number first, then the symbols by name); None for anything else, for a
    lone symbol's negative power (which the printer writes its own way), and for two symbols of one name.

    Most coefficients of a large network are such products: sympy's printer sorts their factors by their
    general sort keys and asks each its precedence (`to_text` of 25 000 states 5.2 times slower,
    bench/equations_text.py).
    `tests/test_properties.py` holds the texts equal to the printer's on random products."""
    coefficient = None
    factors: list[tuple[str, int]] = []
    for position, item in enumerate(expr.args if expr.__class__ is sp.Mul else (expr,)):
        if isinstance(item, sp.Rational):
            if position or item is sp.S.One and expr.__class__ is sp.Mul:
                return None  # a number after the first factor, or a 1: an unevaluated product, printed as built
            coefficient = item
        elif item.__class__ is sp.Symbol and item.is_commutative:
            factors.append((item.name, 1))
        elif (item.__class__ is sp.Pow and item.base.__class__ is sp.Symbol and isinstance(item.exp, sp.Integer)
              and item.exp is not sp.S.Zero and item.base.is_commutative):
            factors.append((item.base.name, int(item.exp)))
        else:
            return None
    if coefficient is None:
        if len(factors) == 1 and factors[0][1] < 0:
            return None
        p, q = 1, 1
    else:
        p, q = coefficient.p, coefficient.q
    factors.sort()  # by name, then exponent: the order of their sort keys
    if any(a[0] == b[0] for a, b in zip(factors, factors[1:])):
        return None  # two symbols of one name (`k` and a positive `k`): their sort keys differ in more than it
    numerator = ([str(abs(p))] if abs(p) != 1 else []) + [
        name if exponent == 1 else f"{name}**{exponent}" for name, exponent in factors if exponent > 0]
    denominator = ([str(q)] if q != 1 else []) + [
        name if exponent == -1 else f"{name}**{-exponent}" for name, exponent in factors if exponent < 0]
    return p < 0, numerator, denominator


def sum_text(terms, print_term, zero: str = "0") -> str:
    """A sum written term by term in the order given, with `print_term` for each term.

    sympy's printers sort the terms of a sum by monomials over all its symbols,
    which is quadratic in their number: the energy of a 10 000-state model is
    printed this way instead, in the order of the states.
    """
    text = ""
    for term in terms:
        printed = print_term(term)
        if not text:
            text = printed
        elif printed.startswith("-"):
            text += " - " + printed[1:]
        else:
            text += " + " + printed
    return text or zero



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


class AtomsOnce:
    """One code printer for every value a writer prints (sympy's `doprint` starts each text afresh), and the
    text of each atom kept: a diagram of 10 000 blocks prints the same few gains and names again and again,
    and building a printer per value was a tenth of the writer."""

    KEPT = 100_000  # atoms' texts held at most (then forgotten, and printed again as met)

    def __init__(self, printer) -> None:
        self.printer = printer
        self.atoms: dict = {}

    def text(self, value) -> str:
        value = sp.sympify(value)
        if not isinstance(value, sp.Atom):
            return self.printer.doprint(value)
        found = self.atoms.get(value)
        if found is None:
            if len(self.atoms) >= self.KEPT:
                self.atoms.clear()
            found = self.atoms[value] = self.printer.doprint(value)
        return found
