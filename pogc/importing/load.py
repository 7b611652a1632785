"""An import from a file: it is read (bounded, a regular file, UTF-8), its format told from its name and
its lines, and its circuit written as `.pog` text (with the signals of its sources, if any vary)."""

from __future__ import annotations

import os
import re
import stat
from dataclasses import dataclass
from pathlib import Path

from pogc.ground.diagnostics import Diagnostic, PogError, shown_path
from pogc.ground.limits import DEFAULT_LIMITS, Limits, hint
from pogc.importing.circuit import Circuit, pog_text, signals_csv
from pogc.importing.modeler import read_scheme
from pogc.importing.spice import read_netlist

FORMATS = ("spice", "pog-modeler")
SPICE_SUFFIXES = frozenset({".cir", ".net", ".sp", ".spi", ".spice", ".ckt", ".netlist", ".inc", ".sub"})
_MODELER_LINE = re.compile(r"\s*(\*\*|--|CB|[emri][A-Z]|mV|mF)\s*,")


@dataclass(frozen=True)
class Imported:
    """What an import gives: the circuit read, the `.pog` text, the signals' CSV (or None) and the texts of
    the files read (for the messages' snippets)."""

    circuit: Circuit
    text: str
    signals: str | None
    signals_file: str | None
    sources: dict[str, str]


def _read(path: Path, limits: Limits) -> str:
    shown = shown_path(path)
    try:
        mode = os.stat(path).st_mode
        if not stat.S_ISREG(mode):
            raise PogError([Diagnostic("P501", f"cannot read `{shown}`: it is not a regular file", None,
                                       hints=("name a netlist or scheme file",))])
        with open(path, "rb") as stream:
            data = stream.read(limits.source_size + 1)
    except OSError as error:
        raise PogError([Diagnostic("P501", f"cannot read `{shown}`: {error.strerror or error}", None,
                                   hints=("check the path",))]) from None
    if len(data) > limits.source_size:
        raise PogError([Diagnostic("P601", f"`{shown}` is larger than the limit of {limits.source_size:_} bytes",
                                   None, hints=(hint("source_size"),))])
    try:
        return data.decode("utf-8").removeprefix("\ufeff")
    except UnicodeDecodeError:
        try:
            return data.decode("latin-1")  # LTspice and older tools write Latin-1 (`µ`); every byte is a character
        except UnicodeDecodeError:  # pragma: no cover - latin-1 decodes every byte
            raise PogError([Diagnostic("P501", f"cannot read `{shown}`: not text", None)]) from None


def guess_format(path: Path, text: str) -> str:
    """`spice` or `pog-modeler`, from the file's name and then its lines; P812 when neither is clear."""
    if path.suffix.lower() in SPICE_SUFFIXES:
        return "spice"
    lines = [line for line in text.split("\n")[:200] if line.strip()]
    modeler = sum(1 for line in lines if _MODELER_LINE.match(line))
    if lines and modeler >= max(1, len(lines) // 2):
        return "pog-modeler"
    if any(line.lstrip()[:1].lower() in "rlcvikx." for line in lines[1:]):
        return "spice"
    raise PogError([Diagnostic("P812", f"cannot tell what `{shown_path(path)}` is", None,
                               hints=("say it with `--from spice` (a netlist) or `--from pog-modeler` (a POG "
                                      "Modeler scheme)",))])


def import_file(path: str | Path, fmt: str | None = None, limits: Limits = DEFAULT_LIMITS,
                root: str | Path | None = None, signals_name: str | None = None) -> Imported:
    """The `.pog` text of a netlist or a POG Modeler scheme.  `signals_name`: the file the varying sources'
    CSV is to be written to, named in the text's run command (by default `NAME.signals.csv`)."""
    path = Path(path)
    text = _read(path, limits)
    chosen = fmt or guess_format(path, text)
    shown = shown_path(path)
    if chosen == "spice":
        circuit, sources = read_netlist(path, text, shown, limits, Path(root) if root else None,
                                        lambda found: _read(found, limits))
    elif chosen == "pog-modeler":
        circuit, sources = read_scheme(path, text, shown, limits)
    else:
        raise PogError([Diagnostic("P502", f"`{chosen}` is not a format pogc imports", None,
                                   hints=("the formats are " + ", ".join(FORMATS),))])
    signals = signals_csv(circuit)
    signals_file = (signals_name or f"{circuit.name}.signals.csv") if signals is not None else None
    return Imported(circuit, pog_text(circuit, signals_file), signals, signals_file, sources)
