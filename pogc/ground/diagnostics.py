"""Positioned diagnostics: the one error currency of every stage.

A stage collects `Diagnostic` records and raises them together as a `PogError`;
the CLI renders them (full, rustc-like, or one line per error) and exits 2.
Error codes are stable and listed once, in `CODES`.
"""

from __future__ import annotations

import json
import unicodedata
from dataclasses import dataclass

# Stable error codes.  P1xx syntax, P2xx names, P3xx structure and
# dimensions, P4xx physics and algebra, P5xx command line and files, P6xx
# limits on the work one model may ask for (pogc.ground.limits), P7xx units, P8xx networks.
CODES: dict[str, str] = {
    "P101": "unexpected token",
    "P102": "unexpected character",
    "P103": "unexpected end of file",
    "P104": "unterminated string",
    "P105": "malformed number",
    "P201": "unknown name",
    "P202": "duplicate name",
    "P203": "invalid or reserved name",
    "P204": "wrong kind of name here",
    "P205": "wrong number of arguments",
    "P206": "unknown block kind or argument",
    "P207": "circular definition",
    "P208": "missing model declaration",
    "P209": "statement out of place (subsystem, port, end, import)",
    "P210": "import cycle or recursive subsystem",
    "P211": "import outside the model's root, or of something that is not a model file",
    "P301": "dimension mismatch",
    "P302": "section not connected on both sides",
    "P303": "block used more than once or never",
    "P304": "invalid dimension",
    "P305": "expression of the wrong shape",
    "P306": "source is not an input",
    "P307": "model stores no energy",
    "P309": "variable kinds contradict",
    "P401": "algebraic loop that cannot be solved",
    "P402": "dependent states",
    "P403": "non-positive energy coefficient, or a stored energy without its energy variable",
    "P404": "a stored energy reads an input or another store's state",
    "P405": "expression cannot be evaluated",
    "P406": "negative dissipation",
    "P407": "algebraic loop through static blocks with a law",
    "P408": "energy coefficient that moves (depends on a state, an input or time)",
    "P501": "cannot read file",
    "P502": "bad command-line value",
    "P503": "unknown name on the command line",
    "P504": "refusing to overwrite a file pogc did not generate",
    "P505": "cannot write file",
    "P506": "bad signal specification",
    "P507": "simulation failed",
    "P508": "a stage or target has no rule for a block kind",
    "P509": "two models of the same name in one command",
    "P510": "simulation reached a value that is not finite",
    "P601": "model file too large",
    "P602": "too many statements",
    "P603": "expression too large",
    "P604": "expression nested too deeply",
    "P605": "number literal with too many digits",
    "P606": "number literal beyond the double range",
    "P607": "exact number too large",
    "P608": "dimension too large",
    "P609": "matrix too large",
    "P610": "too many states",
    "P611": "too many simulation steps, runs, or rows",
    "P612": "signal file too large",
    "P613": "imports nested too deeply",
    "P614": "static network too large to eliminate",
    "P615": "line of an imported file too long",
    "P616": "subcircuits nested or expanded too far",
    "P617": "signal of an imported source with too many points",
    "P701": "unknown or malformed unit",
    "P702": "units disagree",
    "P703": "quantity without a unit (`--units strict`)",
    "P704": "analogy that cannot be read",
    "P705": "unit that cannot be converted where it is written",
    "P801": "network element with both ends on one node",
    "P802": "floating network node",
    "P803": "across sources in a loop",
    "P804": "through source in series with nothing",
    "P805": "network element that must be given an across it cannot have",
    "P806": "a node of several nodes reached by parallel paths",
    "P811": "card or element of an imported file that pogc does not take",
    "P812": "malformed card or value in an imported file",
    "P813": "name an imported card refers to that is not defined",
    "P814": "subcircuit defined or used wrongly (pins, nesting, recursion)",
    "P820": "operation (transform, reduce, invert) on a model it does not take",
    "P821": "result of an operation that the language cannot write",
    "P822": "transformation matrix of the wrong shape or singular",
    "P823": "element that cannot be taken as rigid",
    "P824": "input and output that cannot be inverted",
    "P901": "pogc fmt would change a file's tokens (a bug of the formatter)",
}


@dataclass(frozen=True)
class Span:
    """A region of a source file; lines and columns are 1-based, end exclusive."""

    file: str
    line: int
    column: int
    end_line: int
    end_column: int

    @staticmethod
    def point(file: str, line: int, column: int) -> Span:
        return Span(file, line, column, line, column + 1)


@dataclass(frozen=True)
class Diagnostic:
    """One problem: its code, message and span, a label, hints and notes."""

    code: str
    message: str
    span: Span | None = None
    label: str = ""
    hints: tuple[str, ...] = ()
    notes: tuple[tuple[str, Span], ...] = ()  # secondary locations

    def __post_init__(self) -> None:
        if self.code not in CODES:
            raise ValueError(f"unregistered diagnostic code {self.code}")


class PogError(Exception):
    """Raised by every stage; carries one or more positioned diagnostics."""

    def __init__(self, diagnostics: list[Diagnostic] | tuple[Diagnostic, ...], sources: dict[str, str] | None = None,
                 omitted: int = 0):
        self.diagnostics = tuple(diagnostics)
        self.sources = dict(sources or {})
        self.omitted = omitted  # errors found but not listed (past `--limit errors`)
        super().__init__(self.render_short())

    def __reduce__(self):
        # A process pool or a Dask worker sends an error back pickled; the default rebuilds it from its message.
        return (type(self), (self.diagnostics, self.sources, self.omitted))

    def render_short(self) -> str:
        lines = [render_short(d) for d in self.diagnostics]
        if self.omitted:
            lines.append(f"pogc: {_more(self.omitted)}")
        return "\n".join(lines)

    def render(self, sources: dict[str, str] | None = None) -> str:
        texts = {**self.sources, **(sources or {})}
        return render_all(self.diagnostics, texts, self.omitted)


class DiagnosticSink:
    """Collects diagnostics within one stage and raises them together."""

    def __init__(self) -> None:
        self.items: list[Diagnostic] = []

    def error(self, code: str, message: str, span: Span | None = None, label: str = "",
              hints: tuple[str, ...] | list[str] = (), notes=()) -> None:
        self.items.append(Diagnostic(code, message, span, label, tuple(hints), tuple(notes)))

    def __bool__(self) -> bool:
        return bool(self.items)

    def raise_if_any(self, sources: dict[str, str] | None = None) -> None:
        if self.items:
            raise PogError(sorted_diagnostics(self.items), sources)


def sorted_diagnostics(items) -> list[Diagnostic]:
    def key(d: Diagnostic):
        s = d.span
        return (s is None, s.file if s else "", s.line if s else 0, s.column if s else 0, d.code, d.message)
    unique = list(dict.fromkeys(items))
    return sorted(unique, key=key)


# What a terminal must never be sent from model text: C0 and C1 controls (ESC starts the sequences that retitle,
# clear or recolour it), DEL, format characters (the bidi overrides among them), line and paragraph separators,
# surrogates, private-use and unassigned code points.
NOT_TEXT = frozenset(("Cc", "Cf", "Zl", "Zp", "Cs", "Co", "Cn"))  # also what `registry.visible` escapes


def terminal_text(text: str) -> str:
    """Text as it may be printed: every character that is not text shown as `\\u{1b}`, as rustc does.

    Applied to everything a diagnostic carries (message, label, help, file name) and to the source lines of
    its snippet, in the full, short and JSON forms, so that a model can neither move the cursor, retitle or
    clear the terminal, nor print a line of its own (a newline inside a message is shown too)."""
    if text.isprintable():
        return text
    return "".join(f"\\u{{{ord(c):x}}}" if unicodedata.category(c) in NOT_TEXT else c for c in text)


def _displayed(line: str) -> tuple[str, list[int]]:
    """A source line as shown (tabs as one space, the rest through `terminal_text`) and, for each character
    of the line and one past its end, the column where it is shown, so that the marks stay under it."""
    shown, columns = [], []
    width = 0
    for character in line:
        columns.append(width)
        piece = " " if character == "\t" else terminal_text(character)
        shown.append(piece)
        width += len(piece)
    columns.append(width)
    return "".join(shown), columns


def render_short(d: Diagnostic) -> str:
    message = terminal_text(d.message.replace("`", "'"))
    if d.span is None:
        return f"pogc: error[{d.code}] {message}"
    return f"{terminal_text(d.span.file)}:{d.span.line}:{d.span.column}: error[{d.code}] {message}"


def _underline(span: Span, columns: list[int]) -> tuple[int, int]:
    """Start column (1-based, as shown) and width of the marks under a span on its first line."""
    last = len(columns) - 1  # the column one past the line's end
    first = min(max(span.column, 1) - 1, last)
    end = min(max(span.end_column - 1, first + 1), last) if span.end_line == span.line else last
    start = columns[first]
    return start + 1, max(columns[end] - start, 1) if end > first else 1


def _snippet(labels: list[tuple[Span, str, str]], text: str, gutter: int) -> list[str]:
    """Source lines with their labels drawn under them: `^` for the primary one, `-` for secondary ones.

    Lines far apart are separated by `...`, as rustc does.
    """
    # lines as the parser counts them: at "\n" only (splitlines() would also cut at U+2028 and shift them)
    lines = [line[:-1] if line.endswith("\r") else line for line in text.split("\n")]
    pad = " " * gutter
    out = [f"{pad} |"]
    by_line: dict[int, list[tuple[Span, str, str]]] = {}
    for label in labels:
        by_line.setdefault(label[0].line, []).append(label)
    previous = None
    for number in sorted(by_line):
        if not 1 <= number <= len(lines) + 1:
            continue
        if previous is not None and number == previous + 2:  # one line between: show it rather than `...`
            out.append(f"{previous + 1:>{gutter}} | {_displayed(lines[previous])[0]}")
        elif previous is not None and number > previous + 2:
            out.append("...")
        previous = number
        source_line, columns = _displayed(lines[number - 1] if number <= len(lines) else "")
        labelled = sorted(by_line[number], key=lambda item: item[0].column)
        marks = [_underline(span, columns) for span, _, _ in labelled]
        source_line, marks = _window(source_line, marks)
        out.append(f"{number:>{gutter}} | {source_line}")
        for (_, mark, text_label), (start, width) in zip(labelled, marks):
            shown = f" {terminal_text(text_label)}" if text_label else ""
            out.append(f"{pad} | " + " " * (start - 1) + mark * width + shown)
    return out


# The widest source line a snippet shows; a longer one is cut to a window at its first label, `…` each side.
SNIPPET_WIDTH = 320


def _window(line: str, marks: list[tuple[int, int]]) -> tuple[str, list[tuple[int, int]]]:
    if len(line) <= SNIPPET_WIDTH:
        return line, marks
    first = min(start for start, _ in marks) if marks else 1
    low = max(1, first - 20)  # display columns, 1-based, of the window [low, high)
    high = min(len(line) + 1, low + SNIPPET_WIDTH)
    shift = 1 if low > 1 else 0  # the leading `…`
    shown = ("…" if low > 1 else "") + line[low - 1:high - 1] + ("…" if high <= len(line) else "")
    kept = []
    for start, width in marks:
        begin = min(max(start, low), high - 1)
        end = min(max(start + width, begin + 1), high)
        kept.append((begin - low + 1 + shift, end - begin))
    return shown, kept


def render_full(d: Diagnostic, sources: dict[str, str]) -> str:
    out = [f"error[{d.code}]: {terminal_text(d.message)}"]
    text = sources.get(d.span.file) if d.span is not None else None
    # secondary locations in the same file are drawn in the snippet; others get a snippet of their own
    inline = [(span, "-", note) for note, span in d.notes
              if text is not None and d.span is not None and span.file == d.span.file]
    elsewhere = [(note, span) for note, span in d.notes if (note, span) not in {(n, s) for s, _, n in inline}]
    lines = [d.span.line] if d.span is not None else []
    lines += [span.line for span, _, _ in inline] + [span.line for _, span in elsewhere]
    gutter = " " * len(str(max(lines))) if lines else " "
    if d.span is not None:
        out.append(f"{gutter}--> {terminal_text(d.span.file)}:{d.span.line}:{d.span.column}")
        if text is not None:
            out.extend(_snippet([(d.span, "^", d.label)] + inline, text, len(gutter)))
    for note, span in elsewhere:
        other = sources.get(span.file)
        if other is not None:
            out.append(f"{gutter}::: {terminal_text(span.file)}:{span.line}:{span.column}")
            out.extend(_snippet([(span, "-", note)], other, len(gutter)))
        else:
            where = f"{terminal_text(span.file)}:{span.line}:{span.column}"
            out.append(f"{gutter} = note: {terminal_text(note)} at {where}")
    if d.hints and (inline or any(sources.get(span.file) for _, span in elsewhere) or text is not None):
        out.append(f"{gutter} |")
    for hint in d.hints:
        out.append(f"{gutter} = help: {terminal_text(hint)}")
    return "\n".join(out)


def _more(omitted: int) -> str:
    return (f"and {omitted:_} more error{'s' if omitted != 1 else ''} not shown "
            "(`--limit errors=N` shows more)")


def render_all(diagnostics, sources: dict[str, str], omitted: int = 0) -> str:
    blocks = [render_full(d, sources) for d in diagnostics]
    count = len(diagnostics) + omitted
    summary = "error: 1 error" if count == 1 else f"error: {count:_} errors"
    if omitted:
        summary += f", {_more(omitted)}"
    return "\n\n".join(blocks) + f"\n\n{summary}\n"


def _span_record(span: Span) -> dict:
    return dict(file=terminal_text(span.file), line=span.line, column=span.column, end_line=span.end_line,
                end_column=span.end_column)


def render_json(diagnostics) -> str:
    """One record per diagnostic: code, message, the primary position and label, secondary labels, help."""
    records = []
    for d in diagnostics:
        record: dict = {"code": d.code, "message": terminal_text(d.message)}
        if d.span is not None:
            record.update(_span_record(d.span))
        record["label"] = terminal_text(d.label)
        record["labels"] = [dict(_span_record(span), message=terminal_text(note)) for note, span in d.notes]
        record["help"] = [terminal_text(hint) for hint in d.hints]
        record["hints"] = record["help"]  # the name used before `help`; kept for scripts that read it
        records.append(record)
    return json.dumps(records, indent=2)


def render_as(error: PogError, style: str, sources: dict[str, str] | None = None) -> str:
    """An error as the command line prints it: `json`, `short` (file:line:col) or `full` (with source)."""
    if style == "json":
        return render_json(error.diagnostics) + "\n"
    if style == "short":
        return error.render_short() + "\n"
    return error.render(sources)


def visible(text: str, keep_newlines: bool = False) -> str:
    """Model text made inert on one line (or several, with `keep_newlines`) of any generated file.

    A backslash is doubled, and every control, format (bidi overrides among
    them), line- or paragraph-separator character becomes a `\\xNN` or `\\uXXXX`
    escape written out as text; printable text is unchanged.  Each target adds
    what its own comment or string syntax needs on top.
    """
    out = []
    for character in text:
        if character == "\\":
            out.append("\\\\")
        elif character == "\n" and keep_newlines:
            out.append(character)
        elif unicodedata.category(character) in NOT_TEXT:
            code = ord(character)
            out.append(f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}")
        else:
            out.append(character)
    return "".join(out)


def shown_path(path: object, width: int = 160) -> str:
    """A path as a message names it: a very long one (a 5 000-character argument) is cut in the middle."""
    text = str(path)
    return text if len(text) <= width else text[:width // 2] + "…" + text[-width // 2:]
