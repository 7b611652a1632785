"""`pogc import FILE [--from spice|pog-modeler] [-o MODEL.pog]`: a SPICE netlist or a POG Modeler scheme
written as a `.pog` network (docs/importing.md).

The text is compiled before anything is written, so a circuit that is not a POG (dependent stores, a
floating node) is refused with nothing written; the `.pog` and the signals' CSV are written together, and
neither replaces a file pogc did not write."""

from __future__ import annotations

import argparse
import re
import sys
from dataclasses import replace
from pathlib import Path

from pogc.compiler.pipeline import compile_source
from pogc.front.commands.invocation import Invocation
from pogc.ground.diagnostics import PogError, Span, terminal_text
from pogc.ground.writer import STDOUT, check_output, usable, write_output
from pogc.importing.load import FORMATS, import_file

DESCRIPTION = ("Read a SPICE netlist (ngspice, LTspice, a KiCad export) or a POG Modeler scheme and write it as "
               "a .pog model with one network: names, values and units kept, each element's source line in a "
               "comment.  Time-varying sources (PULSE, PWL, SIN) are written as a CSV of signals beside it, and the "
               "model's first lines give the `pogc simulate` command of the netlist's `.tran`.")
EPILOG = ("examples:\n  pogc import filter.cir -o filter.pog\n  pogc import motor.txt --from pog-modeler\n"
          "  pogc import filter.cir -o -      # the .pog on standard output")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", metavar="FILE", help="the netlist or scheme")
    parser.add_argument("--from", dest="format", choices=FORMATS, default=None,
                        help="its format (default: from the file's extension and lines)")
    parser.add_argument("-o", "--output", metavar="MODEL.pog", default=None,
                        help="where to write the model (default: NAME.pog beside the file; `-` standard output)")


_ORIGIN = re.compile(r"#\s*(\S+):(\d+)")


def with_origin(diagnostic, shown: str, text: str, sources: dict[str, str]):
    """The diagnostic with a note at the line of the imported file its `.pog` line was read from."""
    span = diagnostic.span
    if span is None or span.file != shown:
        return diagnostic
    lines = text.split("\n")
    found = _ORIGIN.search(lines[span.line - 1]) if 0 < span.line <= len(lines) else None
    if found is None or found.group(1) not in sources:
        return diagnostic
    number = int(found.group(2))
    source_lines = sources[found.group(1)].split("\n")
    width = len(source_lines[number - 1].rstrip()) if number <= len(source_lines) else 1
    note = ("read from this line", Span(found.group(1), number, 1, number, max(width, 1) + 1))
    return replace(diagnostic, notes=(*diagnostic.notes, note))


def run(args, invocation: Invocation) -> int:
    source = Path(args.file)
    to_stdout = args.output == STDOUT
    output = usable(Path(args.output)) if args.output else source.with_suffix(".pog")  # a NUL: P502
    if not to_stdout and output.resolve() == source.resolve():  # a netlist named `x.pog` is never written over
        output = source.with_name(source.name + ".pog")
    signals_path = None if to_stdout else output.with_name(f"{output.stem}.signals.csv")
    imported = import_file(source, args.format, invocation.limits, invocation.root,
                           signals_path.name if signals_path is not None else None)
    invocation.sources.update(imported.sources)
    shown = f"{imported.circuit.name}.pog" if to_stdout else str(output)
    invocation.sources[shown] = imported.text
    try:
        compile_source(imported.text, shown, {}, invocation.limits, invocation.search_path, invocation.root)
    except PogError as error:  # the circuit is not a POG: each problem shown where the file says it too
        raise PogError([with_origin(d, shown, imported.text, imported.sources) for d in error.diagnostics],
                       error.sources) from None
    check_output(output)
    if imported.signals is not None and signals_path is not None:
        check_output(signals_path)
        write_output(signals_path, imported.signals)
    write_output(output, imported.text)
    if not to_stdout:
        print(f"wrote {terminal_text(str(output))}"
              + (f" and {terminal_text(str(signals_path))}" if imported.signals is not None else ""))
        for note in imported.circuit.notes:
            print(f"note: {note}", file=sys.stderr)
    return 0
