"""Stage 2, check: `ast.Module` -> `CheckedModel`.

Resolves every name (`names`), evaluates dimensions and parameter defaults
(`values`), builds the sympy value of every expression, and validates each
block's arguments against the facts of its kind (`blocks`).  All problems are
collected and raised together; a definition that failed poisons its uses
silently, so one typo gives one error.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import sympy as sp

from pogc.ground import units as U
from pogc.ground.diagnostics import Diagnostic, DiagnosticSink, PogError, Span
from pogc.ground.kinds import KINDS
from pogc.ground.limits import DEFAULT_LIMITS, Limits, hint
from pogc.semantics.blocks import SIGNAL_KINDS, Blocks
from pogc.semantics.checked import (
    Block,
    Chain,
    ChainEnd,
    CheckedModel,
    Dim,
    Input,
    Output,
    Param,
    Placement,
    SectionDoc,
    SectionRef,
)
from pogc.semantics.expressions import (
    EvalError,
    Poisoned,
    Scope,
    UserFunction,
    Value,
    describe_shape,
    evaluate,
    fail,
    is_matrix,
    unknown_name,
)
from pogc.semantics.names import Names
from pogc.semantics.values import Values, numbers_only, to_fraction
from pogc.source import ast

__all__ = ["Block", "CheckedModel", "check", "state_symbols", "to_fraction"]

PARAM_SIGNS = {"positive": {"positive": True}, "nonnegative": {"nonnegative": True}, "real": {"real": True}}


def state_symbols(name: str, dim: int) -> tuple[sp.Symbol, ...]:
    if dim == 1:
        return (sp.Symbol(name, real=True),)
    return tuple(sp.Symbol(f"{name}[{k}]", real=True) for k in range(dim))


class _Checker(Names, Values, Blocks):
    def __init__(self, module: ast.Module, overrides: Mapping[str, object], reserved: Mapping[str, str],
                 limits: Limits, table: U.UnitTable = U.NO_UNITS):
        self.module = module
        self.limits = limits
        self.table = table
        self.overrides = dict(overrides)
        self.reserved = reserved
        self.sink = DiagnosticSink()
        self.decls: dict[str, Any] = {}
        self.order: list[str] = []
        self.values: dict[str, object] = {}
        self.in_progress: set[str] = set()
        self.failed: set[str] = set()
        self.defaults: dict[str, sp.Expr] = {}
        self.dim_values: dict[str, int] = {}
        self.symbols: dict[str, Any] = {}

    def known_names(self) -> list[str]:
        return list(self.decls)

    # ---- symbols and the main scope ---------------------------------------------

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
                return self.to_si(name.id, self.symbols[name.id])  # its symbol holds it in its declared unit
            if isinstance(decl, ast.BlockDecl):
                if name.id in self.symbols:  # its kind stores a state
                    return self.symbols[name.id]
                if decl.kind.id not in KINDS:  # P206 says so: whether it has a value is not known
                    raise Poisoned()
                raise fail("P204", f"`{name.id}` is a {decl.kind.id} block and has no value", name.span,
                           "not a value", ["only blocks that store a state (dynamic, kinematic) have a value"])
            if isinstance(decl, ast.LetDecl):
                return self._guarded(name.id, lambda: self.let_value(decl, scope))
            if isinstance(decl, ast.FnDecl):
                return self._guarded(name.id, lambda: self.function(decl, scope))
            raise fail("P204", f"`{name.id}` is an output and cannot be used in an expression", name.span,
                       "an output", ["use a `let` for values shared by several expressions"])
        scope = Scope(resolve, self.known_names, limits=self.limits, quantity=self.quantity_value)
        return scope

    def let_value(self, decl: ast.LetDecl, scope: Scope):
        """A let in SI units: numbers are written in its unit; a value computed from quantities already is SI."""
        value = evaluate(decl.value, scope)
        return self.to_si(decl.name.id, value) if numbers_only(decl.value, self.dim_names()) else value

    def function(self, decl: ast.FnDecl, scope: Scope) -> UserFunction:
        params = tuple(sp.Dummy(p.id, real=True) for p in decl.params)
        seen = set()
        for p in decl.params:
            if p.id in seen:
                raise fail("P202", f"argument `{p.id}` appears twice in `{decl.name.id}`", p.span)
            seen.add(p.id)
        body = evaluate(decl.body, scope.child({p.id: s for p, s in zip(decl.params, params)}))
        if is_matrix(body):
            raise fail("P305", f"function `{decl.name.id}` must return a scalar, not {describe_shape(body)}",
                       decl.body.span, "not a scalar")
        return UserFunction(decl.name.id, params, body, decl.span)

    def make_symbols(self) -> None:
        counts: dict[str, int] = {}
        for name in self.order:
            decl = self.decls[name]
            stores = isinstance(decl, ast.BlockDecl) and decl.kind.id in KINDS and KINDS[decl.kind.id].stores_state
            if (stores or isinstance(decl, ast.InputDecl)) and not self.within_state_limit(decl, counts):
                continue  # past the limit: no symbols, so the block or input is left out (reported once)
            if isinstance(decl, ast.ParamDecl):
                sign = decl.attribute.id if decl.attribute else "real"
                if decl.attribute is not None and sign not in PARAM_SIGNS:
                    self.sink.error("P206", f"unknown parameter attribute `{sign}`", decl.attribute.span,
                                    "not an attribute", ["use `positive`, `nonnegative` or `real`"])
                    sign = "real"
                self.symbols[name] = sp.Symbol(name, **PARAM_SIGNS[sign])
            elif isinstance(decl, ast.InputDecl):
                syms = state_symbols(name, self.block_dim(decl))
                self.symbols[name] = syms[0] if len(syms) == 1 else sp.ImmutableMatrix(syms)
            elif isinstance(decl, ast.BlockDecl) and decl.kind.id in KINDS and KINDS[decl.kind.id].stores_state:
                syms = state_symbols(name, self.block_dim(decl))
                self.symbols[name] = syms[0] if len(syms) == 1 else sp.ImmutableMatrix(syms)

    def within_state_limit(self, decl: ast.BlockDecl | ast.InputDecl, counts: dict[str, int]) -> bool:
        """Count the states (or input entries) of a declaration; past the limit, report it and say no."""
        what = "states" if isinstance(decl, ast.BlockDecl) else "input entries"
        before = counts.get(what, 0)
        counts[what] = before + self.block_dim(decl)
        if counts[what] <= self.limits.states:
            return True
        if before > self.limits.states:
            return False  # already reported
        self.sink.error("P610", f"with `{decl.name.id}` the model has {counts[what]:_} {what}, more than the limit "
                        f"of {self.limits.states:_}", decl.name.span, "the limit is passed here", [hint("states")])
        return False

    # ---- declarations --------------------------------------------------------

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

    def param_symbols(self) -> set[sp.Symbol]:
        return {self.symbols[n] for n in self.order if isinstance(self.decls[n], ast.ParamDecl) and n in self.symbols}

    def check_inputs(self, scope: Scope) -> list[Input]:
        inputs = []
        params = self.param_symbols()  # what an input's default may be made of, besides numbers
        for name in self.order:
            decl = self.decls[name]
            if not isinstance(decl, ast.InputDecl) or name not in self.symbols:  # (past the limit: reported)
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
                    number = self.given(name)
                    default = number if dim == 1 else sp.ImmutableMatrix([number] * dim)
                except (ValueError, ZeroDivisionError) as why:
                    self.sink.error("P502", f"the value given for `{name}` is not usable: {why}", decl.name.span,
                                    hints=["values are finite numbers such as `6`, `0.25` or `4.5e-4`"])
            elif decl.value is not None:
                found = self.expression(decl.value, scope)
                if found is not None and not found.free_symbols <= params:
                    others = sorted(str(s) for s in found.free_symbols - params)
                    self.sink.error("P204", f"the default of input `{name}` uses `{others[0]}`", decl.value.span,
                                    "not a constant", ["an input's default is made of numbers, `dim`s and `param`s"])
                    found = None
                if found is not None:
                    found = self.in_declared_unit(name, decl.value, found)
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

    # ---- the whole model -----------------------------------------------------

    def warm(self, names: list[str], compute) -> None:
        """Compute values in dependency order, so that later uses find them done; errors are kept by `_guarded`."""
        for name in names:
            try:
                compute(name)
            except Poisoned:
                pass
            except EvalError as error:
                self.sink.items.append(error.diagnostic)

    def check_scaled_units(self) -> None:
        """Where a unit that is not SI's (`mA`, `bar`, `degC`) cannot be converted in the equations: a state, the
        signal a block sends, an input that drives a section (they enter the state space as they are); an
        offset (`degC`) on an input or output, which would make a linear model affine."""
        sources = {end.name.id for chain in self.module.statements if isinstance(chain, ast.ChainDecl)
                   for end in (chain.left, chain.right) if end is not None and end.name is not None}
        for name, decl in self.decls.items():
            unit = self.unit_of(name)
            if unit is None or unit.is_coherent:
                continue
            if isinstance(decl, ast.BlockDecl) or (isinstance(decl, ast.InputDecl)
                                                   and (decl.attribute is not None or name in sources)):
                si = _si_name(unit, self.table)  # only for a hint: it parses units (deg, rpm, degC: 18 on the engine)
                what = ("a block's state or signal" if isinstance(decl, ast.BlockDecl)
                        else "an input that drives a section")
                self.sink.error("P705", f"`{name}` is declared in [{decl.unit}], but {what} is computed in SI "
                                        "units", decl.unit_span, "not an SI unit",
                                [f"declare it in [{si}], and show it in [{decl.unit}] with an output: "
                                 f"`output {name.split('.')[-1]}_shown = {name} [{decl.unit}]`"])
            elif isinstance(decl, (ast.InputDecl, ast.OutputDecl)) and unit.offset:
                self.sink.error("P705", f"`{name}` is declared in [{decl.unit}], a unit with an offset from SI's",
                                decl.unit_span, "an offset unit",
                                [f"declare it in [{_si_name(unit, self.table)}]: an input or output with an offset "
                                 "would make the model affine"])

    def run(self) -> CheckedModel:
        self.declare_names()
        self.check_override_names()
        self.check_scaled_units()
        order = self.evaluation_order()
        self.warm([n for n in order if isinstance(self.decls[n], ast.DimDecl)], self.dim)
        self.warm([n for n in order if isinstance(self.decls[n], ast.ParamDecl)], self.default)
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
        self.warm([n for n in order if isinstance(self.decls[n], (ast.LetDecl, ast.FnDecl))],
                  lambda name: scope.lookup(ast.Name(name, self.decls[name].name.span)))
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
                    value = self.in_declared_unit(name, decl.value, value)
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
        chains = tuple(_chain(s) for s in self.module.statements if isinstance(s, ast.ChainDecl))
        section_docs = tuple(SectionDoc(s.section.label, s.doc, s.section.span)
                             for s in self.module.statements if isinstance(s, ast.SectionDecl))
        self.sink.raise_if_any()
        return CheckedModel(model_name, model_doc, self.module.file, tuple(dims), tuple(params), tuple(inputs),
                            tuple(blocks), chains, section_docs, tuple(outputs), tuple(lets), tuple(functions))


def _si_name(unit: U.Unit, table: U.UnitTable) -> str:
    """The SI unit to suggest for a scaled one: `mV` -> `V`, `kPa` -> `Pa`; else its dimension in base units."""
    for prefix in ("m", "k", "u", "µ", "n", "M", "G", "c", "d", "p"):
        rest = unit.text[len(prefix):]
        if unit.text.startswith(prefix) and rest and rest[0].isalpha():
            found = U.parse_one(rest)
            if isinstance(found, U.Unit) and found.is_coherent and table.dimension(found) == table.dimension(unit):
                return rest
    return U.dimension_text(table.dimension(unit))


def _stem(file: str) -> str:
    base = file.replace("\\", "/").rsplit("/", 1)[-1]
    stem = base.rsplit(".", 1)[0] or "model"
    return stem if stem.isidentifier() else "model"


def _end(end: ast.EndSource | None) -> ChainEnd | None:
    if end is None:
        return None
    return ChainEnd(end.name.id if end.name else None, end.sign, end.span, end.name.span if end.name else None)


def _chain(chain: ast.ChainDecl) -> Chain:
    return Chain(chain.name.id if chain.name else None, tuple(SectionRef(s.label, s.span) for s in chain.sections),
                 tuple(Placement(b.id, b.span) for b in chain.blocks if isinstance(b, ast.Name)),
                 _end(chain.left), _end(chain.right), chain.power or "")


def check(module: ast.Module, overrides: Mapping[str, object] | None = None,
          reserved: Mapping[str, str] | None = None, limits: Limits = DEFAULT_LIMITS,
          units: U.UnitTable = U.NO_UNITS) -> CheckedModel:
    """Resolve and evaluate a parsed module; raises `PogError` with every problem found.

    `reserved` maps the names the generated languages reserve to who needs them
    (`pogc.targets.reserved_names()`); the language's own words are always refused.  `units`: the module's
    units (`unit_table.read_units`), with which values written in a scaled unit are converted into SI.
    """
    return _Checker(module, overrides or {}, reserved or {}, limits, units).run()


def require_state(module: ast.Module, checked: CheckedModel) -> None:
    """A model to derive needs an energy store: one without (an empty file, declarations only) is P307.

    `check` itself accepts such a file, since its declarations are sound; it is
    the whole model that has nothing to derive, simulate or generate.
    """
    if any(block.facts.stores_energy for block in checked.blocks):
        return
    models = [s for s in module.statements if isinstance(s, ast.ModelDecl)]
    where = models[0].name.span if models else Span.point(module.file, 1, 1)
    raise PogError([Diagnostic("P307", "the model stores no energy: there is nothing to derive, simulate or generate",
                               where, "no energy store in this model",
                               ("declare at least one block that stores a state, such as "
                                "`block x: dynamic(C, state = across)`, and connect it in a `chain`",))])
