"""lark's contextual lexer, giving the same tokens without compiling a scanner per parser state.

lark's contextual lexer keeps one scanner per parser state (49 distinct sets of
terminals in the grammar), each a regular expression of the state's terminals
compiled the first time the state lexes: 42 compiles for models/engine.pog,
which make its first parse in a process 25 ms instead of 14 (bench/startup.py).
`RootFirstLexer` compiles one scanner, the whole grammar's, and works out from
its answer what the state's scanner would have answered.

How.  A lark scanner tries its terminals in one total order (priority, width,
length, name) and takes the first that matches, the text its own expression
matches.  It leaves out a literal that one of its regular expressions of the
same priority matches whole (the keyword `block`, left to NAME) and retypes
that expression's text when it equals the literal.  A state's terminals `A`
are a subset of the whole grammar's, so its scanner tries, in the same order,
the whole scanner's terminals that are in `A` and a few literals the whole
scanner leaves out but `A` keeps (`block` where NAME cannot come).  If the
whole scanner's first match here is `T`, every terminal before `T` fails here.
So when `T` is in `A`, the state's answer is `T` — unless one of those few
literals, before `T` in the order, matches here, and then the first one does.
When `T` is not in `A`, the state's terminals are tried one by one, in order
(each small expression compiled once).  The keyword rule is the state's: the
text becomes a keyword only if that keyword is in `A` (so a keyword is read as
a name where the grammar expects no keyword).  Where the state's scanner
matches nothing, it runs itself, to raise lark's own error.

`tests/test_stages.py` compares the tokens and the parse of every model, and
of fuzzed texts, with lark's own contextual lexer; it passes with lark 1.1.9,
1.2.2 and 1.3.1 (pyproject allows 1.1 and later; before 1.3 a lexer state
reads the whole string, from 1.3 a `TextSlice`).
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from typing import Any

from lark import Token
from lark.exceptions import UnexpectedCharacters, UnexpectedToken
from lark.lexer import BasicLexer, ContextualLexer, LexerState, PatternRE, PatternStr, TerminalDef


class _State:
    """One state's scanner as lark would build it: its terminals, tried in order, and its keyword rule."""

    __slots__ = ("names", "order", "extras", "keywords")

    def __init__(self, names: frozenset[str], order: tuple[TerminalDef, ...], extras: tuple[TerminalDef, ...],
                 keywords: dict[str, tuple[TerminalDef, ...]]) -> None:
        self.names = names  # the state's terminals
        self.order = order  # what its scanner tries, in its order
        self.extras = extras  # of those, the ones the whole scanner leaves out
        self.keywords = keywords  # a regular expression's name -> the literals its text may become


class RootFirstLexer(ContextualLexer):
    """A `ContextualLexer` (given to lark as `_plugins`) whose states are read off the whole grammar's scanner."""

    def __init__(self, conf: Any, states: dict[int, Any], always_accept: Any = ()) -> None:
        super().__init__(conf, states, always_accept)
        root = self.root_lexer
        assert isinstance(root, BasicLexer)
        self._flags = root.g_regex_flags
        self._rank = {t.name: rank for rank, t in enumerate(root.terminals)}  # lark sorted them: the order
        literals = [t for t in root.terminals if isinstance(t.pattern, PatternStr)]
        self._keywords = {regex.name: tuple(literal for literal in literals if self._retypes(regex, literal))
                          for regex in root.terminals if isinstance(regex.pattern, PatternRE)}
        self._left_out = self._embedded(list(root.terminals))
        self._states: dict[int, _State] = {}  # by parser state, made when first lexed
        self._by_lexer: dict[int, _State] = {}  # states sharing a scanner share it
        self._compiled: dict[str, re.Pattern[str]] = {}
        self._root = root
        self._fast = not root.user_callbacks
        self._root_expressions: list[re.Pattern[str]] = []  # the whole scanner's, once it is built

    def _retypes(self, regex: TerminalDef, literal: TerminalDef) -> bool:
        """lark's keyword rule: a literal that a regular expression of the same priority matches whole."""
        if literal.priority != regex.priority:
            return False
        found = re.match(regex.pattern.to_regexp(), literal.pattern.value, self._flags)
        return found is not None and found.group(0) == literal.pattern.value

    def _embedded(self, terminals: list[TerminalDef]) -> set[str]:
        """The literals a scanner of `terminals` leaves to a regular expression (as lark's `_create_unless`)."""
        names = {t.name for t in terminals}
        return {literal.name for regex in terminals if isinstance(regex.pattern, PatternRE)
                for literal in self._keywords[regex.name]
                if literal.name in names and set(literal.pattern.flags) <= set(regex.pattern.flags)}

    def _state(self, position: int) -> _State:
        state = self._states.get(position)
        if state is None:
            lexer = self.lexers[position]
            assert isinstance(lexer, BasicLexer)
            state = self._by_lexer.get(id(lexer))
            if state is None:
                names = frozenset(t.name for t in lexer.terminals)
                kept = self._embedded(list(lexer.terminals))
                order = tuple(sorted((t for t in lexer.terminals if t.name not in kept),
                                     key=lambda t: self._rank[t.name]))
                keywords = {name: kept_literals for name, literals in self._keywords.items() if name in names
                            if (kept_literals := tuple(t for t in literals if t.name in names))}
                state = _State(names, order, tuple(t for t in order if t.name in self._left_out), keywords)
                self._by_lexer[id(lexer)] = state
            self._states[position] = state
        return state

    def _match(self, terminal: TerminalDef, source: str, position: int, end: int) -> str | None:
        if isinstance(terminal.pattern, PatternStr) and not terminal.pattern.flags and not self._flags:
            value = terminal.pattern.value  # a keyword or a sign: no expression to compile
            return value if position + len(value) <= end and source.startswith(value, position) else None
        pattern = self._compiled.get(terminal.name)
        if pattern is None:
            pattern = self._compiled[terminal.name] = re.compile(terminal.pattern.to_regexp(), self._flags)
        found = pattern.match(source, position, end)
        return found.group(0) if found else None

    def _scan(self, state: _State, source: str, position: int, end: int) -> tuple[str, str] | None:
        """The state's scanner at `position` of `source[:end]`: (text, terminal), or None where it matches
        nothing."""
        for expression in self._root_expressions:
            found = expression.match(source, position, end)
            if found is not None:
                break
        if found is not None and found.lastgroup in state.names:
            kind = found.lastgroup
            if state.extras:
                rank = self._rank[kind]
                for extra in state.extras:  # in order: the first that matches comes before the root's answer
                    if self._rank[extra.name] > rank:
                        break
                    value = self._match(extra, source, position, end)
                    if value is not None:
                        return value, extra.name
            return found.group(0), kind
        for terminal in state.order:
            value = self._match(terminal, source, position, end)
            if value is not None:
                return value, terminal.name
        return None

    def lex(self, lexer_state: LexerState, parser_state: Any) -> Iterator[Token]:
        if not self._fast:
            yield from super().lex(lexer_state, parser_state)
            return
        if not self._root_expressions:
            self._root_expressions = list(self._root.scanner._mres)
        try:
            while True:
                token = self._next_token(lexer_state, parser_state)
                if token is None:  # the state's own scanner raises lark's error
                    token = self.lexers[parser_state.position].next_token(lexer_state, parser_state)
                yield token
        except EOFError:
            pass
        except UnexpectedCharacters as error:  # as lark's: a terminal of another state makes a clearer error
            try:
                last_token = lexer_state.last_token
                token = self.root_lexer.next_token(lexer_state, parser_state)
                raise UnexpectedToken(token, error.allowed, state=parser_state, token_history=[last_token],
                                      terminals_by_name=self.root_lexer.terminals_by_name) from None
            except UnexpectedCharacters:
                raise error from None

    def _next_token(self, lexer_state: LexerState, parser_state: Any) -> Token | None:
        """As lark's `BasicLexer.next_token` of the state (ignored terminals skipped), or None on no match."""
        state = self._states.get(parser_state.position) or self._state(parser_state.position)
        source, end = _bounds(lexer_state.text)
        counter = lexer_state.line_ctr
        newline_types, ignore_types = self._root.newline_types, self._root.ignore_types
        while counter.char_pos < end:
            found = self._scan(state, source, counter.char_pos, end)
            if found is None:
                return None
            value, kind = found
            position, line, column = counter.char_pos, counter.line, counter.column
            counter.feed(value, kind in newline_types)
            if kind in ignore_types:
                continue
            if kind in state.keywords:
                kind = next((k.name for k in state.keywords[kind] if _whole(k, value, self._flags)), kind)
            token = Token(kind, value, position, line, column)
            token.end_line, token.end_column, token.end_pos = counter.line, counter.column, counter.char_pos
            lexer_state.last_token = token
            return token
        raise EOFError(self)

def _bounds(text: Any) -> tuple[str, int]:
    """The text a lexer state reads and where it ends: lark 1.3 gives a `TextSlice`, earlier ones the string."""
    if isinstance(text, str):
        return text, len(text)
    return text.text, text.end


def _whole(literal: TerminalDef, value: str, flags: int) -> bool:
    """Whether `value` is the literal (lark's keyword rule matches the literal's expression in full)."""
    if not literal.pattern.flags and not flags:
        return value == literal.pattern.value
    return re.fullmatch(literal.pattern.to_regexp(), value, flags) is not None
