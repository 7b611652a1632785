"""Signals for inputs and time-varying parameters, from the command line's specs.

Every signal is a piecewise-linear table of (time, value) points, constant
outside them; a repeated time is a step (the later value holds from that
instant).  Specs:

    3.5                        constant
    step(T, BEFORE, AFTER)     a step at time T
    ramp(T0, T1, V0, V1)       V0 until T0, linear to V1 at T1, then V1
    pwl(T:V, T:V, ...)         piecewise linear through the points
    csv(PATH[, COLUMN])        time in the first column, the value in COLUMN (default 2, counted from 1)
"""

from __future__ import annotations

import bisect
import csv
import difflib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from pogc.ground.diagnostics import Diagnostic, PogError, shown_path
from pogc.ground.limits import DEFAULT_LIMITS, Limits, hint
from pogc.ground.numbers import Bound, number_from_text

KINDS = ("step", "ramp", "pwl", "csv", "noise")
NOISE_HOLDS = 20_000  # values a `noise` signal draws; it holds the last one after them


@dataclass(frozen=True)
class Signal:
    """A sampled signal: its times and its values."""

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __call__(self, t: float) -> float:
        times, values = self.times, self.values
        k = bisect.bisect_right(times, t) - 1  # the last point with time <= t (the C driver's search)
        if k < 0:
            return values[0]
        if k >= len(times) - 1:
            return values[-1]
        t0, t1, v0, v1 = times[k], times[k + 1], values[k], values[k + 1]
        return v0 + (v1 - v0) * (t - t0) / (t1 - t0)


def _error(option: str, message: str, hint: str) -> PogError:
    return PogError([Diagnostic("P506", f"bad signal `{option}`: {message}", None, hints=(hint,))])


# A number in a data file: ASCII digits only.  float() also takes `1_000`, `nan`, `inf` and digits of every
# script (`١٢`, fullwidth `１`), which no CSV writer means as a number.
_DATA_NUMBER = re.compile(r"\s*[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\s*", re.ASCII)


def data_number(text: str) -> float:
    """A value of a CSV data file as a float; ValueError unless it is written as a number in ASCII.  A number
    beyond the double range is inf: the caller, which knows the line, refuses what is not finite."""
    if _DATA_NUMBER.fullmatch(text) is None:
        raise ValueError(f"`{text.strip()[:40]}` is not a number")
    return float(text)


def read_data_file(path: Path, option: str, limits: Limits, kind: str = "signal") -> str:
    """The text of a file a command line names (a signal, measured data, overrides, a point): a regular file
    of at most `limits.input_file_size` bytes, UTF-8, a byte-order mark dropped (spreadsheets write one).
    `kind` names it in the messages: `signal` (P506), anything else (P501)."""
    return _read_signal_file(path, option, limits, kind).removeprefix("\ufeff")


def _number(text: str, option: str) -> float:
    try:
        return float(number_from_text(text))
    except (ValueError, ZeroDivisionError) as why:
        raise _error(option, str(why), "numbers are finite and look like `0.1`, `250` or `4.5e-4`") from None


def parse_signal(spec: str, option: str, base: Path | None = None, limits: Limits = DEFAULT_LIMITS) -> Signal:
    text = spec.strip()
    call = re.fullmatch(r"([A-Za-z_]\w*)\s*\((.*)\)", text, flags=re.S)
    if call is None:
        value = _number(text, option)
        return Signal((0.0,), (value,))
    kind, inner = call.group(1), call.group(2)
    args = [a.strip() for a in inner.split(",")] if inner.strip() else []
    if kind not in KINDS:
        close = difflib.get_close_matches(kind, KINDS, n=1)
        raise _error(option, f"unknown signal kind `{kind}`",
                     f"did you mean `{close[0]}`?" if close else "signals are a number, step(...), ramp(...), "
                                                                  "pwl(...) or csv(...)")
    if kind == "csv":
        return _csv_signal(args, option, base, limits)
    return _FORMS[kind](args, option)


def _step(args: list[str], option: str) -> Signal:
    if len(args) != 3:
        raise _error(option, "`step` takes 3 numbers", "step(TIME, BEFORE, AFTER), e.g. step(0.1, 140, 60)")
    at, before, after = (_number(a, option) for a in args)
    return Signal((at, at), (before, after))


def _ramp(args: list[str], option: str) -> Signal:
    if len(args) != 4:
        raise _error(option, "`ramp` takes 4 numbers", "ramp(T0, T1, V0, V1), e.g. ramp(0.1, 0.2, 140, 60)")
    t0, t1, v0, v1 = (_number(a, option) for a in args)
    if t1 <= t0:
        raise _error(option, "the ramp ends before it starts", "give T0 < T1")
    return Signal((t0, t1), (v0, v1))


def _pwl(args: list[str], option: str) -> Signal:
    if not args:
        raise _error(option, "`pwl` needs points", "pwl(T:V, T:V, ...), e.g. pwl(0:140, 0.1:60)")
    points = []
    for arg in args:
        time_text, sep, value_text = arg.partition(":")
        if not sep:
            raise _error(option, f"`{arg}` is not TIME:VALUE", "pwl(T:V, T:V, ...), e.g. pwl(0:140, 0.1:60)")
        points.append((_number(time_text, option), _number(value_text, option)))
    return _table(points, option)


def _csv_signal(args: list[str], option: str, base: Path | None, limits: Limits) -> Signal:
    """csv(PATH[, COLUMN]): `time,value` rows of a file (one header line allowed, `#` lines skipped)."""
    if not 1 <= len(args) <= 2:
        raise _error(option, "`csv` takes a path and an optional column", "csv(throttle.csv) or csv(data.csv, 3)")
    path = Path(args[0])
    if base is not None and not path.is_absolute():
        path = base / path
    column = int(_number(args[1], option)) if len(args) == 2 else 2
    if column > 10_000:
        raise _error(option, f"column {column} is beyond any signal file", "csv(PATH, 2)")
    if column < 2:
        raise _error(option, "the value column is 2 or more (column 1 is the time)", "csv(PATH, 2)")
    rows = csv.reader(read_data_file(path, option, limits).splitlines())
    points: list[tuple[float, float]] = []
    for number, row in enumerate(rows, 1):
        if not row or row[0].strip().startswith("#"):
            continue
        try:
            point = (data_number(row[0]), data_number(row[column - 1]))
        except (ValueError, IndexError):
            if points or number > 1:
                raise _error(option, f"line {number} of `{path}` has no number in columns 1 and {column}",
                             "a signal file has `time,value` rows (one header line is allowed)") from None
            continue
        if not all(math.isfinite(v) for v in point):
            raise _error(option, f"line {number} of `{path}` holds `{row[0].strip()}, {row[column - 1].strip()}`, "
                         "which is not a pair of finite numbers", "fill the gap or remove the line")
        points.append(point)
    if not points:
        raise _error(option, f"`{path}` holds no data", "a signal file has `time,value` rows")
    return _table(points, option)


def _noise(args: list[str], option: str) -> Signal:
    """noise(MEAN, COV, HOLD, SEED): values drawn from a normal distribution of mean MEAN and standard
    deviation COV * |MEAN|, each held for HOLD seconds, from a generator seeded with SEED (numpy's PCG64):
    the same seed gives the same values on every run and machine."""
    if len(args) != 4:
        raise _error(option, "`noise` takes 4 numbers", "noise(MEAN, COV, HOLD, SEED), e.g. noise(1, 0.03, 0.06, 7)")
    mean, cov, hold, seed = (_number(a, option) for a in args)
    if cov < 0 or hold <= 0:
        raise _error(option, "the spread is negative or the hold not positive", "noise(1, 0.03, 0.06, 7)")
    if seed != int(seed) or not 0 <= seed < 2**63:
        raise _error(option, f"the seed `{args[3]}` is not a whole number in [0, 2^63)", "noise(1, 0.03, 0.06, 7)")
    import numpy as np

    draws = np.random.default_rng(int(seed)).normal(mean, cov * abs(mean), NOISE_HOLDS)
    times: list[float] = [0.0]
    values: list[float] = [float(draws[0])]
    for k in range(1, NOISE_HOLDS):  # a step at each k * HOLD: the time twice, the value before and after
        times += [k * hold, k * hold]
        values += [float(draws[k - 1]), float(draws[k])]
    return Signal(tuple(times), tuple(values))


def _read_signal_file(path: Path, option: str, limits: Limits, kind: str = "signal") -> str:
    """The text of a signal file: a regular file of at most `limits.input_file_size` bytes, in UTF-8."""
    def error(message: str, advice: str) -> PogError:
        if kind == "signal":
            return _error(option, message, advice)
        return PogError([Diagnostic("P501", f"{message} (`{option}`: {kind})", None, hints=(advice,))])

    try:
        if path.exists() and not path.is_file():  # a device or a fifo could be read forever
            raise error(f"`{path}` is not a regular file", f"give the path of {'a CSV' if kind == 'signal' else 'a'}"
                                                            " file")
        with open(path, "rb") as stream:
            data = stream.read(limits.input_file_size + 1)
    except (OSError, ValueError) as why:  # ValueError: a NUL in the path
        reason = why.strerror if isinstance(why, OSError) and why.strerror else str(why)
        raise error(f"cannot read `{shown_path(path)}`: {reason}", "check the path") from None
    if len(data) > limits.input_file_size:
        raise PogError([Diagnostic("P612", f"`{path}` (in `{option}`) is larger than the limit of "
                                   f"{limits.input_file_size:_} bytes", None, hints=(hint("input_file_size"),))])
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as undecodable:
        raise error(f"`{path}` is not a text file (byte {undecodable.start + 1} is not UTF-8)",
                    "a signal file is CSV text with `time,value` rows" if kind == "signal" else "give a text file"
                    ) from None


def _table(points, option: str) -> Signal:
    times = [t for t, _ in points]
    if any(b < a for a, b in zip(times, times[1:])):
        raise _error(option, "the times decrease", "list the points in time order")
    return Signal(tuple(times), tuple(v for _, v in points))


# The signal kinds but csv (which reads a file), by name: each takes the call's arguments as text.
_FORMS = {"step": _step, "ramp": _ramp, "pwl": _pwl, "noise": _noise}


# a spec's unit: after the number (`5 mV`) or after the call (`step(0.1, 140, 60) kPa`), past a space, bare or
# in brackets as a model writes it (`5 [mV]`), as `--set` takes it (`units.split_quantity`)
_UNIT_AFTER = re.compile(r"(.*?[\d.)])\s+\[?\s*((?:1\s*/\s*)?[A-Za-z_µμΩ°%][^()\[\]]*?)\s*\]?", re.S)


def names_a_unit(item: str) -> bool:
    """Whether a `NAME=SPEC` (or `NAME=VALUE`) gives its value with a unit (which only the model can convert)."""
    return _UNIT_AFTER.fullmatch(item.partition("=")[2].strip()) is not None


def parse_assignments(items, names: tuple[str, ...], base: Path | None = None, limits: Limits = DEFAULT_LIMITS,
                      unit_of=None, bounds: Mapping[str, Bound] | None = None) -> dict[str, Signal]:
    """`NAME=SPEC` strings to signals; NAME must be one of `names` (inputs and parameters).  A unit after the
    spec (`V=5 mV`, `alpha=pwl(0:7, 1:90) deg`) converts its values (not its times) into the name's declared
    unit, by `unit_of(name, unit) -> (a, b)` (`Model.conversion`).  Every value must be what `bounds` allows the
    name (`Model.value_bounds`: a `positive` parameter stays positive, as `--set` has it)."""
    signals = {}
    for item in items or ():
        name, signal = _assignment(item, names, base, limits, unit_of)
        bound = (bounds or {}).get(name, Bound())
        for time, value in zip(signal.times, signal.values):
            problem = bound.problem(value)
            if problem is not None:
                raise _error(f"--input {item}", f"`{name}` would be {value:g} at t = {time:g}: {problem}",
                             "give values its declaration allows, in its declared unit")
        signals[name] = signal
    return signals


def _assignment(item: str, names: tuple[str, ...], base: Path | None, limits: Limits, unit_of) -> tuple[str, Signal]:
    name, sep, spec = item.partition("=")
    name = name.strip()
    option = f"--input {item}"
    if not sep:
        raise _error(option, "expected NAME=SPEC", "for example `--input R_t=step(0.1, 140, 60)`")
    if name not in names:
        close = difflib.get_close_matches(name, names, n=1)
        raise PogError([Diagnostic("P503", f"`{name}` in `{option}` is not an input or parameter of the model",
                                   None, hints=(f"did you mean `{close[0]}`?" if close else
                                                "the names are " + ", ".join(names),))])
    with_unit = _UNIT_AFTER.fullmatch(spec.strip())
    if with_unit is None or unit_of is None:
        return name, parse_signal(spec, option, base, limits)
    a, b = unit_of(name, with_unit.group(2).strip())
    signal = parse_signal(with_unit.group(1), option, base, limits)
    values = tuple(float(v * a + b) for v in signal.values)
    if not all(map(math.isfinite, values)):
        raise _error(option, f"a value is beyond the double range once in the declared unit of `{name}`",
                     "give a smaller value")
    return name, Signal(signal.times, values)
