"""`pogc fmt`: a model file in its one canonical layout (docs/formatting.md).

A stage from source text to source text, over the tokens the parser reads
(`syntax.tokens`: the contextual lexer's, so a unit `[mH]` and a matrix's `[`
are apart) and the text between them, which holds only spaces, comments and
line continuations.  Nothing a token says changes: the layout is the spaces
between tokens, the indentation, the blank lines and the columns of runs of
declarations.  `format_source` checks that the formatted text parses to the
same tokens before it returns it, so a bug here is an error, never a changed
model.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from lark import Token

from pogc.ground.diagnostics import Diagnostic, PogError
from pogc.ground.limits import DEFAULT_LIMITS, Limits, fitting
from pogc.source.syntax import tokens as lex

INDENT = "    "
# the width the formatter keeps its own layout within: the code of a line, before its doc string and comment
# (an author's text, never broken)
WIDTH = 100
_OPEN = {"LPAR": "RPAR", "LSQB": "RSQB", "LBRACE": "RBRACE"}
_CLOSE = set(_OPEN.values())
# keywords written as words; a word after one of these and before `(` keeps its space (`section (1)`)
_KEYWORDS = frozenset({"MODEL", "DIM", "PARAM", "INPUT", "OUTPUT", "LET", "FN", "ANALOGY", "BLOCK", "CHAIN",
                       "SECTION", "IMPORT", "AS", "SUBSYSTEM", "PORT", "END", "AND", "OR", "NOT", "FOR", "IN",
                       "NETWORK", "NODE"})
_BINARY = frozenset({"PLUS", "MINUS", "STAR", "SLASH", "EQUAL", "COMPARE", "__ANON_0", "__ANON_1", "AND", "OR"})
# after these a `+` or `-` is a sign, not an operator
_BEFORE_SIGN = _BINARY | {"LPAR", "LSQB", "LBRACE", "COMMA", "SEMICOLON", "COLON", "CIRCUMFLEX", "NOT", "IN"}
# declarations whose runs of one-line statements are set in columns
_ALIGNED = frozenset({"DIM", "PARAM", "INPUT", "OUTPUT", "LET", "BLOCK", "PORT", "SECTION"})
_COMMENT = re.compile(r"#[^\n]*")


@dataclass
class _Line:
    """One line of output: its indent level's text and its tokens, or a comment or a blank line."""

    indent: str
    tokens: list[Token] = field(default_factory=list)
    text: str = ""  # the rendered tokens (a comment line: the comment)
    comment: str = ""  # a comment after the tokens
    single: bool = False  # the whole statement is on this line


def format_source(text: str, file: str = "<string>", limits: Limits = DEFAULT_LIMITS) -> str:
    """`text` in the canonical layout; raises `PogError` (the syntax errors, a limit passed) for a text that does
    not parse under `limits`."""
    found = lex(text, file, limits)
    broken = _break_long_statements(text, found)
    if broken != text:
        text, relexed = broken, lex(broken, file, fitting(broken, limits))
    else:
        relexed = found
    lines = _lines(text, relexed)
    _align(lines)
    result = _join(lines)
    # a bug of this module, never a changed model
    if _signature(lex(result, file, fitting(result, limits))) != _signature(found):
        raise PogError([Diagnostic("P901", "pogc fmt would change the meaning of this file; it is left as it is",
                                   None, hints=("report this as a bug of pogc fmt, with the file",))])
    return result


def _break_long_statements(text: str, found: list[Token]) -> str:
    """`text` with line breaks after the commas of one argument list in each statement that is on one line and
    whose code, laid out alone, passes `WIDTH`, where that brings each of its lines within it: the layout then
    keeps those breaks, so formatting again changes nothing."""
    cuts: list[int] = []
    index = depth = 0
    while index < len(found):
        end = _statement_end(found, index)
        block = found[index:end]
        if block and block[0].type == "END":
            depth = max(0, depth - 1)
        if block and all(token.type != "_NL" for token in block) and not _continued(text, block):
            cuts.extend(_cuts(block[:-1] if block[-1].type == "STRING" else block, len(INDENT) * depth))
        if block and block[0].type == "SUBSYSTEM":
            depth += 1
        index = end + 1
    for cut in sorted(cuts, reverse=True):
        text = text[:cut] + "\n" + text[cut:]
    return text


def _continued(text: str, block: list[Token]) -> bool:
    """A backslash continuation between two of the statement's tokens."""
    return any("\\" in text[_end(a):_start(b)] for a, b in zip(block, block[1:]))


def _cuts(code: list[Token], indent: int) -> list[int]:
    """Where to break a one-line statement's `code` (source offsets after commas): the widest argument list
    whose commas, broken, bring every line within `WIDTH`; none when the line fits or no list does."""
    columns: list[int] = []
    rendered = _render(code, indent, [], 0, None, bool(code) and code[0].type == "CHAIN", columns=columns)
    if indent + len(rendered) <= WIDTH:
        return []
    line_end = indent + len(rendered)
    for opening, commas in _argument_lists(code, columns)[:64]:
        continuation = columns[opening] + 1
        # the first line ends after the first comma; each next one starts under the bracket
        ends = [columns[k] + 1 for k in commas] + [line_end]
        widths = [ends[0]] + [continuation + end - columns[k + 1] for k, end in zip(commas, ends[1:])]
        if max(widths) <= WIDTH:
            return [_end(code[k]) for k in commas]
    return []


def _argument_lists(code: list[Token], columns: list[int]) -> list[tuple[int, list[int]]]:
    """Each bracket holding commas directly: its index and theirs, widest first; a matrix with rows is cut at
    its semicolons only, a row to a line."""
    stack: list[tuple[int, list[int], list[int]]] = []
    found: list[tuple[int, int, list[int]]] = []
    for k, token in enumerate(code):
        if token.type in _OPEN:
            stack.append((k, [], []))
        elif token.type in _CLOSE and stack:
            opening, commas, semicolons = stack.pop()
            if commas or semicolons:
                found.append((columns[opening] - columns[k], opening, semicolons or commas))
        elif token.type in ("COMMA", "SEMICOLON") and stack and k + 1 < len(code):
            _, commas, semicolons = stack[-1]
            (commas if token.type == "COMMA" else semicolons).append(k)
    return [(opening, commas) for _, opening, commas in sorted(found, key=lambda item: (item[0], item[1]))]


def _start(token: Token) -> int:
    return token.start_pos or 0


def _end(token: Token) -> int:
    return token.end_pos or 0


def _signature(found: list[Token]) -> list[tuple[str, str]]:
    return [(t.type, t.value) for t in found if t.type != "_NL"]


def _gap_comments(gap: str) -> list[str]:
    return _COMMENT.findall(gap)


def _lines(text: str, found: list[Token]) -> list[_Line]:
    """The output lines: statements split where their text has line breaks inside brackets, comments and
    blank lines between them (at most one blank line in a row), each statement's depth of `subsystem`."""
    lines: list[_Line] = []
    depth = 0  # inside a subsystem
    previous_end = 0
    pending_blank = False

    def gap_before(token: Token) -> str:
        return text[previous_end:_start(token)]

    def flush_comments(gap: str, indent: str) -> None:
        """Comments in a gap between statements, each on its own line; blank lines kept (at most one)."""
        nonlocal pending_blank
        for piece in re.split(r"(#[^\n]*)", gap):
            if piece.startswith("#"):
                if pending_blank and lines:
                    lines.append(_Line(indent))
                pending_blank = False
                lines.append(_Line(indent, text=piece))
            elif piece.count("\n") >= 2:
                pending_blank = True

    index = 0
    while index < len(found):
        token = found[index]
        gap = gap_before(token)
        if token.type == "_NL":  # an empty line, or one of comments only
            flush_comments(gap + token.value, INDENT * depth)
            previous_end = _end(token)
            index += 1
            continue
        flush_comments(gap, INDENT * depth)
        if token.type == "END":
            depth = max(0, depth - 1)
        if pending_blank and lines:
            lines.append(_Line(INDENT * depth))
        pending_blank = False
        statement_end = _statement_end(found, index)
        block = found[index:statement_end]
        rendered = _statement(text, block, INDENT * depth, previous_end)
        lines.extend(rendered)
        if token.type == "SUBSYSTEM":
            depth += 1
        previous_end = _end(block[-1])
        index = statement_end
        # the statement's own end of line, and the comment on it
        if index < len(found) and found[index].type == "_NL":
            trailing = _gap_comments(text[previous_end:_start(found[index])])
            if trailing:
                rendered[-1].comment = trailing[0]
            rest = found[index].value
            previous_end = _end(found[index])
            if rest.count("\n") >= 2:
                pending_blank = True
            index += 1
    tail = _gap_comments(text[previous_end:])
    for comment in tail:
        lines.append(_Line(INDENT * depth, text=comment))
    while lines and not lines[-1].text and not lines[-1].tokens:
        lines.pop()
    return lines


def _statement_end(found: list[Token], start: int) -> int:
    """The index of the newline that ends the statement starting at `start` (outside any bracket)."""
    depth = 0
    for k in range(start, len(found)):
        kind = found[k].type
        if kind in _OPEN:
            depth += 1
        elif kind in _CLOSE:
            depth -= 1
        elif kind == "_NL" and depth <= 0:
            return k
    return len(found)


def _statement(text: str, block: list[Token], indent: str, start: int) -> list[_Line]:
    """A statement's lines: one per line of its text (breaks inside brackets are kept, and a backslash
    continuation), each indented under the bracket it continues."""
    physical: list[tuple[list[Token], list[str]]] = [([], [])]  # tokens, and comments, of each line
    continued: set[int] = set()  # the lines that end in a backslash
    blank_after: set[int] = set()  # inside a network: the lines a blank line follows (at most one is kept)
    network = bool(block) and block[0].type == "NETWORK"
    previous_end = start
    for token in block:
        gap = text[previous_end:_start(token)]
        if token.type == "_NL":
            physical[-1][1].extend(_gap_comments(gap))
            if network and (token.value.count("\n") >= 2 or re.search(r"\n[ \t]*\n", gap + token.value)):
                blank_after.add(len(physical) - 1)
            physical.append(([], []))
        else:
            if "\\" in gap and "\n" in gap:  # a line continuation outside brackets
                physical[-1][1].extend(_gap_comments(gap))
                continued.add(len(physical) - 1)
                physical.append(([], []))
            physical[-1][0].append(token)
        previous_end = _end(token)
    lines: list[_Line] = []
    opened: list[tuple[int, bool, int]] = []  # per open bracket: its column's continuation, hanging, line
    before: Token | None = None  # the statement's last token so far (a comment line between has none)
    for row, (line_tokens, comments) in enumerate(physical):
        if not line_tokens:
            for comment in comments:  # a comment on a line of its own inside brackets
                lines.append(_Line(_continuation(indent, opened), text=comment))
            continue
        if row == 0:
            prefix = indent
        elif line_tokens[0].type in _CLOSE and opened:
            prefix = lines[opened[-1][2]].indent if opened[-1][2] < len(lines) else indent
        else:
            prefix = _continuation(indent, opened)
        rendered = _render(line_tokens, len(prefix), opened, len(lines), before, in_chain=block[0].type == "CHAIN",
                           in_network=network)
        line = _Line(prefix, line_tokens, rendered + (" \\" if row in continued else ""))
        if comments:
            line.comment = comments[0]
            extra = comments[1:]
        else:
            extra = []
        lines.append(line)
        before = line_tokens[-1]
        for comment in extra:
            lines.append(_Line(_continuation(indent, opened), text=comment))
        if row in blank_after and row + 1 < len(physical) and physical[row + 1][0] \
                and physical[row + 1][0][0].type != "RBRACE":
            lines.append(_Line(""))
        # a bracket opened last on its line hangs: the next line is indented one level deeper
        opened[:] = [(column, hanging or (k == len(opened) - 1 and line_tokens[-1].type in _OPEN), where)
                     for k, (column, hanging, where) in enumerate(opened)]
    if len(lines) == 1:
        lines[0].single = True
    elif network:
        _network_columns(lines)
    elif block[0].type in _ALIGNED and block[-1].type == "STRING" and lines[-1].tokens:
        lines[-1].text = lines[-1].text[:-len(block[-1].value)] + " " + block[-1].value  # a doc: two spaces
    return lines


def _network_cells(found: list[Token]) -> tuple[str, str, str, str, str] | None:
    """(head, element, nodes, unit, doc) of one network item on one line, each rendered; None for a line that
    is not one whole item (an item over several lines, the closing brace)."""
    if not found or found[0].type not in ("NAME", "NODE"):
        return None
    end = len(found)
    doc = unit = ""
    if found[end - 1].type == "STRING":
        doc, end = found[end - 1].value, end - 1
    if end and found[end - 1].type == "UNIT":
        unit, end = found[end - 1].value, end - 1
    depth, colon = 0, None
    for k, token in enumerate(found[:end]):
        depth += token.type in _OPEN
        depth -= token.type in _CLOSE
        if depth < 0:
            return None
        if depth == 0 and token.type == "COLON" and colon is None:
            colon = k
    if depth != 0:
        return None
    if found[0].type == "NODE":
        return _render(found[:end], 0, [], 0, None, False), "", "", unit, doc
    if colon is None:  # a source: NAME (P, Q)
        return found[0].value, "", _render(found[1:end], 0, [], 0, None, True), unit, doc
    close = colon + 2  # the kind's `(` ... `)`
    depth = 0
    for k in range(colon + 1, end):
        depth += found[k].type in _OPEN
        depth -= found[k].type in _CLOSE
        if depth == 0 and found[k].type == "RPAR":
            close = k + 1
            break
    head = _render(found[:colon + 1], 0, [], 0, None, False)
    element = _render(found[colon + 1:close], 0, [], 0, found[colon], False)
    return head, element, _render(found[close:end], 0, [], 0, None, True), unit, doc


def _network_columns(lines: list[_Line]) -> None:
    """The items of a network set in columns (name, element, nodes, unit, doc), run by run between blank
    lines, as the declarations of a file are."""
    runs: list[list[tuple[_Line, tuple[str, str, str, str, str]]]] = [[]]
    for line in lines:
        cells = _network_cells(line.tokens) if line.tokens else None
        if cells is None:
            if not line.tokens and not line.text or line.tokens:
                runs.append([])
            continue
        runs[-1].append((line, cells))
    for run in runs:
        if not run:
            continue
        head_width = max(len(cells[0]) for _, cells in run)
        element_width = max(len(cells[1]) for _, cells in run)
        nodes_width = max(len(cells[2]) for _, cells in run)
        first = []
        for _, (head, element, nodes, _, _) in run:
            text = head.ljust(head_width)
            if element_width:
                text += " " + element.ljust(element_width)
            if nodes_width:
                text += " " + nodes.ljust(nodes_width)
            first.append(text.rstrip())
        unit_column = max((len(text) for text, (_, cells) in zip(first, run) if cells[3]), default=0)
        second = [text.ljust(unit_column) + " " + cells[3] if cells[3] else text
                  for text, (_, cells) in zip(first, run)]
        doc_column = max((len(text) for text, (_, cells) in zip(second, run) if cells[4]), default=0)
        for (line, cells), text in zip(run, second):
            line.text = text.ljust(doc_column) + "  " + cells[4] if cells[4] else text


def _continuation(indent: str, opened: list[tuple[int, bool, int]]) -> str:
    if not opened:
        return indent + INDENT
    column, hanging, _ = opened[-1]
    if hanging:
        return indent + INDENT * sum(1 for _ in opened)
    return " " * column


def _render(line_tokens: list[Token], column: int, opened: list, line_index: int, before: Token | None,
            in_chain: bool, in_network: bool = False, columns: list[int] | None = None) -> str:
    """The tokens of one line with the canonical spaces; `opened` tracks the brackets open at its end (with
    the column a continuation inside each would start at); `before` is the statement's token before the line
    (a `-` that starts a continuation line after an operand is an operator, not a sign)."""
    parts: list[str] = []
    previous: Token | None = None
    after_sign = False
    position = column
    for token in line_tokens:
        sign = token.type in ("PLUS", "MINUS") and _is_sign(previous if previous is not None else before)
        if previous is None:
            space = ""
        elif after_sign:
            space = ""
        elif sign:
            space = "" if previous.type in ("LPAR", "LSQB") else " "
        elif in_network and token.type == "LPAR" and previous.type == "NAME" and len(opened) == 1 \
                and (len(parts) < 2 or line_tokens[len(parts) - 2].type != "COLON"):
            space = " "  # a source's nodes, `V (a, 0)`, against an element's kind, `R1: resistor(`
        else:
            space = _space(previous, token, in_chain)
        parts.append(space + token.value)
        if columns is not None:
            columns.append(position + len(space))
        position += len(space) + len(token.value)
        if token.type in _OPEN:
            opened.append((position + (1 if token.type == "LBRACE" else 0), False, line_index))
        elif token.type in _CLOSE and opened:
            opened.pop()
        previous, after_sign = token, sign
    return "".join(parts)


def _is_sign(previous: Token | None) -> bool:
    """A `+` or `-` after this is a sign (`-x`, `= -5`, `<- -tau`), not an operator."""
    return previous is None or previous.type in _BEFORE_SIGN or previous.type in _KEYWORDS


def _space(previous: Token, token: Token, in_chain: bool) -> str:
    kind, last = token.type, previous.type
    if last == "LBRACE" or kind == "RBRACE":
        return " "
    if last in ("LPAR", "LSQB") or kind in ("RPAR", "RSQB", "COMMA", "SEMICOLON", "COLON", "QUOTE"):
        return ""
    if last in ("COMMA", "SEMICOLON", "COLON"):
        return " "
    if kind == "CIRCUMFLEX" or last == "CIRCUMFLEX":
        return ""
    if kind in _BINARY or last in _BINARY:
        return " "
    if kind == "LPAR":
        # a call or a block kind reads `f(`; a chain's section `(1)` and a keyword's `section (1)` a space
        return " " if in_chain or last in _KEYWORDS or last in ("NUMBER", "RPAR", "STRING", "UNIT") else ""
    if kind == "LSQB":
        return "" if last in ("NAME", "RSQB", "RPAR") else " "
    return " "


def _align(lines: list[_Line]) -> None:
    """Runs of one-line declarations of one kind, not parted by a blank line or another statement (comment
    lines do not part them), set in columns: what follows the head (`param R:`, `let x`), the unit, the
    doc string."""
    run: list[_Line] = []

    def close() -> None:
        if run:
            _columns(run)
        run.clear()

    for line in lines:
        if line.tokens and line.single and line.tokens[0].type in _ALIGNED:
            if run and (run[0].tokens[0].type != line.tokens[0].type or run[0].indent != line.indent):
                close()
            run.append(line)
        elif line.tokens or not line.text:  # another statement, or a blank line
            close()
    close()


def _cells(line: _Line) -> tuple[str, str, str, str]:
    """(head, body, unit, doc) of a one-line declaration, each rendered."""
    found = line.tokens
    end = len(found)
    doc = unit = ""
    if end and found[end - 1].type == "STRING":
        doc = found[end - 1].value
        end -= 1
    if end and found[end - 1].type == "UNIT" and found[0].type != "SECTION":
        unit = found[end - 1].value
        end -= 1
    split = _head_end(found[:end])
    head = _render(found[:split], 0, [], 0, None, False)
    body = _render(found[split:end], 0, [], 0, found[split - 1] if split else None, False) if split < end else ""
    return head, body, unit, doc


def _head_end(found: list[Token]) -> int:
    """Where the head of a declaration ends: after its `:` (param, input, block) or before its `=`."""
    kind = found[0].type if found else ""
    if kind in ("PORT", "SECTION"):
        return len(found)
    depth = 0
    for k, token in enumerate(found):
        if token.type in _OPEN:
            depth += 1
        elif token.type in _CLOSE:
            depth -= 1
        elif depth == 0 and token.type == "COLON" and kind in ("PARAM", "INPUT", "BLOCK"):
            return k + 1
        elif depth == 0 and token.type == "EQUAL":
            return k
    return len(found)


def _columns(run: list[_Line]) -> None:
    """The run's declarations in columns, but for the widest ones, set alone, where the columns would carry a
    line's code (all before its doc string) past `WIDTH`."""
    cells = [_cells(line) for line in run]
    indent = len(run[0].indent)
    by_width = sorted(range(len(run)), key=lambda k: (-len(" ".join(filter(None, cells[k][:3]))), k))

    def fits(skipped: int) -> bool:
        kept = sorted(by_width[skipped:])
        return all(indent + width <= WIDTH for width in _laid_out([cells[k] for k in kept])[1])

    low, high = 0, len(run)  # the fewest set alone for the rest to fit: fitting only gets easier with fewer
    while low < high:
        middle = (low + high) // 2
        low, high = (low, middle) if fits(middle) else (middle + 1, high)
    kept = sorted(by_width[low:])
    for k, text in zip(kept, _laid_out([cells[k] for k in kept])[0]):
        run[k].text = text
    for k in by_width[:low]:
        run[k].text = _laid_out([cells[k]])[0][0]


def _laid_out(cells: list[tuple[str, str, str, str]]) -> tuple[list[str], list[int]]:
    """The lines of declarations set in columns, and the width of each one's code (to its doc string)."""
    if not cells:
        return [], []
    width = max(len(head) for head, body, _, _ in cells if body) if any(body for _, body, _, _ in cells) else 0
    first = [head.ljust(width) + " " + body if body else head for head, body, _, _ in cells]
    unit_column = max((len(text) for text, (_, _, unit, _) in zip(first, cells) if unit), default=0)
    second = [text.ljust(unit_column) + " " + unit if unit else text for text, (_, _, unit, _) in zip(first, cells)]
    doc_column = max((len(text) for text, (_, _, _, doc) in zip(second, cells) if doc), default=0)
    texts = [text.ljust(doc_column) + "  " + doc if doc else text for text, (_, _, _, doc) in zip(second, cells)]
    return texts, [doc_column if doc else len(text) for text, (_, _, _, doc) in zip(second, cells)]


def _join(lines: list[_Line]) -> str:
    out = []
    for line in lines:
        if not line.tokens and not line.text:
            out.append("")
            continue
        text = line.indent + line.text
        if line.comment:
            text += "  " + line.comment
        out.append(text.rstrip())
    return "\n".join(out) + "\n" if out else ""
