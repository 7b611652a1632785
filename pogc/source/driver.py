"""lark's LALR tables, run by a loop of pogc's own: the same shifts and reductions, fewer steps in Python.

lark's parser loop (`ParserState.feed_token`) looks up each reduction's size
and left side on the rule, and calls a callback for every reduction.  Of the
781 322 reductions of a 12 500-state ladder, 500 037 are of a `?rule` with one
child (an expression climbing the precedence levels: `?sum: product`,
`?product: unary`, ...), whose callback gives its child back unchanged.  This
loop reads each rule's facts from a table made once, and for such a rule only
moves the state (`goto`); every other reduction calls lark's callback as
lark's loop does, with the same children.  The stacks are lark's own
`ParserState`'s at every token, so where a token is unexpected, lark's loop
takes that token and raises its own `UnexpectedToken`; the end of the input
is fed to lark's loop as well.  `tests/test_stages.py` compares the modules
this loop builds with lark's loop's, on every model and the fuzzer's texts.
"""

from __future__ import annotations

from typing import Any

from lark import Lark, Token
from lark.exceptions import UnexpectedInput
from lark.parse_tree_builder import ExpandSingleChild, PropagatePositions
from lark.parsers.lalr_analysis import Shift
from lark.parsers.lalr_interactive_parser import InteractiveParser

# A rule's facts, as the loop reads them: how many children it takes, its left side, its callback, and
# whether it passes its one child up unchanged.
RuleFacts = tuple[int, str, Any, bool]


def _passes_child_up(expansion, wrappers) -> bool:
    """A `?rule` of one symbol with nothing to filter: lark's `ExpandSingleChild` returns that child itself, and
    the positions' wrapper (ours, `syntax._Reduce._placing`) returns it as it is."""
    return len(expansion) == 1 and list(wrappers) == [ExpandSingleChild, PropagatePositions]


def rule_facts(parser: Lark, callbacks: dict) -> dict[Any, RuleFacts]:
    """Each rule's `RuleFacts`, from lark's tree builder (which wrappers a rule's callback has)."""
    return {rule: (len(rule.expansion), rule.origin.name, callbacks[rule], _passes_child_up(rule.expansion, wrappers))
            for rule, wrappers in parser._parse_tree_builder.rule_builders}


def install(parser: Lark, callbacks: dict) -> None:
    """Make `parser` run its tables with `run` (lark's own loop only for an unexpected token and the end)."""
    if any(isinstance(key, str) for key in callbacks):  # a terminal's callback: lark's loop calls it at a shift
        return
    lalr = parser.parser.parser.parser
    states = lalr.parse_table.states
    facts = rule_facts(parser, callbacks)

    def parse_from_state(state, last_token=None):
        try:
            return run(state, states, facts, last_token)
        except UnexpectedInput as error:  # as lark's loop leaves it, for error recovery
            error.interactive_parser = InteractiveParser(lalr, state, state.lexer)
            raise

    lalr.parse_from_state = parse_from_state


def run(state, states: dict, facts: dict[Any, RuleFacts], last_token: Token | None = None):
    """lark's `parse_from_state`, the same actions: each token shifted after the reductions it makes."""
    state_stack: list = state.state_stack
    value_stack: list = state.value_stack
    feed = state.feed_token
    token = last_token
    for token in state.lexer.lex(state):
        kind = token.type
        while True:
            action = states[state_stack[-1]].get(kind)
            if action is None:
                feed(token)  # lark's own loop raises its error, with these stacks
                break
            if action[0] is Shift:
                state_stack.append(action[1])
                value_stack.append(token)
                break
            size, origin, callback, passes_up = facts[action[1]]
            if passes_up:  # the value stays; the state is the one below's goto
                state_stack[-1] = states[state_stack[-2]][origin][1]
                continue
            if size:
                children = value_stack[-size:]
                del state_stack[-size:]
                del value_stack[-size:]
            else:
                children = []
            value_stack.append(callback(children))
            state_stack.append(states[state_stack[-1]][origin][1])
    end = Token.new_borrow_pos("$END", "", token) if token else Token("$END", "", 0, 1, 1)
    return feed(end, True)
