"""What the browser playground (web/) shows of a model's text, as JSON for its page.

The page's worker runs this module inside Pyodide, so it imports nothing that
is not pure Python: no NumPy, SciPy, matplotlib (pogc's check, derivation and
code generation need none).  Two calls, so that the page shows the diagnostics
of a keystroke before the derivation's panes are built:

* `check(text)`: pogc's diagnostics (the command line's codes, messages,
  spans, hints and notes, with each span also as UTF-16 offsets into the text,
  which is what an editor in a browser counts in) and the compiled model;
* `views(model)`: the panes of a model that compiled: its state equations as
  LaTeX, its POG scheme as SVG, its energy decomposition as tables, and its
  simulator as the `js` target's ECMAScript module.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import sympy as sp

from pogc.compiler.model import Model
from pogc.compiler.pipeline import check_source
from pogc.ground.diagnostics import Diagnostic, PogError, Span
from pogc.ground.limits import DEFAULT_LIMITS
from pogc.targets import render
from pogc.targets.printers import readable
from pogc.targets.scheme import draw_scheme
from pogc.targets.state_space import to_latex

FILE = "playground.pog"  # the name the page's text goes by in diagnostics and in the generated files


@dataclass(frozen=True)
class Checked:
    """One check of the page's text: its diagnostics as JSON, the model when it compiled."""

    json: str
    model: Model | None


def _offsets(text: str) -> list[int]:
    """The UTF-16 offset of the start of each line (1-based lines: entry 0 is line 1)."""
    starts, offset = [0], 0
    for line in text.splitlines(keepends=True):
        offset += len(line.encode("utf-16-le")) // 2
        starts.append(offset)
    return starts


def _offset(text: str, starts: list[int], line: int, column: int) -> int:
    """The UTF-16 offset of a 1-based line and column (columns count characters), clamped to the text."""
    if line > len(starts) - 1:
        return starts[-1]
    lines = text.splitlines(keepends=True)
    head = lines[line - 1][: max(column - 1, 0)] if line - 1 < len(lines) else ""
    return min(starts[line - 1] + len(head.encode("utf-16-le")) // 2, starts[-1])


def _place(text: str, starts: list[int], span: Span | None) -> dict:
    """Where a span is in the page's text; a span in an imported file (or none) is placed at its start."""
    if span is None or span.file != FILE:
        return {"line": 1, "column": 1, "from": 0, "to": 0, "file": span.file if span else None}
    start = _offset(text, starts, span.line, span.column)
    end = max(_offset(text, starts, span.end_line, span.end_column), start)
    return {"line": span.line, "column": span.column, "from": start, "to": end, "file": None}


def diagnostic_record(text: str, starts: list[int], diagnostic: Diagnostic) -> dict:
    where = _place(text, starts, diagnostic.span)
    message = diagnostic.message
    if where["file"] is not None and diagnostic.span is not None:
        message = f"{where['file']}:{diagnostic.span.line}:{diagnostic.span.column}: {message}"
    return {"code": diagnostic.code, "message": message, "label": diagnostic.label, "hints": list(diagnostic.hints),
            "notes": [{"message": note, **_place(text, starts, span)} for note, span in diagnostic.notes], **where}


def check(text: str) -> Checked:
    """What `pogc check` says of the text (units checked as `pogc check` does), as the page shows it."""
    starts = _offsets(text)
    try:
        found = check_source(text, FILE, None, DEFAULT_LIMITS, units="check")
    except PogError as error:
        records = [diagnostic_record(text, starts, d) for d in error.diagnostics]
        return Checked(json.dumps({"diagnostics": records, "compiled": False, "omitted": error.omitted}), None)
    model = found if isinstance(found, Model) else None
    return Checked(json.dumps({"diagnostics": [], "compiled": model is not None, "omitted": 0}), model)


def _equations(model: Model) -> list[str]:
    """The LaTeX of `pogc derive --format latex`, one display per equation environment, comments dropped."""
    body = "\n".join(line for line in to_latex(model).splitlines() if not line.startswith("%"))
    parts = body.split("\\begin{equation}")
    return [part.replace("\\end{equation}", "").strip() for part in parts if part.strip()]


def _states_of(model: Model) -> dict[sp.Symbol, str]:
    return {symbol: state_block.name for state_block in model.state_blocks
            for symbol in model.block(state_block.name).symbols}


def _energy_tables(model: Model) -> dict:
    """The energy decomposition E = 1/2 x' L x (per store), the power dissipated -x' A_s x term by term, the
    pairs A_w couples, and the power the inputs supply, as rows of readable text."""
    owner = _states_of(model)
    stored: dict[str, list[sp.Expr]] = {b.name: [] for b in model.state_blocks}
    for term in model.energy_terms:
        blocks = sorted({owner[s] for s in term.free_symbols if s in owner}, key=list(stored).index)
        stored[blocks[0] if blocks else model.state_blocks[0].name].append(term)
    states = list(model.space.states)
    names = [str(s) for s in states]
    skew = model.sparse("A_w")
    return {
        "stored": [{"block": name, "doc": model.block(name).doc, "unit": model.block(name).unit,
                    "states": [str(s) for s in model.block(name).symbols], "energy": readable(sp.Add(*terms))}
                   for name, terms in stored.items()],
        "dissipated": [readable(-term) for term in model.dissipation_terms],
        "redistribution": [{"from": names[i], "to": names[j], "coefficient": readable(value)}
                           for i, j, value in skew.nonzeros if i < j],
        "supplied": [readable(term) for term in model.supplied_terms],
    }


def views(model: Model) -> str:
    """The panes of a compiled model, as JSON."""
    files = render(model, "js")
    return json.dumps({
        "name": model.name,
        "doc": model.doc,
        "states": list(model.states),
        "inputs": list(model.inputs),
        "equations": _equations(model),
        "scheme": draw_scheme(model),
        "energy": _energy_tables(model),
        "simulator": files[f"{model.name}.mjs"],
    })


def example_models(folder: Path) -> list[dict]:
    """The shipped models the page offers as examples: name, first line of doc, text."""
    return [{"name": path.stem, "text": path.read_text()} for path in sorted(folder.glob("*.pog"))]
