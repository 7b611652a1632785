"""The bounds on the work one model may ask for.

A `.pog` file is untrusted input: a short text can ask for a billion-entry
matrix, a number with a billion digits or a trillion simulation steps.  Each
such request is checked against a `Limits` record before the work starts and
refused with a positioned error of its own code (P6xx).  The defaults are far
above any model we know of (the engine with n = 100 cylinders fits); a user who
knows better raises one with `--limit NAME=VALUE` on any command.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass


@dataclass(frozen=True)
class Limits:
    """Upper bounds; every field is a positive integer named on the command line with `-` for `_`."""

    source_size: int = 4_000_000         # bytes of one model file
    statements: int = 100_000            # statements in one file (a flat 10 000-state ladder has 25 004)
    expression_size: int = 100_000       # syntax nodes in one expression
    expression_depth: int = 100          # nesting of one expression, after `let`s are substituted
    number_digits: int = 100             # digits of a number literal
    number_exponent: int = 308           # |exponent| of a number literal (the double range)
    number_bits: int = 1024              # bits of an exact integer, numerator or denominator (2^1024: the double range)
    dimension: int = 10_000              # a `dim`, a `[n]`, a `range(n)`, a `* n`, a size given to ones/zeros/eye
    matrix_entries: int = 1_000_000      # entries of one matrix, and multiplications of one matrix product
    states: int = 10_000                 # state variables of one model (10 000: derive and gen C in 20 s each)
    steps: int = 10_000_000              # steps of one simulation
    runs: int = 1_000_000                # simulations of one sweep (grid points or samples)
    run_memory: int = 1_000_000_000      # bytes the rows of one simulation's trajectory may take
    input_file_size: int = 100_000_000   # bytes of one CSV signal file
    static_network: int = 12             # static blocks coupled in one network, eliminated exactly together
    import_depth: int = 100              # files importing files importing files ... (each level is a frame)
    line_length: int = 100_000           # characters of one line (a card with its continuations) of an imported file
    subcircuit_depth: int = 50           # subcircuits instantiated inside subcircuits, in an imported netlist
    signal_points: int = 1_000_000       # points of the signals an import writes (a PULSE's periods, a SIN's samples)
    errors: int = 50                     # syntax errors reported before the rest are only counted

    def raised(self, settings: dict[str, int]) -> Limits:
        return dataclasses.replace(self, **settings)


DEFAULT_LIMITS = Limits()


def fitting(text: str, limits: Limits = DEFAULT_LIMITS) -> Limits:
    """`limits` raised to a text's own size and lines, for reading again a text pogc has read or written:
    a model's source a compile accepted (under the limits it was compiled under), a layout or a model pogc made
    from one (which may be longer)."""
    return dataclasses.replace(limits, source_size=max(limits.source_size,
                                                       len(text.encode("utf-8", "surrogatepass"))),
                               statements=max(limits.statements, text.count("\n") + 1))

# The rows a run writes unless `--every` says otherwise (`pogc simulate` and the generated C driver alike):
# what a plot resolves, and a CSV of a few MB.  Not a limit: a default cadence, which --every overrides.
DEFAULT_ROWS = 10_000

# What each limit is called on the command line and what it bounds, for messages and --help.
LIMIT_NAMES: dict[str, str] = {f.name.replace("_", "-"): f.name for f in dataclasses.fields(Limits)}


def hint(field: str) -> str:
    """How to raise a limit, for the hint of the error it caused."""
    option = field.replace("_", "-")
    return f"if the model really needs more, raise the limit with `--limit {option}=N` (default " \
           f"{getattr(DEFAULT_LIMITS, field):_})"


def parse_limit(text: str) -> tuple[str, int]:
    """`NAME=N` from the command line; `ValueError` naming what is wrong."""
    name, sep, value = text.partition("=")
    name = name.strip()
    if not sep or name not in LIMIT_NAMES:
        known = ", ".join(sorted(LIMIT_NAMES))
        raise ValueError(f"unknown limit `{name}`; the limits are {known}")
    digits = value.strip().replace("_", "")
    if not digits.isdigit() or len(digits) > 18 or int(digits) < 1:
        raise ValueError(f"the limit `{name}` must be a positive whole number, not `{value.strip()}`")
    return LIMIT_NAMES[name], int(digits)
