"""Values and expressions of a foreign file, read token by token into `.pog` expression trees.

SPICE writes numbers with engineering suffixes (`1k`, `10u`, `2meg`, `4.7nF`: letters after the suffix
are ignored) and expressions in braces (`{2*R_load + 1k}`); POG Modeler writes plain numbers.  Nothing
is evaluated: an expression becomes the same tree pogc's parser would build from it (names mapped to the
model's identifiers, unknown ones refused at their column), printed by the network printer.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from fractions import Fraction

import sympy as sp

from pogc.ground.diagnostics import Diagnostic, PogError, Span
from pogc.ground.limits import Limits, hint
from pogc.network.printer import expression_text
from pogc.source import ast

# SPICE's scale factors, longest first (`meg` before `m`, `mil` before `m`), and the unit prefix each is.
SUFFIXES = (("meg", Decimal("1e6"), "M"), ("mil", Decimal("25.4e-6"), None), ("t", Decimal("1e12"), "T"),
            ("g", Decimal("1e9"), "G"), ("k", Decimal("1e3"), "k"), ("m", Decimal("1e-3"), "m"),
            ("u", Decimal("1e-6"), "u"), ("µ", Decimal("1e-6"), "u"), ("n", Decimal("1e-9"), "n"),
            ("p", Decimal("1e-12"), "p"), ("f", Decimal("1e-15"), "f"))
PREFIX_SUFFIX = {prefix: suffix for suffix, _, prefix in SUFFIXES if prefix is not None and suffix != "µ"}
_NUMBER = re.compile(r"([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)([A-Za-zµ]*)")
_TOKEN = re.compile(r"\s*(?:(?P<number>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?[A-Za-zµ]*)|(?P<name>[A-Za-z_][\w.]*)"
                    r"|(?P<op>\*\*|[-+*/^(),]))")
FUNCTIONS = {"sqrt": "sqrt", "exp": "exp", "ln": "log", "sin": "sin", "cos": "cos", "tan": "tan", "atan": "atan",
             "abs": "abs", "min": "min", "max": "max", "sinh": "sinh", "cosh": "cosh", "tanh": "tanh"}
MAX_DIGITS = 60


@dataclass(frozen=True)
class Number:
    """A number as written: its exact value and the unit prefix its suffix stands for (`k`, `u`, none)."""

    value: Decimal
    mantissa: Decimal
    prefix: str | None  # a unit prefix for the mantissa, or None when the value is written unscaled


def read_number(text: str) -> Number | None:
    """`1k`, `10uF`, `2MEG`, `-4.7e-9`: the value, or None if the text is not a number."""
    match = _NUMBER.fullmatch(text)
    if match is None:
        return None
    digits, letters = match.groups()
    if len(digits) > MAX_DIGITS:
        return None
    try:
        mantissa = Decimal(digits)
    except InvalidOperation:
        return None
    if not mantissa.is_finite() or abs(mantissa.adjusted()) > 300:
        return None
    lowered = letters.lower()
    for suffix, scale, prefix in SUFFIXES:
        if lowered.startswith(suffix):
            value = mantissa * scale
            if prefix is None:
                return Number(value, value, None)
            return Number(value, mantissa, prefix)
    return Number(mantissa, mantissa, "")  # no suffix (letters after a number are a unit, ignored)


def _span(file: str, line: int, column: int, length: int) -> Span:
    return Span(file, line, column, line, column + max(length, 1))


def _error(code: str, message: str, span: Span, label: str, hints: tuple[str, ...] = ()) -> PogError:
    return PogError([Diagnostic(code, message, span, label, hints)])


class ExpressionReader:
    """A SPICE expression (the text inside `{}` or `''`) as a `.pog` expression, names through `name_of`."""

    def __init__(self, text: str, file: str, line: int, column: int, name_of: Callable[[str, Span], ast.Expr],
                 limits: Limits):
        self.text, self.file, self.line, self.column = text, file, line, column
        self.name_of = name_of
        self.limits = limits
        self.tokens: list[tuple[str, str, int]] = []  # kind, text, offset
        position = 0
        while position < len(text):
            match = _TOKEN.match(text, position)
            if match is None or match.end() == position:
                if not text[position:].strip():
                    break
                offset = len(text) - len(text[position:].lstrip())
                raise _error("P812", f"`{text[offset]!s}` cannot stand in an expression", self.at(offset, 1),
                             "not an expression", ("an expression holds numbers, parameter names, `+ - * / ^`, "
                                                   "parentheses and " + ", ".join(FUNCTIONS),))
            kind = match.lastgroup or "op"
            start = match.start(kind)
            self.tokens.append((kind, match.group(kind), start))
            position = match.end()
        if len(self.tokens) > limits.expression_size:
            raise _error("P603", f"an expression of more than {limits.expression_size:_} terms", self.at(0, 1),
                         "too long", (hint("expression_size"),))
        self.index = 0
        self.depth = 0

    def at(self, offset: int, length: int) -> Span:
        return _span(self.file, self.line, self.column + offset, length)

    def peek(self) -> tuple[str, str, int] | None:
        return self.tokens[self.index] if self.index < len(self.tokens) else None

    def take(self) -> tuple[str, str, int]:
        token = self.peek()
        if token is None:
            raise _error("P812", "the expression ends too early", self.at(len(self.text), 1), "more expected",
                         ("complete the expression",))
        self.index += 1
        return token

    def read(self) -> ast.Expr:
        if not self.tokens:
            raise _error("P812", "an empty expression", self.at(0, 1), "empty", ("write a value between the braces",))
        tree = self.sum()
        extra = self.peek()
        if extra is not None:
            raise _error("P812", f"`{extra[1]}` after a complete expression", self.at(extra[2], len(extra[1])),
                         "unexpected", ("an operator is missing, or a parenthesis is unbalanced",))
        return tree

    def nested(self, offset: int) -> None:
        self.depth += 1
        if self.depth > self.limits.expression_depth:
            raise _error("P604", f"an expression nested deeper than {self.limits.expression_depth}",
                         self.at(offset, 1), "too deep", (hint("expression_depth"),))

    def sum(self) -> ast.Expr:
        left = self.product()
        while (token := self.peek()) is not None and token[1] in "+-" and token[0] == "op":
            self.take()
            left = ast.Binary(token[1], left, self.product(), self.at(token[2], 1))
        return left

    def product(self) -> ast.Expr:
        left = self.unary()
        while (token := self.peek()) is not None and token[0] == "op" and token[1] in ("*", "/"):
            self.take()
            left = ast.Binary(token[1], left, self.unary(), self.at(token[2], 1))
        return left

    def unary(self) -> ast.Expr:
        token = self.peek()
        if token is not None and token[0] == "op" and token[1] in "+-" and token[1] != "":
            self.take()
            self.nested(token[2])
            operand = self.unary()
            self.depth -= 1
            return operand if token[1] == "+" else ast.Unary("-", operand, self.at(token[2], 1))
        return self.power()

    def power(self) -> ast.Expr:
        base = self.atom()
        token = self.peek()
        if token is not None and token[0] == "op" and token[1] in ("^", "**"):
            self.take()
            self.nested(token[2])
            exponent = self.unary()
            self.depth -= 1
            return ast.Binary("^", base, exponent, self.at(token[2], len(token[1])))
        return base

    def atom(self) -> ast.Expr:
        kind, text, offset = self.take()
        span = self.at(offset, len(text))
        if kind == "number":
            number = read_number(text)
            if number is None:
                raise _error("P105", f"`{text}` is not a number pogc can hold", span, "malformed number",
                             ("a number is finite, of at most 60 digits: `1k`, `4.7e-9`",))
            return number_node(number.value, span)
        if kind == "name":
            following = self.peek()
            if following is not None and following[1] == "(":
                return self.call(text, span)
            if text.lower() == "pi":
                return ast.Name("pi", span)
            return self.name_of(text, span)
        if text == "(":
            self.nested(offset)
            inner = self.sum()
            self.depth -= 1
            closing = self.take()
            if closing[1] != ")":
                raise _error("P812", f"`{closing[1]}` where `)` closes the parenthesis", self.at(closing[2], 1),
                             "expected `)`")
            return inner
        raise _error("P812", f"`{text}` cannot start a value", span, "unexpected",
                     ("a value is a number, a parameter's name, a function call or a parenthesis",))

    def call(self, text: str, span: Span) -> ast.Expr:
        lowered = text.lower()
        if lowered not in FUNCTIONS and lowered != "pow":
            raise _error("P813", f"`{text}` is not a function pogc knows in a netlist", span, "unknown function",
                         ("the functions are " + ", ".join([*FUNCTIONS, "pow"])
                          + ("; write `ln` for the natural logarithm" if lowered in ("log", "log10") else ""),))
        self.take()  # (
        self.nested(span.column - self.column)
        arguments = [self.sum()]
        while (token := self.peek()) is not None and token[1] == ",":
            self.take()
            arguments.append(self.sum())
        self.depth -= 1
        closing = self.take()
        if closing[1] != ")":
            raise _error("P812", f"`{closing[1]}` where `)` closes the call", self.at(closing[2], 1), "expected `)`")
        wanted = 2 if lowered in ("pow", "min", "max") else 1
        if len(arguments) != wanted:
            raise _error("P205", f"`{text}` takes {wanted} argument{'s' if wanted > 1 else ''}", span,
                         f"{len(arguments)} given")
        if lowered == "pow":
            return ast.Binary("^", arguments[0], arguments[1], span)
        return ast.Call(ast.Name(FUNCTIONS[lowered], span), tuple(arguments), span)


def number_node(value: Decimal, span: Span) -> ast.Number:
    text = number_text(value)
    return ast.Number(Fraction(text), text, span)


def number_text(value: Decimal) -> str:
    """A decimal as `.pog` writes it, the same text for the same value: `1000`, `0.5`, `4.7e-9`."""
    if value == 0:
        return "0"
    value = value.normalize()
    sign, digits, exponent = value.as_tuple()
    assert isinstance(exponent, int)
    magnitude = abs(value)
    if Decimal("1e-3") <= magnitude < Decimal("1e7"):
        text = format(value, "f")
    else:
        mantissa = "".join(map(str, digits))
        shown = mantissa[0] + ("." + mantissa[1:] if len(mantissa) > 1 else "")
        text = ("-" if sign else "") + f"{shown}e{exponent + len(mantissa) - 1}"
    return text



def symbolic(tree: ast.Expr):
    """The tree as a sympy expression, built node by node (never from text): names are plain symbols."""
    functions = {"sqrt": sp.sqrt, "exp": sp.exp, "log": sp.log, "sin": sp.sin, "cos": sp.cos, "tan": sp.tan,
                 "atan": sp.atan, "abs": sp.Abs, "min": sp.Min, "max": sp.Max, "sinh": sp.sinh, "cosh": sp.cosh,
                 "tanh": sp.tanh}

    def build(node: ast.Expr):
        if isinstance(node, ast.Number):
            return sp.Rational(node.value.numerator, node.value.denominator)
        if isinstance(node, ast.Name):
            return sp.pi if node.id == "pi" else sp.Symbol(node.id)
        if isinstance(node, ast.Unary):
            return -build(node.operand)
        if isinstance(node, ast.Binary):
            left, right = build(node.left), build(node.right)
            operations = {"+": lambda: left + right, "-": lambda: left - right, "*": lambda: left * right,
                          "/": lambda: left / right, "^": lambda: left ** right}
            return operations[node.op]()
        if isinstance(node, ast.Call):
            return functions[node.function.id](*(build(a) for a in node.args))
        raise TypeError(type(node).__name__)
    return build(tree)


def cancel(one: ast.Expr, other: ast.Expr) -> bool:
    """Whether two expressions are each other's negative: their sum simplifies to 0."""
    total = symbolic(one) + symbolic(other)
    return bool(total == 0 or total.expand() == 0 or sp.simplify(total) == 0)


def text_of(tree: ast.Expr) -> str:
    return expression_text(tree)
