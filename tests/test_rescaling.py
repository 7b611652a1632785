"""#32's property: a model written in other units without saying so computes the same thing, scaled.

Each shipped and test model is rewritten in other base units (the kilogram, metre, ampere and kelvin each
10^k of themselves, the second kept so that times stay the same): every parameter and input default,
literal initial state and `let` quantity becomes its number in the new units (its declared unit's dimension
says by what power of ten), while the declared units stay, so pogc reads plain numbers of other sizes.  Then the states
are the original's times their own factor: the trajectories (RK4, to rounding), the equilibrium (to the
Newton tolerance, relative to the sizes the state sweeps), the discrete gradient's energy balance (the same
class), and the adaptive method's runs (to its tolerance: its absolute tolerance is not in the model's
units, so the step sequence may differ).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import pogc
from pogc.ground import units

ROOT = Path(__file__).resolve().parent.parent
MODELS = sorted(p for p in (ROOT / "models").glob("*.pog") if p.stem != "engine_full") \
    + sorted((ROOT / "tests" / "models").glob("*.pog"))
LIBRARY = str(ROOT / "models")
_LITERAL_LET = re.compile(r"^(let\s+[A-Za-z_]\w*\s*=\s*)([0-9][0-9.]*(?:[eE][+-]?[0-9]+)?)(\s*\[([^\]\n]*)\])",
                          re.MULTILINE)
_LITERAL_INIT = re.compile(r"^(block\s+([A-Za-z_]\w*)\b.*?\binit\s*=\s*)([0-9][0-9.]*(?:[eE][+-]?[0-9]+)?)(\s*[,)])",
                           re.MULTILINE)


def factor(model, unit_text: str, exponents: tuple[int, ...]) -> float:
    """What a quantity's number is multiplied by in base units each 10^exponent of the SI one (kg, m, s, A, K)."""
    if not unit_text:
        return 1.0
    unit = model.unit_table.get(unit_text) or units.parse_one(unit_text)
    dimension = model.unit_table.dimension(unit)
    return 10.0 ** -sum(float(d) * e for d, e in zip(dimension, exponents))


def rescaled(path: Path, exponents: tuple[int, ...]):
    """The model, and the same model with every number in the new units (overrides, literal inits and lets)."""
    text = path.read_text()
    model = pogc.compile_source(text, str(path), search_path=(LIBRARY,))
    inits = _LITERAL_INIT.sub(lambda m: f"{m.group(1)}"
                              f"{float(m.group(3)) * factor(model, model.unit(m.group(2)), exponents)!r}{m.group(4)}",
                              text)
    inits = _LITERAL_LET.sub(lambda m: f"{m.group(1)}{float(m.group(2)) * factor(model, m.group(4), exponents)!r}"
                             f"{m.group(3)}", inits)  # a quantity written in a `let` (`let p_fmep = 1 [bar]`)
    overrides = {}
    for record in (*model.checked.params, *model.checked.inputs):
        scale = factor(model, record.unit, exponents)
        if scale != 1.0 and record.default is not None:
            overrides[record.name] = float(record.default) * scale
    other = pogc.compile_source(inits, str(path), overrides, search_path=(LIBRARY,))
    scales = np.array([factor(model, model.unit(state), exponents) for state in model.states])
    return model, other, scales


def _states(run, count: int) -> np.ndarray:
    return run.data[:, 1:1 + count]


def _balance(model) -> float | str:
    """The discrete gradient's energy balance residual, relative to what moved (or the error's code)."""
    try:
        run = pogc.simulate(model, "python", 0.05, 1e-3, "gradient")
    except pogc.PogError as error:
        return error.diagnostics[0].code
    energy, supplied, dissipated = (run.column(c) for c in ("E", "W_in", "W_diss"))
    moved = max(np.ptp(energy), np.abs(supplied).max(), np.abs(dissipated).max())
    return abs(energy[-1] - energy[0] - supplied[-1] + dissipated[-1]) / moved if moved else 0.0


EXPONENTS = st.tuples(st.integers(-3, 3), st.integers(-3, 3), st.just(0), st.integers(-3, 3), st.integers(-2, 2))


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(path=st.sampled_from(MODELS), exponents=EXPONENTS)
def test_a_model_in_other_units_has_the_same_trajectories_scaled(path, exponents):
    model, other, scales = rescaled(path, exponents)
    count = len(model.states)
    for method, allowed in (("rk4", 1e-9), ("adaptive", 1e-5)):
        original, changed = (pogc.simulate(m, "python", 0.02, 1e-4, method) for m in (model, other))
        expected, found = _states(original, count) * scales, _states(changed, count)
        moved = np.ptp(expected, axis=0)
        assert moved.max() > 0, path.stem  # something moved
        size = np.abs(expected).max(axis=0)
        assert np.all(np.abs(found - expected) <= allowed * moved + 1e-12 * size), (path.stem, method, exponents)


@pytest.mark.parametrize("path", MODELS, ids=[p.stem for p in MODELS])
def test_a_model_in_other_units_has_the_same_equilibrium_and_balance_class(path):
    exponents = (2, -3, 0, 3, 1)  # grams of 100 kg, millimetres, kiloamperes, 10 K
    model, other, scales = rescaled(path, exponents)
    try:
        first = pogc.equilibrium(model)
    except pogc.PogError as error:  # none found from the initial state: none in other units either
        with pytest.raises(pogc.PogError) as again:
            pogc.equilibrium(other)
        assert again.value.diagnostics[0].code == error.diagnostics[0].code
    else:
        second = pogc.equilibrium(other)
        assert first.stability == second.stability and first.states.keys() == second.states.keys()
        sweep = np.abs(_states(pogc.simulate(model, "python", 0.02, 1e-4, "rk4"), len(model.states))).max(axis=0)
        for (state, value), scale, size in zip(first.states.items(), scales, sweep):
            # zero to rounding is zero: within 1e-9 of the sizes the state takes, in its own units
            near = 1e-9 * (size + abs(value)) * scale
            assert second.states[state] == pytest.approx(value * scale, rel=1e-9, abs=near)
    residuals = [_balance(model), _balance(other)]
    if all(isinstance(r, float) for r in residuals):
        exact = [r < 1e-8 for r in residuals]
        assert exact[0] == exact[1], residuals
        if not exact[0]:
            assert max(residuals) <= 10 * min(residuals), residuals  # the same inexact class
    else:
        assert residuals[0] == residuals[1]


ENGINE_FULL = ROOT / "models" / "engine_full.pog"


def test_the_full_engine_in_other_units_has_the_same_trajectories_scaled():
    """The full engine too (a shorter run: it is the slowest model): its laws hold no number in SI units
    that a change of units would leave behind (the exhaust manifold's initial pressure is a parameter)."""
    model, other, scales = rescaled(ENGINE_FULL, (2, -3, 0, 3, 1))
    count = len(model.states)
    original, changed = (pogc.simulate(m, "python", 0.005, 1e-5, "rk4") for m in (model, other))
    expected, found = _states(original, count) * scales, _states(changed, count)
    moved = np.ptp(expected, axis=0)
    assert moved.max() > 0
    assert np.all(np.abs(found - expected) <= 1e-9 * moved + 1e-12 * np.abs(expected).max(axis=0))


def test_the_full_engine_in_other_units_has_the_same_equilibrium_answer():
    """It has none from its initial state in any units (a running engine; stopped, its equilibria are a line,
    which --fix finds).  Before the unknowns' sizes ignored rounding-level derivatives, the crank angle was
    sized 2.3 rad in SI but 1.5e14 in these units, and only these found a point."""
    model, other, _ = rescaled(ENGINE_FULL, (2, -3, 0, 3, 1))
    outcomes = []
    for m in (model, other):
        try:
            pogc.equilibrium(m)
            outcomes.append("found")
        except pogc.PogError as error:
            outcomes.append(error.diagnostics[0].code)
    assert outcomes[0] == outcomes[1], outcomes
