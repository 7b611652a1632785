"""Expressions of the POG language, built into sympy from the syntax tree.

Nothing here parses text: every sympy object is constructed from `ast` nodes,
so no string of a model file is ever evaluated.  A value is a sympy scalar or
an immutable sympy matrix; a 1x1 matrix is always turned back into a scalar.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import sympy as sp

from . import ast
from .diagnostics import Diagnostic, Span

Value = Any  # a sympy expression or an ImmutableMatrix; sympy's types do not say more

TIME = sp.Symbol("t", real=True)


class EvalError(Exception):
    """One positioned problem found while evaluating an expression."""

    def __init__(self, diagnostic: Diagnostic):
        super().__init__(diagnostic.message)
        self.diagnostic = diagnostic


class Poisoned(Exception):
    """The expression uses a definition that already failed; stay silent."""


def fail(code: str, message: str, span: Span, label: str = "", hints=()) -> EvalError:
    return EvalError(Diagnostic(code, message, span, label, tuple(hints)))


def is_matrix(value) -> bool:
    return isinstance(value, sp.MatrixBase)


def shape_of(value) -> tuple[int, int]:
    return value.shape if is_matrix(value) else (1, 1)


def describe_shape(value) -> str:
    if not is_matrix(value):
        return "a scalar"
    rows, cols = value.shape
    if cols == 1:
        return f"a column vector of {rows}"
    if rows == 1:
        return f"a row vector of {cols}"
    return f"a {rows}x{cols} matrix"


def uniform_scalar(value):
    """`c` for `c * I` (the same coefficient on every element), the value itself for a scalar, else None."""
    if not is_matrix(value):
        return value
    rows, cols = value.shape
    if rows != cols or value != value[0, 0] * sp.eye(rows):
        return None
    return value[0, 0]


def normalise(value):
    if is_matrix(value):
        if value.shape == (1, 1):
            return value[0, 0]
        return sp.ImmutableMatrix(value)
    return value


def _elementwise(function):
    def apply(value):
        if is_matrix(value):
            return value.applyfunc(function)
        return function(value)
    return apply


UNARY_FUNCTIONS: dict[str, Callable] = {
    "sin": sp.sin, "cos": sp.cos, "tan": sp.tan, "asin": sp.asin, "acos": sp.acos, "atan": sp.atan,
    "sinh": sp.sinh, "cosh": sp.cosh, "tanh": sp.tanh, "exp": sp.exp, "log": sp.log,
    "sqrt": sp.sqrt, "abs": sp.Abs, "sign": sp.sign,
}
OTHER_FUNCTIONS = ("min", "max", "atan2", "ones", "zeros", "eye", "diag")
BUILTIN_FUNCTIONS = frozenset(UNARY_FUNCTIONS) | frozenset(OTHER_FUNCTIONS)
BUILTIN_CONSTANTS = {"pi": sp.pi, "t": TIME}


@dataclass(frozen=True)
class UserFunction:
    """A scalar function declared with `fn`; kept as an applied sympy function."""

    name: str
    params: tuple[sp.Symbol, ...]
    body: sp.Expr
    span: Span

    @property
    def symbol(self):
        return sp.Function(self.name, real=True)


@dataclass(frozen=True)
class BuiltinFunction:
    name: str


class Scope:
    """Resolves names to values; `lookup` returns a Value, a UserFunction, or raises."""

    def __init__(self, resolve: Callable[[ast.Name], object], known_names: Callable[[], list[str]],
                 locals_: Mapping[str, object] | None = None):
        self._resolve = resolve
        self._known = known_names
        self._locals = dict(locals_ or {})

    def child(self, **bindings) -> Scope:
        return Scope(self._resolve, self._known, {**self._locals, **bindings})

    def lookup(self, name: ast.Name):
        if name.id in self._locals:
            return self._locals[name.id]
        if name.id in BUILTIN_CONSTANTS:
            return BUILTIN_CONSTANTS[name.id]
        if name.id in BUILTIN_FUNCTIONS:
            return BuiltinFunction(name.id)
        return self._resolve(name)

    def suggestions(self, name: str) -> list[str]:
        candidates = list(self._locals) + list(BUILTIN_CONSTANTS) + self._known()
        return difflib.get_close_matches(name, candidates, n=1)


def unknown_name(name: ast.Name, scope: Scope, what: str = "name") -> EvalError:
    close = scope.suggestions(name.id)
    hints = [f"did you mean `{close[0]}`?"] if close else [
        "declare it with `param`, `input`, `dim`, `let`, `fn` or `block` first"]
    return fail("P201", f"unknown {what} `{name.id}`", name.span, "not declared", hints)


def evaluate(node: ast.Expr, scope: Scope) -> Value:
    """Build the sympy value of an expression node."""
    if isinstance(node, ast.Number):
        return sp.Rational(node.value.numerator, node.value.denominator)
    if isinstance(node, ast.Name):
        value = scope.lookup(node)
        if isinstance(value, (UserFunction, BuiltinFunction)):
            raise fail("P204", f"`{node.id}` is a function and needs arguments", node.span,
                       "a function", [f"call it as `{node.id}(...)`"])
        return value
    if isinstance(node, ast.Unary):
        operand = evaluate(node.operand, scope)
        if node.op == "-":
            return normalise(-operand)
        if node.op == "'":
            return normalise(operand.T) if is_matrix(operand) else operand
        return operand
    if isinstance(node, ast.Binary):
        return _binary(node, evaluate(node.left, scope), evaluate(node.right, scope))
    if isinstance(node, ast.Call):
        return _call(node, scope)
    if isinstance(node, ast.MatrixLiteral):
        return _matrix(node, scope)
    if isinstance(node, ast.Comprehension):
        return _comprehension(node, scope)
    raise TypeError(f"unknown expression node {node!r}")


def _shape_error(node: ast.Binary, left, right, why: str) -> EvalError:
    return fail("P305", f"cannot {why} {describe_shape(left)} and {describe_shape(right)}", node.span,
                "shapes do not fit")


def _binary(node: ast.Binary, left, right):
    op = node.op
    if op in "+-":
        if is_matrix(left) != is_matrix(right) or shape_of(left) != shape_of(right):
            raise _shape_error(node, left, right, "add" if op == "+" else "subtract")
        return normalise(left + right if op == "+" else left - right)
    if op == "*":
        if is_matrix(left) and is_matrix(right) and left.shape[1] != right.shape[0]:
            raise _shape_error(node, left, right, "multiply")
        return normalise(left * right)
    if op == "/":
        if is_matrix(right):
            raise fail("P305", f"cannot divide by {describe_shape(right)}", node.right.span if hasattr(
                node.right, "span") else node.span, "divisor must be a scalar")
        if right == 0:
            raise fail("P405", "division by zero", node.span, "this divides by zero")
        return normalise(left / right)
    if op == "^":
        if is_matrix(left) or is_matrix(right):
            raise fail("P305", "`^` takes scalars only", node.span, "not a scalar",
                       ["for a matrix product use `*`"])
        if left == 0 and right.is_negative:
            raise fail("P405", "zero raised to a negative power", node.span)
        return left ** right
    raise TypeError(op)


def _integer(node: ast.Expr, scope: Scope, what: str) -> int:
    value = evaluate(node, scope)
    if is_matrix(value) or not value.is_Integer:
        raise fail("P304", f"{what} must be a whole number, not `{value}`", node.span, "not an integer",
                   ["use a number or a `dim`"])
    return int(value)


def _call(node: ast.Call, scope: Scope):
    name = node.function.id
    target = scope.lookup(node.function)
    if isinstance(target, UserFunction):
        return _call_user(node, target, scope)
    if isinstance(target, BuiltinFunction):
        return _call_builtin(node, scope)
    raise fail("P204", f"`{name}` is not a function", node.function.span, "cannot be called",
               ["functions are declared with `fn NAME(ARGS) = EXPR`"])


def _arity(node: ast.Call, *counts: int) -> None:
    if len(node.args) not in counts:
        want = " or ".join(str(c) for c in counts)
        raise fail("P205", f"`{node.function.id}` takes {want} argument{'s' if counts != (1,) else ''}, "
                   f"got {len(node.args)}", node.span, "wrong number of arguments")


def _call_user(node: ast.Call, function: UserFunction, scope: Scope):
    _arity(node, len(function.params))
    args = [evaluate(a, scope) for a in node.args]
    for arg, arg_node in zip(args, node.args):
        if is_matrix(arg):
            raise fail("P305", f"`{function.name}` takes scalars, got {describe_shape(arg)}", arg_node.span,
                       "not a scalar", ["build a vector with `[f(x) for k in range(n)]`"])
    return function.symbol(*args)


def _call_builtin(node: ast.Call, scope: Scope):
    name = node.function.id
    if name in UNARY_FUNCTIONS:
        _arity(node, 1)
        return normalise(_elementwise(UNARY_FUNCTIONS[name])(evaluate(node.args[0], scope)))
    if name in ("min", "max", "atan2"):
        _arity(node, 2)
        a, b = (evaluate(arg, scope) for arg in node.args)
        if is_matrix(a) or is_matrix(b):
            raise fail("P305", f"`{name}` takes scalars", node.span, "not scalars")
        return {"min": sp.Min, "max": sp.Max, "atan2": sp.atan2}[name](a, b)
    if name in ("ones", "zeros"):
        _arity(node, 1, 2)
        rows = _integer(node.args[0], scope, f"the size in `{name}`")
        cols = _integer(node.args[1], scope, f"the size in `{name}`") if len(node.args) == 2 else 1
        if rows < 1 or cols < 1:
            raise fail("P304", f"`{name}` needs positive sizes", node.span)
        make = sp.ones if name == "ones" else sp.zeros
        return normalise(make(rows, cols))
    if name == "eye":
        _arity(node, 1)
        size = _integer(node.args[0], scope, "the size in `eye`")
        if size < 1:
            raise fail("P304", "`eye` needs a positive size", node.span)
        return normalise(sp.eye(size))
    if name == "diag":
        if not node.args:
            raise fail("P205", "`diag` needs at least one argument", node.span)
        values = [evaluate(a, scope) for a in node.args]
        entries: list[Any] = []
        for value, arg in zip(values, node.args):
            if is_matrix(value):
                if 1 not in value.shape:
                    raise fail("P305", "`diag` takes scalars or vectors", arg.span)
                entries.extend(list(value))
            else:
                entries.append(value)
        return normalise(sp.diag(*entries))
    raise TypeError(name)


def _matrix(node: ast.MatrixLiteral, scope: Scope):
    rows = []
    width = None
    for row in node.rows:
        values = [evaluate(e, scope) for e in row]
        for value, element in zip(values, row):
            if is_matrix(value):
                raise fail("P305", "matrix literals take scalar entries", element.span,
                           describe_shape(value), ["write the entries one by one"])
        if width is None:
            width = len(values)
        elif len(values) != width:
            raise fail("P305", f"matrix rows differ in length ({width} and {len(values)})", node.span,
                       "ragged matrix")
        rows.append(values)
    return normalise(sp.ImmutableMatrix(rows))


def _comprehension(node: ast.Comprehension, scope: Scope):
    count = _integer(node.count, scope, "the count in `range`")
    if count < 1:
        raise fail("P304", "`range` needs a positive count", node.count.span)
    entries = []
    for k in range(count):
        value = evaluate(node.body, scope.child(**{node.index.id: sp.Integer(k)}))
        if is_matrix(value):
            raise fail("P305", "each entry of `[... for k in range(n)]` must be a scalar", node.body.span)
        entries.append(value)
    return normalise(sp.ImmutableMatrix(entries))


def names_in(node: ast.Expr):
    """Every `Name` referenced by an expression (for dependency checks)."""
    if isinstance(node, ast.Name):
        yield node
    elif isinstance(node, ast.Unary):
        yield from names_in(node.operand)
    elif isinstance(node, ast.Binary):
        yield from names_in(node.left)
        yield from names_in(node.right)
    elif isinstance(node, ast.Call):
        yield node.function
        for a in node.args:
            yield from names_in(a)
    elif isinstance(node, ast.MatrixLiteral):
        for row in node.rows:
            for e in row:
                yield from names_in(e)
    elif isinstance(node, ast.Comprehension):
        yield from names_in(node.body)
        yield from names_in(node.count)
