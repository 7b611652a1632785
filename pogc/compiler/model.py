"""The compiled model as the Python API returns it: plain, immutable, sympy inside."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction
from functools import cached_property
from types import MappingProxyType

import sympy as sp

from pogc.derivation.derive import SectionSignals, StateBlock, StateSpace, per_element, source_coefficients
from pogc.derivation.lower import Element, Graph, Section
from pogc.derivation.sparse import Sparse
from pogc.derivation.unit_check import UnitSummary
from pogc.ground import kinds, units
from pogc.ground.diagnostics import Diagnostic, PogError
from pogc.ground.display import shown
from pogc.ground.numbers import Bound
from pogc.ground.units import NO_UNITS, UnitTable
from pogc.semantics.checked import Block, CheckedModel, Input, Output, Param
from pogc.semantics.expressions import NUMERIC_DIGITS, TIME, UserFunction, Value, substitute

_MATRICES = frozenset({"L", "A", "B", "A_s", "A_w", "C", "D", "D_s", "D_w"})


@dataclass(frozen=True)
class Origin:
    """What a model was compiled from, as plain data: a sweep's worker compiles the model again from it."""

    source: str  # the text of its file
    overrides: tuple[tuple[str, object], ...] = ()
    search_path: tuple[str, ...] = ()
    root: str | None = None


@dataclass(frozen=True)
class Model:
    """A POG model and its state space `L x' = A x + B u`, `y = B' x`.

    Back ends ask the model, not its intermediate forms: the questions they
    need answered are the methods and properties below.  The three forms
    (`checked`, `graph`, `space`) stay reachable for tests and scripts.
    """

    name: str
    doc: str
    file: str
    checked: CheckedModel
    graph: Graph
    space: StateSpace
    instances: tuple[tuple[str, str], ...] = ()  # (instance, subsystem) of a composed model, outermost first
    # What the model was compiled from, as a digest (`pipeline.content_key`): equal keys, equal generated code,
    # so the simulator cache finds a model's simulator without rendering it.  Empty: not known (no cache look-up).
    key: str = ""
    looked_at: tuple[str, ...] = ()  # every path its imports looked at (`Composed.looked_at`)
    origin: Origin | None = None
    units: UnitSummary | None = None  # how much of it its units checked (None: not checked)
    unit_table: UnitTable = NO_UNITS  # every unit it writes, parsed, and its analogy

    @cached_property
    def memo(self) -> dict:
        """This model's later stages kept for reuse (its simulators, by target): a kept `Model` builds each once."""
        return {}

    # names, in the order of x and u
    @cached_property
    def states(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.space.states)

    @property
    def z(self) -> tuple[sp.Symbol, ...]:
        """The simulation state: the energy states `x`, then the kinematic states."""
        return self.space.states + tuple(s for s, _ in self.space.kinematic)

    @cached_property
    def z_initial(self) -> tuple[sp.Expr, ...]:
        """The initial state, each value in parameters and inputs only: an `init` may read another state's
        initial value (a cylinder's mass at its initial crank angle), put in here, in dependency order."""
        values = tuple(sp.sympify(v) for v in self.space.initial + self.space.kinematic_initial)
        states = set(self.z)
        for _ in range(len(values)):
            if not any(v.free_symbols & states for v in values):
                break
            known = dict(zip(self.z, values))
            values = tuple(substitute(v, known) if v.free_symbols & states else v for v in values)
        return values

    @cached_property
    def nominal_sizes(self) -> tuple[float, ...]:
        """Each state's typical magnitude, for a solver's absolute tolerance (its relative one times this): its
        block's `nominal` where it declares one, else the size of its initial value at the defaults, 1 where
        that is 0 or not a number.  An absolute tolerance of 1e-10 is none on the full engine's cylinder masses
        of 1e-5 kg (bench/fmu_me.py); an intake runner's flow starts at 0 and swings by 0.05 kg/s."""
        defaults = {**self.input_defaults, **{p.symbol: p.default for p in self.param_records}}
        declared = self._declared_nominals()
        sizes = []
        for name, initial in zip(self.states + self.kinematic_states, self.z_initial):
            value = declared.get(name, initial)
            try:
                inlined = self.inline(sp.sympify(value))  # a cylinder's mass reads the model's `fn volume`
                size = abs(float(substitute(inlined, defaults)))
            except (TypeError, ValueError):
                size = 1.0
            sizes.append(size if math.isfinite(size) and size > 0 else 1.0)
        return tuple(sizes)

    def _declared_nominals(self) -> dict[str, sp.Expr]:
        """The `nominal` of each state whose block declares one, by the state's name."""
        found: dict[str, sp.Expr] = {}
        for block in self.checked.blocks:
            entries = per_element(block, "nominal")
            if entries is not None:
                found.update((symbol.name, value) for symbol, value in zip(block.symbols, entries))
        return found

    # the scheme
    @property
    def blocks(self) -> tuple[Block, ...]:
        return self.checked.blocks

    def block(self, name: str) -> Block:
        return self.checked.block(name)

    @property
    def state_blocks(self) -> tuple[StateBlock, ...]:
        """Where each energy store's states sit in `x`."""
        return self.space.blocks

    @property
    def elements(self) -> tuple[Element, ...]:
        return self.graph.elements

    def element(self, element_id: str) -> Element:
        return self.graph.element(element_id)

    @property
    def sections(self) -> tuple[Section, ...]:
        return self.graph.sections

    def section(self, label: str) -> Section:
        return self.graph.section(label)

    @property
    def section_signals(self) -> tuple[SectionSignals, ...]:
        return self.space.sections

    @property
    def chains(self) -> tuple[tuple[str, ...], ...]:
        """Each chain's section labels, left to right."""
        return self.graph.chains

    def conductance(self, block: Block) -> sp.ImmutableMatrix:
        """The gain of a static block, y = gain (x1 - x2), in its orientation (see `kinds.conductance`)."""
        return kinds.conductance(block.values(), block.dim, self.section(self.element(block.name).left_section).kind)

    @property
    def is_nonlinear_model(self) -> bool:
        """A model with a law, a stored energy or a nonlinear source: `L x' = A x + B u + N`."""
        return self.space.nonlinear is not None

    def is_nonlinear(self, block: Block) -> bool:
        """A block on the nonlinear path (`law`, `energy`, or a source not linear in the inputs)."""
        return kinds.is_nonlinear(block.values(), self.space.inputs)

    def store(self, name: str):
        """The `Store` of a dynamic block with `energy` (its E, dE/dq and modulation), or None."""
        nonlinear = self.space.nonlinear
        return None if nonlinear is None else next((s for s in nonlinear.stores if s.name == name), None)

    def nonlinear_source(self, block: Block) -> tuple[sp.Expr, ...]:
        """A block's `source = ...` entry by entry when it is a nonlinear term (empty otherwise)."""
        return kinds.nonlinear_source(block.values(), self.space.inputs)

    def sources_of(self, block: Block) -> dict[str, sp.ImmutableMatrix]:
        """The coefficient of each input in a block's `source = ...` term."""
        return source_coefficients(block, self.checked.inputs)

    # declarations
    @property
    def param_records(self) -> tuple[Param, ...]:
        return self.checked.params

    @property
    def input_records(self) -> tuple[Input, ...]:
        return self.checked.inputs

    def input(self, name: str) -> Input:
        return self.checked.input(name)

    @property
    def outputs(self) -> tuple[Output, ...]:
        return self.checked.outputs

    def unit(self, name: str) -> str:
        """The unit `name` (a param, an input, a state's block, an output) is declared in: what its values are in,
        on the command line, in the simulators and in every table pogc writes ("" when it has none)."""
        return self._declared_units.get(name.split("[")[0], "")  # `P_c[0]` is in its block's unit

    @cached_property
    def _declared_units(self) -> Mapping[str, str]:
        """Each name's declared unit, once: every column of every run asks (a 1000-state ladder has thousands)."""
        records: tuple[Param | Input | Output | Block, ...] = (*self.checked.params, *self.checked.inputs,
                                                               *self.checked.outputs, *self.checked.blocks)
        found: dict[str, str] = {}
        for record in records:
            found.setdefault(record.name, record.unit)  # the first of a name, as a search in this order finds
        return MappingProxyType(found)

    # a notebook front end's display protocol (pogc.ground.display): the views import only when shown
    def _repr_html_(self) -> str | None:
        return shown("model_html", self)

    def _repr_latex_(self) -> str | None:
        return shown("model_latex", self)

    @cached_property
    def value_bounds(self) -> Mapping[str, Bound]:
        """What a value given for a parameter or an input (a signal, a setting) may be: its sign and the
        conversion from its declared unit into SI, where a value must still be a double."""
        found: dict[str, Bound] = {}
        records: tuple[tuple[str, str, str], ...] = (*((p.name, p.sign, p.unit) for p in self.checked.params),
                                                     *((i.name, "real", i.unit) for i in self.checked.inputs))
        for name, sign, unit_text in records:
            unit = self.unit_table.get(unit_text)
            factor, offset = (float(unit.factor), float(unit.offset)) if unit is not None else (1.0, 0.0)
            found.setdefault(name, Bound(sign, factor, offset))
        return MappingProxyType(found)

    def conversion(self, name: str, given: str) -> tuple[Fraction, Fraction]:
        """(a, b): a value v of `name` given in the unit `given` (`--input V=5 mV`) is `a v + b` in its declared
        unit; P502 naming both units when they do not convert."""
        try:
            return units.conversion_into(self.unit_table, self.unit(name), given, name)
        except ValueError as why:
            raise PogError([Diagnostic("P502", f"the value given for `{name}` is not usable: {why}", None,
                                       hints=("give a number in the declared unit, or one with a unit of the same "
                                              "dimension after a space: `5 mV`, `1500 rpm`",))]) from None

    @property
    def lets(self) -> tuple[tuple[str, Value], ...]:
        return self.checked.lets

    @property
    def matrix_lets(self) -> tuple[tuple[str, sp.MatrixBase], ...]:
        """The named vectors and matrices, which LaTeX and drawings print by name (not an instance's
        parameters, `p.K`: they stand for the caller's own values)."""
        return tuple((name, value) for name, value in self.checked.lets
                     if isinstance(value, sp.MatrixBase) and "." not in name)

    @cached_property
    def input_defaults(self) -> Mapping[sp.Symbol, sp.Expr]:
        """The default of every input entry, as an expression of the parameters."""
        return MappingProxyType({s: d for i in self.checked.inputs for s, d in zip(i.symbols, i.default_entries)})

    def operating_point(self) -> dict[sp.Symbol, sp.Expr]:
        """Parameters and inputs at their defaults, the initial state, t = 0: values by symbol, as Floats
        (`expressions.as_numbers`: exact ones can make sympy's evaluation unbounded)."""
        point: dict[sp.Symbol, sp.Expr] = dict(self.numeric_defaults)
        point.update(self.numeric_input_defaults)
        point.update({s: self.inline(sp.sympify(v)).xreplace(point) for s, v in zip(self.z, self.z_initial)})
        point[TIME] = sp.Integer(0)
        return point

    @cached_property
    def inputs(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.space.inputs)

    @cached_property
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
        return self.space.L.matrix

    @property
    def A(self) -> sp.ImmutableSparseMatrix:
        return self.space.A.matrix

    @property
    def B(self) -> sp.ImmutableSparseMatrix:
        return self.space.B.matrix

    @property
    def A_s(self) -> sp.ImmutableSparseMatrix:
        return self.space.A_s.matrix

    @property
    def A_w(self) -> sp.ImmutableSparseMatrix:
        return self.space.A_w.matrix

    @property
    def energy(self) -> sp.Expr:
        """Stored energy 1/2 x' L x."""
        return self.space.energy

    @property
    def dissipation(self) -> sp.Expr:
        """x' A_s x, the storage side of the balance; all the power dissipated is `dissipated`."""
        return self.space.dissipation

    @property
    def y(self) -> sp.ImmutableMatrix:
        """What each source sees, y = C x + D u, so that u' y is the power it delivers."""
        return self.space.y

    @property
    def C(self) -> sp.ImmutableSparseMatrix:
        """The output matrix: B' unless a static block touches a source."""
        return self.space.C.matrix

    @property
    def D(self) -> sp.ImmutableSparseMatrix:
        """The feedthrough of y = C x + D u (zero unless a static block touches a source)."""
        return self.space.D.matrix

    @property
    def D_s(self) -> sp.ImmutableSparseMatrix:
        return self.space.D_s.matrix

    @property
    def D_w(self) -> sp.ImmutableSparseMatrix:
        return self.space.D_w.matrix

    def sparse(self, name: str) -> Sparse:
        """One of L, A, B, A_s, A_w, C, D, D_s, D_w as its nonzero entries (what printers should walk)."""
        if name not in _MATRICES:
            raise KeyError(name)
        return getattr(self.space, name)

    @property
    def has_feedthrough(self) -> bool:
        return bool(self.space.feedthrough_terms)

    # the same sums term by term, in the order of the states, for printing (see `printers.sum_text`)
    @property
    def energy_terms(self) -> tuple[sp.Expr, ...]:
        return self.space.energy_terms

    @property
    def dissipation_terms(self) -> tuple[sp.Expr, ...]:
        return self.space.dissipation_terms

    @property
    def dissipated_terms(self) -> tuple[sp.Expr, ...]:
        return self.space.dissipated_terms

    @property
    def supplied_terms(self) -> tuple[sp.Expr, ...]:
        return self.space.supplied_terms

    @property
    def feedthrough_terms(self) -> tuple[sp.Expr, ...]:
        return self.space.feedthrough_terms

    @property
    def supplied(self) -> sp.Expr:
        """Power delivered by the sources, u' y."""
        return self.space.supplied

    @property
    def dissipated(self) -> sp.Expr:
        """All the power dissipated: -x' A_s x + u' (C - B') x + u' D_s u, so that u' y = dE/dt + dissipated."""
        return self.space.dissipated

    @property
    def feedthrough(self) -> sp.Expr:
        """u' (C - B') x + u' D_s u: the part of the dissipation the sources drive directly."""
        return self.space.feedthrough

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

    @property
    def numeric_defaults(self) -> Mapping[sp.Symbol, sp.Expr]:
        """The defaults as Floats: what to put into an expression whose value is wanted as a number."""
        return self.checked.numeric_defaults

    @cached_property
    def numeric_input_defaults(self) -> Mapping[sp.Symbol, sp.Expr]:
        """The inputs' defaults at the parameters' defaults, as Floats (or what is left of them)."""
        return MappingProxyType({s: sp.sympify(d).xreplace(self.numeric_defaults).evalf(NUMERIC_DIGITS)
                                 for s, d in self.input_defaults.items()})

    def inline(self, expression):
        """Replace calls of the model's `fn` functions by their bodies."""
        functions = self.functions
        if not functions:
            return expression

        def expand(node):
            function = functions[node.func.__name__]
            return function.body.xreplace(dict(zip(function.params, node.args)))

        def is_user_call(node) -> bool:
            return isinstance(node, sp.core.function.AppliedUndef) and node.func.__name__ in functions

        previous = None
        while previous != expression:
            previous = expression
            expression = expression.replace(is_user_call, expand)
        # a derivative of a call (a moving store's dE/dtheta through `fn volume(a)`) is sympy's unevaluated
        # Subs(Derivative(volume(x), x), x, a) until the body is in: take it now
        if expression.has(sp.Derivative, sp.Subs):
            expression = expression.replace(lambda node: isinstance(node, (sp.Derivative, sp.Subs)),
                                            lambda node: node.doit())
        return expression
