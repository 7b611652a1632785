"""Operations on a derived model that keep the POG form: the congruent transformation, the reduction of
stiff couplings, the input–output inversion (docs/operations.md).

Each takes a linear model's state space `L x' = A x + B u` (its parameters as symbols, a gain of a
kinematic state allowed), gives a new one, and writes it as a `.pog` model (`realization`) that compiles
like any other: every target and command takes the result, and a person can read it and derive it again.

    transform   x = T z + Tu u:   Lt = Tᵀ L T,  At = Tᵀ A T,  Bt = Tᵀ (B + A Tu),  Ct = C T,  Dt = D + C Tu
    reduce      the T of the constraint a rigid element leaves (its row of A, x_k gone)
    invert      u = D⁻¹ (y - C x):  Ai = A - B D⁻¹ C,  Bi = B D⁻¹,  Ci = -D⁻¹ C,  Di = D⁻¹
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import sympy as sp

from pogc.analyses.realization import (
    InputEntry,
    KinematicEntry,
    OutputEntry,
    ParamEntry,
    Realizable,
    StateEntry,
    pog_text,
)
from pogc.compiler.model import Model
from pogc.compiler.pipeline import compile_source
from pogc.ground.diagnostics import Diagnostic, PogError, Span
from pogc.ground.writer import output_banner
from pogc.importing.circuit import Names
from pogc.semantics.expressions import is_matrix


@dataclass(frozen=True)
class Operated:
    """What an operation gives: the model it compiled and its `.pog` text."""

    model: Model
    text: str
    notes: tuple[str, ...] = ()  # what the user should hear (an output left out, an initial value tied)


def _fail(message: str, hint: str, code: str, span: Span | None = None) -> PogError:
    return PogError([Diagnostic(code, message, span, hints=(hint,))])


def _identifier(names: Names, name: str) -> str:
    return names.identifier(name.replace("[", "_").replace("]", ""), "x")


@dataclass(frozen=True)
class _Space:
    """A model's state space, every expression in the parameters, inputs, states and kinematic states."""

    x: tuple[sp.Symbol, ...]
    u: tuple[sp.Symbol, ...]
    L: sp.Matrix
    A: sp.Matrix
    B: sp.Matrix
    C: sp.Matrix  # what each source sees: y = C x + D u
    D: sp.Matrix
    initial: tuple[sp.Expr, ...]
    outputs: tuple[tuple[str, sp.Expr, str, str, Span | None], ...]  # (name, value, unit, doc, span), by entry


def _space(model: Model, operation: str) -> _Space:
    if model.is_nonlinear_model:
        raise _fail(f"`{operation}` takes a linear model; `{model.name}` has nonlinear blocks",
                    "linearise it first (`pogc.linearize`), or operate on a linear variant", "P820")
    x, u = tuple(model.space.states), tuple(model.space.inputs)
    L, A, B = (model.inline(sp.Matrix(m)) for m in (model.L, model.A, model.B))
    C, D = (model.inline(sp.Matrix(m)) for m in (model.C, model.D))
    initial = tuple(model.inline(sp.sympify(v)) for v in model.z_initial[:len(x)])
    outputs = []
    for output in model.outputs:
        values = list(output.value) if is_matrix(output.value) else [output.value]
        for k, value in enumerate(values):
            name = output.name if len(values) == 1 else f"{output.name}[{k}]"
            outputs.append((name, _in_si(model, model.inline(sp.sympify(value)), output.unit), output.unit,
                            output.doc, output.span))
    return _Space(x, u, L, A, B, C.reshape(len(u), len(x)), D.reshape(len(u), len(u)), initial, tuple(outputs))


def _scale(model: Model, unit: str) -> tuple[sp.Rational, sp.Rational]:
    """(factor, offset): a value v in `unit` is `v factor + offset` in SI units ((1, 0) without a unit)."""
    parsed = model.unit_table.get(unit)
    if parsed is None:
        return sp.Integer(1), sp.Integer(0)
    return sp.Rational(parsed.factor), sp.Rational(parsed.offset)


def _unconverted(model: Model) -> tuple[tuple[sp.Symbol, sp.Expr], ...]:
    found = []
    records = [((p.symbol,), p.unit) for p in model.param_records] + [(i.symbols, i.unit) for i in model.input_records]
    for symbols, unit in records:
        factor, offset = _scale(model, unit)
        if (factor, offset) != (1, 0):
            found += [(symbol, (symbol - offset) / factor) for symbol in symbols]
    return tuple(found)


def _in_si(model: Model, value: sp.Expr, unit: str) -> sp.Expr:
    """An output as its declaration computes it (in SI units, shown in its unit): the model keeps it
    converted, `1000*i` for `[mA]`."""
    factor, offset = _scale(model, unit)
    return value * factor + offset


def _declared(model: Model, value: sp.Expr, unit: str) -> sp.Expr:
    """An SI value in the unit `unit`: what a default written in it must say."""
    factor, offset = _scale(model, unit)
    return (value - offset) / factor


def _registry(model: Model, taken: Sequence[str] = ()) -> Names:
    """Identifiers for the new model's names, none of them its parameters', inputs' or kinematic states'."""
    registry = Names(case_sensitive=True)
    for name in [p.name for p in model.param_records] + list(model.inputs) + list(model.kinematic_states) + \
            list(taken):
        registry.identifier(name)
    return registry


def _input_defaults(model: Model, space: _Space) -> sp.Matrix:
    return sp.Matrix([model.input_defaults[s] for s in space.u])


def _params(model: Model) -> tuple[ParamEntry, ...]:
    return tuple(ParamEntry(p.symbol, p.default, p.sign if p.sign != "any" else "", p.unit, p.doc)
                 for p in model.param_records)


def _inputs(model: Model) -> list[InputEntry]:
    return [InputEntry(i.name, i.symbols, i.default_entries, i.unit, i.doc) for i in model.input_records]


def _kinematic(model: Model, substitution: dict) -> tuple[KinematicEntry, ...]:
    found = []
    for (symbol, rate), initial in zip(model.space.kinematic, model.space.kinematic_initial):
        block = model.block(symbol.name)
        found.append(KinematicEntry(symbol, sp.expand(model.inline(sp.sympify(rate)).xreplace(substitution)),
                                    model.inline(sp.sympify(initial)), block.unit, block.doc))
    return tuple(found)


def _grouped(outputs: list[tuple[str, sp.Expr, str, str]]) -> tuple[OutputEntry, ...]:
    """`P_c[0]`, `P_c[1]`, ... back into one vector output `P_c`."""
    groups: dict[str, list] = {}
    for name, value, unit, doc in outputs:
        stem = name.split("[")[0]
        groups.setdefault(stem, [[], unit, doc])[0].append(value)
    return tuple(OutputEntry(stem, tuple(values), unit, doc) for stem, (values, unit, doc) in groups.items())


def _state_unit(model: Model, index: int) -> tuple[str, str]:
    block = next(b for b in model.state_blocks if b.offset <= index < b.offset + b.dim)
    record = model.block(block.name)
    return record.unit, record.doc


def _symbolic(value, rows: int, cols: int, what: str) -> sp.Matrix:
    matrix = sp.Matrix(value)
    if matrix.shape != (rows, cols):
        raise _fail(f"{what} is {matrix.rows}x{matrix.cols}, but the model needs {rows}x{cols}",
                    f"give {what} with {rows} rows (one per state) and {cols} columns", "P822")
    return matrix.applyfunc(lambda v: sp.nsimplify(v, rational=True) if isinstance(v, float | sp.Float) else v)


def _header(model: Model, command: Sequence[str], what: str) -> tuple[str, ...]:
    return (output_banner(list(command)), f"{what} of the model `{model.name}` ({model.file}).",
            "The scheme below realises its state space (pogc's docs/operations.md): a block for each state (one "
            "vector block where L couples them), a connection for each redistribution, a static block for each "
            "dissipative coupling.")


def _compile(form: Realizable) -> tuple[Model, str]:
    text = pog_text(form)
    return compile_source(text, f"{form.name}.pog"), text


def _tidy(value: sp.Expr) -> sp.Expr:
    """0 where an entry cancels to 0; else as the products wrote it (cancelling a crank's sqrt into one
    fraction makes it unreadable)."""
    return sp.Integer(0) if sp.cancel(value) == 0 else sp.expand(value)


def _congruent(space: _Space, T: sp.Matrix, Tu: sp.Matrix, z: tuple[sp.Symbol, ...]):
    """Lt, At, Bt, and x = T z + Tu u (entry by entry) with the substitution x -> it."""
    Lt = (T.T * space.L * T).applyfunc(_tidy)
    At = (T.T * space.A * T).applyfunc(_tidy)
    Bt = (T.T * (space.B + space.A * Tu)).applyfunc(_tidy)
    x_of_z = T * sp.Matrix(z) + Tu * sp.Matrix(space.u)
    return Lt, At, Bt, x_of_z, dict(zip(space.x, x_of_z))


def transform(model: Model, T, Tu=None, names: Sequence[str] | None = None,
              command: Sequence[str] = ("pogc.transform",)) -> Operated:
    """The model in the coordinates `x = T z + Tu u` (T square and invertible; Tu: states × inputs, default
    0), with the states `names` (default z_1 … z_n).  Its energy is ½ zᵀ Lt z and its dissipation
    zᵀ (Tᵀ A_s T) z: those of the model when Tu = 0."""
    space = _space(model, "transform")
    n, m = len(space.x), len(space.u)
    T = _symbolic(T, n, n, "T")
    Tu = sp.zeros(n, m) if Tu is None else _symbolic(Tu, n, m, "Tu")
    determinant = sp.cancel(T.det())
    if determinant == 0:
        raise _fail("T is singular: the new coordinates do not determine the states",
                    "give an invertible T (its columns the new coordinates' directions in the old states)", "P822")
    registry = _registry(model)
    chosen = list(names) if names is not None else [f"z_{k + 1}" for k in range(n)]
    if len(chosen) != n:
        raise _fail(f"{len(chosen)} names for {n} states", "give one name per column of T", "P822")
    state_names = [_identifier(registry, name) for name in chosen]
    z = tuple(sp.Symbol(f"__z{k}") for k in range(n))
    Lt, At, Bt, x_of_z, substitution = _congruent(space, T, Tu, z)
    u = sp.Matrix(space.u)
    z0 = (T.inv() * (sp.Matrix(space.initial) - Tu * _input_defaults(model, space))).applyfunc(sp.cancel) if n \
        else sp.Matrix()
    states = tuple(StateEntry(name, "", f"new coordinate {k + 1}", z0[k]) for k, name in enumerate(state_names))
    outputs = [(o, sp.expand(v.xreplace(substitution)), unit, doc) for o, v, unit, doc, _ in space.outputs
               if o.split("[")[0] not in state_names]
    names_used = set(state_names) | {o.split("[")[0] for o, *_ in outputs}
    for k, name in enumerate(model.states):  # the old states, mapped back
        if name.split("[")[0] in names_used:
            continue  # its name is a new state's (a permutation keeps names) or an output's
        unit, doc = _state_unit(model, k)
        outputs.append((name, sp.expand(x_of_z[k]), unit, f"{doc} (the old state, T z + Tu u)"))
    if Tu != sp.zeros(n, m) or space.D != sp.zeros(m, m) or space.C != space.B.T:
        Ct, Dt = space.C * T, space.D + space.C * Tu
        for i, name in enumerate(model.inputs):
            value = sp.expand((Ct[i, :] * sp.Matrix(z))[0] + (Dt[i, :] * u)[0])
            outputs.append((f"seen_by_{name}", value, "", f"what {name} sees, Ct z + Dt u"))
    form = Realizable(f"{model.name}_transformed", model.doc, _header(model, command, "A congruent transformation"),
                      _params(model), tuple(_inputs(model)), states, z, sp.ImmutableMatrix(Lt),
                      sp.ImmutableMatrix(At), sp.ImmutableMatrix(Bt), _kinematic(model, substitution),
                      _grouped(outputs), _unconverted(model), "z")
    return Operated(*_compile(form))


def _rigid_rows(model: Model, space: _Space, rigid: Sequence[str]) -> list[int]:
    blocks = {b.name: b for b in model.state_blocks}
    rows: list[int] = []
    for name in rigid:
        if name not in blocks:
            stores = ", ".join(b.name for b in model.state_blocks)
            raise _fail(f"`{name}` is not an energy store of `{model.name}`",
                        f"name a spring or an inductance to take as rigid; its stores are {stores}", "P823")
        block = blocks[name]
        rows += range(block.offset, block.offset + block.dim)
    n = len(space.x)
    for k in rows:
        name = model.states[k]
        span = model.block(name.split("[")[0]).span
        others = [j for j in range(n) if j not in rows]
        if sp.cancel(space.A[k, k]) != 0:
            raise _fail(f"`{name}` has a resistance of its own: taken as rigid it becomes a static block, "
                        "not a tie between the states it joins", "remove its `R`, or keep it", "P823", span)
        if any(sp.cancel(space.L[k, j]) != 0 for j in others):
            raise _fail(f"`{name}` is coupled in `L` to other stores", "a rigid element stores nothing: "
                        "uncouple it first", "P823", span)
        if any(sp.cancel(space.A[j, k] + space.A[k, j]) != 0 for j in others):
            raise _fail(f"`{name}` is joined to its neighbours through a static block, so its state is not a "
                        "pure constraint force", "take as rigid a store joined by connections only", "P823", span)
    return rows


def _tie(space: _Space, rows: list[int], names: Sequence[str]):
    """T, Tu and the kept states: the constraint A[rows, kept] x + B[rows] u = 0 solved for the later
    states of each tie, so that the first (the motor's inertia across a shaft) is the one kept."""
    n = len(space.x)
    others = [j for j in range(n) if j not in rows]
    M = space.A.extract(rows, others)
    N = space.B.extract(rows, list(range(space.B.cols))) if space.B.cols else sp.zeros(len(rows), 0)
    reversed_columns = list(reversed(range(len(others))))
    echelon, pivots = M.extract(list(range(len(rows))), reversed_columns).row_join(N).rref(
        simplify=sp.cancel, iszerofunc=lambda v: sp.cancel(v) == 0)
    pivots = [p for p in pivots if p < len(others)]
    if len(pivots) < len(rows):
        raise _fail("the rigid elements close a loop: their constraints are not independent",
                    "take fewer of them as rigid (" + ", ".join(names) + ")", "P823")
    pivot_states = [others[reversed_columns[p]] for p in pivots]
    kept = [j for j in others if j not in pivot_states]
    T = sp.zeros(n, len(kept))
    Tu = sp.zeros(n, space.B.cols)
    for c, j in enumerate(kept):
        T[j, c] = 1
    for r, state in enumerate(pivot_states):
        for c, j in enumerate(kept):
            T[state, c] = sp.cancel(-echelon[r, reversed_columns.index(others.index(j))])
        for c in range(space.B.cols):
            Tu[state, c] = sp.cancel(-echelon[r, len(others) + c])
    return T, Tu, kept, pivot_states


def reduce(model: Model, rigid: Sequence[str], command: Sequence[str] = ("pogc.reduce",)) -> Operated:
    """`rigid` (springs taken as rigid, inductances as negligible) eliminated: each leaves the constraint its
    row of A writes (w_1 - w_2 = 0 across a shaft), solved for the later states it ties, and the model is
    transformed congruently by that T (J_1 + J_2 n² through a gear n)."""
    space = _space(model, "reduce")
    rows = _rigid_rows(model, space, rigid)
    T, Tu, kept, tied = _tie(space, rows, rigid)
    if (T.T * space.L * Tu).applyfunc(sp.cancel) != sp.zeros(len(kept), space.B.cols):
        raise _fail("a rigid element ties a store to an input, so the reduced model would need the input's "
                    "derivative", "keep that element, or drive the store with the other kind of source", "P823")
    registry = _registry(model)
    state_names = [_identifier(registry, model.states[k]) for k in kept]
    z = tuple(sp.Symbol(f"__z{k}") for k in range(len(kept)))
    Lt, At, Bt, x_of_z, substitution = _congruent(space, T, Tu, z)
    notes = []
    states = []
    for c, k in enumerate(kept):
        unit, doc = _state_unit(model, k)
        partners = [model.states[j] for j in tied if T[j, c] != 0]
        suffix = f" (carries {', '.join(partners)})" if partners else ""
        states.append(StateEntry(state_names[c], unit, doc + suffix, space.initial[k]))
    tied_initial = T * sp.Matrix([space.initial[k] for k in kept]) + Tu * _input_defaults(model, space)
    for j in tied:
        if sp.cancel(tied_initial[j] - space.initial[j]) != 0:
            notes.append(f"`{model.states[j]}` starts at {tied_initial[j]} (tied), not at its own initial value "
                         f"{space.initial[j]}")
    eliminated = {space.x[k] for k in rows}
    outputs = []
    for name, value, unit, doc, _span in space.outputs:
        if value.free_symbols & eliminated:
            notes.append(f"output `{name}` reads a rigid element's state, which the reduced model does not have: "
                         "left out")
            continue
        outputs.append((name, sp.expand(value.xreplace(substitution)), unit, doc))
    for j in tied:
        unit, doc = _state_unit(model, j)
        name = _identifier(registry, model.states[j])
        outputs.append((name, sp.expand(x_of_z[j]), unit, f"{doc} (tied)"))
    rigid_text = ", ".join(rigid)
    header = _header(model, command, f"The reduction ({rigid_text} taken as rigid)") + tuple(notes)
    form = Realizable(f"{model.name}_reduced", model.doc, header, _params(model), tuple(_inputs(model)),
                      tuple(states), z, sp.ImmutableMatrix(Lt), sp.ImmutableMatrix(At), sp.ImmutableMatrix(Bt),
                      _kinematic(model, substitution), _grouped(outputs), _unconverted(model))
    return Operated(*_compile(form), tuple(notes))


def _relative_degree(model: Model, space: _Space, c: sp.Matrix, column: int) -> int | None:
    """How many integrations lie between the input and the output, at the defaults (None: never reached)."""
    defaults = dict(model.numeric_defaults)
    try:
        L = np.array(space.L.xreplace(defaults).evalf(), dtype=float)
        A = np.array(space.A.xreplace(defaults).evalf(), dtype=float)
        b = np.array(space.B[:, column].xreplace(defaults).evalf(), dtype=float).ravel()
        row = np.array(c.xreplace(defaults).evalf(), dtype=float).ravel()
        step = np.linalg.solve(L, A)
        vector = np.linalg.solve(L, b)
    except (TypeError, ValueError, np.linalg.LinAlgError):
        return None
    scale = max(np.abs(row).max(initial=0) * np.abs(vector).max(initial=0), 1e-300)
    for degree in range(1, len(space.x) + 1):
        if abs(row @ vector) > 1e-12 * scale:
            return degree
        vector = step @ vector
        scale = max(scale, np.abs(row).max(initial=0) * np.abs(vector).max(initial=0))
    return None


def _invertible_outputs(model: Model, space: _Space) -> dict[str, tuple[sp.Expr, str, str, Span | None]]:
    """y_<input> (what each scalar source sees, y = C x + D u), then the named outputs."""
    known: dict[str, tuple[sp.Expr, str, str, Span | None]] = {}
    offset = 0
    for name in model.inputs:
        if model.input(name).dim == 1:
            seen = (space.C[offset, :] * sp.Matrix(space.x))[0] + (space.D[offset, :] * sp.Matrix(space.u))[0]
            known[f"y_{name}"] = (sp.expand(seen), "", "", None)
        offset += model.input(name).dim
    known.update({name: (value, unit, doc, span) for name, value, unit, doc, span in space.outputs})
    return known


def _no_feedthrough(model: Model, space: _Space, c: sp.Matrix, column: int, input_name: str, output_name: str,
                    span: Span | None) -> PogError:
    degree = _relative_degree(model, space, c, column)
    reach = (f"it reaches `{input_name}` only through {degree} integration{'s' if degree != 1 else ''} "
             f"(relative degree {degree})") if degree else f"`{input_name}` does not reach it"
    return _fail(f"output `{output_name}` has no direct feedthrough from `{input_name}`: {reach}, so "
                 f"`{input_name}` cannot be read from it",
                 f"invert for its derivative of order {degree} (write it as an output: the rows of L x' = A x + "
                 "B u give it), or choose an output that the input reaches directly (D ≠ 0)" if degree else
                 "choose an output the input reaches", "P824", span)


def invert(model: Model, input_name: str, output_name: str,
           command: Sequence[str] = ("pogc.invert",)) -> Operated:
    """The model driven by what was its output `output_name`, giving what was its input `input_name`:
    u = D⁻¹ (y - C x - D_w w) with w the other inputs.  The output must reach the input directly (D ≠ 0)."""
    space = _space(model, "invert")
    if input_name not in model.inputs:
        raise _fail(f"the model has no input `{input_name}`", f"its inputs are {', '.join(model.inputs)}", "P503")
    if model.input(input_name).dim != 1:
        raise _fail(f"`{input_name}` is a vector input", "invert one scalar input at a time", "P824",
                    model.input(input_name).span)
    column = sum(model.input(name).dim for name in model.inputs[:list(model.inputs).index(input_name)])
    known = _invertible_outputs(model, space)
    if output_name not in known:
        raise _fail(f"the model has no output `{output_name}`", "an output is y_<input> (what a source sees) or a "
                    "named output: " + ", ".join(sorted(known)), "P503")
    value, unit, doc, span = known[output_name]
    x, u = list(space.x), list(space.u)
    c = sp.Matrix([[sp.diff(value, s) for s in x]])
    d = sp.Matrix([[sp.diff(value, s) for s in u]])
    if (c.free_symbols | d.free_symbols) & set(x + u):
        raise _fail(f"output `{output_name}` is not linear in the states and inputs", "invert a linear output",
                    "P824", span)
    gain = sp.cancel(d[column])
    if gain == 0:
        raise _no_feedthrough(model, space, c, column, input_name, output_name, span)
    u_symbol = space.u[column]
    new_symbol = sp.Symbol(f"__y_{output_name}")
    # u = (y - c x - d_w w) / d: the input as the new model computes it
    others = sum((d[k] * s for k, s in enumerate(u) if k != column), sp.Integer(0))
    solved = sp.expand((new_symbol - (c * sp.Matrix(x))[0] - others) / gain)
    substitution = {u_symbol: solved}
    B_u = space.B[:, column]
    Ai = (space.A - B_u * c / gain).applyfunc(_tidy)
    Bi = sp.Matrix.hstack(*[(B_u / gain if k == column else space.B[:, k] - B_u * d[k] / gain).applyfunc(_tidy)
                            for k in range(len(u))])
    registry = _registry(model)
    new_input = _identifier(registry, output_name)
    z = tuple(space.x)
    states = []
    for k in range(len(x)):
        unit_k, doc_k = _state_unit(model, k)
        states.append(StateEntry(_identifier(registry, model.states[k]), unit_k, doc_k, space.initial[k]))
    inputs = _inputs(model)
    old = inputs[list(model.inputs).index(input_name)]
    start = {**dict(zip(space.x, space.initial)), **model.input_defaults}
    inputs[list(model.inputs).index(input_name)] = InputEntry(
        new_input, (new_symbol,), (_declared(model, sp.expand(value.xreplace(start)), unit),), unit,
        f"{doc or output_name}: what drives the inverse (its default: the output at the initial state)")
    outputs = [(input_name, _in_si(model, solved, old.unit), old.unit, f"{old.doc} (what the output needs)")]
    outputs += [(name, sp.expand(v.xreplace(substitution)), unit_o, doc_o)
                for name, v, unit_o, doc_o, _ in space.outputs if name.split("[")[0] != output_name.split("[")[0]]
    form = Realizable(f"{model.name}_inverse", model.doc,
                      _header(model, command, f"The inversion ({output_name} in, {input_name} out)"),
                      _params(model), tuple(inputs), tuple(states), z, sp.ImmutableMatrix(space.L),
                      sp.ImmutableMatrix(Ai), sp.ImmutableMatrix(Bi), _kinematic(model, substitution),
                      _grouped(outputs), _unconverted(model))
    return Operated(*_compile(form))
