"""Where a run starts: `Model` + what `--init` (or `pogc.simulate(..., initial=)`) says -> z at t = 0.

A run starts at the model's own initial state unless it is told otherwise, in
order, each later word overriding the states the earlier ones set:

- `equilibrium`: the operating point at the inputs' values at t = 0 (a quarter
  car resting on its springs before its bump, not sagging into them);
- `FILE.json`: the states a JSON object names, either at its top level or
  under `"states"` (what `pogc equilibrium --format json` writes);
- `NAME=VALUE`: one state, in its declared unit or with a unit after a space.

States no word names keep their initial values.  The values are those of the
simulators' `z`, in the states' declared units.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TypeGuard

import numpy as np

from pogc.analyses.operating import equilibrium, initial_values
from pogc.compiler.model import Model
from pogc.compiler.overrides import values
from pogc.ground.diagnostics import Diagnostic, PogError, Span
from pogc.ground.limits import DEFAULT_LIMITS, Limits
from pogc.running.signals import Signal, read_data_file

EQUILIBRIUM = "equilibrium"
Initial = str | Mapping[str, float] | Sequence[str] | np.ndarray


def initial_state(model: Model, initial: Initial | None, inputs: Mapping[str, Signal] | None = None,
                  limits: Limits = DEFAULT_LIMITS, option: str = "--init") -> np.ndarray | None:
    """z at t = 0 for a run from `initial` (None: the model's own, left to the simulator); `inputs` are the
    run's signals, whose values at t = 0 the equilibrium is found at."""
    if initial is None:
        return None
    names = model.states + model.kinematic_states
    if isinstance(initial, np.ndarray) or (isinstance(initial, Sequence) and not isinstance(initial, str)
                                           and all(_is_number(v) for v in initial)):
        return _checked(model, np.asarray(initial, dtype=float).reshape(-1), option)  # z itself
    words: Sequence = initial if isinstance(initial, Sequence) and not isinstance(initial, str) else [initial]
    z = dict(zip(names, initial_values(model)))
    for word in words:
        z.update(_states_of(model, word, inputs or {}, limits, option))
    return _checked(model, np.array([z[name] for name in names], dtype=float), option)


def _states_of(model: Model, word: object, inputs: Mapping[str, Signal], limits: Limits,
               option: str) -> dict[str, float]:
    if isinstance(word, Mapping):
        return _named(model, {str(k): v for k, v in word.items()}, option)
    if not isinstance(word, str):
        raise _error(f"an initial state is given as {type(word).__name__}", f"give `{EQUILIBRIUM}`, a .json file, "
                     "NAME=VALUE, {state: value}, or z itself (one number per state)", "P502")
    if word == EQUILIBRIUM:
        at = {name: float(signal(0.0)) for name, signal in inputs.items() if name in model.inputs}
        return dict(equilibrium(model, at, classify=False).states)
    if "=" in word and not word.lower().endswith(".json"):
        return _named(model, values([word], model.conversion, option), option)
    if word.lower().endswith(".json"):
        return _named(model, _read_states(Path(word), limits, option), option, word)
    raise _error(f"`{option} {word}` is neither `{EQUILIBRIUM}`, a .json file nor NAME=VALUE",
                 f"`{option} {EQUILIBRIUM}`, `{option} point.json` (as `pogc equilibrium --format json` writes "
                 f"it) or `{option} {(model.states + model.kinematic_states)[0]}=0`", "P502")


def _read_states(path: Path, limits: Limits, option: str) -> dict[str, object]:
    text = read_data_file(path, option, limits, "an initial state")
    try:
        found = json.loads(text)
    except json.JSONDecodeError as why:
        raise PogError([Diagnostic("P501", f"`{path}` is not JSON: {why.msg}",
                                   Span.point(str(path), why.lineno, why.colno), "here",
                                   hints=('an initial state file is `{"states": {"NAME": VALUE, ...}}`',))],
                       {str(path): text}) from None
    except (RecursionError, ValueError):  # nesting past Python's stack, an integer of thousands of digits
        raise _error(f"`{path}` nests or spells its values past what is read", 'give `{"NAME": VALUE, ...}`',
                     "P501") from None
    states = found.get("states", found) if isinstance(found, dict) else None
    if not isinstance(states, dict):
        raise _error(f"`{path}` holds no object of states", 'an initial state file is `{"states": {"NAME": '
                     'VALUE, ...}}`, or `{"NAME": VALUE, ...}`', "P501")
    return states


def _named(model: Model, given: Mapping[str, object], option: str, source: str = "") -> dict[str, float]:
    names = model.states + model.kinematic_states
    where = f" in `{source}`" if source else ""
    found = {}
    for name, value in given.items():
        if name not in names:
            raise _error(f"`{name}`{where} is not a state of `{model.name}`", f"its states are {', '.join(names)}",
                         "P503")
        if not _is_number(value) or not math.isfinite(float(value)):
            raise _error(f"the initial value of `{name}`{where} is not a finite number: {str(value)[:40]}",
                         "give a number", "P502")
        found[name] = float(value)
    return found


def _is_number(value: object) -> TypeGuard[float]:
    return isinstance(value, (int, float, np.number)) and not isinstance(value, bool)


def _checked(model: Model, z: np.ndarray, option: str) -> np.ndarray:
    names = model.states + model.kinematic_states
    if z.shape != (len(names),) or not np.isfinite(z).all():
        raise _error(f"an initial state of `{model.name}` is {len(names)} finite values, one per state ({option})",
                     f"its states are {', '.join(names)}", "P502")
    return z


def _error(message: str, hint: str, code: str) -> PogError:
    return PogError([Diagnostic(code, message, None, hints=(hint,))])
