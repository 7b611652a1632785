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
from functools import lru_cache, partial

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken
from lark.parse_tree_builder import PropagatePositions

from pogc.ground.diagnostics import Diagnostic, PogError, Span, sorted_diagnostics
from pogc.ground.limits import DEFAULT_LIMITS, Limits, hint
from pogc.ground.numbers import number_problem
from pogc.source import ast, driver, parser_tables

STATEMENT_KEYWORDS = ("model", "dim", "param", "input", "output", "let", "fn", "analogy", "block", "chain",
                      "section", "import", "subsystem", "port", "end", "network")
KEYWORDS = frozenset(STATEMENT_KEYWORDS + ("for", "in", "range", "and", "or", "not", "as", "node"))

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

    recording: list[Token] | None = None  # every token the lexer gives, newlines in brackets too (`tokens`)

    def _remember(self, token: Token) -> None:
        self.previous, self.current = self.current, token

    def process(self, stream):
        self.reset()
        last = None
        for token in stream:
            kind = token.type
            if self.recording is not None:
                self.recording.append(token)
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
    parser = parser_tables.load(postlexer)
    _build_while_parsing(parser)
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


def _quantity(value, unit):
    """`2.5 [l]`: the value with its unit, or the bare value when no unit is written."""
    if unit is None:
        return value
    text, where = unit
    start = value.span
    return ast.Quantity(value, text, where, Span(start.file, start.line, start.column, where.end_line,
                                                 where.end_column))


def _string_value(token: Token) -> str:
    text = token.value
    if text.startswith('"""'):
        return text[3:-3].strip("\n")
    body = text[1:-1]
    return re.sub(r"\\(.)", lambda m: {"n": "\n", "t": "\t"}.get(m.group(1), m.group(1)), body)


def _binary(op: str):
    def build(self, meta, items):
        return ast.Binary(op, items[0], items[1], self.sp(meta))
    return build


class _ToAst:
    """The AST of one text, built rule by rule as the parser reduces (`_Reduce`): no parse tree is made.

    Each method is a rule of the grammar (or its alias): it is given the rule's
    position (`_Built`, where lark's `propagate_positions` puts a node's meta)
    and its children, tokens or what the methods of the rules inside gave.  The
    parser is LALR, a loop over a stack, so a file nested ten thousand deep
    recurses nowhere.  Problems found on the way (a number too long to hold)
    are collected in `problems` and the node is replaced by a harmless one, so
    one pass finds them all.
    """

    def __init__(self, file: str, limits: Limits):
        self.file = file
        self.limits = limits
        self.problems: list[Diagnostic] = []

    def sp(self, m) -> Span:
        return _span(self.file, m)

    def name_of(self, token: Token) -> ast.Name:
        return ast.Name(str(token), _span(self.file, token))

    # top level
    def start(self, meta, items):
        return ast.Module(self.file, tuple(items))

    def doc(self, meta, items):
        return _string_value(items[0])

    item_doc = doc

    def unit(self, meta, items):
        return items[0].value[1:-1].strip(), _span(self.file, items[0])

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
        text, where = unit or ("", None)
        return ast.ParamDecl(self.name_of(name), attribute, value, text, _doc(doc), self.sp(meta), where)

    def input_decl(self, meta, items):
        name, dims, attribute, value, unit, doc = items
        text, where = unit or ("", None)
        return ast.InputDecl(self.name_of(name), dims, attribute, value, text, _doc(doc), self.sp(meta), where)

    def output_decl(self, meta, items):
        name, value, unit, doc = items
        text, where = unit or ("", None)
        return ast.OutputDecl(self.name_of(name), value, text, _doc(doc), self.sp(meta), where)

    def let_decl(self, meta, items):
        name, value, unit, doc = items
        text, where = unit or ("", None)
        return ast.LetDecl(self.name_of(name), value, _doc(doc), self.sp(meta), text, where)

    def analogy_decl(self, meta, items):
        (base, base_span), (meaning, meaning_span), doc = items
        return ast.AnalogyDecl(base, base_span, meaning, meaning_span, _doc(doc), self.sp(meta))

    def fn_decl(self, meta, items):
        name, *rest = items
        doc = rest.pop()
        body = rest.pop()
        params = tuple(self.name_of(p) for p in rest if p is not None)
        return ast.FnDecl(self.name_of(name), params, body, _doc(doc), self.sp(meta))

    def block_decl(self, meta, items):
        name, dims, kind, *rest = items
        doc = rest.pop()
        text, where = rest.pop() or ("", None)
        args = tuple(a for a in rest if a is not None)
        return ast.BlockDecl(self.name_of(name), dims, self.name_of(kind), args, text, _doc(doc),
                             self.sp(meta), where)

    def section_decl(self, meta, items):
        section, doc = items
        return ast.SectionDecl(section, doc, self.sp(meta))

    def positional(self, meta, items):
        return ast.Argument(None, items[0], self.sp(meta))

    def named(self, meta, items):
        name, value, unit = items
        return ast.Argument(self.name_of(name), _quantity(value, unit), self.sp(meta))

    # chains
    def chain_decl(self, meta, items):
        if len(items) == 3:
            name, unit, body = items
        else:
            name, unit, body = None, None, items[0]
        left, sections, blocks, right = body
        power, where = unit or ("", None)
        return ast.ChainDecl(self.name_of(name) if name is not None else None, left, sections, blocks, right,
                             self.sp(meta), power, where)

    def chain_body(self, meta, items):
        left, *middle, right = items
        sections = tuple(middle[0::2])
        blocks = tuple(middle[1::2])
        return left, sections, blocks, right

    def placed(self, meta, items):
        return self.name_of(items[0])

    def repeated(self, meta, items):
        return ast.Repeated(self.name_of(items[0]), items[1], self.sp(meta))

    def count_number(self, meta, items):
        return self.number(meta, items)

    def count_name(self, meta, items):
        return self.name_of(items[0])

    def repeat_count(self, meta, items):
        return items[0]

    # networks
    def network_decl(self, meta, items):
        name, unit, doc, *elements = items
        power, where = unit or ("", None)
        return ast.NetworkDecl(self.name_of(name), tuple(elements), _doc(doc), self.sp(meta), power, where)

    def node_item(self, meta, items):
        name, dims, doc = items
        return ast.NetworkNode(self.name_of(name), dims, _doc(doc), self.sp(meta))

    def element_item(self, meta, items):
        name, dims, kind, *rest = items
        doc = rest.pop()
        text, where = rest.pop() or ("", None)
        ports = tuple(p for p in rest if isinstance(p, ast.Terminals))
        args = tuple(a for a in rest if isinstance(a, ast.Argument))
        return ast.NetworkElement(self.name_of(name), dims, self.name_of(kind), args, ports, text, _doc(doc),
                                  self.sp(meta), where)

    def source_item(self, meta, items):
        name, terminals, doc = items
        return ast.NetworkSource(self.name_of(name), terminals, _doc(doc), self.sp(meta))

    def port_item(self, meta, items):
        section, terminals, doc = items
        return ast.NetworkPort(section, terminals, _doc(doc), self.sp(meta))

    def terminals(self, meta, items):
        return ast.Terminals(items[0], items[1], self.sp(meta))

    def terminal(self, meta, items):
        token = items[0]
        if token.type == "NUMBER" and token.value != "0":
            self.problems.append(Diagnostic("P204", f"`{token.value}` is not a node: name a node, or write 0 for the "
                                                    "reference", _span(self.file, token), "a node here",
                                            ("the reference node is `0`; every other node has a name",)))
        return self.name_of(token)

    # composition
    def import_decl(self, meta, items):
        path, alias = items
        return ast.ImportDecl(_string_value(path), self.name_of(alias), self.sp(meta))

    def subsystem_decl(self, meta, items):
        name, *rest = items
        doc = rest.pop()
        params = tuple(p for p in rest if p is not None)
        return ast.SubsystemDecl(self.name_of(name), params, _doc(doc), self.sp(meta))

    def sub_param(self, meta, items):
        name, attribute, value, unit = items
        return (self.name_of(name), _quantity(value, unit), attribute)

    def port_decl(self, meta, items):
        section, kind, doc = items
        return ast.PortDecl(section, kind, _doc(doc), self.sp(meta))

    def end_decl(self, meta, items):
        return ast.EndDecl(self.sp(meta))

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
        if self.number_value(token) != 0:
            self.problems.append(_number_diagnostic(token, self.file))
        return ast.EndSource(+1, None, self.sp(meta))

    def section_ref(self, meta, items):
        return ast.SectionRef(str(items[0]), self.sp(meta))

    # expressions
    def number(self, meta, items):
        token = items[0]
        return ast.Number(self.number_value(token), str(token), self.sp(meta))

    def number_value(self, token: Token) -> Fraction:
        problem = number_problem(token.value, self.limits)
        if problem is None:
            return Fraction(token.value)
        code, message, label, field = problem
        self.problems.append(Diagnostic(code, message, _span(self.file, token), label, (hint(field),)))
        return Fraction(0)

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
    or_ = _binary("or")
    and_ = _binary("and")

    def compare(self, meta, items):
        return ast.Binary(str(items[1]), items[0], items[2], self.sp(meta))

    def not_(self, meta, items):
        return ast.Unary("not", items[0], self.sp(meta))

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


# ---- errors -------------------------------------------------------------------

class _Built:
    """What a rule gave (`value`), with where its text is: from the start of its first child to the end of its
    last, the tokens the tree leaves out (keywords, brackets) included, as lark's `propagate_positions` computes
    a node's container."""

    __slots__ = ("value", "line", "column", "end_line", "end_column")

    def __init__(self, value, line, column, end_line, end_column):
        self.value, self.line, self.column, self.end_line, self.end_column = value, line, column, end_line, end_column

    @property
    def children(self):  # an inlined rule (`_statement`, a repetition): lark's child filter splices these in
        return self.value.children


class _Reduce:
    """The parser's callbacks, one a rule: each finds its rule's position, then calls the rule's method of the
    `_ToAst` being built (`builder`); lark's own wrappers keep their work (placeholders, inlined rules, `?rule`s
    of one child), only the tree and its positions are ours."""

    def __init__(self, parser: Lark):
        self.builder: _ToAst | None = None
        self.where: _Built | None = None
        self.callbacks = dict(parser._callbacks)
        for rule, wrappers in parser._parse_tree_builder.rule_builders:
            name = rule.alias or rule.options.template_source or rule.origin.name
            method = getattr(_ToAst, name, None)
            callback = self._calling(method) if callable(method) else partial(Tree, name)
            for wrapper in wrappers:
                callback = self._placing(callback) if wrapper is PropagatePositions else wrapper(callback)
            self.callbacks[rule] = callback

    def _calling(self, method):
        def call(children):
            values = [child.value if child.__class__ is _Built else child for child in children]
            return method(self.builder, self.where, values)
        return call

    def _placing(self, inner):
        def place(children):
            if len(children) == 1:  # most reductions: a `?rule` of an expression passing its one child up
                self.where = children[0]
                result = inner(children)
                if result is children[0]:
                    return result
                where = _position(children)
            else:
                where = self.where = _position(children)
                result = inner(children)
            # `where` is this reduction's own (the rule's method has read it), so it carries the result
            if result.__class__ is _Built:  # a `?rule`'s only child: its own span stays, its container grows
                where.value = result.value
                return where
            if isinstance(result, Token):
                return result
            where.value = result
            return where
        return place


def _position(children) -> _Built:
    """From the first child with a position to the last (lark's rule: a child without text has none)."""
    first = last = None
    for child in children:
        if child.__class__ is not _Built or child.line is not None:
            first = child
            break
    for child in reversed(children):
        if child.__class__ is not _Built or child.line is not None:
            last = child
            break
    if first is None or last is None:
        return _Built(None, None, None, None, None)
    return _Built(None, first.line, first.column, last.end_line, last.end_column)


def _build_while_parsing(parser: Lark) -> None:
    """Make the parser build pogc's AST as it reduces, instead of a tree to transform after (half its time)."""
    reduce = _Reduce(parser)
    parser.parser.parser.parser.callbacks = reduce.callbacks
    driver.install(parser, reduce.callbacks)  # and the tables run by a loop that skips the `?rule`s' steps
    parser._pogc_reduce = reduce  # type: ignore[attr-defined]


def _line_end_span(file: str, text: str, line: int) -> Span:
    source_line = _line(text, line)
    code = source_line.split("#", 1)[0].rstrip()
    return Span.point(file, line, len(code) + 1)


def _line(text: str, number: int) -> str:
    """Line `number` (1-based) of a text, found without splitting the whole of it."""
    start = 0
    for _ in range(number - 1):
        start = text.find("\n", start) + 1
        if start == 0:
            return ""
    end = text.find("\n", start)
    return text[start:] if end < 0 else text[start:end]


def _end_of_file_span(file: str, text: str) -> Span:
    return _line_end_span(file, text, max(len(text.splitlines()), 1))


def _diagnose(error: UnexpectedInput, file: str, text: str, postlexer: _BracketPostLexer) -> Diagnostic:
    if isinstance(error, UnexpectedCharacters):
        position = error.pos_in_stream or 0
        char = text[position] if position < len(text) else ""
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
    previous_line = previous.end_line if previous is not None and previous.end_line is not None else None
    if open_brackets and previous_line is not None and token.type != "$END" and token.line > previous_line:
        opener = open_brackets[-1]
        closer = {"LPAR": ")", "LSQB": "]", "LBRACE": "}"}[opener.type]
        at = _line_end_span(file, text, previous_line)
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


def _parse_text(text: str, file: str, limits: Limits) -> tuple[ast.Module, list[Diagnostic]]:
    """The module and the problems its literals have; lark's `UnexpectedInput` when it does not parse."""
    parser, _ = _parser()
    reduce: _Reduce = parser._pogc_reduce  # type: ignore[attr-defined]
    builder = reduce.builder = _ToAst(file, limits)
    try:
        built: _Built = parser.parse(text)  # type: ignore[assignment]  # what `_Reduce` gave for `start`
    finally:
        reduce.builder = reduce.where = None
    return built.value, builder.problems


def _errors_of(text: str, file: str, limits: Limits) -> list[Diagnostic]:
    """Every problem of a text that holds one statement: lark's first error, or those of its literals."""
    parser, postlexer = _parser()
    try:
        return _parse_text(text, file, limits)[1]
    except UnexpectedInput as error:
        return [_diagnose(error, file, text, postlexer)]


def _number_diagnostic(token: Token, file: str) -> Diagnostic:
    return Diagnostic("P306", f"a chain can only end in an input or `0`, not `{token.value}`",
                      _span(file, token), "not an input",
                      ("declare the source with `input NAME = VALUE` and name it here",))


def _moved(span: Span, lines: int) -> Span:
    return Span(span.file, span.line + lines, span.column, span.end_line + lines, span.end_column)


def _shifted(diagnostic: Diagnostic, lines: int) -> Diagnostic:
    """A diagnostic found in a statement parsed on its own, moved to where the statement is in the file."""
    if not lines:
        return diagnostic
    return Diagnostic(diagnostic.code, diagnostic.message,
                      _moved(diagnostic.span, lines) if diagnostic.span else None, diagnostic.label,
                      diagnostic.hints, tuple((note, _moved(span, lines)) for note, span in diagnostic.notes))


def _size_error(text: str, file: str, limits: Limits) -> Diagnostic | None:
    size = len(text.encode("utf-8", "surrogatepass"))
    if size <= limits.source_size:
        return None
    line = text.count("\n", 0, limits.source_size) + 1  # where (about) the limit is crossed
    return Diagnostic("P601", f"the model file is larger than the limit of {limits.source_size:_} bytes",
                      Span.point(file, line, 1), "the limit is reached on this line", (hint("source_size"),))


def _recovered(text: str, file: str, limits: Limits) -> tuple[list[Diagnostic], int]:
    """The syntax errors of a file that does not parse, statement by statement, and how many were left out.

    Each statement is parsed on its own and its errors moved to its lines, so
    the work is linear in the file; past `limits.errors` they are only counted.
    """
    diagnostics: list[Diagnostic] = []
    omitted = 0
    lines = text.split("\n")
    for start, end in _statement_chunks(text):
        piece = "\n".join(lines[start - 1:end]) + "\n"
        for found in _errors_of(piece, file, limits):
            if found.code == "P103":  # the piece ended early: say where it ends in the file
                found = Diagnostic("P103", "statement is not complete", _line_end_span(file, piece, end - start + 1),
                                   "the statement ends here", ("finish the statement or remove it",))
            if len(diagnostics) < limits.errors:
                diagnostics.append(_shifted(found, start - 1))
            else:
                omitted += 1
    return diagnostics, omitted


def _bounds_errors(module: ast.Module, limits: Limits) -> list[Diagnostic]:
    """The statements and expressions that exceed the limits, before anything evaluates them."""
    problems = []
    if len(module.statements) > limits.statements:
        extra = module.statements[limits.statements]
        problems.append(Diagnostic("P602", f"the model has {len(module.statements):_} statements, more than the "
                                   f"limit of {limits.statements:_}", extra.span, "the limit is passed here",
                                   (hint("statements"),)))
    for statement in module.statements:
        for expression in ast.expressions_of(statement):
            size, depth = ast.measure(expression)
            if size > limits.expression_size:
                problems.append(Diagnostic("P603", f"expression of {size:_} terms, more than the limit of "
                                           f"{limits.expression_size:_}", expression.span, "too large",
                                           ("split it with `let`", hint("expression_size"))))
            elif depth > limits.expression_depth:
                problems.append(Diagnostic("P604", f"expression nested {depth:_} deep, more than the limit of "
                                           f"{limits.expression_depth:_}", expression.span, "nested too deeply",
                                           ("name inner parts with `let`", hint("expression_depth"))))
    return problems


def tokens(text: str, file: str = "<string>", limits: Limits = DEFAULT_LIMITS) -> list[Token]:
    """Every token of a text that parses, as the contextual lexer reads it (a unit `[mH]` and a matrix's `[`
    apart), with the newlines inside brackets, which the parser does not see; comments and spaces are the
    text between them.  Raises `PogError` as `parse` does."""
    parse(text, file, limits)  # every problem reported first, as for any command
    _, postlexer = _parser()
    postlexer.recording = []
    try:
        _parse_text(text, file, limits)
        return postlexer.recording
    finally:
        postlexer.recording = None


BOM = "\ufeff"  # a byte-order mark: Notepad saves UTF-8 with one


def parse(text: str, file: str = "<string>", limits: Limits = DEFAULT_LIMITS) -> ast.Module:
    """Parse a `.pog` source text; raises `PogError` listing every syntax error.  A leading byte-order mark (a
    Windows editor's) is not part of the text."""
    text = text.removeprefix(BOM)
    too_large = _size_error(text, file, limits)
    if too_large is not None:
        raise PogError([too_large], {file: text})
    try:
        module, problems = _parse_text(text, file, limits)
    except UnexpectedInput:
        diagnostics, omitted = _recovered(text, file, limits)
        if not diagnostics:  # every statement parses alone, but not together
            diagnostics = _errors_of(text, file, limits)
        raise PogError(sorted_diagnostics(diagnostics), {file: text}, omitted) from None
    problems += _bounds_errors(module, limits)
    if problems:
        raise PogError(sorted_diagnostics(problems[:limits.errors]), {file: text},
                       max(len(problems) - limits.errors, 0))
    return module


class Reparser:
    """`parse` for a text that changes a little at a time, as an editor's does: each statement is parsed on
    its own, at its own lines, and kept, so that the statements of the next text that are unchanged and
    where they were are not parsed again.  The module and the errors are `parse`'s: a text whose statements
    do not all parse alone is parsed whole, and `tests/test_stages.py` compares the two on every model and
    the fuzzer's texts.  What is kept is the last text's statements of each file (bounded by its size)."""

    def __init__(self, limits: Limits = DEFAULT_LIMITS):
        self.limits = limits
        self.kept: dict[str, dict[tuple[int, str], tuple[tuple[ast.Statement, ...], tuple[Diagnostic, ...]]]] = {}

    def parse(self, text: str, file: str = "<string>") -> ast.Module:
        text = text.removeprefix(BOM)
        if _size_error(text, file, self.limits) is not None:
            return parse(text, file, self.limits)
        before = self.kept.get(file, {})
        now: dict[tuple[int, str], tuple[tuple[ast.Statement, ...], tuple[Diagnostic, ...]]] = {}
        lines = text.split("\n")
        statements: list[ast.Statement] = []
        problems: list[Diagnostic] = []
        for start, end in _statement_chunks(text):
            # the statement at its own lines: blank lines before it cost the lexer one token
            key = (start, "\n".join(lines[start - 1:end]))
            found = before.get(key) or now.get(key)
            if found is None:
                try:
                    module, literal = _parse_text("\n" * (start - 1) + key[1] + "\n", file, self.limits)
                except UnexpectedInput:
                    self.kept.pop(file, None)
                    return parse(text, file, self.limits)  # its errors as the whole file's parse finds them
                found = (module.statements, tuple(literal))
            now[key] = found
            statements.extend(found[0])
            problems.extend(found[1])
        self.kept[file] = now
        module = ast.Module(file, tuple(statements))
        problems += _bounds_errors(module, self.limits)
        if problems:
            raise PogError(sorted_diagnostics(problems[:self.limits.errors]), {file: text},
                           max(len(problems) - self.limits.errors, 0))
        return module
