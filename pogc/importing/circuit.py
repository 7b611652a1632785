"""What an importer reads a circuit into, and the `.pog` text it becomes (docs/importing.md).

An importer never writes model text of its own making from the file it reads: every name is made an
identifier here (`identifier`), every number is checked and written as pogc writes numbers, every expression
is built from tokens (`importing.expressions`), and every other piece of text (a title, a note) lands in a
doc string or a comment through the escapes below.  The result is laid out by `pogc fmt` and parsed again
before anyone sees it.
"""

from __future__ import annotations

import bisect
import re
from dataclasses import dataclass

from pogc.ground.diagnostics import visible
from pogc.ground.limits import fitting
from pogc.ground.reserved import reserved_names
from pogc.ground.writer import output_banner
from pogc.source.formatter import format_source
from pogc.source.syntax import KEYWORDS

# Names a model may not give (the language's words, its built-ins) beside the generated languages' words.
_BUILT_INS = frozenset({"pi", "t", "delta", "q", "sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh",
                        "tanh", "exp", "log", "sqrt", "abs", "sign", "min", "max", "atan2", "ones", "zeros",
                        "eye", "diag", "if", "sat", "entry", "across", "through", "e"})


@dataclass(frozen=True)
class Value:
    """An argument's value as `.pog` text: a number with the unit it is written in, or an expression."""

    text: str
    unit: str = ""  # only for a plain number
    si: str = ""  # a plain number's value in SI units, as text

    def plain(self) -> Value:
        """The value without its unit (a number in SI units), for where a unit cannot be written."""
        return Value(self.si or self.text)

    def pog(self) -> str:
        return f"{self.text} [{self.unit}]" if self.unit else self.text


@dataclass(frozen=True)
class Part:
    """One network element: `NAME: KIND(ARGS) (P, Q) [(P2, Q2)] [UNIT]`, and where it was read."""

    name: str
    kind: str
    args: tuple[tuple[str | None, Value], ...]
    ports: tuple[tuple[str, str], ...]
    unit: str
    origin: str
    doc: str = ""
    vectors: tuple[str, ...] = ()  # what ngspice calls each of its states (`v(a)-v(b)`, `i(l.x1.l1)`), if known


@dataclass(frozen=True)
class Source:
    """An input placed between two nodes; `signal` its points in time, when it is not constant."""

    name: str
    kind: str  # across or through
    nodes: tuple[str, str]
    default: Value
    unit: str
    origin: str
    doc: str = ""
    signal: tuple[tuple[float, ...], tuple[float, ...]] | None = None


@dataclass(frozen=True)
class Parameter:
    name: str
    value: Value
    origin: str
    doc: str = ""


@dataclass(frozen=True)
class Transient:
    """The netlist's `.tran`: its step and end time, and whether it starts from the initial values."""

    step: float
    end: float
    from_initial_values: bool


@dataclass(frozen=True)
class Circuit:
    name: str
    title: str
    file: str
    format: str  # "SPICE netlist" or "POG Modeler scheme"
    parameters: tuple[Parameter, ...]
    sources: tuple[Source, ...]
    parts: tuple[Part, ...]
    notes: tuple[str, ...] = ()
    transient: Transient | None = None
    transfer: tuple[str, str] | None = None  # POG Modeler's Hs_In, Hs_Out
    command: tuple[str, ...] = ()  # the command line that imports it again


_NOT_NAME = re.compile(r"[^A-Za-z0-9_]+")


def _taken() -> frozenset[str]:
    return frozenset(KEYWORDS) | _BUILT_INS | frozenset(reserved_names())


class Names:
    """Identifiers for a file's names: each foreign name (any text) becomes one identifier of its own,
    the same every time it is asked for, never a keyword, a built-in or a reserved word, never another's."""

    def __init__(self, case_sensitive: bool = False, words: bool = True) -> None:
        self.case_sensitive = case_sensitive
        self.given: dict[str, str] = {}
        self.used: set[str] = set()
        self.taken = _taken() if words else frozenset()
        self.words = words

    def key(self, name: str) -> str:
        return name if self.case_sensitive else name.lower()

    def find(self, name: str) -> str | None:
        """The identifier already given to `name`, without giving one."""
        return self.given.get(self.key(name))

    def identifier(self, name: str, prefix: str = "n") -> str:
        key = self.key(name)
        if key in self.given:
            return self.given[key]
        stem = _NOT_NAME.sub("_", name).strip("_")[:60] or prefix
        if stem[0].isdigit():
            stem = f"{prefix}{stem}"
        if stem in self.taken or (self.words and stem.lower() in KEYWORDS):
            stem += "_"
        chosen, count = stem, 1
        while chosen in self.used:
            count += 1
            chosen = f"{stem}_{count}"
        self.used.add(chosen)
        self.given[key] = chosen
        return chosen


def node_text(name: str, names: Names) -> str:
    """A node as a terminal: `0` for the reference, anything else an identifier (`1` is `n1`)."""
    if name == "0":
        return "0"
    return names.identifier(name, "n")


def pog_string(text: str) -> str:
    """A doc string: one line, control characters shown, `\\` and `"` escaped, so nothing in it ends it."""
    shown = visible(" ".join(text.split()))[:300]  # backslashes doubled, control characters written out
    return '"' + shown.replace('"', '\\"') + '"'


def comment_text(text: str) -> str:
    """Text for a `#` comment: one line, control characters shown."""
    return visible(" ".join(text.split()))[:300]


def _arguments(part: Part) -> str:
    written = [value.pog() if keyword is None else f"{keyword} = {value.pog()}" for keyword, value in part.args]
    return ", ".join(written)


def _signal_note(circuit: Circuit, signals_file: str | None) -> list[str]:
    lines: list[str] = []
    run = circuit.transient
    if run is not None:
        command = f"pogc simulate {circuit.name}.pog --t-end {run.end!r} --dt {run.step!r}"
        varying = [s for s in circuit.sources if s.signal is not None]
        for column, source in enumerate(varying, start=2):
            command += f" --input '{source.name}=csv({signals_file}, {column})'"
        lines.append(f"# The netlist's transient, as pogc runs it: {command}")
        if not run.from_initial_values:
            lines.append("# (ngspice starts a `.tran` without `uic` from the DC operating point; pogc starts from "
                         "the elements' initial values, as `uic` does.)")
    return lines


def pog_text(circuit: Circuit, signals_file: str | None = None) -> str:
    """The circuit as a `.pog` model with one network, laid out by `pogc fmt`."""
    lines = [f"# {output_banner(list(circuit.command))}",
             f"# Imported from {comment_text(circuit.file)} ({circuit.format}); each element's comment names the "
             "line it was read from."]
    lines += [f"# {comment_text(note)}" for note in circuit.notes]
    lines += _signal_note(circuit, signals_file)
    if circuit.transfer is not None:
        lines.append(f"# The scheme asks for the transfer function from {circuit.transfer[0]} to "
                     f"{circuit.transfer[1]}.")
    lines += ["", f"model {circuit.name} {pog_string(circuit.title or circuit.name)}", ""]
    for parameter in circuit.parameters:
        doc = f" {pog_string(parameter.doc)}" if parameter.doc else ""
        lines.append(f"param {parameter.name} = {parameter.value.pog()}{doc}  # {parameter.origin}")
    if circuit.parameters:
        lines.append("")
    for source in circuit.sources:
        doc = f" {pog_string(source.doc)}" if source.doc else ""
        lines.append(f"input {source.name}: {source.kind} = {source.default.pog()}{doc}  # {source.origin}")
    if circuit.sources:
        lines.append("")
    lines.append(f"network {circuit.name} {{")
    items: list[tuple[str, str]] = []
    for source in circuit.sources:
        items.append((f"{source.name} ({source.nodes[0]}, {source.nodes[1]})", source.origin))
    for part in circuit.parts:
        ports = " ".join(f"({p}, {q})" for p, q in part.ports)
        unit = f" [{part.unit}]" if part.unit else ""
        doc = f" {pog_string(part.doc)}" if part.doc else ""
        items.append((f"{part.name}: {part.kind}({_arguments(part)}) {ports}{unit}{doc}", part.origin))
    lines += [f"    {text}  # {origin}" for text, origin in items]
    lines.append("}")
    text = "\n".join(lines) + "\n"
    return format_source(text, f"{circuit.name}.pog", fitting(text))  # pogc's own text, as large as the netlist


def signals_csv(circuit: Circuit) -> str | None:
    """The time-varying sources as one CSV table (time, then a column each), at the union of their points:
    each is piecewise linear, so its value between the points is what the table interpolates."""
    varying = [s for s in circuit.sources if s.signal is not None]
    if not varying:
        return None
    times = sorted({t for s in varying for t in s.signal[0]})  # type: ignore[index]
    header = "time," + ",".join(s.name for s in varying)
    rows = [f"# {output_banner(list(circuit.command))}", header]
    for time in times:
        rows.append(",".join([repr(time)] + [repr(_at(s.signal, time)) for s in varying]))  # type: ignore[arg-type]
    return "\n".join(rows) + "\n"


def _at(signal: tuple[tuple[float, ...], tuple[float, ...]], time: float) -> float:
    times, values = signal
    k = bisect.bisect_left(times, time)
    if k == 0:
        return values[0]
    if k == len(times):
        return values[-1]
    t0, t1 = times[k - 1], times[k]
    return values[k] if t1 == t0 else values[k - 1] + (values[k] - values[k - 1]) * (time - t0) / (t1 - t0)
