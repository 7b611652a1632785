"""The energy-dissipation report as data: where energy is stored, lost and moved.

`analyse(model)` reads the structure from the symbolic model: stored energy per
dynamic block, dissipation per element (each resistance and each static
block), the redistribution pairs of `A_w` named by the connection or chain link
they come from, the power through every section, passivity (proven under the
parameter assumptions where the structure allows, otherwise checked at the
defaults) and the modes of `L^-1 A` at the initial state.  `with_trajectory`
adds the energy books of a simulated trajectory that is handed to it (this
module never runs a simulator).
"""

from __future__ import annotations

import random
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp

from pogc.analyses.operating import jacobian, linearize, sparse_numbers
from pogc.analyses.transfer import TransferMatrix
from pogc.compiler.model import Model
from pogc.derivation.unit_check import joined_sections
from pogc.ground.diagnostics import Diagnostic, PogError
from pogc.ground.display import shown
from pogc.ground.kinds import DELTA, DispatchTable
from pogc.ground.units import WATT
from pogc.semantics.expressions import TIME, is_matrix, uniform_scalar

if TYPE_CHECKING:
    from pogc.running.signals import Signal
    from pogc.running.simulation import Trajectory

PROVEN, DEFAULTS, NOT = "proven", "defaults", "not"


@dataclass(frozen=True)
class StoredEnergy:
    block: str
    doc: str
    unit: str
    coefficient: sp.Expr  # the energy coefficient L of the block (a matrix for coupled elements)
    sections: tuple[str, str]
    states: tuple[str, ...]
    expression: sp.Expr  # 1/2 x' L x over the block
    per_element: tuple[sp.Expr, ...]


@dataclass(frozen=True)
class Dissipation:
    element: str
    kind: str  # "resistance" (of a dynamic block) or "static block"
    sections: tuple[str, str]
    coefficient: sp.Expr  # R of a dynamic block, G of a static block
    expression: sp.Expr  # dissipated power, >= 0 for a passive element
    sign: str  # PROVEN (nonnegative under the assumptions), DEFAULTS, or NOT (negative at the defaults)
    note: str = ""  # how the sign of a law was decided


@dataclass(frozen=True)
class Redistribution:
    state_i: str
    state_j: str
    coefficient: sp.Expr  # A_w[i, j]
    via: tuple[str, ...]  # the connection blocks between them (empty: a direct chain link)
    sections: tuple[str, ...]


@dataclass(frozen=True)
class SectionPower:
    label: str
    doc: str
    upper: tuple[sp.Expr, ...]
    lower: tuple[sp.Expr, ...]
    expression: sp.Expr


@dataclass(frozen=True)
class Passivity:
    verdict: str  # PROVEN, DEFAULTS or NOT
    energy_matrix: str  # how L > 0 was established
    dissipation: str  # how A_s <= 0 was established
    offenders: tuple[str, ...]


@dataclass(frozen=True)
class Mode:
    eigenvalue: complex
    time_constant: float | None  # s; None for a marginal mode
    natural_frequency: float | None  # Hz, for oscillating modes
    damping: float | None


@dataclass(frozen=True)
class Modal:
    point: str
    modes: tuple[Mode, ...]
    stiffness_ratio: float | None
    rk4_step: float | None  # largest stable RK4 step for the fastest mode, with a margin


@dataclass(frozen=True)
class Simulation:
    target: str
    method: str
    t_end: float
    dt: float
    times: np.ndarray
    stored: tuple[tuple[str, np.ndarray], ...]  # per block, over time
    dissipated: tuple[tuple[str, np.ndarray], ...]  # cumulative, per element
    supplied: tuple[tuple[str, np.ndarray], ...]  # cumulative, per source
    section_power: tuple[tuple[str, np.ndarray], ...]
    section_mean: tuple[tuple[str, float], ...]
    residual: np.ndarray  # E - E0 - W_in + W_diss, from the integrator's own accounting
    relative_residual: float
    energy_scale: float
    states: tuple[tuple[str, np.ndarray], ...] = ()  # every state (its column's name), over time
    driven: tuple[tuple[str, np.ndarray], ...] = ()  # each input or parameter a signal drove, over time
    works: tuple[tuple[str, np.ndarray], ...] = ()  # cumulative J of each output declared in a power unit

    def ranking(self, units: Mapping[str, str] | None = None) -> list[tuple[str, float, float, str]]:
        """Elements by dissipated energy: (name, energy, share, unit), each share of the total of the elements
        whose energy is in the same unit (`units`: an element's, where its chain carries a pseudo-power, as the
        gas path's Pa*kg; J, or none, otherwise): a share of Pa*kg and J together is no share of any energy."""
        of = dict(units or {})
        finals = [(name, float(values[-1]), of.get(name, "")) for name, values in self.dissipated]
        totals: dict[str, float] = {}
        for _, value, unit in finals:
            totals[unit] = totals.get(unit, 0.0) + value
        return sorted(((n, v, v / (totals[u] or 1.0), u) for n, v, u in finals), key=lambda item: (item[3], -item[1]))


@dataclass(frozen=True)
class Transfer:
    """One input-output pair of the linearisation at the initial state."""

    input: str
    output: str
    dc_gain: float | None  # None: a pole at zero (an integrator), the gain at rest is unbounded
    zeros: tuple[complex, ...]
    magnitude: np.ndarray  # |G(j w)| on `InputOutput.frequencies`


@dataclass(frozen=True)
class InputOutput:
    point: str
    pairs: tuple[Transfer, ...]
    frequencies: np.ndarray  # rad/s, for the Bode plot


@dataclass(frozen=True)
class Group:
    """The books of one instance of a subsystem (its blocks, nested instances included), or of all the
    instances of one subsystem."""

    name: str  # the instance, or the subsystem
    subsystem: str
    instances: tuple[str, ...]
    stores: tuple[str, ...]  # its blocks in `Report.stored`
    dissipators: tuple[str, ...]  # its elements in `Report.dissipations`
    stored: sp.Expr
    dissipated: sp.Expr


@dataclass(frozen=True)
class Report:
    model: Model
    stored: tuple[StoredEnergy, ...]
    dissipations: tuple[Dissipation, ...]
    dissipation_covers_A_s: bool  # the element terms add up to -x' A_s x
    redistribution: tuple[Redistribution, ...]
    skew_vanishes: bool  # x' A_w x = 0 symbolically
    sources: tuple[tuple[str, sp.Expr], ...]  # input and the power it supplies, u_j y_j
    passivity: Passivity
    modal: Modal
    sections: tuple[SectionPower, ...]
    simulation: Simulation | None = None
    instances: tuple[Group, ...] = ()  # a composed model's books per instance
    subsystems: tuple[Group, ...] = ()  # and per subsystem
    io: InputOutput | None = None  # the input-output view of the linearisation (None: not finite there)
    transfer: TransferMatrix | None = None  # H(s), symbolic, when asked (`pogc report --transfer`)

    # a notebook front end's display protocol (pogc.ground.display)
    def _repr_html_(self) -> str | None:
        return shown("report_html", self)

    def _repr_markdown_(self) -> str | None:
        return shown("report_markdown", self)


# ---- structure --------------------------------------------------------------------

def _uniform(value):
    """The coefficient of a vector block as `c` when it is `c * I`."""
    scalar = uniform_scalar(value)
    return value if scalar is None else scalar


def _as_matrix(value) -> sp.Matrix:
    return sp.Matrix(value) if is_matrix(value) else sp.Matrix([[value]])


def _stored(model: Model) -> tuple[StoredEnergy, ...]:
    result = []
    for state_block in model.state_blocks:
        block = model.block(state_block.name)
        store = model.store(block.name)
        if store is not None:  # E(q) itself; its "coefficient" column shows dE/dq
            gradient = store.gradient[0] if len(store.gradient) == 1 else sp.ImmutableMatrix(store.gradient)
            result.append(StoredEnergy(block.name, block.doc, block.unit, gradient, (state_block.left,
                                       state_block.right), tuple(s.name for s in block.symbols), store.energy,
                                       (store.energy,) if block.dim == 1 else ()))
            continue
        L = _as_matrix(block.required("L").value)
        x = sp.Matrix(block.symbols)
        per_element = tuple(sp.expand(x[i] * (L.row(i) * x)[0] / 2) for i in range(block.dim))
        result.append(StoredEnergy(block.name, block.doc, block.unit, _uniform(block.required("L").value),
                                   (state_block.left, state_block.right), tuple(s.name for s in block.symbols),
                                   sp.Add(*per_element), per_element))
    return tuple(result)


def _sign(matrix: sp.Matrix, defaults, model: Model) -> str:
    """Whether a coefficient (R or G) is nonnegative: proven, at the defaults, or not."""
    entries = [matrix[i, i] for i in range(matrix.rows)]
    diagonal = all(matrix[i, j] == 0 for i in range(matrix.rows) for j in range(matrix.cols) if i != j)
    if diagonal and all(e.is_nonnegative for e in entries):
        return PROVEN
    if not diagonal:
        minors = [matrix[:k, :k].det() for k in range(1, matrix.rows + 1)]
        if all(m.is_positive for m in minors):
            return PROVEN
    numeric = _floats(matrix.xreplace(defaults), model, "a dissipation coefficient")
    smallest = float(np.min(np.linalg.eigvalsh((numeric + numeric.T) / 2)))
    return DEFAULTS if smallest >= 0 else NOT


def _resistance_term(model: Model, element, block) -> Dissipation | None:
    """An energy store's internal resistance: x' R x (x its power variable, dE/dq for a store with `energy`)."""
    resistance = block.arg("R")
    if resistance is None or resistance.value == 0:
        return None
    R = _as_matrix(resistance.value)
    store = model.store(block.name)
    x = sp.Matrix(block.symbols if store is None else store.gradient)
    power = sp.expand((x.T * R * x)[0])
    return Dissipation(block.name, "resistance", (element.left, element.right), _uniform(resistance.value), power,
                       _sign(R, model.numeric_defaults, model))


def _static_term(model: Model, element, block) -> Dissipation | None:
    """A static block: Δ' G Δ, with Δ the difference of the signals on its two sides (Δ·f(Δ) with a law)."""
    signals = {s.label: s for s in model.section_signals}
    closed = model.space.closed
    drive = sp.Matrix([closed(v) for v in signals[element.left].upper]) - sp.Matrix(
        [closed(v) for v in signals[element.right].lower])
    if block.arg("law") is not None:
        return _law_term(model, element, block, drive)
    G = sp.Matrix(model.conductance(block))
    power = tidy((drive.T * G * drive)[0])
    coefficient = G[0, 0] if G.shape == (1, 1) else _uniform(sp.ImmutableMatrix(G))
    return Dissipation(block.name, "static block", (element.left, element.right), coefficient, power,
                       _sign(G, model.numeric_defaults, model))


def _law_term(model: Model, element, block, drive: sp.Matrix) -> Dissipation:
    """A static block with a law: Δ·f(Δ), its sign proven by cases where sympy can, else sampled."""
    law = block.arg("law").value
    laws = list(law) if is_matrix(law) else [law] * block.dim
    power = sp.Add(*[d * f.xreplace({DELTA: d}) for d, f in zip(drive, laws)])
    signs = [_law_sign(model, f, d * f.xreplace({DELTA: d})) for d, f in zip(drive, laws)]
    sign = NOT if any(s[0] == NOT for s in signs) else PROVEN if all(s[0] == PROVEN for s in signs) else DEFAULTS
    note = next((s[1] for s in signs if s[0] == sign and s[1]), "")
    coefficient = laws[0] if len(set(laws)) == 1 else sp.ImmutableMatrix(laws)
    return Dissipation(block.name, "static block with a law", (element.left, element.right),
                       coefficient.xreplace({DELTA: sp.Symbol("Δ")}), power, sign, note)


def _law_sign(model: Model, law: sp.Expr, power: sp.Expr) -> tuple[str, str]:
    """Whether Δ·f(Δ) ≥ 0: proven (by the cases Δ > 0 and Δ < 0 under the assumptions), or sampled.

    `power` is Δ·f(Δ) in the states.  A law of Δ alone is sampled over Δ; one
    that also reads states, inputs or time is sampled through them, near the
    initial state and the inputs' defaults (Δ then follows from the states).
    """
    magnitude = sp.Symbol("s", positive=True)
    cases = [(sign * magnitude) * law.xreplace({DELTA: sign * magnitude}) for sign in (1, -1)]
    if all(model.inline(case).is_nonnegative for case in cases):
        return PROVEN, "proven for Δ > 0 and Δ < 0 under the parameter assumptions"
    try:
        if not (law.free_symbols - {DELTA}) - set(model.defaults):
            found = _negative_point(model, DELTA * law, {DELTA: _DELTAS})
            where = "at 400 values of Δ, |Δ| from 1e-6 to 1e6, the parameters at their defaults"
        else:
            found = _negative_point(model, power, _neighbourhood(model, power))
            where = ("at 400 points with each state within [x0/2, 2 x0] of its initial value x0 (±1 where x0 = 0), "
                     "each input likewise about its default, t in [0, 10], the parameters at their defaults")
    except (ValueError, TypeError):  # sympy cannot order a value that is not real (fuzz seed 4050526)
        return NOT, "Δ·f(Δ) is not a real number at the parameters' defaults (a min or max of a complex value)"
    if found is not None:
        return NOT, f"Δ·f(Δ) < 0 at {found}"
    return DEFAULTS, f"sampled: Δ·f(Δ) ≥ 0 {where}"


_MAGNITUDES = np.logspace(-6, 6, 200)
_DELTAS = np.concatenate([_MAGNITUDES, -_MAGNITUDES])


def _neighbourhood(model: Model, expression: sp.Expr) -> dict:
    """Deterministic samples of each state, input and t in `expression`, about the initial state and defaults."""
    point = model.operating_point()
    rng = np.random.default_rng(12)
    samples = {}
    for symbol in sorted(expression.free_symbols - set(model.defaults), key=lambda s: s.name):
        if symbol == TIME:
            samples[symbol] = rng.uniform(0.0, 10.0, _DELTAS.size)
            continue
        centre = float(sp.sympify(point.get(symbol, 0)).xreplace(model.numeric_defaults))
        low, high = (-1.0, 1.0) if centre == 0 else sorted((centre / 2, 2 * centre))
        if not np.isfinite(high - low):  # a start near the double's limit (fuzz seed 2067949): stay below it
            low, high = sorted((centre / 2, centre))
        samples[symbol] = rng.uniform(low, high, _DELTAS.size)
    return samples


def _negative_point(model: Model, power: sp.Expr, samples: dict) -> str | None:
    """A sample where `power` < 0, as text, or None."""
    symbols = list(samples)
    function = sp.lambdify(symbols, model.inline(power).xreplace(model.numeric_defaults), "numpy")
    with np.errstate(all="ignore"):
        values = np.broadcast_to(np.asarray(function(*samples.values()), dtype=complex), _DELTAS.shape)
    real = values.real
    bad = np.flatnonzero((real < 0) & np.isfinite(real) & (np.abs(values.imag) <= 1e-12 * np.abs(values)))
    if not bad.size:
        return None
    k = int(bad[0])
    shown = [f"{'Δ' if s == DELTA else s} = {samples[s][k]:.3g}" for s in symbols]
    return ", ".join(shown) + f" (Δ·f(Δ) = {real[k]:.3g})"


# The dissipation term of each kind of element (None: it stores and dissipates nothing).
DISSIPATION: DispatchTable[Callable | None] = DispatchTable("the report's dissipation table", {
    "dynamic": _resistance_term, "static": _static_term, "connection": None, "gyrator": None,
}, applies_to=lambda kind: kind.in_chain)


def _dissipations(model: Model) -> tuple[Dissipation, ...]:
    result = []
    for element in model.elements:
        if element.is_source:
            continue
        rule = DISSIPATION[element.kind]
        term = None if rule is None else rule(model, element, model.block(element.name))
        if term is not None:
            result.append(term)
    return tuple(result)


def _path(model: Model, start: str, goal: str) -> tuple[tuple[str, ...], tuple[str, ...]] | None:
    """Connection blocks and sections joining two dynamic blocks with no elaboration block between."""
    begin = model.element(start)
    queue: deque[tuple[str, tuple[str, ...], tuple[str, ...]]] = deque(
        [(label, (), (label,)) for label in (begin.left_section, begin.right_section)])
    seen = set()
    while queue:
        label, via, sections = queue.popleft()
        if label in seen:
            continue
        seen.add(label)
        section = model.section(label)
        for element_id in section.left + section.right:
            element = model.element(element_id)
            if element.name == goal:
                return via, sections
            if element.is_connection:
                other = element.right_section if element.left == label else element.left_section
                queue.append((other, via + (element.name,), sections + (other,)))
    return None


def _redistribution(model: Model) -> tuple[Redistribution, ...]:
    owner = {}
    for state_block in model.state_blocks:
        for k in range(state_block.dim):
            owner[state_block.offset + k] = state_block.name
    result = []
    for i, j, value in model.sparse("A_w").nonzeros:
        if i >= j or value == 0:
            continue
        found = _path(model, owner[i], owner[j])
        via, sections = found if found is not None else (("(through static blocks)",), ())
        result.append(Redistribution(model.states[i], model.states[j], value, via, sections))
    return tuple(result)


def _sections(model: Model) -> tuple[SectionPower, ...]:
    docs = {s.label: s.doc for s in model.sections}
    closed = model.space.closed
    return tuple(SectionPower(s.label, docs.get(s.label, ""), tuple(closed(v) for v in s.upper),
                              tuple(closed(v) for v in s.lower), tidy(closed(s.power)))
                 for s in model.section_signals)


def _sources(model: Model) -> tuple[tuple[str, sp.Expr], ...]:
    y = [model.space.closed(v) for v in model.y]
    found = tuple((u.name, tidy(u * y[k])) for k, u in enumerate(model.space.inputs))
    nonlinear = model.space.nonlinear
    if nonlinear is None:
        return found
    x = nonlinear.power_variables
    states = model.states
    count = {name: sum(1 for other, _, _ in nonlinear.sources if other == name) for name, _, _ in nonlinear.sources}
    # a vector block's sources by element: its state's name (`P_c[2]`) where the block has several
    found += tuple((f"{states[row] if count[name] > 1 else name} (source)", model.space.closed(x[row] * value))
                   for name, row, value in nonlinear.sources)
    return found + tuple((f"{store.name} (modulation)", store.modulation) for store in nonlinear.stores
                         if store.modulation != 0)


def tidy(expression: sp.Expr) -> sp.Expr:
    """Expanded when that stays small, that is when no denominator is a sum; else as built (a product of short factors).

    After an elimination through static blocks the coefficients are rational
    functions of the parameters, and expanding products of them is what once
    made a report take minutes.
    """
    if any(p.exp.is_negative and p.base.is_Add for p in expression.atoms(sp.Pow)):
        return expression
    return sp.expand(expression)


def _passivity(model: Model, dissipations, covers: bool) -> Passivity:
    # L > 0: every block's energy coefficient, by Sylvester's criterion under the assumptions
    energy_status = PROVEN
    for state_block in model.state_blocks:
        L = _as_matrix(model.block(state_block.name).required("L").value)
        minors = [L[:k, :k].det() for k in range(1, L.rows + 1)]
        if not all(m.is_positive for m in minors):
            energy_status = DEFAULTS  # positive at the defaults: derive refuses the model otherwise
    energy_text = ("L > 0 proven: every energy coefficient is positive under the parameter assumptions "
                   "(Sylvester's criterion on each block)" if energy_status == PROVEN else
                   "L > 0 at the defaults only: some energy coefficient has no proven sign")
    offenders = tuple(d.element for d in dissipations if d.sign == NOT)
    # what must be negative semidefinite: A_s, or with feedthrough the whole port form of the dissipation
    form = "[A_s, (B - C')/2; (B' - C)/2, -D_s] <= 0" if model.has_feedthrough else "A_s <= 0"
    dissipated = "-x' A_s x + u' (C - B') x + u' D_s u" if model.has_feedthrough else "-x' A_s x"
    if covers and all(d.sign == PROVEN for d in dissipations):
        status, text = PROVEN, (f"{form} proven by the structure: the power dissipated, {dissipated}, is the sum "
                                "of the element dissipations below, each a quadratic form with a nonnegative "
                                "coefficient")
    else:
        numeric = _numeric(_port_form(model), model, model.operating_point(), "the dissipation form")
        largest = float(np.max(np.linalg.eigvalsh((numeric + numeric.T) / 2))) if numeric.size else 0.0
        scale = max(1.0, float(np.max(np.abs(numeric)))) if numeric.size else 1.0
        if largest <= 1e-12 * scale and not offenders:
            unproven = [d.element for d in dissipations if d.sign != PROVEN]
            reason = ("the coefficients of " + ", ".join(f"`{n}`" for n in unproven) + " have no proven sign"
                      if unproven else "the element terms do not add up to the power dissipated")
            status = DEFAULTS
            text = f"{form} at the defaults (largest eigenvalue {largest:.3g}); not proven: {reason}"
        else:
            status = NOT
            named = ", ".join(f"`{n}`" for n in offenders) if offenders else "the scheme"
            text = f"{form} fails: a positive eigenvalue ({largest:.3g}) at the defaults; {named} supplies energy"
    verdict = NOT if NOT in (energy_status, status) else (PROVEN if status == energy_status == PROVEN else DEFAULTS)
    return Passivity(verdict, energy_text, text, offenders)


def _bounded_below(model: Model, energy: sp.Expr) -> bool:
    """E(q) ≥ 0 proven under the assumptions (also through 1 - cos a = 2 sin²(a/2), a pendulum's height,
    and cosh a - 1 = 2 sinh²(a/2))."""
    energy = model.inline(energy)
    if energy.is_nonnegative:
        return True
    rewritten = energy.replace(sp.cos, lambda a: 1 - 2 * sp.sin(a / 2) ** 2).replace(
        sp.cosh, lambda a: 1 + 2 * sp.sinh(a / 2) ** 2)
    return bool(sp.expand(rewritten).is_nonnegative or sp.factor(rewritten).is_nonnegative)


def _nonlinear_passivity(model: Model, dissipations) -> Passivity:
    """Passivity of `L x' = A x + B u + N`: every store's energy bounded below and every block dissipating.

    Stated honestly: proven only when each store's energy is proven
    nonnegative and each dissipation term proven; a law seen negative at a
    sampled point makes the model not passive; internal sources (a source of
    the states or of time) supply energy of their own, so the model is not
    passive from its inputs alone.
    """
    nonlinear = model.space.nonlinear
    assert nonlinear is not None
    stores = {store.name: store for store in nonlinear.stores}
    unproven_stores = []
    for state_block in model.state_blocks:
        store = stores.get(state_block.name)
        if store is not None:
            if not _bounded_below(model, store.energy):
                unproven_stores.append(state_block.name)
            continue
        L = _as_matrix(model.block(state_block.name).required("L").value)
        if not all(L[:k, :k].det().is_positive for k in range(1, L.rows + 1)):
            unproven_stores.append(state_block.name)
    energy_text = ("every stored energy proven nonnegative under the parameter assumptions (E(q) ≥ 0, and "
                   "L > 0 for the quadratic stores)" if not unproven_stores else
                   "stored energy not proven bounded below for " + ", ".join(f"`{n}`" for n in unproven_stores))
    offenders = tuple(d.element for d in dissipations if d.sign == NOT)
    sources = tuple(dict.fromkeys(name for name, _, _ in nonlinear.sources))
    if offenders:
        notes = "; ".join(f"`{d.element}`: {d.note or 'negative at the defaults'}" for d in dissipations
                          if d.sign == NOT)
        status, text = NOT, f"a block supplies energy: {notes}"
    elif sources:
        status, text = NOT, ("internal sources (" + ", ".join(f"`{n}`" for n in sources) + ") supply energy of "
                             "their own: the model is not passive from its inputs alone")
        offenders = sources
    elif all(d.sign == PROVEN for d in dissipations):
        status, text = PROVEN, ("every dissipating block proven: its power (Δ·f(Δ) for a law, a quadratic form "
                                "otherwise) is nonnegative, and they add up to the power dissipated")
    else:
        unproven = ", ".join(f"`{d.element}`" for d in dissipations if d.sign != PROVEN)
        status, text = DEFAULTS, f"passive at the sampled points only: {unproven} not proven"
    energy_status = PROVEN if not unproven_stores else DEFAULTS
    verdict = NOT if status == NOT else (PROVEN if status == energy_status == PROVEN else DEFAULTS)
    return Passivity(verdict, energy_text, text, offenders)


def _port_form(model: Model) -> sp.Matrix:
    """The symmetric matrix Q with  power dissipated = -[x; u]' Q [x; u]  (A_s alone without feedthrough)."""
    if not model.has_feedthrough:
        return sp.Matrix(model.A_s)
    cross = (sp.Matrix(model.B) - sp.Matrix(model.C).T) / 2
    return sp.Matrix(sp.BlockMatrix([[sp.Matrix(model.A_s), cross], [cross.T, -sp.Matrix(model.D_s)]]))


# ---- numbers at a point ---------------------------------------------------------------

def _numeric(matrix, model: Model, point, what: str = "the state space") -> np.ndarray:
    inlined = model.inline(sp.Matrix(matrix))
    try:
        dense = inlined.xreplace(point)
    except (TypeError, ValueError):  # a min or max of a value that is not real there (fuzz seed 4050526)
        row = next((i for i in range(inlined.rows) if any(_unordered(inlined[i, j], point)
                                                           for j in range(inlined.cols))), 0)
        raise _not_finite(model, what, row) from None
    return _floats(dense, model, what)


def _numeric_sparse(name: str, model: Model, point, what: str = "the state space") -> np.ndarray:
    """One of the model's matrices at a point as doubles, read by its nonzero entries; P405 at the block of
    the first row with an entry that is not a finite real."""
    return _finite(sparse_numbers(model, name, point), model, what)


def energy_units(model: Model, dissipations) -> dict[str, str]:
    """The unit of each element's dissipated energy whose chain carries a pseudo-power (`chain gas [Pa*kg/s]`:
    Pa*kg), through every chain that shares a section with a declaring one; the others' are left out."""
    chains = model.checked.chains
    find, _ = joined_sections(chains)
    declared = {find(chain.sections[0].label): chain.power for chain in chains if chain.power and chain.sections
                and (unit := model.unit_table.get(chain.power)) is not None
                and model.unit_table.dimension(unit) != WATT}
    found = {}
    for dissipation in dissipations:
        power = declared.get(find(dissipation.sections[0])) if dissipation.sections else None
        if power is not None:
            found[dissipation.element] = power[:-2] if power.endswith("/s") else f"{power}*s"
    return found


def _unordered(entry: sp.Expr, point) -> bool:
    try:
        entry.xreplace(point)
    except (TypeError, ValueError):
        return True
    return False


def _floats(matrix, model: Model, what: str) -> np.ndarray:
    """A symbolic matrix at a point as doubles; P405 at the block concerned when an entry is not a finite real."""
    try:
        numeric = np.array(matrix.evalf(), dtype=float)
    except (TypeError, ValueError):  # a complex entry: a root or a logarithm of a negative number
        numeric = None
    if numeric is not None and np.isfinite(numeric).all():
        return numeric
    bad = next(((i, j) for i in range(matrix.rows) for j in range(matrix.cols)
                if not (numeric is not None and np.isfinite(numeric[i, j]))), (0, 0))
    raise _not_finite(model, what, bad[0])


def _finite(numeric: np.ndarray, model: Model, what: str) -> np.ndarray:
    if np.isfinite(numeric).all():
        return numeric
    raise _not_finite(model, what, int(np.argwhere(~np.isfinite(numeric))[0][0]))


def _not_finite(model: Model, what: str, row: int) -> PogError:
    bad = (row,)
    block = next((b for b in model.state_blocks if b.offset <= bad[0] < b.offset + b.dim), None)
    record = model.block(block.name) if block is not None else None
    where = f" in the row of `{block.name}`" if block is not None else ""
    return PogError([Diagnostic("P405", f"{what} at the defaults has an entry that is not a finite real number{where}",
                               record.span if record is not None else None, "its parameters overflow a double here",
                               ("the parameters' defaults are too large or too small for doubles, or a root or "
                                "logarithm of a negative value appears; rescale the units",))])


def _jacobian(model: Model) -> sp.Matrix:
    """∂(L x')/∂x of a nonlinear model, the rows closed in the states (its linearisation's `A`)."""
    space = model.space
    return jacobian([space.closed(row) for row in space.rows], space.states)


def _modal(model: Model) -> Modal:
    point = model.operating_point()
    if model.is_nonlinear_model:  # the modes of the linearisation at the initial state
        try:
            L, A = _numeric_sparse("L", model, point), _numeric(_jacobian(model), model, point, "the linearisation")
        except PogError:
            return Modal("the initial state, where the nonlinear model has no finite linearisation", (), None, None)
    else:
        L, A = _numeric_sparse("L", model, point), _numeric_sparse("A", model, point)
    try:
        eigenvalues = np.linalg.eigvals(_finite(np.linalg.solve(L, A), model, "L^-1 A")) if L.size else np.array([])
    except np.linalg.LinAlgError:  # derive checks L at the start; a parameter's signal can still make it singular
        block = next(b for b in model.state_blocks
                     if any(abs(L[b.offset + k, b.offset + k]) == 0 for k in range(b.dim)))
        raise PogError([Diagnostic("P403", f"the energy matrix L is singular at {point_text(model)}",
                                   model.block(block.name).span, "its energy coefficient is zero there",
                                   ("an energy coefficient must stay positive",))]) from None
    largest = float(np.max(np.abs(eigenvalues))) if eigenvalues.size else 0.0
    modes = []
    for value in sorted(eigenvalues, key=lambda v: (abs(v), v.real, v.imag)):
        if value.imag < -1e-12 * max(largest, 1.0):
            continue  # listed with its conjugate
        marginal = abs(value.real) <= 1e-9 * max(largest, 1.0)
        time_constant = None if marginal else -1.0 / value.real
        oscillating = abs(value.imag) > 1e-12 * max(largest, 1.0)
        frequency = abs(value) / (2 * np.pi) if oscillating else None
        damping = -value.real / abs(value) if oscillating and abs(value) > 0 else None
        modes.append(Mode(complex(value), time_constant, frequency, damping))
    decaying = [abs(m.eigenvalue.real) for m in modes if m.time_constant is not None and m.time_constant > 0]
    stiffness = max(decaying) / min(decaying) if len(decaying) > 1 else None
    step = 2.5 / largest if largest > 0 else None  # RK4's stability region reaches about 2.8 on both axes
    kinematic = ", ".join(f"{s.name} = {v}" for (s, _), v in zip(model.space.kinematic, model.space.kinematic_initial))
    where = "the initial state" + (f" ({kinematic})" if kinematic else "") + ", t = 0, parameters and inputs at " \
            "their defaults"
    return Modal(where, tuple(modes), stiffness, step)


def point_text(model: Model) -> str:
    return "the initial state, t = 0, with parameters and inputs at their defaults"


def rk4_step_limit(model: Model) -> float | None:
    """The largest stable RK4 step for the model's fastest mode at its defaults (with a margin), if it has one."""
    return _modal(model).rk4_step


def analyse(model: Model) -> Report:
    """The structural part of the report, from the symbolic model alone."""
    dissipations = _dissipations(model)
    x = list(model.space.states)
    total = sp.Add(*[d.expression for d in dissipations])
    covers = identical(model, total, model.space.closed(model.dissipated))
    skew = sp.Add(*[value * x[i] * x[j] for i, j, value in model.sparse("A_w").nonzeros])
    passivity = _nonlinear_passivity(model, dissipations) if model.is_nonlinear_model else _passivity(
        model, dissipations, covers)
    stored = _stored(model)
    instances, subsystems = _groups(model, stored, dissipations)
    return Report(model, stored, dissipations, covers, _redistribution(model), identical(model, skew, 0),
                  _sources(model), passivity, _modal(model), _sections(model), None, instances, subsystems,
                  _input_output(model))


MAX_PAIRS = 12  # input-output pairs listed; the Bode plot draws the first four


def _input_output(model: Model) -> InputOutput | None:
    """DC gains, zeros and the frequency response of each input to each output, at the initial state.

    The outputs are the model's named outputs, or the signals the sources see
    where it names none.
    """
    names = [o.name for o in model.outputs if not is_matrix(o.value)] or [f"y_{n}" for n in model.inputs]
    if not model.inputs or not names:
        return None
    try:
        lin = linearize(model, "initial", None, None, names)
    except (PogError, ValueError, ZeroDivisionError, TypeError):
        return None
    A, B, C, D = lin.A, lin.B, lin.C, lin.D
    poles = np.linalg.eigvals(A) if A.size else np.array([])
    moving = np.abs(poles[np.abs(poles) > 1e-12 * max(1.0, float(np.max(np.abs(poles), initial=0.0)))])
    low, high = (float(moving.min()) / 10, float(moving.max()) * 10) if moving.size else (1e-2, 1e2)
    if not (np.isfinite(poles).all() and 0 < low and np.isfinite(high)):
        return None  # poles past the double range (a hostile model's): no frequency axis to draw
    frequencies = np.logspace(np.log10(low), np.log10(high), 200)
    singular = not A.size or np.linalg.cond(A) > 1e12
    dc_gains = None if singular else D - C @ np.linalg.solve(A, B)
    # G(jw) = C (jw I - A)^-1 B + D: one solve per frequency for every pair at once
    identity = np.eye(len(A))
    with np.errstate(all="ignore"):
        response = np.abs(np.array([C @ np.linalg.solve(1j * w * identity - A, B) + D for w in frequencies]))
    if not np.isfinite(response).all():
        return None  # a gain past the double range: the table and the plot would show inf
    pairs: list[Transfer] = []
    for i, output in enumerate(lin.outputs):
        for j, name in enumerate(lin.inputs):
            if len(pairs) == MAX_PAIRS:
                break
            dc = None if dc_gains is None else float(dc_gains[i, j])
            try:
                zeros = _zeros(A, B[:, j:j + 1], C[i:i + 1, :], D[i, j], poles)
            except np.linalg.LinAlgError:  # LAPACK's QZ did not converge (fuzz seed 2063240): no view to give
                return None
            pairs.append(Transfer(name, output, dc, zeros, response[:, i, j]))
    return InputOutput(point_text(model), tuple(pairs), frequencies)


def _zeros(A: np.ndarray, b: np.ndarray, c: np.ndarray, d: float, poles: np.ndarray) -> tuple[complex, ...]:
    """The zeros of one pair's transfer function: the finite generalised eigenvalues of [[A, b], [c, d]]
    against diag(I, 0), less those a pole cancels (the modes this input does not reach or this output does
    not see), each conjugate pair once."""
    from scipy.linalg import eigvals

    n = len(A)
    pencil = np.block([[A, b], [c, np.array([[d]])]])
    mass = np.block([[np.eye(n), np.zeros((n, 1))], [np.zeros((1, n)), np.zeros((1, 1))]])
    with np.errstate(all="ignore"):
        values = eigvals(pencil, mass)
    scale = max(1.0, float(np.max(np.abs(A), initial=0.0)))
    finite = [complex(v) for v in values if np.isfinite(v) and abs(v) < 1e8 * scale]
    remaining = list(poles)
    kept = []
    for zero in finite:
        match = next((k for k, p in enumerate(remaining) if abs(p - zero) <= 1e-6 * max(1.0, abs(p))), None)
        if match is None:
            kept.append(zero)
        else:
            remaining.pop(match)
    kept = [z if abs(z.real) > 1e-9 * max(1.0, abs(z)) else complex(0.0, z.imag) for z in kept]
    return tuple(sorted({complex(round(z.real, 12), abs(round(z.imag, 12))) for z in kept},
                        key=lambda v: (abs(v), v.real, v.imag)))


def _groups(model: Model, stored, dissipations) -> tuple[tuple[Group, ...], tuple[Group, ...]]:
    """The books of each instance (a block belongs to every instance its name is inside: `a.b.c` to `a.b`
    and to `a`; `self` blocks carry the instance's own name) and of each subsystem."""
    def members(instance: str, names):
        return tuple(n for n in names if n == instance or n.startswith(instance + "."))
    store_names, element_names = [s.block for s in stored], [d.element for d in dissipations]
    energy = {s.block: s.expression for s in stored}
    power = {d.element: d.expression for d in dissipations}
    instances = []
    for name, subsystem in model.instances:
        stores, dissipators = members(name, store_names), members(name, element_names)
        if len(set(stores) | set(dissipators)) < 2 and not any(n != name for n in stores + dissipators):
            continue  # a one-block instance is its block (`self`): the element tables already book it
        instances.append(Group(name, subsystem, (name,), stores, dissipators,
                               sp.Add(*[energy[n] for n in stores]), sp.Add(*[power[n] for n in dissipators])))
    subsystems = []
    for subsystem in dict.fromkeys(g.subsystem for g in instances):
        # the outermost instances of it only: a nested one is inside another and counted there
        chosen = [g for g in instances if g.subsystem == subsystem]
        outer = [g for g in chosen if not any(g.name.startswith(o.name + ".") for o in chosen if o is not g)]
        stores = tuple(n for g in outer for n in g.stores)
        dissipators = tuple(n for g in outer for n in g.dissipators)
        subsystems.append(Group(subsystem, subsystem, tuple(g.name for g in outer), stores, dissipators,
                                sp.Add(*[energy[n] for n in stores]), sp.Add(*[power[n] for n in dissipators])))
    return tuple(instances), tuple(subsystems)


# ---- identities, decided at random points -------------------------------------------------

_TRIALS = 3
_DIGITS = 60


def identical(model: Model, left, right) -> bool:
    """Whether two expressions are the same function of the model's symbols.

    Decided by evaluating both at random points, exactly where the values are
    rational and to 60 digits where functions such as `sin` keep them
    irrational: the cost is that of evaluating the expressions, not of
    expanding and cancelling them (which can take minutes after an
    elimination through static blocks).  Positive and nonnegative symbols get
    values of their sign; the points are drawn from a fixed seed, so the verdict
    is the same on every run.  A wrong "identical" needs the difference to
    vanish at every point by chance, for a rational function of small degree
    practically impossible.
    """
    difference = model.inline(sp.sympify(left) - sp.sympify(right))
    if difference == 0:
        return True
    # every symbol of both sides, not only of the difference: the scale below evaluates `left`
    symbols = sorted(difference.free_symbols | model.inline(sp.sympify(left)).free_symbols, key=lambda s: s.name)
    rng = random.Random(1)
    agreed = 0
    for _ in range(10 * _TRIALS):
        point = {s: _sample(s, rng) for s in symbols}
        value = difference.xreplace(point)
        if value.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
            continue  # a pole: try another point
        if value.is_Rational:
            if value != 0:
                return False
        else:
            scale = max(abs(sp.N(model.inline(sp.sympify(left)).xreplace(point), _DIGITS)), 1)
            if abs(sp.N(value, _DIGITS)) > sp.Float(10) ** (10 - _DIGITS) * scale:
                return False
        agreed += 1
        if agreed == _TRIALS:
            return True
    return False


def _sample(symbol: sp.Symbol, rng: random.Random) -> sp.Rational:
    value = sp.Rational(rng.randint(1, 997), rng.randint(1, 991))
    if symbol.is_nonnegative or symbol.is_positive:
        return value
    return value if rng.random() < 0.5 else -value


# ---- from a simulation ------------------------------------------------------------------

def _evaluator(model: Model, expressions):
    """Vectorised numeric evaluation of expressions in (t, z, u, p)."""
    z = list(model.z)
    u = list(model.space.inputs)
    p = [param.symbol for param in model.param_records]
    function = sp.lambdify([TIME, z, u, p], [model.inline(sp.sympify(e)) for e in expressions], "numpy")

    def evaluate(t, Z, U, P):
        with np.errstate(all="ignore"):  # a law's branch not taken may be NaN where it is not taken
            values = function(t, list(Z), list(U), list(P))
        return [np.broadcast_to(np.asarray(v, dtype=float), t.shape) for v in values]
    return evaluate


def power_outputs(model: Model) -> tuple[tuple[str, float], ...]:
    """The outputs declared in a unit of power (W, kW, ...) with the factor to watts: the report books the work
    of each, a power the model names that no element carries (the pistons' pumping work, a shaft's output)."""
    found = []
    for output in model.outputs:
        unit = model.unit_table.get(output.unit) if output.unit else None
        if unit is not None and unit.offset == 0 and model.unit_table.dimension(unit) == WATT:
            found.append((output.name, float(unit.factor)))
    return tuple(found)


def _works(model: Model, trajectory: Trajectory) -> tuple[tuple[str, np.ndarray], ...]:
    times = trajectory.column("t")
    works = []
    for name, factor in power_outputs(model):
        for column in trajectory.columns:  # a vector output is a column per entry, `name[k]`
            if column == name or (column.startswith(name + "[") and column.endswith("]")):
                works.append((column, _cumulative(times, factor * trajectory.column(column))))
    return tuple(works)


def _cumulative(times: np.ndarray, values: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.diff(times) * (values[1:] + values[:-1]) / 2)])


def with_trajectory(report: Report, trajectory: Trajectory, signals: Mapping[str, Signal]) -> Report:
    """The report with the energy books of a simulated run; `signals` are the ones that drove it."""
    model = report.model
    times = trajectory.column("t")
    z_names = model.states + model.kinematic_states
    Z = np.array([trajectory.column(n) for n in z_names])
    defaults_u = [float(d) for d in model.numeric_input_defaults.values()]
    U = np.array([[signals[n](t) if n in signals else d for t in times] for n, d in zip(model.inputs, defaults_u)])
    P = np.array([[signals[p.name](t) if p.name in signals else float(p.default) for t in times]
                  for p in model.param_records])
    if not U.size:
        U = np.zeros((0, len(times)))
    stored_values = _evaluator(model, [s.expression for s in report.stored])(times, Z, U, P)
    power_values = _evaluator(model, [d.expression for d in report.dissipations])(times, Z, U, P)
    section_values = _evaluator(model, [s.expression for s in report.sections])(times, Z, U, P)
    supplied_values = _evaluator(model, [e for _, e in report.sources])(times, Z, U, P)
    energy = trajectory.column("E")
    residual = energy - energy[0] - trajectory.column("W_in") + trajectory.column("W_diss")
    scale = max(float(np.max(np.abs(energy))), float(np.max(np.abs(trajectory.column("W_in")))),
                float(np.max(np.abs(trajectory.column("W_diss")))), 1e-300)
    span = times[-1] - times[0]
    simulation = Simulation(
        trajectory.target, trajectory.method, trajectory.t_end, trajectory.dt, times,
        tuple((s.block, v) for s, v in zip(report.stored, stored_values)),
        tuple((d.element, _cumulative(times, v)) for d, v in zip(report.dissipations, power_values)),
        tuple((name, _cumulative(times, v)) for (name, _), v in zip(report.sources, supplied_values)),
        tuple((s.label, v) for s, v in zip(report.sections, section_values)),
        tuple((s.label, float(_cumulative(times, v)[-1] / span)) for s, v in zip(report.sections, section_values)),
        residual, float(np.max(np.abs(residual)) / scale), scale,
        tuple(zip(z_names, Z)), tuple((name, np.array([signal(t) for t in times], dtype=float))
                                      for name, signal in sorted(signals.items())), _works(model, trajectory))
    return replace(report, simulation=simulation)
