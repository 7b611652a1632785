"""Reading an expression of pogc's JSON back into sympy without running it.

sympy's `parse_expr` evaluates its text as Python (`__import__('os').system(...)` in a tampered file runs),
so the reader here walks Python's syntax tree of the text instead and builds sympy objects from an
allowlist: numbers, the names of the file's symbol table, sympy's functions that pogc prints, arithmetic,
comparisons and logic.  Anything else, and anything past the size limits, is a `ValueError`.
"""

from __future__ import annotations

import ast
from collections.abc import Callable, Mapping

import sympy as sp

from pogc.semantics.expressions import UNARY_FUNCTIONS, power_too_large

MAX_TEXT = 1_000_000  # characters of one expression
MAX_NODES = 200_000  # nodes of its syntax tree

# what sympy's str printer writes for the functions a model's expressions use: the language's own, by their
# sympy names (`abs` is printed `Abs`), and what `min`, `max`, `atan2`, `if`, `sat` and a moving store's
# derivative become
FUNCTIONS: Mapping[str, Callable] = {
    **{function.__name__: function for function in UNARY_FUNCTIONS.values()},
    "Max": sp.Max, "Min": sp.Min, "atan2": sp.atan2, "Piecewise": sp.Piecewise, "Derivative": sp.Derivative,
    "Subs": sp.Subs, "Heaviside": sp.Heaviside, "Eq": sp.Eq, "Ne": sp.Ne,
}
CONSTANTS: Mapping[str, sp.Basic] = {"pi": sp.pi, "oo": sp.oo, "zoo": sp.zoo, "nan": sp.nan}

_BINARY = {ast.Add: lambda a, b: a + b, ast.Sub: lambda a, b: a - b, ast.Mult: lambda a, b: a * b,
           ast.Div: lambda a, b: a / b, ast.BitAnd: sp.And, ast.BitOr: sp.Or}
_COMPARE = {ast.Gt: sp.StrictGreaterThan, ast.Lt: sp.StrictLessThan, ast.GtE: sp.GreaterThan,
            ast.LtE: sp.LessThan}


def read(text: str, names: Mapping[str, sp.Basic]) -> sp.Basic:
    """The sympy value of `text`, an expression as pogc's JSON prints it, with `names` for its keys."""
    if not isinstance(text, str) or len(text) > MAX_TEXT:
        raise ValueError(f"an expression of at most {MAX_TEXT:_} characters is expected")
    try:
        tree = ast.parse(text.strip(), mode="eval")
    except (SyntaxError, RecursionError, MemoryError, ValueError) as error:
        raise ValueError(f"not an expression pogc writes: {error}") from None
    if sum(1 for _ in ast.walk(tree)) > MAX_NODES:
        raise ValueError(f"an expression of more than {MAX_NODES:_} parts")
    try:
        return _Reader(text, names).value(tree.body)
    except RecursionError:
        raise ValueError("an expression nested too deeply") from None


class _Reader:
    def __init__(self, text: str, names: Mapping[str, sp.Basic]):
        self.text = text
        self.names = names

    def value(self, node: ast.AST):
        if isinstance(node, ast.Constant):
            return self.constant(node)
        if isinstance(node, ast.Name):
            return self.name(node.id)
        if isinstance(node, ast.Tuple):
            return sp.Tuple(*(self.value(e) for e in node.elts))
        if isinstance(node, ast.UnaryOp):
            operand = self.value(node.operand)
            if isinstance(node.op, ast.USub):
                return -operand
            if isinstance(node.op, ast.UAdd):
                return operand
            if isinstance(node.op, ast.Invert):
                return sp.Not(operand)
        if isinstance(node, ast.BinOp):
            left, right = self.value(node.left), self.value(node.right)
            if isinstance(node.op, ast.Pow):
                if power_too_large(left, right):
                    raise ValueError("a power of numbers too large to compute exactly")
                return left ** right
            if type(node.op) in _BINARY:
                return _BINARY[type(node.op)](left, right)
        if isinstance(node, ast.Compare) and len(node.ops) == 1 and type(node.ops[0]) in _COMPARE:
            return _COMPARE[type(node.ops[0])](self.value(node.left), self.value(node.comparators[0]))
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and not node.keywords:
            function = self.function(node.func.id)
            return function(*(self.value(a) for a in node.args))
        raise ValueError(f"`{ast.get_source_segment(self.text, node) or type(node).__name__}` is not part "
                         "of an expression pogc writes")

    def constant(self, node: ast.Constant):
        value = node.value
        if isinstance(value, bool):
            return sp.true if value else sp.false
        if isinstance(value, int):
            return sp.Integer(value)
        if isinstance(value, float):  # the literal's own digits, as sympy's parser keeps them
            return sp.Float(ast.get_source_segment(self.text, node) or repr(value))
        raise ValueError(f"`{value!r}` is not a number")

    def name(self, name: str):
        if name in self.names and not isinstance(self.names[name], sp.FunctionClass):
            return self.names[name]
        if name in CONSTANTS:
            return CONSTANTS[name]
        raise ValueError(f"`{name}` is neither in the symbol table nor a constant pogc writes")

    def function(self, name: str):
        if name in self.names and isinstance(self.names[name], sp.FunctionClass):
            return self.names[name]
        if name in FUNCTIONS:
            return FUNCTIONS[name]
        raise ValueError(f"`{name}` is not a function pogc writes")
