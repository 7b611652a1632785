"""Stage 2, check: `ast.Module` -> `CheckedModel`.

Resolves every name, evaluates dimensions and parameter defaults, builds the
sympy value of every expression, and validates each block's arguments against
its kind.  All problems are collected and raised together; a definition that
failed poisons its uses silently, so one typo gives one error.
"""

from __future__ import annotations

import difflib
import keyword
from dataclasses import dataclass
from fractions import Fraction
from typing import Mapping

import sympy as sp

from . import ast
from .diagnostics import DiagnosticSink, Span
from .expressions import (BUILTIN_CONSTANTS, BUILTIN_FUNCTIONS, EvalError, Poisoned, Scope, UserFunction,
                          Value, describe_shape, evaluate, fail, is_matrix, unknown_name)
from .syntax import KEYWORDS

C_KEYWORDS = frozenset("""auto break case char const continue default do double else enum extern float for
goto if inline int long register restrict return short signed sizeof static struct switch typedef union
unsigned void volatile while _Bool _Complex _Imaginary NAN INFINITY main errno""".split())
# Names become MATLAB and Scilab workspace variables in the block diagrams, too.
MATLAB_SCILAB_KEYWORDS = frozenset("""end function endfunction persistent otherwise elseif classdef parfor spmd
methods properties events enumeration then select""".split())
ATTRIBUTE_WORDS = frozenset({"across", "through", "positive", "nonnegative", "real"})
RESERVED = (KEYWORDS | C_KEYWORDS | frozenset(keyword.kwlist) | BUILTIN_FUNCTIONS | frozenset(BUILTIN_CONSTANTS)
            | ATTRIBUTE_WORDS | MATLAB_SCILAB_KEYWORDS)

PARAM_SIGNS = {"positive": {"positive": True}, "nonnegative": {"nonnegative": True}, "real": {"real": True}}
SIGNAL_KINDS = ("across", "through")


@dataclass(frozen=True)
class BlockKind:
    positional: tuple[str, ...]
    allowed: tuple[str, ...]
    required: tuple[str, ...]
    doc: str


BLOCK_KINDS: dict[str, BlockKind] = {
    "dynamic": BlockKind(("L", "R"), ("L", "R", "init", "state", "source"), ("L",),
                         "dynamic elaboration block: L x' = x1 - x2 - R x"),
    "static": BlockKind(("R",), ("R", "G"), (), "static elaboration block: y = (x1 - x2) / R"),
    "connection": BlockKind(("K",), ("K",), ("K",), "connection block: x2 = K x1, y1 = K' y2"),
    "gyrator": BlockKind(("K",), ("K",), ("K",),
                         "connection block that swaps across and through variables"),
    "kinematic": BlockKind(("rate",), ("rate", "init"), ("rate",),
                           "kinematic state that stores no energy: x' = rate"),
}
ELABORATION = ("dynamic", "static")
CONNECTION = ("connection", "gyrator")


@dataclass(frozen=True)
class Dim:
    name: str
    value: int
    doc: str
    span: Span


@dataclass(frozen=True)
class Param:
    name: str
    symbol: sp.Symbol
    default: sp.Expr
    sign: str
    unit: str
    doc: str
    span: Span


@dataclass(frozen=True)
class Input:
    name: str
    dim: int
    kind: str | None
    symbols: tuple[sp.Symbol, ...]
    default: Value
    unit: str
    doc: str
    span: Span

    @property
    def value(self) -> Value:
        return self.symbols[0] if self.dim == 1 else sp.ImmutableMatrix(self.symbols)

    @property
    def default_entries(self) -> tuple[sp.Expr, ...]:
        """The default of each entry, as expressions (of the parameters)."""
        return tuple(self.default) if is_matrix(self.default) else (self.default,)


@dataclass(frozen=True)
class Arg:
    value: Value
    span: Span


@dataclass(frozen=True)
class Block:
    name: str
    kind: str
    dim: int
    dim_label: str
    symbols: tuple[sp.Symbol, ...]  # the states of dynamic and kinematic blocks
    args: tuple[tuple[str, Arg], ...]
    state_kind: str | None
    unit: str
    doc: str
    span: Span

    def arg(self, name: str) -> Arg | None:
        return dict(self.args).get(name)

    @property
    def value(self) -> Value:
        return self.symbols[0] if self.dim == 1 else sp.ImmutableMatrix(self.symbols)


@dataclass(frozen=True)
class Output:
    name: str
    value: Value
    unit: str
    doc: str
    span: Span


@dataclass(frozen=True)
class CheckedModel:
    name: str
    doc: str
    file: str
    dims: tuple[Dim, ...]
    params: tuple[Param, ...]
    inputs: tuple[Input, ...]
    blocks: tuple[Block, ...]
    chains: tuple[ast.ChainDecl, ...]
    section_docs: tuple[tuple[str, str], ...]
    section_decls: tuple[ast.SectionDecl, ...]
    outputs: tuple[Output, ...]
    lets: tuple[tuple[str, Value], ...]
    functions: tuple[UserFunction, ...]

    def block(self, name: str) -> Block:
        return next(b for b in self.blocks if b.name == name)

    @property
    def defaults(self) -> dict[sp.Symbol, sp.Expr]:
        return {p.symbol: p.default for p in self.params}


def _dims_label(node: ast.Expr | None, value: int) -> str:
    if node is None:
        return "1"
    if isinstance(node, ast.Name):
        return node.id
    return str(value)


def state_symbols(name: str, dim: int) -> tuple[sp.Symbol, ...]:
    if dim == 1:
        return (sp.Symbol(name, real=True),)
    return tuple(sp.Symbol(f"{name}[{k}]", real=True) for k in range(dim))


def to_fraction(value) -> Fraction:
    """An override value as an exact fraction; floats go through their shortest repr."""
    if isinstance(value, Fraction):
        return value
    if isinstance(value, bool):
        raise ValueError("a boolean is not a number")
    if isinstance(value, int):
        return Fraction(value)
    if isinstance(value, float):
        return Fraction(repr(value))
    if isinstance(value, sp.Rational):
        return Fraction(int(value.p), int(value.q))
    if isinstance(value, str):
        return Fraction(value.strip())
    raise ValueError(f"{value!r} is not a number")


class _Checker:
    def __init__(self, module: ast.Module, overrides: Mapping[str, object]):
        self.module = module
        self.overrides = dict(overrides)
        self.sink = DiagnosticSink()
        self.decls: dict[str, ast.Statement] = {}
        self.order: list[str] = []
        self.values: dict[str, object] = {}
        self.in_progress: set[str] = set()
        self.failed: set[str] = set()
        self.defaults: dict[str, sp.Expr] = {}
        self.dim_values: dict[str, int] = {}
        self.symbols: dict[str, object] = {}

    # ---- names -------------------------------------------------------------

    def declare_names(self) -> None:
        models = [s for s in self.module.statements if isinstance(s, ast.ModelDecl)]
        for extra in models[1:]:
            self.sink.error("P208", "more than one `model` declaration", extra.span, "second model name",
                            ["one file describes one model"], [("the first is", models[0].span)])
        for statement in self.module.statements:
            if isinstance(statement, (ast.ModelDecl, ast.ChainDecl, ast.SectionDecl)):
                continue
            name = statement.name
            if name.id in RESERVED or name.id.startswith("__") or name.id.lower().startswith("pogc"):
                self.sink.error("P203", f"`{name.id}` is reserved and cannot name a model entity", name.span,
                                "reserved", ["pick another name: the generated Python and C code needs "
                                             "this one"])
                continue
            if name.id in self.decls:
                first = self.decls[name.id]
                self.sink.error("P202", f"`{name.id}` is declared twice", name.span, "declared again here",
                                ["rename one of them"], [("first declared", first.name.span)])
                continue
            self.decls[name.id] = statement
            self.order.append(name.id)
        for statement in self.module.statements:
            locals_ = ()
            if isinstance(statement, ast.FnDecl):
                locals_ = statement.params
            for local in locals_:
                if local.id in RESERVED:
                    self.sink.error("P203", f"`{local.id}` is reserved and cannot name a function argument",
                                    local.span, "reserved")

    def known_names(self) -> list[str]:
        return list(self.decls)

    def apply_override_check(self) -> None:
        for name in self.overrides:
            decl = self.decls.get(name)
            if not isinstance(decl, (ast.DimDecl, ast.ParamDecl, ast.InputDecl)):
                close = difflib.get_close_matches(name, [n for n, d in self.decls.items() if isinstance(
                    d, (ast.DimDecl, ast.ParamDecl, ast.InputDecl))], n=1)
                hint = [f"did you mean `{close[0]}`?"] if close else ["only `dim`, `param` and `input` values "
                                                                     "can be set"]
                self.sink.error("P503", f"cannot set `{name}`: the model has no dim, param or input of that name",
                                None, hints=hint)

    # ---- constant evaluation (dims and defaults) ---------------------------------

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
                return self.default(name.id)
            raise fail("P204", f"`{name.id}` cannot be used in {what}", name.span, "not a constant",
                       ["only numbers, `dim`s and `param`s are allowed here"])
        scope = Scope(resolve, self.known_names)
        return scope

    def dim(self, name: str) -> int:
        key = "dim:" + name
        if key in self.dim_values:
            return self.dim_values[key]

        def compute():
            decl = self.decls[name]
            if name in self.overrides:
                try:
                    fraction = to_fraction(self.overrides[name])
                except (ValueError, ZeroDivisionError):
                    raise fail("P502", f"`{name}` must be a whole number", decl.name.span) from None
                value = sp.Rational(fraction.numerator, fraction.denominator)
            else:
                value = evaluate(decl.value, self.constant_scope("a dimension"))
            if is_matrix(value) or not value.is_Integer or value < 1:
                span = decl.value.span if name not in self.overrides else decl.name.span
                raise fail("P304", f"dimension `{name}` must be a positive whole number, not `{value}`", span,
                           "not a positive integer")
            return int(value)
        value = self._guarded(name, compute)
        self.dim_values[key] = value
        return value

    def default(self, name: str) -> sp.Expr:
        decl = self.decls[name]

        def compute():
            if name in self.overrides:
                try:
                    fraction = to_fraction(self.overrides[name])
                except (ValueError, ZeroDivisionError):
                    raise fail("P502", f"the value given for `{name}` is not a number", decl.name.span) from None
                return sp.Rational(fraction.numerator, fraction.denominator)
            value = evaluate(decl.value, self.constant_scope("a parameter value"))
            if is_matrix(value):
                raise fail("P305", f"parameter `{name}` must be a scalar, not {describe_shape(value)}",
                           decl.value.span, "not a scalar", ["use `let` for vectors and matrices"])
            if not value.is_number or not value.is_real or not value.is_finite:
                raise fail("P405", f"the value of `{name}` is not a finite real number", decl.value.span)
            return value
        return self._guarded(name, compute)

    # ---- symbols and the main scope ---------------------------------------------

    def block_dim(self, decl: ast.BlockDecl | ast.InputDecl) -> int:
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
        return int(value)

    def main_scope(self) -> Scope:
        def resolve(name: ast.Name):
            decl = self.decls.get(name.id)
            if decl is None:
                raise unknown_name(name, scope)
            if isinstance(decl, ast.DimDecl):
                return sp.Integer(self.dim(name.id))
            if isinstance(decl, (ast.ParamDecl, ast.InputDecl)):
                if name.id in self.failed:
                    raise Poisoned()
                return self.symbols[name.id]
            if isinstance(decl, ast.BlockDecl):
                if decl.kind.id in ("dynamic", "kinematic"):
                    return self.symbols[name.id]
                raise fail("P204", f"`{name.id}` is a {decl.kind.id} block and has no value", name.span,
                           "not a value", ["only dynamic and kinematic blocks name a state"])
            if isinstance(decl, ast.LetDecl):
                return self._guarded(name.id, lambda: evaluate(decl.value, scope))
            if isinstance(decl, ast.FnDecl):
                return self._guarded(name.id, lambda: self.function(decl, scope))
            raise fail("P204", f"`{name.id}` is an output and cannot be used in an expression", name.span,
                       "an output", ["use a `let` for values shared by several expressions"])
        scope = Scope(resolve, self.known_names)
        return scope

    def function(self, decl: ast.FnDecl, scope: Scope) -> UserFunction:
        params = tuple(sp.Dummy(p.id, real=True) for p in decl.params)
        seen = set()
        for p in decl.params:
            if p.id in seen:
                raise fail("P202", f"argument `{p.id}` appears twice in `{decl.name.id}`", p.span)
            seen.add(p.id)
        body = evaluate(decl.body, scope.child(**{p.id: s for p, s in zip(decl.params, params)}))
        if is_matrix(body):
            raise fail("P305", f"function `{decl.name.id}` must return a scalar, not {describe_shape(body)}",
                       decl.body.span, "not a scalar")
        return UserFunction(decl.name.id, params, body, decl.span)

    def make_symbols(self) -> None:
        for name in self.order:
            decl = self.decls[name]
            if isinstance(decl, ast.ParamDecl):
                sign = decl.attribute.id if decl.attribute else "real"
                if sign not in PARAM_SIGNS:
                    self.sink.error("P206", f"unknown parameter attribute `{sign}`", decl.attribute.span,
                                    "not an attribute", ["use `positive`, `nonnegative` or `real`"])
                    sign = "real"
                self.symbols[name] = sp.Symbol(name, **PARAM_SIGNS[sign])
            elif isinstance(decl, ast.InputDecl):
                syms = state_symbols(name, self.block_dim(decl))
                self.symbols[name] = syms[0] if len(syms) == 1 else sp.ImmutableMatrix(syms)
            elif isinstance(decl, ast.BlockDecl) and decl.kind.id in ("dynamic", "kinematic"):
                syms = state_symbols(name, self.block_dim(decl))
                self.symbols[name] = syms[0] if len(syms) == 1 else sp.ImmutableMatrix(syms)

    # ---- declarations --------------------------------------------------------

    def expression(self, node: ast.Expr, scope: Scope) -> Value | None:
        try:
            return evaluate(node, scope)
        except EvalError as error:
            self.sink.items.append(error.diagnostic)
        except Poisoned:
            pass
        return None

    def check_params(self) -> list[Param]:
        params = []
        for name in self.order:
            decl = self.decls[name]
            if not isinstance(decl, ast.ParamDecl):
                continue
            try:
                value = self.default(name)
            except Poisoned:
                continue
            symbol = self.symbols[name]
            sign = "real" if symbol.is_positive is None and symbol.is_nonnegative is None else (
                "positive" if symbol.is_positive else "nonnegative")
            if (sign == "positive" and not value > 0) or (sign == "nonnegative" and value < 0):
                where = decl.name.span if name in self.overrides else decl.value.span
                self.sink.error("P403", f"`{name}` is declared {sign} but its value is {value}", where,
                                "contradicts the declared sign",
                                [f"give a {sign} value, or declare `{name}: real`"])
            params.append(Param(name, symbol, value, sign, decl.unit, decl.doc, decl.span))
        return params

    def check_inputs(self, scope: Scope) -> list[Input]:
        inputs = []
        for name in self.order:
            decl = self.decls[name]
            if not isinstance(decl, ast.InputDecl):
                continue
            value = self.symbols[name]
            dim = value.shape[0] if is_matrix(value) else 1
            kind = None
            if decl.attribute is not None:
                kind = decl.attribute.id
                if kind not in SIGNAL_KINDS:
                    self.sink.error("P206", f"unknown signal kind `{kind}`", decl.attribute.span,
                                    "not a signal kind", ["an input is `across` (pressure, voltage, velocity) "
                                                          "or `through` (flow, current, force)"])
                    kind = None
            default: Value = sp.Integer(0) if dim == 1 else sp.ImmutableMatrix.zeros(dim, 1)
            if name in self.overrides:
                try:
                    fraction = to_fraction(self.overrides[name])
                    number = sp.Rational(fraction.numerator, fraction.denominator)
                    default = number if dim == 1 else sp.ImmutableMatrix([number] * dim)
                except (ValueError, ZeroDivisionError):
                    self.sink.error("P502", f"the value given for `{name}` is not a number", decl.name.span)
            elif decl.value is not None:
                found = self.expression(decl.value, scope)
                if found is not None:
                    if not is_matrix(found) and dim > 1:
                        found = sp.ImmutableMatrix([found] * dim)
                    if (found.shape if is_matrix(found) else (1, 1)) != (dim, 1):
                        self.sink.error("P301", f"input `{name}` has {dim} entries but its default is "
                                                f"{describe_shape(found)}", decl.value.span, "wrong shape")
                    else:
                        default = found
            inputs.append(Input(name, dim, kind, tuple(value) if is_matrix(value) else (value,), default,
                                decl.unit, decl.doc, decl.span))
        return inputs

    def check_block(self, decl: ast.BlockDecl, scope: Scope) -> Block | None:
        kind_name = decl.kind.id
        kind = BLOCK_KINDS.get(kind_name)
        if kind is None:
            close = difflib.get_close_matches(kind_name, list(BLOCK_KINDS), n=1)
            hint = f"did you mean `{close[0]}`?" if close else "block kinds are " + ", ".join(
                f"`{k}`" for k in BLOCK_KINDS)
            self.sink.error("P206", f"unknown block kind `{kind_name}`", decl.kind.span, "not a block kind",
                            [hint])
            return None
        dim = self.block_dim(decl)
        raw: dict[str, ast.Argument] = {}
        ok = True
        for index, argument in enumerate(decl.args):
            if argument.keyword is None:
                if raw and any(a.keyword is not None for a in raw.values()):
                    self.sink.error("P206", "a positional argument cannot follow a named one", argument.span,
                                    "positional after named")
                    ok = False
                    continue
                if index >= len(kind.positional):
                    self.sink.error("P205", f"`{kind_name}` takes at most {len(kind.positional)} positional "
                                            f"argument{'s' if len(kind.positional) > 1 else ''}",
                                    argument.span, "one too many",
                                    [f"its arguments are {', '.join(kind.allowed)}; name the others, "
                                     f"as in `init = 0`"])
                    ok = False
                    continue
                key = kind.positional[index]
            else:
                key = argument.keyword.id
                if key not in kind.allowed:
                    self.sink.error("P206", f"`{kind_name}` has no argument `{key}`", argument.keyword.span,
                                    "unknown argument", [f"its arguments are {', '.join(kind.allowed)}"])
                    ok = False
                    continue
            if key in raw:
                self.sink.error("P202", f"argument `{key}` is given twice", argument.span, "given again")
                ok = False
                continue
            raw[key] = argument
        for key in kind.required:
            if key not in raw:
                self.sink.error("P205", f"`{kind_name}` block `{decl.name.id}` needs its `{key}` argument",
                                decl.span, f"missing `{key}`", [kind.doc])
                ok = False
        if kind_name == "static" and ("R" in raw) == ("G" in raw):
            self.sink.error("P205", f"static block `{decl.name.id}` needs exactly one of `R` (resistance) "
                                    f"and `G` (conductance)", decl.span, "give `R` or `G`")
            ok = False
        state_kind = None
        args: dict[str, Arg] = {}
        for key, argument in raw.items():
            if key == "state":
                node = argument.value
                if isinstance(node, ast.Name) and node.id in SIGNAL_KINDS:
                    state_kind = node.id
                else:
                    self.sink.error("P206", "`state` is `across` or `through`", argument.value.span,
                                    "not a signal kind", ["a capacity or inertia stores an `across` state, "
                                                          "an inductance a `through` state"])
                    ok = False
                continue
            value = self.expression(argument.value, scope)
            if value is None:
                ok = False
                continue
            shaped = self.shape_argument(decl, kind_name, key, value, dim, argument.value.span)
            if shaped is None:
                ok = False
                continue
            args[key] = Arg(shaped, argument.value.span)
        if not ok:
            return None
        symbols = ()
        if kind_name in ("dynamic", "kinematic"):
            value = self.symbols[decl.name.id]
            symbols = tuple(value) if is_matrix(value) else (value,)
        return Block(decl.name.id, kind_name, dim, _dims_label(decl.dims, dim), symbols, tuple(args.items()),
                     state_kind, decl.unit, decl.doc, decl.span)

    def shape_argument(self, decl, kind: str, key: str, value: Value, dim: int, span: Span) -> Value | None:
        """Bring an argument to its canonical shape: dim x dim for L, R, G; dim x 1 for init, source, rate."""
        name = decl.name.id
        if key == "K":
            return value
        if key in ("L", "R", "G"):
            if not is_matrix(value):
                return sp.ImmutableMatrix(sp.eye(dim) * value) if dim > 1 else value
            if value.shape in ((dim, 1), (1, dim)) and dim > 1:
                return sp.ImmutableMatrix(sp.diag(*value))
            if value.shape == (dim, dim):
                if (value - value.T).applyfunc(sp.expand) != sp.zeros(dim, dim):
                    self.sink.error("P305", f"`{key}` of `{name}` must be symmetric", span, "not symmetric",
                                    ["energy and dissipation matrices are symmetric: use `(M + M')/2`"])
                    return None
                return value
            self.sink.error("P301", f"`{key}` of `{name}` is {describe_shape(value)}, but the block has "
                                    f"{dim} element{'s' if dim > 1 else ''}", span, "wrong shape",
                            [f"give a scalar, a vector of {dim} or a {dim}x{dim} matrix"])
            return None
        if key == "source" and not self.linear_in_inputs(value):
            self.sink.error("P404", f"the source of `{name}` must be linear in the inputs", span,
                            "not of the form `k * INPUT`",
                            ["a source is a sum of inputs times coefficients; make a constant an input"])
            return None
        # init, source, rate: one value per element
        if not is_matrix(value):
            return sp.ImmutableMatrix([value] * dim) if dim > 1 else value
        if value.shape == (dim, 1):
            return value
        self.sink.error("P301", f"`{key}` of `{name}` is {describe_shape(value)}, but the block has {dim} "
                                f"element{'s' if dim > 1 else ''}", span, "wrong shape",
                        [f"give a scalar or a column vector of {dim}"])
        return None

    def linear_in_inputs(self, value: Value) -> bool:
        inputs = [s for n, v in self.symbols.items() if isinstance(self.decls[n], ast.InputDecl)
                  for s in (v if is_matrix(v) else [v])]
        for entry in (value if is_matrix(value) else [value]):
            coefficients = [sp.diff(entry, u) for u in inputs]
            if any(c.free_symbols & set(inputs) for c in coefficients):
                return False
            if sp.expand(entry - sum((c * u for c, u in zip(coefficients, inputs)), sp.Integer(0))) != 0:
                return False
        return True

    # ---- the whole model -----------------------------------------------------

    def run(self) -> CheckedModel:
        self.declare_names()
        self.apply_override_check()
        dims = []
        for name in self.order:
            decl = self.decls[name]
            if isinstance(decl, ast.DimDecl):
                try:
                    dims.append(Dim(name, self.dim(name), decl.doc, decl.span))
                except Poisoned:
                    pass
                except EvalError as error:
                    self.sink.items.append(error.diagnostic)
        self.make_symbols()
        params = self.check_params()
        scope = self.main_scope()
        inputs = self.check_inputs(scope)
        blocks, outputs, lets, functions = [], [], [], []
        for name in self.order:
            decl = self.decls[name]
            if isinstance(decl, ast.BlockDecl):
                block = self.check_block(decl, scope)
                if block is not None:
                    blocks.append(block)
            elif isinstance(decl, ast.OutputDecl):
                value = self.expression(decl.value, scope)
                if value is not None:
                    outputs.append(Output(name, value, decl.unit, decl.doc, decl.span))
            elif isinstance(decl, ast.LetDecl):
                value = self.expression(ast.Name(name, decl.name.span), scope)
                if value is not None:
                    lets.append((name, value))
            elif isinstance(decl, ast.FnDecl):
                try:
                    functions.append(scope.lookup(ast.Name(name, decl.name.span)))
                except (EvalError, Poisoned):
                    pass
        models = [s for s in self.module.statements if isinstance(s, ast.ModelDecl)]
        model_name = models[0].name.id if models else _stem(self.module.file)
        model_doc = models[0].doc if models else ""
        chains = tuple(s for s in self.module.statements if isinstance(s, ast.ChainDecl))
        section_decls = tuple(s for s in self.module.statements if isinstance(s, ast.SectionDecl))
        section_docs = tuple((s.section.label, s.doc) for s in section_decls)
        self.sink.raise_if_any()
        return CheckedModel(model_name, model_doc, self.module.file, tuple(dims), tuple(params), tuple(inputs),
                            tuple(blocks), chains, section_docs, section_decls, tuple(outputs), tuple(lets),
                            tuple(functions))


def _stem(file: str) -> str:
    base = file.replace("\\", "/").rsplit("/", 1)[-1]
    stem = base.rsplit(".", 1)[0] or "model"
    return stem if stem.isidentifier() else "model"


def check(module: ast.Module, overrides: Mapping[str, object] | None = None) -> CheckedModel:
    """Resolve and evaluate a parsed module; raises `PogError` with every problem found."""
    return _Checker(module, overrides or {}).run()
