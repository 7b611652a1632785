"""The compiled model as the Python API returns it: plain, immutable, sympy inside."""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import sympy as sp

from .language.check import CheckedModel
from .language.derive import StateSpace
from .language.expressions import UserFunction
from .language.lower import Graph


@dataclass(frozen=True)
class Model:
    """A POG model and its state space `L x' = A x + B u`, `y = B' x`."""

    name: str
    doc: str
    file: str
    checked: CheckedModel
    graph: Graph
    space: StateSpace

    # names, in the order of x and u
    @property
    def states(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.space.states)

    @property
    def inputs(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.space.inputs)

    @property
    def kinematic_states(self) -> tuple[str, ...]:
        return tuple(s.name for s, _ in self.space.kinematic)

    @property
    def params(self) -> Mapping[str, sp.Expr]:
        return MappingProxyType({p.name: p.default for p in self.checked.params})

    @property
    def dims(self) -> Mapping[str, int]:
        return MappingProxyType({d.name: d.value for d in self.checked.dims})

    @property
    def symbols(self) -> Mapping[str, sp.Symbol]:
        """Every symbol of the model by name: parameters, states, inputs, kinematic states."""
        found = {p.name: p.symbol for p in self.checked.params}
        found.update({s.name: s for s in self.space.states + self.space.inputs})
        found.update({s.name: s for s, _ in self.space.kinematic})
        return MappingProxyType(found)

    # the state space
    @property
    def x(self) -> sp.ImmutableMatrix:
        return sp.ImmutableMatrix(self.space.states)

    @property
    def u(self) -> sp.ImmutableMatrix:
        return sp.ImmutableMatrix(self.space.inputs)

    @property
    def L(self) -> sp.ImmutableSparseMatrix:
        return self.space.L

    @property
    def A(self) -> sp.ImmutableSparseMatrix:
        return self.space.A

    @property
    def B(self) -> sp.ImmutableSparseMatrix:
        return self.space.B

    @property
    def A_s(self) -> sp.ImmutableSparseMatrix:
        return self.space.A_s

    @property
    def A_w(self) -> sp.ImmutableSparseMatrix:
        return self.space.A_w

    @property
    def energy(self) -> sp.Expr:
        """Stored energy 1/2 x' L x."""
        return self.space.energy

    @property
    def dissipation(self) -> sp.Expr:
        """x' A_s x: the power dissipated is its negative."""
        return self.space.dissipation

    @property
    def y(self) -> sp.ImmutableMatrix:
        return self.space.y

    @property
    def kinematic(self) -> Mapping[str, sp.Expr]:
        """Rate of each kinematic state, e.g. theta' = omega_m."""
        return MappingProxyType({s.name: rate for s, rate in self.space.kinematic})

    @property
    def initial(self) -> Mapping[str, sp.Expr]:
        states = {s.name: v for s, v in zip(self.space.states, self.space.initial)}
        states.update({s.name: v for (s, _), v in zip(self.space.kinematic, self.space.kinematic_initial)})
        return MappingProxyType(states)

    @property
    def functions(self) -> Mapping[str, UserFunction]:
        return MappingProxyType({f.name: f for f in self.checked.functions})

    @property
    def defaults(self) -> dict[sp.Symbol, sp.Expr]:
        return self.checked.defaults

    def inline(self, expression):
        """Replace calls of the model's `fn` functions by their bodies."""
        functions = self.functions

        def expand(node):
            function = functions[node.func.__name__]
            return function.body.xreplace(dict(zip(function.params, node.args)))

        def is_user_call(node) -> bool:
            return isinstance(node, sp.core.function.AppliedUndef) and node.func.__name__ in functions

        previous = None
        while previous != expression:
            previous = expression
            expression = expression.replace(is_user_call, expand)
        return expression
