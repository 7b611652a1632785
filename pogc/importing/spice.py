"""SPICE netlists (ngspice, LTspice, a KiCad export) read into a `Circuit` (docs/importing.md).

A netlist is untrusted input, as a `.pog` is: its size and line length are bounded, an `.include` follows
the import rule (a relative path to a regular file inside the root, links resolved), a subcircuit may not
instantiate itself and its expansion is bounded, every value is a number or an expression read token by
token, and every error names the netlist's file, line and column.

What is read: `R L C V I` elements, `K` (coupled inductors), `X` instances of `.subckt … .ends` (flattened:
each instance's elements and inner nodes prefixed by its name, its parameters `let`s of its own),
`.param`, `{expressions}` and `'expressions'`, `.include`, engineering suffixes, `+` continuations, `*`
and `;` comments, any case, node `0` or `gnd`; sources with `DC`, `PULSE`, `PWL`, `SIN`; `.tran`.  What is
refused, at its column: semiconductor and controlled-source cards (`D Q M J E F G H B …`), `.model`,
`.func`, `.lib`, `.ic`, options a linear element does not have.  Analysis and output cards (`.op`, `.ac`,
`.print`, `.control` blocks, `.options`) are ignored, each with a note.
"""

from __future__ import annotations

import math
import os
import stat
from collections.abc import Callable
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path

from pogc.ground.diagnostics import Diagnostic, DiagnosticSink, PogError, Span, shown_path
from pogc.ground.limits import DEFAULT_LIMITS, Limits, hint
from pogc.importing.circuit import Circuit, Names, Parameter, Part, Source, Transient, Value, node_text
from pogc.importing.expressions import (
    ExpressionReader,
    Number,
    cancel,
    number_node,
    number_text,
    read_number,
    text_of,
)
from pogc.source import ast

GROUND = ("0", "gnd")
FORMAT = "SPICE netlist"
# The units each element's value is written in (its mantissa with the suffix's prefix: `1k` is `1 [kohm]`).
UNITS = {"r": "ohm", "c": "F", "l": "H", "v": "V", "i": "A"}
STATE_UNITS = {"c": "V", "l": "A"}
REFUSED = {"d": "a diode", "q": "a bipolar transistor", "m": "a MOSFET", "j": "a JFET", "z": "a MESFET",
           "b": "a behavioural source", "e": "a voltage-controlled voltage source",
           "f": "a current-controlled current source", "g": "a voltage-controlled current source",
           "h": "a current-controlled voltage source", "s": "a voltage-controlled switch",
           "w": "a current-controlled switch", "t": "a transmission line", "o": "a lossy transmission line",
           "u": "a distributed RC line", "a": "an XSPICE code model", "n": "a device of a Verilog-A model",
           "p": "a coupled transmission line", "y": "a transmission line"}
CONTROLLED = frozenset("efgh")
TIME_FUNCTIONS = frozenset({"pulse", "pwl", "sin", "exp", "sffm", "am", "trrandom", "trnoise"})
IGNORED_CARDS = frozenset({".op", ".ac", ".dc", ".noise", ".tf", ".sens", ".pz", ".four", ".disto", ".print",
                           ".plot", ".probe", ".save", ".meas", ".measure", ".width", ".options", ".option",
                           ".opt", ".temp", ".backanno", ".step", ".nodeset"})
REFUSED_CARDS = {".model": "a device model (pogc's elements are linear R, L, C, K and sources)",
                 ".func": "a user function", ".lib": "a library section", ".ic": "initial node voltages",
                 ".global": "global nodes", ".csparam": "a control-section parameter", ".if": "a conditional",
                 ".connect": "a connection"}
REFUSED_HINTS = {".ic": "give each capacitor its initial voltage and each inductor its current with `IC=` on "
                        "its card",
                 ".model": "pogc imports linear circuits; model the device by its linear equivalent (R, L, C)",
                 ".func": "write the function's expression where it is used",
                 ".lib": "`.include` the file that holds the subcircuits instead"}


@dataclass(frozen=True)
class Token:
    text: str
    kind: str  # word, expr (the text inside braces or quotes), "=", "(", ")"
    span: Span


@dataclass(frozen=True)
class Card:
    tokens: tuple[Token, ...]
    span: Span

    @property
    def word(self) -> str:
        return self.tokens[0].text.lower()


@dataclass
class Subcircuit:
    name: str
    pins: tuple[Token, ...]
    defaults: tuple[tuple[Token, Token], ...]
    cards: list[Card]
    span: Span


@dataclass
class _Scope:
    """Where the cards of one instance are read: its prefix, its pins' outer nodes, its parameters."""

    prefix: str
    pins: dict[str, str]  # a pin (lower case) -> the outer node's text
    values: dict[str, str]  # a parameter (lower case) -> its identifier in the model
    depth: int
    path: tuple[str, ...]  # the subcircuits being expanded, outermost first
    instances: tuple[str, ...] = ()  # the instances' names (lower case), outermost first: ngspice's `x1.x2.`
    spice_pins: dict[str, str] = field(default_factory=dict)  # a pin -> the outer node as ngspice names it
    names: tuple[str, ...] = ()  # the instances' names as written, outermost first


def _error(code: str, message: str, span: Span | None, label: str = "", hints: tuple[str, ...] = (),
           notes=()) -> PogError:
    return PogError([Diagnostic(code, message, span, label, tuple(hints), tuple(notes))])


# ---- lines and tokens -------------------------------------------------------------------------------------
def _strip_comment(line: str) -> str:
    """The line without its `;` comment (or ngspice's ` $ `), outside braces and quotes."""
    depth, quoted = 0, False
    for index, char in enumerate(line):
        if char == "'" and depth == 0:
            quoted = not quoted
        elif char == "{" and not quoted:
            depth += 1
        elif char == "}" and not quoted:
            depth = max(depth - 1, 0)
        elif depth == 0 and not quoted and (char == ";" or (char == "$" and (index == 0 or line[index - 1] in " \t")
                                                            and line[index + 1:index + 2] in ("", " ", "\t"))):
            return line[:index]
    return line


def _tokens(line: str, file: str, number: int, start: int) -> list[Token]:
    """The tokens of one physical line from column `start` (0-based): words, `=`, `(`, `)`, and expressions
    in braces or single quotes kept whole."""
    found: list[Token] = []
    index = start
    while index < len(line):
        char = line[index]
        if char in " \t,\r\f\v":
            index += 1
            continue
        column = index + 1
        if char in "=()":
            found.append(Token(char, char, Span(file, number, column, number, column + 1)))
            index += 1
            continue
        if char in "{'":
            closing = "}" if char == "{" else "'"
            end, depth = index + 1, 1
            while end < len(line) and depth:
                if line[end] == closing and (closing == "'" or depth == 1):
                    depth -= 1
                elif line[end] == "{" and char == "{":
                    depth += 1
                elif line[end] == "}" and char == "{":
                    depth -= 1
                if depth:
                    end += 1
            if depth:
                raise _error("P812", f"`{char}` opens an expression that this line does not close",
                             Span(file, number, column, number, column + 1), "not closed",
                             (f"close it with `{closing}` on the same line",))
            found.append(Token(line[index + 1:end], "expr", Span(file, number, column + 1, number, end + 1)))
            index = end + 1
            continue
        end = index
        depth = 0  # a KiCad node `Net-(C1-Pad1)`: parentheses inside a word that is not a time function
        while end < len(line):
            char = line[end]
            if char == "(" and end > index and line[index:end].lower() not in TIME_FUNCTIONS:
                depth += 1
            elif char == ")" and depth:
                depth -= 1
            elif char in " \t,=(){}'\r\f\v":
                break
            end += 1
        if end == index:  # a `}` that no `{` opened: nothing else stops a word before its first character
            raise _error("P812", f"`{char}` closes no expression", Span(file, number, column, number, column + 1),
                         "nothing to close", ("an expression is written `{2*R}`",))
        found.append(Token(line[index:end], "word", Span(file, number, column, number, end + 1)))
        index = end
    return found


def read_cards(text: str, file: str, limits: Limits, title_line: bool) -> tuple[str, list[Card]]:
    """The netlist's title (its first line, as SPICE reads it, or a `.title` card) and its cards, each with
    its continuation lines (`+`) joined and its position kept."""
    title = ""
    cards: list[Card] = []
    lines = text.split("\n")
    for number, raw in enumerate(lines, start=1):
        line = raw.rstrip("\r")
        if len(line) > limits.line_length:
            raise _error("P615", f"line {number} is {len(line):_} characters long, longer than the limit of "
                                 f"{limits.line_length:_}", Span(file, number, 1, number, 2), "too long",
                         (hint("line_length"),))
        if number == 1 and title_line and not line.lstrip().lower().startswith((".title", ".")):
            title = line.strip().lstrip("*").strip()
            continue
        stripped = line.strip()
        if not stripped or stripped.startswith("*"):
            continue
        body = _strip_comment(line)
        if not body.strip():
            continue
        first = len(body) - len(body.lstrip())
        if body[first] == "+":
            if not cards:
                raise _error("P812", "a continuation line `+` with no card before it",
                             Span(file, number, first + 1, number, first + 2), "continues nothing",
                             ("a `+` line continues the card on the line above it",))
            more = _tokens(body, file, number, first + 1)
            previous = cards[-1]
            if sum(len(t.text) for t in previous.tokens) + len(body) > limits.line_length:
                raise _error("P615", f"the card of line {previous.span.line} is longer than the limit of "
                                     f"{limits.line_length:_} characters", previous.span, "too long",
                             (hint("line_length"),))
            cards[-1] = Card(previous.tokens + tuple(more), previous.span)
            continue
        tokens = _tokens(body, file, number, first)
        if not tokens:
            continue
        if tokens[0].text.lower() == ".title":
            title = body.strip()[len(".title"):].strip()
            continue
        cards.append(Card(tuple(tokens), Span(file, number, first + 1, number, len(body.rstrip()) + 1)))
    return title, cards


# ---- the reader -----------------------------------------------------------------------------------------
@dataclass
class _Read:
    parameters: list[Parameter] = field(default_factory=list)
    sources: list[Source] = field(default_factory=list)
    parts: list[Part | None] = field(default_factory=list)  # None: a winding that joined a coupled pair
    notes: list[str] = field(default_factory=list)
    transient: Transient | None = None
    elements: int = 0


class NetlistReader:
    """One netlist (and what it includes) read into a `Circuit`."""

    def __init__(self, path: Path, text: str, shown: str, limits: Limits, root: Path | None,
                 read_file: Callable[[Path], str]):
        self.path = path
        self.text = text
        self.file = shown
        self.limits = limits
        self.root = (root or path.parent).resolve()
        self.read_file = read_file
        self.sources_text: dict[str, str] = {shown: text}
        self.names = Names()
        self.nodes = Names(words=False)  # nodes are terminals, not identifiers: `in` and `out` are theirs
        self.params: dict[str, str] = {}  # a global parameter (lower case) -> its identifier
        self.subcircuits: dict[str, Subcircuit] = {}
        self.out = _Read()
        self.sink = DiagnosticSink()
        self.noted: set[str] = set()
        self.including: list[str] = []

    # ---- files ------------------------------------------------------------------------------------------
    def cards_of(self, path: Path, text: str, shown: str, top: bool) -> tuple[str, list[Card]]:
        self.including.append(str(path.resolve()))
        title, cards = read_cards(text, shown, self.limits, title_line=top)
        expanded: list[Card] = []
        for card in cards:
            if card.word in (".include", ".inc"):
                expanded.extend(self.include(card, path))
            elif card.word == ".end":
                break
            else:
                expanded.append(card)
        self.including.pop()
        return title, expanded

    def include(self, card: Card, importer: Path) -> list[Card]:
        if len(card.tokens) != 2:
            raise _error("P812", "`.include` takes one file name", card.span, "one path",
                         ('write `.include "filters.lib"`',))
        token = card.tokens[1]
        name = token.text.strip('"')
        if os.path.isabs(name) or name.startswith("~"):
            raise _error("P211", f"cannot include `{name}`: it is an absolute path", token.span, "refused",
                         ("include by a path relative to the netlist, inside its directory (or --root DIR)",))
        candidate = importer.parent / name
        try:
            found = candidate.resolve()
            mode = found.stat().st_mode
        except FileNotFoundError:
            raise _error("P501", f"cannot include `{name}`: no such file", token.span, "not found",
                         (f"the path is relative to `{shown_path(importer.parent)}`",)) from None
        except (OSError, RuntimeError, ValueError) as why:  # ValueError: a NUL in the name
            raise _error("P501", f"cannot include `{name}`: {getattr(why, 'strerror', None) or why}", token.span,
                         "unreadable") from None
        if not found.is_relative_to(self.root):
            raise _error("P211", f"cannot include `{name}`: it leads outside `{shown_path(self.root)}`", token.span,
                         "refused", ("keep included files inside the netlist's directory, or widen it with "
                                     "--root DIR",))
        if not stat.S_ISREG(mode):
            raise _error("P211", f"cannot include `{name}`: it is not a regular file", token.span, "refused")
        if str(found) in self.including:
            raise _error("P210", f"include cycle: `{name}` includes itself", token.span, "closes the cycle")
        if len(self.including) > self.limits.import_depth:
            raise _error("P613", f"`{name}` is included {len(self.including)} files deep", token.span, "too deep",
                         (hint("import_depth"),))
        text = self.read_file(found)
        shown = shown_path(candidate)
        self.sources_text[shown] = text
        return self.cards_of(found, text, shown, top=False)[1]

    # ---- definitions --------------------------------------------------------------------------------------
    def collect(self, cards: list[Card]) -> list[Card]:
        """The subcircuit definitions and global parameters taken out; the top level's other cards returned."""
        top: list[Card] = []
        index = 0
        while index < len(cards):
            card = cards[index]
            word = card.word
            if word == ".subckt":
                index = self.define(cards, index)
                continue
            if word == ".ends":
                raise _error("P814", "`.ends` with no `.subckt` open", card.tokens[0].span, "closes nothing")
            if word == ".control":
                end = next((k for k in range(index + 1, len(cards)) if cards[k].word == ".endc"), None)
                if end is None:
                    raise _error("P812", "`.control` with no `.endc`", card.tokens[0].span, "not closed")
                self.note(".control", f"the `.control` block at line {card.span.line} is ngspice's script; "
                                      "pogc ignores it")
                index = end + 1
                continue
            top.append(card)
            index += 1
        return top

    def define(self, cards: list[Card], index: int) -> int:
        card = cards[index]
        if len(card.tokens) < 2 or card.tokens[1].kind != "word":
            raise _error("P812", "`.subckt` needs a name and its pins", card.span, "no name",
                         ("write `.subckt NAME PIN PIN ...`",))
        name = card.tokens[1]
        pins, defaults = self.pins_and_defaults(card.tokens[2:])
        body: list[Card] = []
        end = index + 1
        while end < len(cards) and cards[end].word != ".ends":
            if cards[end].word == ".subckt":
                raise _error("P814", "a `.subckt` defined inside another one", cards[end].tokens[0].span,
                             "nested definition", ("define each subcircuit at the top level of the netlist",))
            body.append(cards[end])
            end += 1
        if end == len(cards):
            raise _error("P814", f"subcircuit `{name.text}` has no `.ends`", name.span, "not closed",
                         (f"end it with `.ends {name.text}`",))
        key = name.text.lower()
        if key in self.subcircuits:
            raise _error("P202", f"subcircuit `{name.text}` is defined twice", name.span, "defined again",
                         notes=(("first here", self.subcircuits[key].span),))
        self.subcircuits[key] = Subcircuit(name.text, pins, defaults, body, card.span)
        return end + 1

    def pins_and_defaults(self, tokens: tuple[Token, ...]) -> tuple[tuple[Token, ...], tuple[tuple[Token, Token], ...]]:
        """`a b params: L=1m C=1u` (also without `params:`): the pins, then the parameters with defaults."""
        pins: list[Token] = []
        defaults: list[tuple[Token, Token]] = []
        index = 0
        while index < len(tokens):
            token = tokens[index]
            if token.kind == "word" and token.text.lower() in ("params:", "params"):
                index += 1
                if index < len(tokens) and tokens[index].text == ":":
                    index += 1
                continue
            if index + 2 < len(tokens) and tokens[index + 1].kind == "=":
                defaults.append((token, tokens[index + 2]))
                index += 3
                continue
            if token.kind != "word":
                raise _error("P812", f"`{token.text}` where a pin or `NAME=VALUE` was expected", token.span,
                             "unexpected")
            if defaults:
                raise _error("P812", f"pin `{token.text}` after the parameters", token.span, "pin after parameters",
                             ("list the pins first, then `params: NAME=VALUE ...`",))
            pins.append(token)
            index += 1
        return tuple(pins), tuple(defaults)

    def note(self, key: str, text: str) -> None:
        if key not in self.noted:
            self.noted.add(key)
            self.out.notes.append(text)

    # ---- values ---------------------------------------------------------------------------------------
    def expression(self, token: Token, scope: _Scope) -> ast.Expr:
        def name_of(text: str, span: Span) -> ast.Expr:
            key = text.lower()
            found = scope.values.get(key) or self.params.get(key)
            if found is None:
                known = sorted({*scope.values, *self.params})
                raise _error("P813", f"`{text}` is not a parameter of this netlist", span, "unknown name",
                             (("the parameters here are " + ", ".join(known[:12])) if known else
                              "define it with `.param NAME=VALUE`",))
            return ast.Name(found, span)
        reader = ExpressionReader(token.text, token.span.file, token.span.line, token.span.column, name_of,
                                  self.limits)
        return reader.read()

    def value(self, token: Token, scope: _Scope, unit: str = "") -> Value:
        """An element's value: a number with its suffix's unit prefix (`1k` -> `1 [kohm]`), or an expression."""
        if token.kind == "expr":
            return Value(text_of(self.expression(token, scope)))
        number = read_number(token.text)
        if number is None:
            if token.kind == "word" and (token.text.lower() in scope.values or token.text.lower() in self.params):
                return Value(text_of(self.expression(token, scope)))
            raise _error("P812", f"`{token.text}` is not a value", token.span, "not a number",
                         ("a value is a number with an optional suffix (`4.7k`, `10u`, `2meg`) or an expression "
                          "in braces (`{2*R}`)",))
        return _number_value(number, unit)

    def number(self, token: Token, what: str) -> float:
        """A number of a source's signal or of `.tran` (no expression: its points are written as numbers)."""
        number = read_number(token.text) if token.kind == "word" else None
        if number is None:
            raise _error("P812", f"`{token.text}` is not a number ({what})", token.span, "not a number",
                         ("the points of a source's signal and of `.tran` are numbers (`1u`, `0.5`, `2e-3`)",))
        return float(number.value)

    # ---- the cards ------------------------------------------------------------------------------------
    def read(self) -> Circuit:
        title, cards = self.cards_of(self.path, self.text, self.file, top=True)
        top = self.collect(cards)
        scope = _Scope("", {}, self.params, 0, ())
        self.parameter_cards(top, scope, global_scope=True)
        for card in top:
            if card.word == ".tran":
                self.tran(card)
        self.instance(top, scope)
        name = Names().identifier(self.path.stem, "netlist")
        return Circuit(name, title, self.file, FORMAT, tuple(self.out.parameters), tuple(self.out.sources),
                       tuple(part for part in self.out.parts if part is not None), tuple(self.out.notes),
                       self.out.transient,
                       command=("pogc", "import", self.file))

    def parameter_pairs(self, card: Card) -> list[tuple[Token, Token]]:
        tokens = card.tokens[1:]
        if not tokens:
            raise _error("P812", "`.param` with nothing to define", card.span, "empty", ("write `.param R=1k`",))
        pairs: list[tuple[Token, Token]] = []
        index = 0
        while index < len(tokens):
            name = tokens[index]
            if name.kind != "word" or index + 2 >= len(tokens) or tokens[index + 1].kind != "=":
                raise _error("P812", f"`{name.text}`: a parameter is `NAME=VALUE`", name.span, "not NAME=VALUE",
                             ("write `.param R_load=1k C={2*C0}`",))
            pairs.append((name, tokens[index + 2]))
            index += 3
        return pairs

    def parameter_cards(self, cards: list[Card], scope: _Scope, global_scope: bool) -> None:
        """The `.param` cards of one level: every name first, so that a value may use one defined below it
        (as LTspice allows), then the values."""
        found = [(card, pair) for card in cards if card.word in (".param", ".params")
                 for pair in self.parameter_pairs(card)]
        seen: dict[str, Token] = {}
        for _, (name, _) in found:
            key = name.text.lower()
            if key in seen or (key in scope.values and not global_scope):
                raise _error("P202", f"parameter `{name.text}` is defined twice", name.span, "defined again",
                             notes=(("first here", seen[key].span),) if key in seen else ())
            seen[key] = name
            scope.values[key] = self.names.identifier(f"{scope.prefix}{name.text}", "p")
        for card, (name, value_token) in found:
            identifier = scope.values[name.text.lower()]
            value = self.value(value_token, scope)
            self.out.parameters.append(Parameter(identifier, value, self.origin(card)))

    def tran(self, card: Card) -> None:
        words = [t for t in card.tokens[1:]]
        uic = any(t.text.lower() == "uic" for t in words)
        numbers = [t for t in words if t.text.lower() != "uic"]
        if not numbers:
            raise _error("P812", "`.tran` needs its end time", card.span, "too few",
                         ("write `.tran 1u 1m` (a step of 1 µs to 1 ms), or LTspice's `.tran 1m`",))
        if len(numbers) == 1:  # LTspice's `.tran TSTOP`
            end = self.number(numbers[0], "the end time")
            step = end / 1000
            self.note(".tran one", "`.tran` gives only its end time (LTspice's form); pogc's run command takes a "
                                   "thousandth of it as the step")
        else:
            step, end = self.number(numbers[0], "the step"), self.number(numbers[1], "the end time")
        if not (step > 0 and end > 0 and math.isfinite(step) and math.isfinite(end)):
            raise _error("P812", "`.tran`'s step and end time must be positive", card.span, "not positive")
        if len(numbers) > 2 and self.number(numbers[2], "the start time") != 0:
            self.note(".tran start", "the `.tran` start time only delays what ngspice prints; pogc writes from 0")
        if self.out.transient is not None:
            self.note(".tran twice", f"the netlist has several `.tran` cards; the one at line {card.span.line} is used")
        self.out.transient = Transient(step, end, uic)

    def instance(self, cards: list[Card], scope: _Scope) -> None:
        """The cards of one level (the top, or one subcircuit instance): its parameters first, its elements,
        and its coupled inductors joined."""
        inductors: dict[str, tuple[Card, Part, int]] = {}  # by name: its card, its part, its slot in the parts
        couplings: list[Card] = []
        controlled: list[Card] = []  # E F G H: read in the pairs that make a transformer or a gyrator
        slots: dict[int, int] = {}
        if scope.depth:
            self.parameter_cards(cards, scope, global_scope=False)
        for card in cards:
            word = card.word
            if word.startswith("."):
                self.dot_card(card, scope)
                continue
            self.out.elements += 1
            if self.out.elements > self.limits.statements:
                raise _error("P616", f"the netlist expands to more than {self.limits.statements:_} elements",
                             card.span, "one too many", ("a subcircuit instantiated within subcircuits multiplies "
                                                          "its elements", hint("statements")))
            letter = word[0]
            if letter in "rcl":
                part = self.two_terminal(card, scope, letter)
                if letter == "l":
                    inductors[word] = (card, part, len(self.out.parts))
                self.out.parts.append(part)
            elif letter in "vi":
                self.source(card, scope, letter)
            elif letter == "k":
                couplings.append(card)
            elif letter == "x":
                self.subcircuit_instance(card, scope)
            elif letter in CONTROLLED:
                controlled.append(card)
                slots[id(card)] = len(self.out.parts)  # the two-port it opens takes its place
                self.out.parts.append(None)
            elif letter in REFUSED:
                self.refuse_element(card, letter)
            else:
                raise _error("P811", f"`{card.tokens[0].text}` is not a SPICE element pogc knows", card.tokens[0].span,
                             "unknown element", ("an element's first letter is its kind: R, L, C, V, I, K, X",))
        coupled: set[str] = set()
        for card in couplings:
            self.coupling(card, scope, inductors, coupled)
        self.controlled_pairs(controlled, scope, slots)

    def dot_card(self, card: Card, scope: _Scope) -> None:
        word = card.word
        if word in (".param", ".params", ".tran"):
            return
        if word in IGNORED_CARDS:
            self.note(word, f"`{card.tokens[0].text}` (line {card.span.line}) is ngspice's analysis or output; "
                            "pogc ignores it")
            return
        if word in REFUSED_CARDS:
            raise _error("P811", f"`{card.tokens[0].text}` is {REFUSED_CARDS[word]}, which pogc does not import",
                         card.tokens[0].span, "not taken", (REFUSED_HINTS.get(word, "remove the card"),))
        raise _error("P811", f"`{card.tokens[0].text}` is not a card pogc knows", card.tokens[0].span,
                     "unknown card", ("pogc reads .param, .subckt/.ends, .include, .tran and .end; it ignores the "
                                      "analysis and output cards (.op, .ac, .print, ...)",))

    # ---- controlled sources in pairs -------------------------------------------------------------------
    def controlled_pairs(self, cards: list[Card], scope: _Scope, slots: dict[int, int]) -> None:
        """The controlled sources of one level, read where they pair into a power-conserving two-port: an E
        with a 0 V sense source in series and an F of the opposite gain on its control nodes (an ideal
        transformer), or two G of opposite gains on each other's nodes (a gyrator).  Any other is refused."""
        pending = list(cards)
        for card in [c for c in cards if c.word[0] == "e"]:
            partner = self.transformer(card, [c for c in pending if c.word[0] == "f"], scope, slots[id(card)])
            if partner is not None:
                pending = [c for c in pending if c is not card and c is not partner]
        for card in [c for c in cards if c.word[0] == "g"]:
            if card not in pending:
                continue
            partner = self.gyrator(card, [c for c in pending if c.word[0] == "g" and c is not card], scope,
                                   slots[id(card)])
            if partner is not None:
                pending = [c for c in pending if c is not card and c is not partner]
        if pending:
            self.refuse_element(pending[0], pending[0].word[0])

    def gain_tree(self, token: Token, scope: _Scope) -> ast.Expr:
        if token.kind == "expr":
            return self.expression(token, scope)
        number = read_number(token.text) if token.kind == "word" else None
        if number is None:
            raise _error("P811", f"`{token.text}` is not a gain pogc reads", token.span, "not a linear gain",
                         ("a linear controlled source has a number or an `{expression}` as its gain",))
        return number_node(number.value, token.span)

    def opposite(self, one: Token, other: Token, scope: _Scope) -> bool:
        """Whether two gains are each other's negative (as expressions, their sum simplifies to 0)."""
        return cancel(self.gain_tree(one, scope), self.gain_tree(other, scope))

    def two_port_name(self, card: Card, scope: _Scope, ending: str = "") -> str:
        """A two-port read from controlled sources is named as the netlist pogc writes names its cards:
        `Exf` and `Fxf` are transformer `xf`, `Ggy_1` and `Ggy_2` gyrator `gy`."""
        text = card.tokens[0].text[1:]
        if ending and text.endswith(ending):
            text = text[:-len(ending)]
        if not text or not (text[0].isalpha() or text[0] == "_"):
            text = card.tokens[0].text
        return self.names.identifier(_scoped(text, scope), "e")

    def transformer(self, card: Card, candidates: list[Card], scope: _Scope, slot: int) -> Card | None:
        tokens = card.tokens
        if len(tokens) != 6 or any(t.kind != "word" for t in tokens[1:5]):
            return None
        p1, middle, c1, c2 = (self.node(t, scope) for t in tokens[1:5])
        sense = next((s for s in self.out.sources if s.kind == "across" and s.nodes[0] == middle and s.signal is None
                      and s.default.text == "0"), None)
        if sense is None or middle == "0":
            return None
        uses = sum(middle in port for part in self.out.parts if part is not None for port in part.ports)
        uses += sum(middle in source.nodes for source in self.out.sources)
        if uses != 1:  # the sense source alone: nothing else may draw on the node between it and the E
            return None
        for other in candidates:
            words = other.tokens
            if len(words) != 5 or any(t.kind != "word" for t in words[1:4]):
                continue
            if (self.node(words[1], scope), self.node(words[2], scope)) != (c1, c2):
                continue
            if self.names.find(_scoped(words[3].text, scope)) != sense.name:
                continue
            if not self.opposite(tokens[5], words[4], scope):
                continue
            self.out.sources.remove(sense)
            gain = Value(text_of(self.gain_tree(tokens[5], scope)))
            origin = f"{self.origin(card)} ({sense.name} {sense.origin}, {words[0].text} {self.origin(other)})"
            self.out.parts[slot] = Part(self.two_port_name(card, scope), "transformer", (("K", gain),),
                                        ((p1, sense.nodes[1]), (c1, c2)), "", origin)
            return other
        return None

    def gyrator(self, card: Card, candidates: list[Card], scope: _Scope, slot: int) -> Card | None:
        tokens = card.tokens
        if len(tokens) != 6 or any(t.kind != "word" for t in tokens[1:5]):
            return None
        p1, q1, p2, q2 = (self.node(t, scope) for t in tokens[1:5])
        for other in candidates:
            words = other.tokens
            if len(words) != 6 or any(t.kind != "word" for t in words[1:5]):
                continue
            if tuple(self.node(t, scope) for t in words[1:5]) != (p2, q2, p1, q1):
                continue
            if not self.opposite(tokens[5], words[5], scope):
                continue
            gain = Value(text_of(self.gain_tree(tokens[5], scope)))
            origin = f"{self.origin(card)} ({words[0].text} {self.origin(other)})"
            self.out.parts[slot] = Part(self.two_port_name(card, scope, "_1"), "gyrator", (("K", gain),),
                                        ((p1, q1), (p2, q2)), "", origin)
            return other
        return None

    def refuse_element(self, card: Card, letter: str) -> None:
        what = REFUSED[letter]
        hints: tuple[str, ...]
        if letter in CONTROLLED:
            hints = ("a controlled source alone neither stores nor dissipates the power it gives, so it is not a "
                     "POG element; pogc reads the pairs that conserve it: an E with a 0 V sense source in series "
                     "and an F of the opposite gain on its control nodes (an ideal transformer), or two G of "
                     "opposite gains on each other's nodes (a gyrator)",)
        else:
            hints = ("pogc imports linear networks: R, L, C, K, V, I and subcircuits of them; replace the device "
                     "by its linear equivalent",)
        raise _error("P811", f"`{card.tokens[0].text}` is {what}, which pogc does not import", card.tokens[0].span,
                     "not taken", hints)

    def origin(self, card: Card) -> str:
        return f"{card.span.file}:{card.span.line}"

    def node(self, token: Token, scope: _Scope) -> str:
        if token.kind != "word":
            raise _error("P812", f"`{token.text}` where a node was expected", token.span, "not a node")
        key = token.text.lower()
        if key in GROUND:
            return "0"
        if key in scope.pins:
            return scope.pins[key]
        return node_text(f"{scope.prefix}{token.text}", self.nodes)

    def spice_node(self, token: Token, scope: _Scope) -> str:
        """The node as ngspice names it after flattening: `x1.mid` inside instance `x1`."""
        key = token.text.lower()
        if key in GROUND:
            return "0"
        if key in scope.pins:
            return scope.spice_pins[key]
        return ".".join((*scope.instances, key))

    def spice_device(self, card: Card, scope: _Scope) -> str:
        word = card.word
        return ".".join((word[0], *scope.instances, word)) if scope.instances else word

    def element_name(self, card: Card, scope: _Scope) -> str:
        """`R1`, and `Lx_X1` for `Lx` inside instance `X1`: the name still opens with its card's letter, so the
        netlist pogc writes back names it alike."""
        return self.names.identifier(_scoped(card.tokens[0].text, scope), "e")

    def two_terminal(self, card: Card, scope: _Scope, letter: str) -> Part:
        tokens = card.tokens
        kind = {"r": "resistor", "c": "capacitor", "l": "inductor"}[letter]
        if len(tokens) < 4:
            raise _error("P812", f"`{tokens[0].text}` needs two nodes and a value", card.span, "too short",
                         (f"write `{tokens[0].text} a b 1k`",))
        p, q = self.node(tokens[1], scope), self.node(tokens[2], scope)
        rest = list(tokens[3:])
        value_token = rest.pop(0)
        if value_token.kind == "word" and rest and rest[0].kind == "=" and value_token.text.lower() in (letter, "r",
                                                                                                      "c", "l"):
            rest.pop(0)
            value_token = rest.pop(0) if rest else value_token
        keyword = {"r": "R", "c": "C", "l": "L"}[letter]
        args: list[tuple[str | None, Value]] = [(keyword, self.value(value_token, scope, UNITS[letter]))]
        while rest:
            option = rest.pop(0)
            is_initial = option.kind == "word" and option.text.lower() == "ic" and letter in "cl"
            if is_initial and rest and rest[0].kind == "=":
                rest.pop(0)
                if not rest:
                    raise _error("P812", "`IC=` without a value", option.span, "no value")
                args.append(("init", self.value(rest.pop(0), scope, STATE_UNITS[letter])))
                continue
            raise _error("P811", f"`{option.text}`: pogc does not take this option of a {kind}", option.span,
                         "not taken", ("a resistor takes its value, a capacitor and an inductor their value and "
                                       "`IC=`",))
        vectors: tuple[str, ...]
        if letter == "c":
            vectors = (_difference(self.spice_node(tokens[1], scope), self.spice_node(tokens[2], scope)),)
        else:
            vectors = (f"i({self.spice_device(card, scope)})",) if letter == "l" else ()
        return Part(self.element_name(card, scope), kind, tuple(args), ((p, q),), STATE_UNITS.get(letter, ""),
                    self.origin(card), vectors=vectors)

    def coupling(self, card: Card, scope: _Scope, inductors: dict[str, tuple[Card, Part, int]],
                 coupled: set[str]) -> None:
        """A `K` card: its two inductors become one `coupled` element, in the first one's place."""
        tokens = card.tokens
        if len(tokens) != 4:
            raise _error("P812", f"`{tokens[0].text}` couples two inductors by a coefficient", card.span,
                         "K NAME L1 L2 k", (f"write `{tokens[0].text} L1 L2 0.99`",))
        pair: list[tuple[Card, Part, int]] = []
        for token in tokens[1:3]:
            key = token.text.lower()
            if key not in inductors:
                raise _error("P813", f"`{token.text}` is not an inductor of this circuit", token.span,
                             "not an inductor", ("a `K` card couples two `L` elements of the same (sub)circuit",))
            if key in coupled:
                raise _error("P811", f"inductor `{token.text}` is coupled twice", token.span, "coupled again",
                             ("pogc takes coupled pairs; a winding coupled to two others (a three-winding "
                              "transformer) is not imported yet",))
            pair.append(inductors[key])
        if tokens[1].text.lower() == tokens[2].text.lower():
            raise _error("P812", "an inductor coupled to itself", tokens[2].span, "the same inductor")
        coupled.update(t.text.lower() for t in tokens[1:3])
        (_, first, first_slot), (_, second, second_slot) = pair
        k_value = self.value(tokens[3], scope).plain()  # a coefficient has no unit
        number = read_number(tokens[3].text) if tokens[3].kind == "word" else None
        if number is not None and not (0 < number.value <= 1):
            raise _error("P812", f"coupling coefficient {tokens[3].text} is not in (0, 1]", tokens[3].span,
                         "out of range", ("a coupling coefficient k is between 0 (none) and 1 (perfect)",))
        if number is not None:
            k_value = Value(number_text(number.value))
        # the pair's inductances and currents sit in one matrix and one column, where no unit can be written
        args: list[tuple[str | None, Value]] = [("L1", first.args[0][1].plain()), ("L2", second.args[0][1].plain()),
                                                ("k", k_value)]
        for index, inductor in ((1, first), (2, second)):
            init = next((v for k, v in inductor.args if k == "init"), None)
            if init is not None:
                args.append((f"init{index}", init.plain()))
        name = self.element_name(card, scope)
        origin = f"{self.origin(card)} ({first.name} {first.origin}, {second.name} {second.origin})"
        self.out.parts[first_slot] = Part(name, "coupled", tuple(args), (first.ports[0], second.ports[0]), "A",
                                          origin, vectors=first.vectors + second.vectors)
        self.out.parts[second_slot] = None

    # ---- sources ----------------------------------------------------------------------------------------
    def source(self, card: Card, scope: _Scope, letter: str) -> None:
        tokens = card.tokens
        if len(tokens) < 3:
            raise _error("P812", f"`{tokens[0].text}` needs two nodes", card.span, "too short",
                         (f"write `{tokens[0].text} in 0 DC 1`",))
        p, q = self.node(tokens[1], scope), self.node(tokens[2], scope)
        unit = UNITS[letter]
        rest = list(tokens[3:])
        default: Value | None = None
        signal: tuple[tuple[float, ...], tuple[float, ...]] | None = None
        described: list[str] = []
        while rest:
            token = rest.pop(0)
            word = token.text.lower()
            if token.kind == "word" and word == "dc":
                if not rest:
                    raise _error("P812", "`DC` without a value", token.span, "no value")
                default = self.value(rest.pop(0), scope, unit)
            elif token.kind == "word" and word == "ac":
                while rest and (rest[0].kind == "expr" or read_number(rest[0].text) is not None):
                    rest.pop(0)
                self.note("ac", "the sources' `AC` values are for ngspice's AC analysis; pogc ignores them (`pogc "
                                "transfer` gives the transfer functions)")
            elif token.kind == "word" and word in ("pulse", "pwl", "sin", "exp", "sffm", "am", "trrandom", "trnoise"):
                if signal is not None:
                    raise _error("P812", "a source with two time functions", token.span, "a second one")
                arguments = self.function_arguments(token, rest)
                signal = self.signal(token, arguments)
                described.append(f"{token.text.upper()}(" + " ".join(a.text for a in arguments) + ")")
            elif default is None and not described:
                default = self.value(token, scope, unit)
            else:
                raise _error("P812", f"`{token.text}` is not part of a source", token.span, "unexpected",
                             ("a source is `V1 p n [DC] VALUE [AC MAG] [PULSE(...) | PWL(...) | SIN(...)]`",))
        if default is None:
            first = signal[1][0] if signal is not None else 0.0
            default = Value(number_text(Decimal(repr(first))), unit)
        kind = "across" if letter == "v" else "through"
        name = self.element_name(card, scope)
        doc = " ".join(described)
        self.out.sources.append(Source(name, kind, (p, q), default, unit, self.origin(card), doc, signal))

    def function_arguments(self, head: Token, rest: list[Token]) -> list[Token]:
        """The arguments of `PULSE(...)` or `PULSE ...` (to the end of the card)."""
        if rest and rest[0].kind == "(":
            rest.pop(0)
            found: list[Token] = []
            while rest and rest[0].kind != ")":
                found.append(rest.pop(0))
            if not rest:
                raise _error("P812", f"`{head.text}(` is not closed", head.span, "no `)`")
            rest.pop(0)
            return found
        found = list(rest)
        rest.clear()
        return found

    def signal(self, head: Token, arguments: list[Token]) -> tuple[tuple[float, ...], tuple[float, ...]]:
        word = head.text.lower()
        if word not in ("pulse", "pwl", "sin"):
            raise _error("P811", f"`{head.text.upper()}` sources are not imported", head.span, "not taken",
                         ("write the signal as `PWL(t1 v1 t2 v2 ...)`",))
        if any(a.kind != "word" for a in arguments):
            bad = next(a for a in arguments if a.kind != "word")
            raise _error("P812", f"`{bad.text}` in `{head.text.upper()}`", bad.span, "not a number",
                         ("a signal's points are numbers",))
        values = [self.number(a, f"an argument of {head.text.upper()}") for a in arguments]
        if not all(math.isfinite(v) for v in values):
            raise _error("P812", f"a value of `{head.text.upper()}` is not finite", head.span, "not finite")
        end = self.out.transient.end if self.out.transient is not None else None
        step = self.out.transient.step if self.out.transient is not None else None
        points = {"pulse": _pulse, "pwl": _pwl, "sin": _sine}[word](values, end, step, head, self.limits)
        if len(points[0]) > self.limits.signal_points:
            raise _error("P617", f"`{head.text.upper()}` is {len(points[0]):_} points until the end time, more than "
                                 f"the limit of {self.limits.signal_points:_}", head.span, "too many points",
                         (hint("signal_points"),))
        return points

    # ---- subcircuits ------------------------------------------------------------------------------------
    def subcircuit_instance(self, card: Card, scope: _Scope) -> None:
        tokens = list(card.tokens[1:])
        overrides: list[tuple[Token, Token]] = []
        while len(tokens) >= 3 and tokens[-2].kind == "=":
            overrides.insert(0, (tokens[-3], tokens[-1]))
            del tokens[-3:]
        if tokens and tokens[-1].text.lower() in ("params:", "params"):
            tokens.pop()
        if not tokens:
            raise _error("P812", f"`{card.tokens[0].text}` names no subcircuit", card.span, "no subcircuit",
                         (f"write `{card.tokens[0].text} in out NAME`",))
        name_token = tokens.pop()
        definition = self.subcircuits.get(name_token.text.lower())
        if definition is None:
            known = ", ".join(s.name for s in self.subcircuits.values()) or "none"
            raise _error("P813", f"`{name_token.text}` is not a subcircuit of this netlist", name_token.span,
                         "unknown subcircuit", (f"the subcircuits defined are: {known}",))
        if definition.name.lower() in scope.path:
            chain = " → ".join([*scope.path, definition.name.lower()])
            raise _error("P814", f"subcircuit `{definition.name}` instantiates itself ({chain})", name_token.span,
                         "recursive", ("a subcircuit cannot contain an instance of itself, even through others",),
                         notes=(("defined here", definition.span),))
        if scope.depth + 1 > self.limits.subcircuit_depth:
            raise _error("P616", f"subcircuits nested {scope.depth + 1} deep, deeper than the limit of "
                                 f"{self.limits.subcircuit_depth}", name_token.span, "too deep",
                         (hint("subcircuit_depth"),))
        if len(tokens) != len(definition.pins):
            raise _error("P814", f"`{card.tokens[0].text}` joins {len(tokens)} nodes to subcircuit "
                                 f"`{definition.name}`, which has {len(definition.pins)} pins", card.span,
                         "wrong number of nodes", (f"its pins are {' '.join(p.text for p in definition.pins)}",),
                         notes=(("defined here", definition.span),))
        prefix = f"{scope.prefix}{card.tokens[0].text}_"
        pins = {pin.text.lower(): self.node(outer, scope) for pin, outer in zip(definition.pins, tokens)}
        spice_pins = {pin.text.lower(): self.spice_node(outer, scope) for pin, outer in zip(definition.pins, tokens)}
        inner = _Scope(prefix, pins, {}, scope.depth + 1, (*scope.path, definition.name.lower()),
                       (*scope.instances, card.tokens[0].text.lower()), spice_pins, (*scope.names, card.tokens[0].text))
        given = {name.text.lower(): (name, value) for name, value in overrides}
        declared = {name.text.lower() for name, _ in definition.defaults}
        for key, (name, _) in given.items():
            if key not in declared:
                raise _error("P813", f"`{name.text}` is not a parameter of subcircuit `{definition.name}`", name.span,
                             "unknown parameter", ("its parameters are " + (", ".join(n.text for n, _ in
                                                                                   definition.defaults) or "none"),))
        for name, default in definition.defaults:
            key = name.text.lower()
            value_token = given[key][1] if key in given else default
            value_scope = scope if key in given else inner
            value = self.value(value_token, value_scope)
            identifier = self.names.identifier(f"{prefix}{name.text}", "p")
            inner.values[key] = identifier
            self.out.parameters.append(Parameter(identifier, value, self.origin(card)))
        self.instance(definition.cards, inner)


def _scoped(name: str, scope: _Scope) -> str:
    """A card's name inside its instances: `Lx` in `X1` is `Lx_X1`."""
    return name + "".join(f"_{instance}" for instance in scope.names)


def _difference(p: str, q: str) -> str:
    """`v(p)-v(q)` as ngspice writes it: the reference has no vector of its own."""
    if q == "0":
        return f"v({p})"
    return f"v({q})*(-1)" if p == "0" else f"v({p})-v({q})"


def _number_value(number: Number, unit: str) -> Value:
    si = number_text(number.value)
    if not unit:
        return Value(si)
    if number.prefix is None:
        return Value(si, unit, si)
    return Value(number_text(number.mantissa), f"{number.prefix}{unit}", si)


# ---- signals --------------------------------------------------------------------------------------------
def _need(values: list[float], count: int, head: Token, form: str) -> None:
    if len(values) < count:
        raise _error("P812", f"`{head.text.upper()}` needs at least {count} values", head.span, "too few",
                     (f"write `{form}`",))


def _pulse(values, end, step, head, limits) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """PULSE(V1 V2 TD TR TF PW PER): exactly piecewise linear, written period by period to the end time."""
    _need(values, 2, head, "PULSE(V1 V2 TD TR TF PW PER)")
    stop = end if end is not None else None
    defaults = [0.0, step or 0.0, step or 0.0, stop, stop]
    v1, v2, *rest = values[:7]
    td, tr, tf, pw, per = (rest + [None] * 5)[:5]
    td = td if td is not None else 0.0
    tr = tr if tr not in (None, 0.0) else defaults[1]
    tf = tf if tf not in (None, 0.0) else defaults[2]
    if not tr or not tf:
        raise _error("P812", "a PULSE with zero rise or fall time and no `.tran` step", head.span, "a jump",
                     ("give the rise and fall times, or put the `.tran` card before the source",))
    pw = pw if pw is not None else (stop if stop is not None else math.inf)
    per = per if per is not None else (stop if stop is not None else math.inf)
    if min(td, tr, tf, pw) < 0 or per <= 0:
        raise _error("P812", "a PULSE's times must not be negative", head.span, "negative time")
    horizon = stop if stop is not None else td + tr + pw + tf
    times, levels = [0.0], [v1]
    start = td
    while start < horizon:
        for offset, level in ((0.0, v1), (tr, v2), (tr + pw, v2), (tr + pw + tf, v1)):
            moment = float(f"{start + offset:.12g}")  # 21e-6, not 2.1000000000000002e-05
            if moment > times[-1]:
                times.append(moment)
                levels.append(level)
        if not math.isfinite(per) or per < tr + pw + tf:
            break
        start += per
        if len(times) > limits.signal_points:
            break
    return tuple(times), tuple(levels)


def _pwl(values, end, step, head, limits) -> tuple[tuple[float, ...], tuple[float, ...]]:
    if len(values) < 2 or len(values) % 2:
        raise _error("P812", "`PWL` takes pairs of a time and a value", head.span, "odd count",
                     ("write `PWL(0 0 1m 5 2m 5)`",))
    times, levels = tuple(values[0::2]), tuple(values[1::2])
    if any(b < a for a, b in zip(times, times[1:])):
        raise _error("P812", "the times of a `PWL` must not decrease", head.span, "out of order")
    if any(b == a for a, b in zip(times, times[1:])):
        raise _error("P812", "a `PWL` with a repeated time (a jump)", head.span, "a jump",
                     ("give the jump a short rise time",))
    return times, levels


CHORD = 1e-7  # a sampled SIN's largest error between its points, relative to its amplitude


def _sine(values, end, step, head, limits) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """SIN(VO VA FREQ TD THETA PHASE), sampled so that the straight lines between the points stay within
    `CHORD` of the amplitude (about 7 000 points a period)."""
    _need(values, 2, head, "SIN(VO VA FREQ TD THETA PHASE)")
    vo, va, *rest = values[:6]
    frequency, delay, theta, phase = (rest + [None] * 4)[:4]
    if end is None:
        raise _error("P812", "a SIN source needs the netlist's `.tran` card, which sets how long it is written",
                     head.span, "no end time", ("add `.tran STEP END` before the source",))
    frequency = frequency if frequency not in (None, 0.0) else 1.0 / end
    delay = delay or 0.0
    theta = theta or 0.0
    phase = math.radians(phase or 0.0)
    spacing = math.sqrt(8 * CHORD) / (2 * math.pi * frequency)
    count = math.ceil(max(end - delay, 0.0) / spacing)
    if count + 2 > limits.signal_points:
        raise _error("P617", f"`SIN` is {count:_} points until the end time, more than the limit of "
                             f"{limits.signal_points:_}", head.span, "too many points", (hint("signal_points"),))
    times = [0.0] if delay > 0 else []
    levels = [vo + va * math.sin(phase)] if delay > 0 else []
    for k in range(count + 1):
        moment = delay + k * (end - delay) / max(count, 1)
        times.append(moment)
        levels.append(vo + va * math.exp(-theta * (moment - delay)) * math.sin(2 * math.pi * frequency
                                                                              * (moment - delay) + phase))
    return tuple(times), tuple(levels)


def read_netlist(path: Path, text: str, shown: str, limits: Limits = DEFAULT_LIMITS, root: Path | None = None,
                 read_file: Callable[[Path], str] | None = None) -> tuple[Circuit, dict[str, str]]:
    """The circuit a netlist describes, and the texts of the files read (for the messages' snippets)."""
    reader = NetlistReader(path, text, shown, limits, root, read_file or (lambda p: p.read_text("utf-8")))
    try:
        return reader.read(), reader.sources_text
    except PogError as error:
        raise PogError(error.diagnostics, reader.sources_text) from None


__all__ = ["read_netlist"]
