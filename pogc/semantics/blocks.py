"""Checking block declarations against the facts of their kind (`pogc.ground.kinds`).

Arguments are matched positionally or by name, each brought to its canonical
shape (`DIM x DIM` for coefficients, `DIM x 1` for per-element values), and
a source term is checked to be linear in the inputs.
"""

from __future__ import annotations

import difflib
from functools import cached_property
from typing import Any

import sympy as sp

from pogc.ground import kinds
from pogc.ground.diagnostics import DiagnosticSink, Span
from pogc.ground.kinds import KINDS, Kind
from pogc.semantics.checked import Arg, Block
from pogc.semantics.expressions import TIME, EvalError, Poisoned, Scope, Value, describe_shape, evaluate, is_matrix
from pogc.source import ast

SIGNAL_KINDS = ("across", "through")


def dims_label(node: ast.Expr | None, value: int) -> str:
    """How a block's dimension is written (`n`), for the LaTeX identity blocks `I_n`."""
    if node is None:
        return "1"
    if isinstance(node, ast.Name):
        return node.id
    return str(value)


def _plural(count: int, word: str) -> str:
    return f"{count} {word}" + ("s" if count > 1 else "")


class Blocks:
    """The block-checking part of the checker."""

    sink: DiagnosticSink
    decls: dict[str, Any]
    symbols: dict[str, Any]

    def block_dim(self, decl: ast.BlockDecl | ast.InputDecl) -> int:
        raise NotImplementedError

    def expression(self, node: ast.Expr, scope: Scope) -> Value | None:
        try:
            return evaluate(node, scope)
        except EvalError as error:
            self.sink.items.append(error.diagnostic)
        except Poisoned:
            pass
        return None

    def block_kind(self, decl: ast.BlockDecl) -> Kind | None:
        found = KINDS.get(decl.kind.id)
        if found is None:
            close = difflib.get_close_matches(decl.kind.id, list(KINDS), n=1)
            hint = f"did you mean `{close[0]}`?" if close else "block kinds are " + ", ".join(
                f"`{k}`" for k in KINDS)
            self.sink.error("P206", f"unknown block kind `{decl.kind.id}`", decl.kind.span, "not a block kind",
                            [hint])
        return found

    def match_arguments(self, decl: ast.BlockDecl, kind: Kind) -> dict[str, ast.Argument] | None:
        """Each argument under its name; None after an error (reported)."""
        raw: dict[str, ast.Argument] = {}
        ok = True
        for index, argument in enumerate(decl.args):
            if argument.keyword is None:
                if any(a.keyword is not None for a in raw.values()):
                    self.sink.error("P206", "a positional argument cannot follow a named one", argument.span,
                                    "positional after named")
                    ok = False
                    continue
                if index >= len(kind.positional):
                    self.sink.error("P205", f"`{kind.name}` takes at most "
                                            f"{_plural(len(kind.positional), 'positional argument')}",
                                    argument.span, "one too many",
                                    [f"its arguments are {', '.join(kind.allowed)}; name the others, "
                                     f"as in `init = 0`"])
                    ok = False
                    continue
                key = kind.positional[index]
            else:
                key = argument.keyword.id
                if key not in kind.allowed:
                    close = difflib.get_close_matches(key, kind.allowed, n=1)
                    self.sink.error("P206", f"`{kind.name}` has no argument `{key}`", argument.keyword.span,
                                    "unknown argument", ([f"did you mean `{close[0]}`?"] if close else [])
                                    + [f"its arguments are {', '.join(kind.allowed)}"])
                    ok = False
                    continue
            if key in raw:
                self.sink.error("P202", f"argument `{key}` is given twice", argument.span, "given again")
                ok = False
                continue
            raw[key] = argument
        for key in kind.required:
            if key not in raw:
                self.sink.error("P205", f"`{kind.name}` block `{decl.name.id}` needs its `{key}` argument",
                                decl.span, f"missing `{key}`", [kind.doc])
                ok = False
        if kind.exactly_one_of and sum(key in raw for key in kind.exactly_one_of) != 1:
            names = [f"`{key}` ({kind.argument(key).doc})" for key in kind.exactly_one_of]
            self.sink.error("P205", f"{kind.name} block `{decl.name.id}` needs exactly one of "
                                    f"{', '.join(names[:-1])} and {names[-1]}", decl.span,
                            "give " + " or ".join(f"`{key}`" for key in kind.exactly_one_of))
            ok = False
        return raw if ok else None

    def check_block(self, decl: ast.BlockDecl, scope: Scope) -> Block | None:
        kind = self.block_kind(decl)
        if kind is None:
            return None
        dim = self.block_dim(decl)
        raw = self.match_arguments(decl, kind)
        if raw is None:
            return None
        ok = True
        state_kind = None
        args: dict[str, Arg] = {}
        for key, argument in raw.items():
            spec = kind.argument(key)
            if spec.shape == kinds.SIGNAL_KIND:
                node = argument.value
                if isinstance(node, ast.Name) and node.id in SIGNAL_KINDS:
                    state_kind = node.id
                else:
                    self.sink.error("P206", f"`{key}` is `across` or `through`", argument.value.span,
                                    "not a signal kind", ["a capacity or inertia stores an `across` state, "
                                                          "an inductance a `through` state"])
                    ok = False
                continue
            if spec.shape == kinds.LAW:
                law = self.law(decl, spec, argument, scope, dim)
                if law is None:
                    ok = False
                else:
                    args[key] = Arg(law, argument.value.span)
                continue
            value = self.expression(argument.value, scope)
            if value is None:
                ok = False
                continue
            shaped = self.shape_argument(decl.name.id, spec, value, dim, argument.value.span)
            if shaped is None:
                ok = False
                continue
            if key == "L" and kind.stores_energy and not self.coefficient_is_constant(decl.name.id, shaped,
                                                                                    argument.value.span):
                ok = False
                continue
            args[key] = Arg(shaped, argument.value.span)
        if not ok:
            return None
        symbols: tuple[sp.Symbol, ...] = ()
        if kind.stores_state:
            if decl.name.id not in self.symbols:  # past the limit on states: already reported
                return None
            value = self.symbols[decl.name.id]
            symbols = tuple(value) if is_matrix(value) else (value,)
        return Block(decl.name.id, kind.name, dim, dims_label(decl.dims, dim), symbols, tuple(args.items()),
                     state_kind, decl.unit, decl.doc, decl.span)

    def shape_argument(self, name: str, spec: kinds.Argument, value: Value, dim: int, span: Span) -> Value | None:
        """Bring an argument to its canonical shape (see `pogc.ground.kinds`); None after an error."""
        key = spec.name
        if spec.shape == kinds.GAIN:
            return value
        if spec.shape in (kinds.SQUARE, kinds.SQUARE_ANY):
            if not is_matrix(value):
                return sp.ImmutableMatrix(sp.eye(dim) * value) if dim > 1 else value
            if value.shape in ((dim, 1), (1, dim)) and dim > 1:
                return sp.ImmutableMatrix(sp.diag(*value))
            if value.shape == (dim, dim):
                if spec.shape == kinds.SQUARE and (value - value.T).applyfunc(sp.expand) != sp.zeros(dim, dim):
                    self.sink.error("P305", f"`{key}` of `{name}` must be symmetric", span, "not symmetric",
                                    ["energy and dissipation matrices are symmetric: use `(M + M')/2`"])
                    return None
                return value
            self.sink.error("P301", f"`{key}` of `{name}` is {describe_shape(value)}, but the block has "
                                    f"{_plural(dim, 'element')}", span, "wrong shape",
                            [f"give a scalar, a vector of {dim} or a {dim}x{dim} matrix"])
            return None
        if not is_matrix(value):
            return sp.ImmutableMatrix([value] * dim) if dim > 1 else value
        if value.shape == (dim, 1):
            return value
        self.sink.error("P301", f"`{key}` of `{name}` is {describe_shape(value)}, but the block has "
                                f"{_plural(dim, 'element')}", span, "wrong shape",
                        [f"give a scalar or a column vector of {dim}"])
        return None

    def law(self, decl: ast.BlockDecl, spec: kinds.Argument, argument: ast.Argument, scope: Scope,
            dim: int) -> Value | None:
        """A `law` (in `delta`) or an `energy` (in `q`), checked; None after an error (reported)."""
        name = decl.name.id
        if spec.binds == "q":
            if name not in self.symbols:  # past the limit on states: already reported
                return None
            bound = self.symbols[name]
        else:
            bound = kinds.DELTA
        value = self.expression(argument.value, scope.child({spec.binds: bound}))
        if value is None:
            return None
        span = argument.value.span
        if spec.binds == "q":
            if is_matrix(value):
                self.sink.error("P301", f"the energy of `{name}` is {describe_shape(value)}; it is one number",
                                span, "not a scalar", ["the stored energy of a vector block is a scalar "
                                                       "function of its vector `q`, such as `q' * q / 2`"])
                return None
            return value if self.energy_is_sound(name, value, span) else None
        if not is_matrix(value):
            return value
        if value.shape == (dim, 1):
            return value
        self.sink.error("P301", f"the law of `{name}` is {describe_shape(value)}, but the block has "
                                f"{_plural(dim, 'element')}", span, "wrong shape",
                        [f"give one law for every element, or a column vector of {dim} laws"])
        return None

    @cached_property
    def symbol_owners(self) -> dict[sp.Symbol, str]:
        """Whose each symbol is (a parameter, an input, a block's state): one look-up per symbol, not a scan."""
        owners = {}
        for owner, value in self.symbols.items():
            for symbol in (value if is_matrix(value) else [value]):
                owners[symbol] = owner
        return owners

    def coefficient_is_constant(self, name: str, value: Value, span: Span) -> bool:
        """An energy coefficient L of parameters only: one that moves stores E = x' L x / 2 no longer.

        With L(theta), q = L x and x' (L x') = dE/dt - x' L' x / 2: the power the
        motion exchanges is lost in `L x' = A x + B u`.  The energy form books it.
        """
        owners = self.symbol_owners
        moving = sorted({owners[symbol] for symbol in value.free_symbols if symbol in owners
                         and not isinstance(self.decls[owners[symbol]], ast.ParamDecl)})
        if not moving and TIME not in value.free_symbols:
            return True
        what = f"`{moving[0]}`" if moving else "time"
        self.sink.error("P408", f"the energy coefficient of `{name}` moves: it depends on {what}", span,
                        "not constant",
                        ["write the block with its stored energy in its energy variable q, "
                         "`dynamic(energy = q^2 / (2 * C), ...)` with C this coefficient: its state is then q = C x, "
                         "and the power exchanged through the motion is booked (docs/language.md, stored energies)"])
        return False

    def energy_is_sound(self, name: str, energy: Value, span: Span) -> bool:
        """A stored energy depends on its own `q`, and besides only on parameters, kinematic states and `t`.

        Another store's state would couple two energies outside the scheme;
        an input would make its modulation power `dE/du u'` need a derivative
        of the input, which a signal does not have.
        """
        owners = self.symbol_owners
        free = energy.free_symbols
        if not any(owners.get(symbol) == name for symbol in free):
            self.sink.error("P403", f"the energy of `{name}` does not depend on its energy variable `q`", span,
                            "no `q` here", ["a dynamic block stores E(q): write it in `q`, such as `q^2 / (2 * C)`"])
            return False
        for other in sorted({owners[symbol] for symbol in free if symbol in owners} - {name}):
            decl = self.decls[other]
            if isinstance(decl, ast.InputDecl):
                self.sink.error("P404", f"the energy of `{name}` depends on the input `{other}`", span,
                                "an input in a stored energy",
                                ["its modulation power would need the input's derivative: drive a kinematic "
                                 "state with the input (`block s: kinematic(rate)`) and write the energy in it"])
                return False
            kind = KINDS.get(decl.kind.id) if isinstance(decl, ast.BlockDecl) else None
            if kind is not None and kind.stores_energy:
                self.sink.error("P404", f"the energy of `{name}` depends on the state of `{other}`, another "
                                        "energy store", span, "another store's state",
                                ["each dynamic block stores its own energy: couple stores through the scheme "
                                 "(a connection block), or use a kinematic state"])
                return False
        return True
