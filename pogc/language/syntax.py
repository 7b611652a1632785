"""Stage 1, parse: source text -> `ast.Module`, or a `PogError` with every syntax error.

The grammar is `grammars/pog.lark` (LALR, contextual lexer).  Statements end at a
newline; a small post-lexer drops newlines inside brackets so that long chains
and argument lists may span lines.  When the file does not parse, each statement
is parsed again on its own so that all syntax errors are reported, not only the
first.
"""

from __future__ import annotations

import re
from fractions import Fraction
from functools import lru_cache

from lark import Lark, Token, Transformer, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken, VisitError

from ..resources import grammar_text
from . import ast
from .diagnostics import Diagnostic, PogError, Span, sorted_diagnostics

STATEMENT_KEYWORDS = ("model", "dim", "param", "input", "output", "let", "fn", "block", "chain", "section")
KEYWORDS = frozenset(STATEMENT_KEYWORDS + ("for", "in", "range"))

_OPENERS = {"LPAR": "RPAR", "LSQB": "RSQB", "LBRACE": "RBRACE"}
_CLOSERS = {v: k for k, v in _OPENERS.items()}

# What the user sees instead of lark's terminal names.
_FRIENDLY = {
    "NAME": "a name", "NUMBER": "a number", "STRING": "a string", "UNIT": "a unit such as `[Pa]`",
    "_NL": "end of line", "$END": "end of file", "LPAR": "`(`", "RPAR": "`)`", "LSQB": "`[`",
    "RSQB": "`]`", "LBRACE": "`{`", "RBRACE": "`}`", "COMMA": "`,`", "COLON": "`:`",
    "SEMICOLON": "`;`", "EQUAL": "`=`", "PLUS": "`+`", "MINUS": "`-`", "STAR": "`*`",
    "SLASH": "`/`", "CIRCUMFLEX": "`^`", "QUOTE": "`'`", "__ANON_0": "`->`", "__ANON_1": "`<-`",
}


class _BracketPostLexer:
    """Drops newlines inside brackets and remembers the token context for error messages."""

    always_accept = ("_NL",)

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.open_brackets: list[Token] = []
        self.previous: Token | None = None
        self.current: Token | None = None

    def _remember(self, token: Token) -> None:
        self.previous, self.current = self.current, token

    def process(self, stream):
        self.reset()
        last = None
        for token in stream:
            kind = token.type
            if kind in _OPENERS:
                self.open_brackets.append(token)
            elif kind in _CLOSERS and self.open_brackets and self.open_brackets[-1].type == _CLOSERS[kind]:
                self.open_brackets.pop()
            if kind == "_NL" and self.open_brackets:
                continue
            last = token
            self._remember(token)
            yield token
        if last is None or last.type != "_NL":
            end = Token("_NL", "\n")
            if last is not None:
                end.line, end.column = last.end_line, last.end_column
                end.end_line, end.end_column = last.end_line, last.end_column + 1
            self._remember(end)
            yield end


@lru_cache(maxsize=1)
def _parser() -> tuple[Lark, _BracketPostLexer]:
    postlexer = _BracketPostLexer()
    parser = Lark(grammar_text(), parser="lalr", lexer="contextual", postlex=postlexer,
                  propagate_positions=True, maybe_placeholders=True)
    return parser, postlexer


def terminal_names() -> dict[str, str]:
    """Map of the grammar's anonymous terminals, for friendly messages."""
    parser, _ = _parser()
    return {t.name: t.pattern.value for t in parser.terminals}


def _friendly(name: str) -> str:
    if name in _FRIENDLY:
        return _FRIENDLY[name]
    pattern = terminal_names().get(name)
    if isinstance(pattern, str) and not name.startswith("__"):
        return f"`{pattern}`"
    if isinstance(pattern, str):
        return f"`{pattern}`"
    return name.lower()


def _describe_found(token: Token) -> str:
    if token.type == "$END":
        return "end of file"
    if token.type == "_NL":
        return "end of line"
    if token.type == "NAME" and token.value in KEYWORDS:
        return f"keyword `{token.value}`"
    return f"`{token.value}`"


def _expected_list(expected) -> str:
    if {"NAME", "NUMBER", "LPAR"} <= set(expected):
        return "an expression"
    names = sorted({_friendly(e) for e in expected if not e.startswith("__ANON") or e in _FRIENDLY})
    if not names:
        return "something else"
    if len(names) > 6:
        names = names[:6] + ["…"]
    return names[0] if len(names) == 1 else ", ".join(names[:-1]) + " or " + names[-1]


# ---- building the AST ---------------------------------------------------------

def _span(file: str, meta_or_token) -> Span:
    m = meta_or_token
    return Span(file, m.line, m.column, m.end_line, m.end_column)


def _doc(value) -> str:
    return value or ""


def _string_value(token: Token) -> str:
    text = token.value
    if text.startswith('"""'):
        return text[3:-3].strip("\n")
    body = text[1:-1]
    return re.sub(r"\\(.)", lambda m: {"n": "\n", "t": "\t"}.get(m.group(1), m.group(1)), body)


class _MalformedNumber(Exception):
    def __init__(self, token: Token):
        self.token = token


def _binary(op: str):
    def build(self, meta, items):
        return ast.Binary(op, items[0], items[1], self.sp(meta))
    return build


@v_args(meta=True)
class _ToAst(Transformer):
    def __init__(self, file: str):
        super().__init__(visit_tokens=False)
        self.file = file

    def sp(self, m) -> Span:
        return _span(self.file, m)

    def name_of(self, token: Token) -> ast.Name:
        return ast.Name(str(token), _span(self.file, token))

    # top level
    def start(self, meta, items):
        return ast.Module(self.file, tuple(items))

    def doc(self, meta, items):
        return _string_value(items[0])

    def unit(self, meta, items):
        return items[0].value[1:-1].strip()

    def attribute(self, meta, items):
        return self.name_of(items[0])

    def dims(self, meta, items):
        return items[0]

    def model_decl(self, meta, items):
        name, doc = items
        return ast.ModelDecl(self.name_of(name), _doc(doc), self.sp(meta))

    def dim_decl(self, meta, items):
        name, value, doc = items
        return ast.DimDecl(self.name_of(name), value, _doc(doc), self.sp(meta))

    def param_decl(self, meta, items):
        name, attribute, value, unit, doc = items
        return ast.ParamDecl(self.name_of(name), attribute, value, unit or "", _doc(doc), self.sp(meta))

    def input_decl(self, meta, items):
        name, dims, attribute, value, unit, doc = items
        return ast.InputDecl(self.name_of(name), dims, attribute, value, unit or "", _doc(doc), self.sp(meta))

    def output_decl(self, meta, items):
        name, value, unit, doc = items
        return ast.OutputDecl(self.name_of(name), value, unit or "", _doc(doc), self.sp(meta))

    def let_decl(self, meta, items):
        name, value, doc = items
        return ast.LetDecl(self.name_of(name), value, _doc(doc), self.sp(meta))

    def fn_decl(self, meta, items):
        name, *rest = items
        doc = rest.pop()
        body = rest.pop()
        params = tuple(self.name_of(p) for p in rest if p is not None)
        return ast.FnDecl(self.name_of(name), params, body, _doc(doc), self.sp(meta))

    def block_decl(self, meta, items):
        name, dims, kind, *rest = items
        doc = rest.pop()
        unit = rest.pop()
        args = tuple(a for a in rest if a is not None)
        return ast.BlockDecl(self.name_of(name), dims, self.name_of(kind), args, unit or "", _doc(doc),
                             self.sp(meta))

    def section_decl(self, meta, items):
        section, doc = items
        return ast.SectionDecl(section, doc, self.sp(meta))

    def positional(self, meta, items):
        return ast.Argument(None, items[0], self.sp(meta))

    def named(self, meta, items):
        return ast.Argument(self.name_of(items[0]), items[1], self.sp(meta))

    # chains
    def chain_decl(self, meta, items):
        if len(items) == 2:
            name, body = items
        else:
            name, body = None, items[0]
        left, sections, blocks, right = body
        return ast.ChainDecl(self.name_of(name) if name is not None else None, left, sections, blocks, right,
                             self.sp(meta))

    def chain_body(self, meta, items):
        left, *middle, right = items
        sections = tuple(middle[0::2])
        blocks = tuple(self.name_of(t) for t in middle[1::2])
        return left, sections, blocks, right

    def left_source(self, meta, items):
        return items[0]

    def right_source(self, meta, items):
        return items[0]

    def source_plus(self, meta, items):
        return ast.EndSource(+1, self.name_of(items[0]), self.sp(meta))

    def source_minus(self, meta, items):
        return ast.EndSource(-1, self.name_of(items[0]), self.sp(meta))

    def source_number(self, meta, items):
        token = items[0]
        if _number_value(token) != 0:
            raise _MalformedNumber(token)
        return ast.EndSource(+1, None, self.sp(meta))

    def section_ref(self, meta, items):
        return ast.SectionRef(str(items[0]), self.sp(meta))

    # expressions
    def number(self, meta, items):
        token = items[0]
        return ast.Number(_number_value(token), str(token), self.sp(meta))

    def name(self, meta, items):
        return self.name_of(items[0])

    def call(self, meta, items):
        function, *args = items
        return ast.Call(self.name_of(function), tuple(a for a in args if a is not None), self.sp(meta))

    add = _binary("+")
    sub = _binary("-")
    mul = _binary("*")
    div = _binary("/")
    pow = _binary("^")

    def neg(self, meta, items):
        return ast.Unary("-", items[0], self.sp(meta))

    def pos(self, meta, items):
        return items[0]

    def transpose(self, meta, items):
        return ast.Unary("'", items[0], self.sp(meta))

    def matrix_row(self, meta, items):
        return tuple(items)

    def matrix(self, meta, items):
        return ast.MatrixLiteral(tuple(items), self.sp(meta))

    def comprehension(self, meta, items):
        body, index, count = items
        return ast.Comprehension(body, self.name_of(index), count, self.sp(meta))


def _number_value(token: Token) -> Fraction:
    return Fraction(token.value)


# ---- errors -------------------------------------------------------------------

def _line_end_span(file: str, text: str, line: int) -> Span:
    lines = text.splitlines()
    source_line = lines[line - 1] if 0 < line <= len(lines) else ""
    code = source_line.split("#", 1)[0].rstrip()
    return Span.point(file, line, len(code) + 1)


def _end_of_file_span(file: str, text: str) -> Span:
    lines = text.splitlines() or [""]
    return _line_end_span(file, text, len(lines))


def _diagnose(error: UnexpectedInput, file: str, text: str, postlexer: _BracketPostLexer) -> Diagnostic:
    if isinstance(error, UnexpectedCharacters):
        char = text[error.pos_in_stream] if error.pos_in_stream < len(text) else ""
        span = Span.point(file, error.line, error.column)
        if char == '"':
            return Diagnostic("P104", "unterminated string", span, "this string has no closing `\"`",
                              ("close the string on the same line, or use `\"\"\"` for text over several lines",))
        shown = repr(char)[1:-1]
        return Diagnostic("P102", f"unexpected character `{shown}`", span, "not part of the POG language",
                          ("names are letters, digits and `_`; comments start with `#`",))
    if isinstance(error, UnexpectedEOF):
        return Diagnostic("P103", "unexpected end of file", _end_of_file_span(file, text),
                          hints=("the last statement is not complete",))
    assert isinstance(error, UnexpectedToken)
    token = error.token
    expected = _expected_list(error.expected)
    if token.type == "$END":
        span = _end_of_file_span(file, text)
    else:
        span = Span(file, token.line, token.column, token.end_line or token.line,
                    token.end_column or token.column + 1)
    open_brackets = postlexer.open_brackets
    previous = postlexer.previous
    # A token on a later line inside an open bracket: the bracket was never closed.
    if (open_brackets and previous is not None and token.type != "$END" and token.line > previous.end_line):
        opener = open_brackets[-1]
        closer = {"LPAR": ")", "LSQB": "]", "LBRACE": "}"}[opener.type]
        at = _line_end_span(file, text, previous.end_line)
        return Diagnostic("P101", f"expected `{closer}`, found end of line", at, f"expected `{closer}` here",
                          (f"every `{opener.value}` needs a matching `{closer}`",),
                          ((f"the `{opener.value}` opened here", _span(file, opener)),))
    hints: tuple[str, ...] = ()
    notes: tuple = ()
    closer_names = {"LPAR": "RPAR", "LSQB": "RSQB", "LBRACE": "RBRACE"}
    if token.type == "_NL" and open_brackets and closer_names[open_brackets[-1].type] in error.expected:
        opener = open_brackets[-1]
        closer = {"LPAR": ")", "LSQB": "]", "LBRACE": "}"}[opener.type]
        return Diagnostic("P101", f"expected `{closer}`, found end of line", _line_end_span(file, text, token.line),
                          f"expected `{closer}` here", (f"every `{opener.value}` needs a matching `{closer}`",),
                          ((f"the `{opener.value}` opened here", _span(file, opener)),))
    if token.type == "_NL":
        span = _line_end_span(file, text, token.line)
        label = f"expected {expected} here"
        if open_brackets:
            opener = open_brackets[-1]
            hints = (f"every `{opener.value}` needs a matching closing bracket",)
            notes = ((f"the `{opener.value}` opened here", _span(file, opener)),)
    else:
        label = f"expected {expected}"
    if token.type == "NAME" and token.value in KEYWORDS:
        hints = (f"`{token.value}` is a keyword and cannot be used as a name",)
    return Diagnostic("P101", f"expected {expected}, found {_describe_found(token)}", span, label, hints, notes)


def _statement_chunks(text: str) -> list[tuple[int, int]]:
    """Line ranges (1-based, inclusive) of the statements, found by bracket depth.

    Used only for error recovery, so it is forgiving: a line that starts with a
    statement keyword at column 1 always starts a new statement, so an unclosed
    bracket cannot swallow the rest of the file.
    """
    lines = text.split("\n")
    chunks: list[tuple[int, int]] = []
    start = None
    depth = 0
    in_long_string = False
    keyword_start = re.compile(r"({})\b".format("|".join(STATEMENT_KEYWORDS)))
    for number, line in enumerate(lines, 1):
        if start is not None and not in_long_string and keyword_start.match(line):
            chunks.append((start, number - 1))
            start, depth = None, 0
        if start is None and line.strip() and not line.strip().startswith("#"):
            start = number
        i = 0
        while i < len(line):
            if in_long_string:
                end = line.find('"""', i)
                if end < 0:
                    break
                in_long_string, i = False, end + 3
                continue
            ch = line[i]
            if line.startswith('"""', i):
                in_long_string, i = True, i + 3
                continue
            if ch == "#":
                break
            if ch == '"':
                close = re.compile(r'(\\.|[^"\\])*"').match(line, i + 1)
                i = close.end() if close else len(line)
                continue
            if ch in "([{":
                depth += 1
            elif ch in ")]}":
                depth = max(depth - 1, 0)
            i += 1
        continued = line.rstrip().endswith("\\")
        if start is not None and depth == 0 and not in_long_string and not continued:
            chunks.append((start, number))
            start = None
    if start is not None:
        chunks.append((start, len(lines)))
    return chunks


def _parse_text(text: str, file: str):
    parser, _ = _parser()
    tree = parser.parse(text)
    try:
        return _ToAst(file).transform(tree)
    except VisitError as wrapped:  # lark wraps exceptions raised inside a Transformer
        raise wrapped.orig_exc from None


def _first_error(text: str, file: str) -> Diagnostic | None:
    parser, postlexer = _parser()
    try:
        _parse_text(text, file)
    except UnexpectedInput as error:
        return _diagnose(error, file, text, postlexer)
    except _MalformedNumber as error:
        return _number_diagnostic(error.token, file)
    return None


def _number_diagnostic(token: Token, file: str) -> Diagnostic:
    return Diagnostic("P306", f"a chain can only end in an input or `0`, not `{token.value}`",
                      _span(file, token), "not an input",
                      ("declare the source with `input NAME = VALUE` and name it here",))


def parse(text: str, file: str = "<string>") -> ast.Module:
    """Parse a `.pog` source text; raises `PogError` listing every syntax error."""
    try:
        return _parse_text(text, file)
    except (UnexpectedInput, _MalformedNumber):
        first = _first_error(text, file)
    diagnostics = []
    lines = text.split("\n")
    for start, end in _statement_chunks(text):
        piece = "\n" * (start - 1) + "\n".join(lines[start - 1:end]) + "\n"
        found = _first_error(piece, file)
        if found is not None:
            if found.code == "P103":  # the piece ended early: say where it ends in the file
                found = Diagnostic("P103", "statement is not complete", _line_end_span(file, text, end),
                                   "the statement ends here", ("finish the statement or remove it",))
            diagnostics.append(found)
    if not diagnostics:
        diagnostics = [first]
    raise PogError(sorted_diagnostics(diagnostics), {file: text})
