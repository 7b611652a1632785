"""Products of numbers, parameters and states, built as sympy's `Mul` builds them, without its general flatten.

Most of a large linear network's expressions are such products: `L0*x0**2/2`
in the energy, `-R2*x2**2` in the dissipation.  sympy's `Mul` reaches them
through a flatten that looks for every rule it knows (powers of one base to
combine, a number to spread over a sum, non-commutative factors); where none
of them applies, its result is the rational coefficient first and the other
factors sorted by sympy's own order (`_args_sortkey`, as its `_mulsort`).
`product` builds that object directly, 8-11 times faster for an energy term
(bench/products.py), and answers None wherever a rule might apply, for the
caller to ask sympy.  `tests/test_properties.py` checks that it equals
`Mul`'s result, args in the same order, on random factors.
"""

from __future__ import annotations

import sympy as sp
from sympy.core.basic import _args_sortkey
from sympy.core.sympify import _sympify

ONE = sp.Integer(1)
ZERO = sp.Integer(0)
NEGATIVE_ONE = sp.Integer(-1)


def _plain(item: sp.Expr) -> bool:
    """A factor no rule of `Mul` changes by itself: a rational number, a symbol, a symbol to an integer power."""
    return item.is_Rational or item.is_Symbol or (item.is_Pow and item.base.is_Symbol and item.exp.is_Integer)


def product(factors) -> sp.Expr | None:
    """`sp.Mul(*factors)` when every factor is a rational number, a symbol, a symbol to an integer power, or a
    product of these, with no base twice; None for anything else (a sum, a function, a float, a base twice)."""
    coefficient = ONE
    others: list[sp.Expr] = []
    bases: set[sp.Symbol] = set()
    for factor in factors:
        for item in factor.args if factor.is_Mul else (factor,):
            if not _plain(item):
                return None
            if item.is_Rational:
                coefficient = coefficient * item
                continue
            base = item if item.is_Symbol else item.base
            if base in bases or not base.is_commutative:
                return None
            bases.add(base)
            others.append(item)
    if coefficient == 0:
        return ZERO
    others.sort(key=_args_sortkey)
    arguments = others if coefficient == 1 else [coefficient, *others]
    return sp.Mul._from_args(arguments, True)


def times(*factors) -> sp.Expr:
    """`sp.Mul(*factors)`: by `product` where it can, else by sympy."""
    built = product(factors)
    return sp.Mul(*factors) if built is None else built


def total(terms) -> sp.Expr:
    """`sp.Add(*terms)`, without its flatten where each term is a product `product` builds with a symbol in it and
    no two terms differ only in their number: there `Add` collects nothing, and its result is the terms in
    sympy's own order (`_args_sortkey`, as its `_addsort`).  Anything else (a number, a float, a function, two
    terms `x` and `2*x`) is sympy's."""
    terms = [term if isinstance(term, sp.Basic) else _sympify(term) for term in terms]  # a 0 of a dict's get
    seen: set = set()
    for term in terms:
        if term.is_Number or not is_product(term):
            return sp.Add(*terms)
        rest = term.as_coeff_Mul()[1]
        if rest in seen or not rest.is_commutative:
            return sp.Add(*terms)
        seen.add(rest)
    if len(terms) < 2:
        return terms[0] if terms else ZERO
    terms.sort(key=_args_sortkey)
    return sp.Add._from_args(terms, True)


def is_product(value: sp.Expr) -> bool:
    """Whether `value` is a product `product` builds (a nonzero one of these is not zero once expanded)."""
    return all(_plain(item) for item in (value.args if value.is_Mul else (value,)))
