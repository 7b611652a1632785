"""Constant evaluation: dimensions and parameter defaults, with `--set` overrides.

Each value is computed once, on first use, in any declaration order; a cycle
is an error at the declaration, and a value that failed poisons its uses so a
single mistake is reported once.
"""

from __future__ import annotations

import math
import sys
from fractions import Fraction
from typing import Any

import sympy as sp

from pogc.ground import units as U
from pogc.ground.diagnostics import DiagnosticSink
from pogc.ground.limits import DEFAULT_LIMITS, Limits
from pogc.ground.numbers import finite, number_from_text
from pogc.ground.order import dependency_order
from pogc.semantics.expressions import (
    BUILTIN_FUNCTIONS,
    EvalError,
    Poisoned,
    Scope,
    check_dimension,
    describe_shape,
    evaluate,
    fail,
    free_names,
    is_matrix,
    normalise,
    unknown_name,
)
from pogc.source import ast


def to_fraction(value, limits: Limits = DEFAULT_LIMITS) -> Fraction:
    """An override value as an exact, finite fraction; floats go through their shortest repr."""
    if isinstance(value, bool):
        raise ValueError("a boolean is not a number")
    if isinstance(value, Fraction):
        return finite(value)
    if isinstance(value, int):
        return finite(Fraction(value))
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"{value} is not a finite number")
        return Fraction(repr(value))
    if isinstance(value, sp.Rational):
        return finite(Fraction(int(value.p), int(value.q)))
    if isinstance(value, str):
        return number_from_text(value, limits)
    raise ValueError(f"{value!r} is not a number")


_LARGEST_DOUBLE = Fraction(sys.float_info.max)


def beyond_double(value) -> bool:
    """|value| > the largest double, as sympy compares them; a rational compared exactly in Python (sympy makes a
    Float of the bound for each comparison)."""
    if isinstance(value, sp.Rational):
        return abs(Fraction(int(value.p), int(value.q))) > _LARGEST_DOUBLE
    return bool(abs(value) > sys.float_info.max)


def override_number(value, limits: Limits = DEFAULT_LIMITS) -> sp.Rational:
    """An override as an exact sympy rational; `ValueError` or `ZeroDivisionError` when it is not a number."""
    fraction = to_fraction(value, limits)
    return sp.Rational(fraction.numerator, fraction.denominator)


def si_scale(unit: U.Unit) -> tuple[sp.Expr, sp.Expr]:
    """(factor, offset) of a unit to SI as exact sympy numbers: `deg` is pi/180, not its float."""
    ratio, power_of_pi = U.pi_multiple(unit.factor)
    factor = sp.Rational(ratio.numerator, ratio.denominator) * sp.pi ** power_of_pi
    return factor, sp.Rational(unit.offset.numerator, unit.offset.denominator)


def numbers_only(node: ast.Expr, dims) -> bool:
    """An expression of numbers (and `dim`s, `pi`, built-in functions): a magnitude in its declaration's unit.
    One that reads a quantity (a param, a let, ...) is a quantity itself, computed in SI units."""
    stack: list[tuple[ast.Expr, frozenset[str]]] = [(node, frozenset())]
    while stack:
        current, indices = stack.pop()
        if isinstance(current, ast.Name) and current.id != "pi" and current.id not in dims \
                and current.id not in indices:
            return False
        if isinstance(current, ast.Call) and current.function.id not in BUILTIN_FUNCTIONS:
            return False
        if isinstance(current, ast.Quantity):
            return False
        if isinstance(current, ast.Comprehension):  # its index is a number
            stack += [(current.count, indices), (current.body, indices | {current.index.id})]
            continue
        stack.extend((child, indices) for child in ast.operands(current))
    return True


class Values:
    """The constant-evaluating part of the checker."""

    overrides: dict[str, object]
    table: U.UnitTable
    _dim_names: set[str] | None = None
    sink: DiagnosticSink
    decls: dict[str, Any]  # the named statements (not chains or sections)
    values: dict[str, object]
    in_progress: set[str]
    failed: set[str]
    dim_values: dict[str, int]
    limits: Limits

    def known_names(self) -> list[str]:
        raise NotImplementedError


    def dependencies(self, name: str) -> set[str]:
        """The declared names the value of a dim, param, let or fn is computed from."""
        decl = self.decls[name]
        if name in self.overrides and isinstance(decl, (ast.DimDecl, ast.ParamDecl)):
            return set()
        if isinstance(decl, (ast.DimDecl, ast.ParamDecl, ast.LetDecl)):
            found = free_names(decl.value)
        elif isinstance(decl, ast.FnDecl):
            found = free_names(decl.body, frozenset(p.id for p in decl.params))
        else:
            return set()
        return {n for n in found if n in self.decls}

    def evaluation_order(self) -> list[str]:
        """The dims, params, lets and fns, each after what it uses, found without recursion.

        Evaluating in this order keeps the evaluator's recursion to one
        expression however long a chain of `let`s is.  A cycle is reported here,
        at its first member, and its members are poisoned.
        """
        return dependency_order(self.decls, self.dependencies, self.report_cycle)

    def report_cycle(self, start: str, path: list[str]) -> None:
        members = path[path.index(start):]
        if start not in self.failed:
            decl = self.decls[start]
            self.sink.error("P207", f"`{start}` is defined in terms of itself", decl.name.span,
                            "circular definition", ["break the cycle with a numeric value"])
        self.failed.update(members)

    def _guarded(self, name: str, compute):
        if name in self.failed:
            raise Poisoned()
        if name in self.values:
            return self.values[name]
        if name in self.in_progress:
            decl = self.decls[name]
            raise fail("P207", f"`{name}` is defined in terms of itself", decl.name.span, "circular definition",
                       ["break the cycle with a numeric value"])
        self.in_progress.add(name)
        try:
            value = compute()
        except EvalError as error:
            self.failed.add(name)
            self.sink.items.append(error.diagnostic)
            raise Poisoned() from None
        except Poisoned:
            self.failed.add(name)
            raise
        finally:
            self.in_progress.discard(name)
        self.values[name] = value
        return value

    def constant_scope(self, what: str) -> Scope:
        def resolve(name: ast.Name):
            decl = self.decls.get(name.id)
            if decl is None:
                raise unknown_name(name, scope)
            if isinstance(decl, ast.DimDecl):
                return sp.Integer(self.dim(name.id))
            if isinstance(decl, ast.ParamDecl):
                return self.to_si(name.id, self.default(name.id))
            raise fail("P204", f"`{name.id}` cannot be used in {what}", name.span, "not a constant",
                       ["only numbers, `dim`s and `param`s are allowed here"])
        scope = Scope(resolve, self.known_names, limits=self.limits, quantity=self.quantity_value)
        return scope

    # ---- units: a value written in a unit is converted into SI where it enters ----------------

    def unit_of(self, name: str) -> U.Unit | None:
        return self.table.get(getattr(self.decls.get(name), "unit", ""))

    def to_si(self, name: str, value):
        """A value of `name` in its declared unit, in SI units (the unit's factor put in the expression)."""
        unit = self.unit_of(name)
        if unit is None or unit.is_coherent:
            return value
        factor, offset = si_scale(unit)
        return normalise(value * factor + offset) if offset else normalise(value * factor)

    def fits_in_si(self, name: str, value) -> bool:
        """Whether a number in the declared unit of `name` is still a double in SI units (`1e308 [kohm]` is not:
        the simulators would compute with inf)."""
        return not beyond_double(self.to_si(name, value))

    def from_si(self, name: str, value):
        """A value in SI units, in the declared unit of `name`."""
        unit = self.unit_of(name)
        if unit is None or unit.is_coherent:
            return value
        factor, offset = si_scale(unit)
        return normalise((value - offset) / factor) if offset else normalise(value / factor)

    def in_declared_unit(self, name: str, node: ast.Expr, value):
        """The value of a declaration: numbers are written in its unit, a value computed from quantities is in
        SI units and converted into it."""
        return value if numbers_only(node, self.dim_names()) else self.from_si(name, value)

    def dim_names(self) -> set[str]:
        found = self._dim_names  # once: every declaration asks (a ladder has thousands)
        if found is None:
            found = self._dim_names = {n for n, d in self.decls.items() if isinstance(d, ast.DimDecl)}
        return found

    def quantity_value(self, node: ast.Quantity, value):
        """`2.5 [l]`, in SI units."""
        unit = self.table.get(node.unit)
        if not numbers_only(node.value, self.dim_names()):
            raise fail("P705", "a value written with a unit is a number", node.value.span, "not a number",
                       [f"write the number in [{node.unit}], `2.5 [{node.unit}]`, or the expression without a unit"])
        if unit is None:  # not a unit: `read_units` reported it
            raise Poisoned()
        factor, offset = si_scale(unit)
        return normalise(value * factor + offset)

    def given(self, name: str):
        """An override (`--set`, `--set-file`, a keyword of `pogc.load`) as an exact number in the declared unit
        of `name`: a number means that unit; `250 kohm` is converted into it."""
        value = self.overrides[name]
        number, unit_text = U.split_quantity(value) if isinstance(value, str) else (value, "")
        if not unit_text:
            return override_number(number, self.limits)
        exact = override_number(number, self.limits)
        a, b = U.conversion_into(self.table, getattr(self.decls[name], "unit", ""), unit_text, name)
        return normalise(exact * sp.Rational(a.numerator, a.denominator) + sp.Rational(b.numerator, b.denominator))

    def dim(self, name: str) -> int:
        key = "dim:" + name
        if key in self.dim_values:
            return self.dim_values[key]

        def compute():
            decl = self.decls[name]
            if name in self.overrides:
                try:
                    value = override_number(self.overrides[name], self.limits)
                except (ValueError, ZeroDivisionError) as why:
                    raise fail("P502", f"`{name}` must be a whole number ({why})", decl.name.span) from None
            else:
                value = evaluate(decl.value, self.constant_scope("a dimension"))
            if is_matrix(value) or not value.is_Integer or value < 1:
                span = decl.value.span if name not in self.overrides else decl.name.span
                raise fail("P304", f"dimension `{name}` must be a positive whole number, not `{value}`", span,
                           "not a positive integer")
            check_dimension(int(value), decl.value.span if name not in self.overrides else decl.name.span,
                            self.limits, f"dimension `{name}`")
            return int(value)
        value = self._guarded(name, compute)
        self.dim_values[key] = value
        return value

    def default(self, name: str) -> sp.Expr:
        decl = self.decls[name]

        def compute():
            if name in self.overrides:
                try:
                    given = self.given(name)
                except (ValueError, ZeroDivisionError) as why:
                    raise fail("P502", f"the value given for `{name}` is not usable: {why}", decl.name.span,
                               hints=["values are finite numbers such as `6`, `0.25` or `4.5e-4`, in the "
                                      "declared unit, or with a unit after a space: `250 kohm`"]) from None
                if not self.fits_in_si(name, given):
                    raise fail("P502", f"the value given for `{name}` is beyond the double range once in SI "
                               f"units", decl.name.span, hints=["give a smaller value"])
                return given
            value = self.in_declared_unit(name, decl.value,
                                          evaluate(decl.value, self.constant_scope("a parameter value")))
            if is_matrix(value):
                raise fail("P305", f"parameter `{name}` must be a scalar, not {describe_shape(value)}",
                           decl.value.span, "not a scalar", ["use `let` for vectors and matrices"])
            if not value.is_number or not value.is_real or not value.is_finite:
                raise fail("P405", f"the value of `{name}` is not a finite real number", decl.value.span)
            if beyond_double(value):
                raise fail("P405", f"the value of `{name}` is beyond the double range", decl.value.span,
                           "too large for a double")
            if not self.fits_in_si(name, value):
                raise fail("P405", f"the value of `{name}` is beyond the double range once in SI units",
                           decl.value.span, "too large for a double in SI units")
            return value
        return self._guarded(name, compute)

    def block_dim(self, decl: ast.BlockDecl | ast.InputDecl) -> int:
        """The `[DIM]` of a block or input: 1 when absent, and 1 after an error (reported here)."""
        if decl.dims is None:
            return 1
        try:
            value = evaluate(decl.dims, self.constant_scope("a dimension"))
        except EvalError as error:
            self.sink.items.append(error.diagnostic)
            return 1
        except Poisoned:
            return 1
        if is_matrix(value) or not value.is_Integer or value < 1:
            self.sink.error("P304", f"the dimension of `{decl.name.id}` must be a positive whole number, "
                                    f"not `{value}`", decl.dims.span, "not a positive integer")
            return 1
        try:
            check_dimension(int(value), decl.dims.span, self.limits, f"the dimension of `{decl.name.id}`")
        except EvalError as error:
            self.sink.items.append(error.diagnostic)
            return 1
        return int(value)
