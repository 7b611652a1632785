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
from sympy.core.relational import Relational
from sympy.logic.boolalg import BooleanAtom, BooleanFunction

from pogc.ground.diagnostics import Diagnostic, Span
from pogc.ground.limits import DEFAULT_LIMITS, Limits, hint
from pogc.source import ast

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


# Digits of the Floats that stand for exact values wherever an expression is wanted as a number.
NUMERIC_DIGITS = 30


def as_numbers(values: Mapping[sp.Symbol, Any]) -> dict[sp.Symbol, sp.Expr]:
    """Exact values as Floats of `NUMERIC_DIGITS` digits, to put into an expression whose value is wanted as a
    number (a check at the defaults, an operating point, a literal of generated code).

    Exact values would have sympy evaluate the expression exactly, at once: `C^k` at C = 3, k = 10^9 is an
    integer of 1.6e9 bits, and `p^(10^9/gamma)` a root of one (both hung pogc; a fuzz case led to them).  A
    Float operation costs the same at any magnitude, and 30 digits round to the same double as the exact value.
    """
    return {symbol: _as_number(value) for symbol, value in values.items()}


def _as_number(value) -> sp.Expr:
    """One exact value as a Float: a rational directly, a constant expression (`2*pi*50`, `sqrt(2)`,
    `2^(1/3)`: exact, and no rational) by evaluating it to `NUMERIC_DIGITS` digits."""
    if isinstance(value, sp.Float):
        return value
    value = sp.sympify(value)
    if value.is_Rational:
        return sp.Float(value, NUMERIC_DIGITS)
    return value.evalf(NUMERIC_DIGITS)


def substitute(expression, values: Mapping, limits: Limits = DEFAULT_LIMITS):
    """`expression.xreplace(values)`, exact, except that a power of two exact numbers whose exact value would
    pass the bit limit is computed in Floats instead (`as_numbers`: an `init` of `3^i`, with `i` starting at
    10^9, is such a power once `i`'s initial value is put in).

    One walk replaces the leaves and rebuilds each node whose arguments changed from the leaves up, so that
    sympy meets each power with its numbers known.  No `sympy.evaluate(False)`: entering and leaving it clears
    every sympy cache, once per call (4000 clears on a 1000-state ladder, growing faster than the model)."""
    done: dict = {}  # `values` is read, not copied: a call costs what its expression costs, not the model

    def walk(node):
        if node in values:
            return sp.sympify(values[node])
        if not isinstance(node, sp.Basic) or not node.args:
            return node
        if node in done:
            return done[node]
        args = [walk(a) for a in node.args]
        if all(new is old for new, old in zip(args, node.args)):
            result = node
        elif isinstance(node, sp.Pow) and _too_large(args[0], args[1], limits):
            result = sp.Float(args[0], NUMERIC_DIGITS) ** sp.Float(args[1], NUMERIC_DIGITS)
        else:
            result = node.func(*args)
        done[node] = result
        return result

    return walk(sp.sympify(expression))


def power_too_large(base, exponent, limits: Limits = DEFAULT_LIMITS) -> bool:
    """Whether sympy's exact `base ** exponent` would pass the bit limit (the rule `_check_power` refuses by)."""
    return _too_large(sp.sympify(base), sp.sympify(exponent), limits)


def _too_large(base, exponent, limits: Limits) -> bool:
    """Whether sympy's exact `base ** exponent` would pass the bit limit (the rule `_check_power` refuses by)."""
    if not (base.is_Rational and exponent.is_Rational) or base in (0, 1, -1):
        return False
    return abs(exponent) > limits.number_bits or _power_bits(base, exponent) > 2 * limits.number_bits


def _power_bits(base: sp.Rational, exponent: sp.Rational):
    """About how many bits the exact `base ** exponent` has."""
    return abs(exponent) * max(abs(int(base.p)).bit_length(), int(base.q).bit_length())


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
OTHER_FUNCTIONS = ("min", "max", "atan2", "ones", "zeros", "eye", "diag", "if", "sat", "entry")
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
    """A function the language provides, by name."""

    name: str


class Scope:
    """Resolves names to values; `lookup` returns a Value, a UserFunction, or raises."""

    def __init__(self, resolve: Callable[[ast.Name], object], known_names: Callable[[], list[str]],
                 locals_: Mapping[str, object] | None = None, limits: Limits = DEFAULT_LIMITS,
                 quantity: Callable[[ast.Quantity, Value], Value] | None = None):
        self._resolve = resolve
        self._known = known_names
        self._locals = dict(locals_ or {})
        self.limits = limits
        self._quantity = quantity  # a value written in a unit, `2.5 [l]`, in SI units

    def child(self, bindings: Mapping[str, object]) -> Scope:
        # a mapping, not keywords: a function's parameter may be named `self` (or anything else)
        return Scope(self._resolve, self._known, {**self._locals, **bindings}, self.limits, self._quantity)

    def quantity(self, node: ast.Quantity, value: Value) -> Value:
        if self._quantity is None:
            raise fail("P204", "a value with a unit cannot be used here", node.span, "a value with a unit")
        return self._quantity(node, value)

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
        # `st_4.w` of an instance whose one block is its own state, `st_4`: the instance, not a near spelling
        # of one of its parameters (`st_4.b`)
        known = set(candidates)
        prefixes = [name[:k] for k in range(len(name) - 1, 0, -1) if name[k] == "." and name[:k] in known]
        return prefixes[:1] or difflib.get_close_matches(name, candidates, n=1)


def unknown_name(name: ast.Name, scope: Scope, what: str = "name") -> EvalError:
    close = scope.suggestions(name.id)
    hints = [f"did you mean `{close[0]}`?"] if close else [
        "declare it with `param`, `input`, `dim`, `let`, `fn` or `block` first"]
    return fail("P201", f"unknown {what} `{name.id}`", name.span, "not declared", hints)


def evaluate(node: ast.Expr, scope: Scope) -> Value:
    """Build the sympy value of an expression node.

    Recursion follows the nesting depth, which the parser bounds; a chain
    `a + b - c + ...` is folded in a loop, however long.  Whatever sympy raises
    on a value it cannot build becomes a positioned error.
    """
    try:
        value = _evaluate(node, scope)
    except (ValueError, TypeError, ArithmeticError, sp.ShapeError, sp.NonSquareMatrixError) as error:
        raise fail("P405", f"cannot evaluate this expression: {_reason(error)}", node.span,
                   "cannot be evaluated") from None
    if is_condition(value):
        raise _condition_misplaced(node)
    return _bounded(value, node, scope.limits)


COMPARISONS: dict[str, Callable] = {"<": sp.Lt, "<=": sp.Le, ">": sp.Gt, ">=": sp.Ge, "==": sp.Eq, "!=": sp.Ne}
LOGICAL: dict[str, Callable] = {"and": sp.And, "or": sp.Or}


def is_condition(value) -> bool:
    """A truth value (a comparison, `and`/`or`/`not` of them): only `if` takes one."""
    # not `Boolean`: sympy's symbols are Booleans too
    return isinstance(value, (Relational, BooleanFunction, BooleanAtom))


def _condition_misplaced(node: ast.Expr) -> EvalError:
    return fail("P305", "a condition is only allowed as the first argument of `if`", node.span,
                "a condition, not a number", ["write `if(CONDITION, VALUE_IF_TRUE, VALUE_OTHERWISE)`"])


def _reason(error: Exception) -> str:
    text = str(error).splitlines()[0] if str(error) else type(error).__name__
    return text if len(text) < 120 else text[:117] + "..."


_DEPTHS: dict[Any, int] = {}  # sympy values are immutable: a depth once found holds (the cache is bounded)
_DEPTHS_KEPT = 50_000


def value_depth(value) -> int:
    """The nesting depth of a sympy value (the deepest of its entries), without recursion.  A check measures
    every value it evaluates, and a value is made of values measured before (a `let` in many expressions):
    depths are kept across calls, so each sub-expression is walked once."""
    roots = list(value) if is_matrix(value) else [value]
    if len(_DEPTHS) > _DEPTHS_KEPT:
        _DEPTHS.clear()
    depth = _DEPTHS
    for root in roots:
        stack = [(root, False)]
        while stack:
            current, expanded = stack.pop()
            if current in depth:
                continue
            args = current.args if isinstance(current, sp.Basic) else ()
            if not args:
                depth[current] = 1
            elif expanded:
                depth[current] = 1 + max(depth[a] for a in args)
            else:
                stack.append((current, True))
                stack.extend((a, False) for a in args if a not in depth)
    return max((depth[r] for r in roots), default=1)


def _bounded(value, node: ast.Expr, limits: Limits):
    """The value, if its exact numbers fit the limit on their size and it nests no deeper than allowed."""
    written = isinstance(value, sp.Rational)  # a number as written (most parameters' values): one size, no depth
    walked = not written and isinstance(value, (sp.Basic, sp.MatrixBase))
    numbers = (value,) if written else value.atoms(sp.Rational) if walked else ()
    for number in numbers:
        bits = max(abs(int(number.p)).bit_length(), int(number.q).bit_length())
        if bits > limits.number_bits:
            raise fail("P607", f"this reaches an exact number of {bits:_} bits, more than the limit of "
                       f"{limits.number_bits:_} (a double holds up to 2^1024)", node.span, "number too large",
                       [hint("number_bits")])
    if walked:
        depth = value_depth(value)
        if depth > limits.expression_depth:
            raise fail("P604", f"this value nests {depth:_} deep once the `let`s and functions it uses are "
                       f"substituted, more than the limit of {limits.expression_depth:_}", node.span,
                       "nested too deeply", [hint("expression_depth")])
    return value


def _evaluate(node: ast.Expr, scope: Scope) -> Value:
    if isinstance(node, ast.Number):
        return sp.Rational(node.value.numerator, node.value.denominator)
    if isinstance(node, ast.Name):
        value = scope.lookup(node)
        if isinstance(value, (UserFunction, BuiltinFunction)):
            raise fail("P204", f"`{node.id}` is a function and needs arguments", node.span,
                       "a function", [f"call it as `{node.id}(...)`"])
        return value
    if isinstance(node, ast.Unary):
        operand = _evaluate(node.operand, scope)
        if node.op == "-":
            return normalise(-operand)
        if node.op == "'":
            return normalise(operand.T) if is_matrix(operand) else operand
        if node.op == "not":
            return sp.Not(_condition(node.operand, operand, "not"))
        return operand
    if isinstance(node, ast.Binary):
        return _chain(node, scope)
    if isinstance(node, ast.Call):
        return _call(node, scope)
    if isinstance(node, ast.MatrixLiteral):
        return _matrix(node, scope)
    if isinstance(node, ast.Comprehension):
        return _comprehension(node, scope)
    if isinstance(node, ast.Quantity):
        return scope.quantity(node, _evaluate(node.value, scope))
    raise TypeError(f"unknown expression node {node!r}")


def _chain(node: ast.Binary, scope: Scope):
    """A binary node and the chain of same-precedence operations on its left, folded left to right."""
    links = [node]
    while isinstance(links[-1].left, ast.Binary) and ast.continues_chain(links[-1], links[-1].left):
        links.append(links[-1].left)
    value = _evaluate(links[-1].left, scope)
    for link in reversed(links):
        value = _binary(link, value, _evaluate(link.right, scope), scope.limits)
        if getattr(value, "is_Rational", False):  # numbers grow here; a full check is done per statement
            _bounded(value, link, scope.limits)
    return value


def _shape_error(node: ast.Binary, left, right, why: str) -> EvalError:
    return fail("P305", f"cannot {why} {describe_shape(left)} and {describe_shape(right)}", node.span,
                "shapes do not fit")


def _condition(node: ast.Expr, value, operator: str):
    if not is_condition(value):
        raise fail("P305", f"`{operator}` takes conditions (comparisons), not numbers", node.span,
                   "not a condition", ["compare with `<`, `<=`, `>`, `>=`, `==` or `!=`"])
    return value


def _binary(node: ast.Binary, left, right, limits: Limits):
    op = node.op
    if op in LOGICAL:
        return LOGICAL[op](_condition(node.left, left, op), _condition(node.right, right, op))
    for operand, side in ((left, node.left), (right, node.right)):
        if is_condition(operand):
            raise _condition_misplaced(side)
    if op in COMPARISONS:
        if is_matrix(left) or is_matrix(right):
            raise fail("P305", f"`{op}` compares scalars", node.span, "not scalars")
        if left.is_extended_real is False or right.is_extended_real is False:
            raise fail("P405", f"`{op}` compares real numbers, and this one is not real", node.span, "not real")
        return COMPARISONS[op](left, right)
    if op in "+-":
        if is_matrix(left) != is_matrix(right) or shape_of(left) != shape_of(right):
            raise _shape_error(node, left, right, "add" if op == "+" else "subtract")
        return normalise(left + right if op == "+" else left - right)
    if op == "*":
        if is_matrix(left) and is_matrix(right) and left.shape[1] != right.shape[0]:
            raise _shape_error(node, left, right, "multiply")
        _check_entries(_multiplications(left, right), node.span, limits, "this product takes")
        return normalise(left * right)
    if op == "/":
        if is_matrix(right):
            raise fail("P305", f"cannot divide by {describe_shape(right)}", node.right.span if hasattr(
                node.right, "span") else node.span, "divisor must be a scalar")
        if right == 0:
            raise fail("P405", "division by zero", node.span, "this divides by zero")
        return _finite(normalise(left / right), node)
    if op == "^":
        if is_matrix(left) or is_matrix(right):
            raise fail("P305", "`^` takes scalars only", node.span, "not a scalar",
                       ["for a matrix product use `*`"])
        if left == 0 and right.is_negative:
            raise fail("P405", "zero raised to a negative power", node.span)
        if left == 0 and right.is_positive is not True:  # 0^(1/u): zero, or a division by zero, as u goes
            raise fail("P405", "zero raised to a power that may not be positive", node.span, "zero to this power",
                       ["write the power's value, or a positive parameter, as the exponent"])
        _check_power(node, left, right, limits)
        return _finite(left ** right, node)
    raise TypeError(op)


_NOT_FINITE = (sp.zoo, sp.nan, sp.oo, -sp.oo)


def _finite(value, node: ast.Binary | ast.Call):
    """A quotient, a power or a function's value, unless sympy made it infinite or undefined (`1/0^(1/u)` is
    `zoo^(1/u)`, `log(0)` and `tan(pi/2)` are `zoo`): a generator has no code for those."""
    if value.has(*_NOT_FINITE):
        raise fail("P405", "this is not a finite value (a division by zero, or a function at a pole)", node.span,
                   "not finite")
    return value


def _multiplications(left, right) -> int:
    """How many scalar multiplications `left * right` takes (m k n for matrices, the entries for a scaling)."""
    rows, inner = shape_of(left)
    return rows * inner * shape_of(right)[1] if is_matrix(left) and is_matrix(right) else \
        max(rows * inner, shape_of(right)[0] * shape_of(right)[1])


def _check_power(node: ast.Binary, base, exponent, limits: Limits) -> None:
    """Refuse `^` on exact numbers whose result would not fit, before sympy computes it.

    An exponent above the bit limit is refused whatever the base: once the
    parameters' exact defaults are put in (the report, the operating point),
    `x^(10^9)` would be such a number.
    """
    if base.is_Rational and base in (0, 1, -1):
        return
    if exponent.is_Rational and abs(exponent) > limits.number_bits:
        raise fail("P607", f"the exponent {exponent} is larger than the limit of {limits.number_bits:_}", node.span,
                   "exponent too large", [hint("number_bits")])
    if not (base.is_Rational and exponent.is_Rational):
        return
    bits = _power_bits(base, exponent)
    if bits > 2 * limits.number_bits:
        raise fail("P607", f"`^` here would reach an exact number of about {int(bits):_} bits, "
                   f"more than the limit of {limits.number_bits:_}", node.span, "number too large",
                   [hint("number_bits")])


def _check_entries(count: int, span: Span, limits: Limits, what: str = "this makes") -> None:
    if count > limits.matrix_entries:
        raise fail("P609", f"{what} {count:_} matrix entries, more than the limit of {limits.matrix_entries:_}",
                   span, "matrix too large", [hint("matrix_entries")])


def _integer(node: ast.Expr, scope: Scope, what: str) -> int:
    value = _evaluate(node, scope)
    if is_matrix(value) or not value.is_Integer:
        raise fail("P304", f"{what} must be a whole number, not `{value}`", node.span, "not an integer",
                   ["use a number or a `dim`"])
    return int(value)


def _size(node: ast.Expr, scope: Scope, what: str) -> int:
    """A size given in the model (of `ones`, `range`, ...): a positive whole number within the limit."""
    size = _integer(node, scope, what)
    if size < 1:
        raise fail("P304", f"{what} must be positive, not {size}", node.span, "not a positive size")
    check_dimension(size, node.span, scope.limits, what)
    return size


def check_dimension(size: int, span: Span, limits: Limits, what: str = "this dimension") -> None:
    if size > limits.dimension:
        raise fail("P608", f"{what} is {size:_}, more than the limit of {limits.dimension:_}", span,
                   "dimension too large", [hint("dimension")])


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
    args = [_evaluate(a, scope) for a in node.args]
    for arg, arg_node in zip(args, node.args):
        if is_matrix(arg):
            raise fail("P305", f"`{function.name}` takes scalars, got {describe_shape(arg)}", arg_node.span,
                       "not a scalar", ["build a vector with `[f(x) for k in range(n)]`"])
    return function.symbol(*args)


def _call_builtin(node: ast.Call, scope: Scope):
    name = node.function.id
    if name in UNARY_FUNCTIONS:
        _arity(node, 1)
        return _finite(normalise(_elementwise(UNARY_FUNCTIONS[name])(_evaluate(node.args[0], scope))), node)
    if name in ("min", "max", "atan2"):
        _arity(node, 2)
        a, b = (_evaluate(arg, scope) for arg in node.args)
        if is_matrix(a) or is_matrix(b):
            raise fail("P305", f"`{name}` takes scalars", node.span, "not scalars")
        if name != "atan2" and (a.is_extended_real is False or b.is_extended_real is False):
            raise fail("P405", f"`{name}` compares real numbers, and this one is not real", node.span,
                       "not real")
        return {"min": sp.Min, "max": sp.Max, "atan2": sp.atan2}[name](a, b)
    if name == "if":
        return _if(node, scope)
    if name == "sat":
        _arity(node, 3)
        x, low, high = (_scalar_argument(arg, scope, name) for arg in node.args)
        return sp.Min(sp.Max(x, low), high)
    if name in ("ones", "zeros"):
        _arity(node, 1, 2)
        rows = _size(node.args[0], scope, f"the size in `{name}`")
        cols = _size(node.args[1], scope, f"the size in `{name}`") if len(node.args) == 2 else 1
        _check_entries(rows * cols, node.span, scope.limits)
        make = sp.ones if name == "ones" else sp.zeros
        return normalise(make(rows, cols))
    if name == "eye":
        _arity(node, 1)
        size = _size(node.args[0], scope, "the size in `eye`")
        _check_entries(size * size, node.span, scope.limits)
        return normalise(sp.eye(size))
    if name == "entry":
        return _entry(node, scope)
    if name == "diag":
        if not node.args:
            raise fail("P205", "`diag` needs at least one argument", node.span)
        values = [_evaluate(a, scope) for a in node.args]
        entries: list[Any] = []
        for value, arg in zip(values, node.args):
            if is_matrix(value):
                if 1 not in value.shape:
                    raise fail("P305", "`diag` takes scalars or vectors", arg.span)
                entries.extend(list(value))
            else:
                entries.append(value)
        _check_entries(len(entries) ** 2, node.span, scope.limits)
        return normalise(sp.diag(*entries))
    raise TypeError(name)


def _entry(node: ast.Call, scope: Scope):
    """`entry(v, k)`: entry k (from 0, as `range` counts) of a vector, the element of a comprehension's `k`."""
    _arity(node, 2)
    vector = _evaluate(node.args[0], scope)
    if not is_matrix(vector) or 1 not in vector.shape:
        raise fail("P305", f"`entry` takes a vector, got {describe_shape(vector)}", node.args[0].span, "not a vector",
                   ["`entry(v, k)` is entry k of a column or a row `v`"])
    index = _integer(node.args[1], scope, "the index of `entry`")
    size = max(vector.shape)
    if not 0 <= index < size:
        raise fail("P304", f"`entry` index {index} is outside the vector's {size} entries (0 to {size - 1})",
                   node.args[1].span, "out of range", ["count from 0, as `range(n)` does"])
    return vector[index]


def _scalar_argument(node: ast.Expr, scope: Scope, function: str):
    value = _evaluate(node, scope)
    if is_condition(value):
        raise _condition_misplaced(node)
    if is_matrix(value):
        raise fail("P305", f"`{function}` takes scalars, got {describe_shape(value)}", node.span, "not a scalar",
                   ["build a vector with `[f(x) for k in range(n)]`"])
    if value.is_extended_real is False:
        raise fail("P405", f"`{function}` takes real numbers, and this one is not real", node.span, "not real")
    return value


def _if(node: ast.Call, scope: Scope):
    """`if(c, a, b)`: a Piecewise, built from the tree; a condition that is already decided picks its branch."""
    _arity(node, 3)
    condition = _condition(node.args[0], _evaluate(node.args[0], scope), "if")
    when_true, otherwise = (_scalar_argument(arg, scope, "if") for arg in node.args[1:])
    if condition is sp.true:
        return when_true
    if condition is sp.false:
        return otherwise
    return sp.Piecewise((when_true, condition), (otherwise, True))


def _matrix(node: ast.MatrixLiteral, scope: Scope):
    rows = []
    width = None
    for row in node.rows:
        values = [_evaluate(e, scope) for e in row]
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
    count = _size(node.count, scope, "the count in `range`")
    entries = []
    for k in range(count):
        value = _evaluate(node.body, scope.child({node.index.id: sp.Integer(k)}))
        if is_matrix(value):
            raise fail("P305", "each entry of `[... for k in range(n)]` must be a scalar", node.body.span)
        entries.append(value)
    return normalise(sp.ImmutableMatrix(entries))


def free_names(node: ast.Expr, bound: frozenset[str] = frozenset()) -> set[str]:
    """The names an expression takes from its surroundings (not a comprehension's own index)."""
    found: set[str] = set()
    stack = [(node, bound)]
    while stack:
        current, hidden = stack.pop()
        if isinstance(current, ast.Name):
            if current.id not in hidden:
                found.add(current.id)
        elif isinstance(current, ast.Call):
            if current.function.id not in hidden:
                found.add(current.function.id)
        if isinstance(current, ast.Comprehension):
            stack.append((current.count, hidden))
            stack.append((current.body, hidden | {current.index.id}))
        else:
            stack.extend((child, hidden) for child in ast.operands(current))
    return found
