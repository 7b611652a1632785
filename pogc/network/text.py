"""A model's text with each network replaced by the POG it became: `pogc derive --format pog`, `--target network`.

Everything else in the file stays as written; the result is laid out by `pogc fmt` and derives the same
L, A, B as the network (tests/test_networks.py)."""

from __future__ import annotations

import re

from pogc.ground.limits import DEFAULT_LIMITS, Limits, fitting
from pogc.network.lower import has_networks, lowered_statements
from pogc.network.printer import statement_text
from pogc.source import ast
from pogc.source.formatter import format_source
from pogc.source.syntax import parse


def _comment(text: str) -> str:
    return " ".join(text.split())


# Where a statement may start with `network`: a line's first word (after a byte-order mark, or spaces).  A
# text without one has no network statement; one with it is parsed to know.
_NETWORK_AT_LINE_START = re.compile(r"^\ufeff?[\t \f]*network\b", re.MULTILINE)


def may_have_networks(source: str) -> bool:
    """False only for a text with no `network` statement, found without parsing it (a large model's parse is
    seconds)."""
    return _NETWORK_AT_LINE_START.search(source) is not None


def pog_text(source: str, file: str, limits: Limits | None = None) -> str | None:
    """The chain text of a model written with networks (None for a model without any).  `limits`: those the
    model was compiled under, by default the defaults; raised to this text's size (`ground.limits.fitting`)."""
    if not may_have_networks(source):
        return None
    limits = fitting(source, DEFAULT_LIMITS if limits is None else limits)
    module = parse(source, file, limits)
    if not has_networks(module):
        return None
    lines = source.split("\n")
    replacements: list[tuple[int, int, list[str]]] = []
    for statement, written in lowered_statements(module):
        if not isinstance(statement, ast.NetworkDecl):
            continue
        head = f"# network {statement.name.id}" + (f": {_comment(statement.doc)}" if statement.doc else "")
        body = [head, "# (as pogc made it a POG: its elements are blocks, its loops and cut-sets chains)"]
        body += [statement_text(s) for s in written if not isinstance(s, ast.ChainDecl)]
        body += [""] + [statement_text(s) for s in written if isinstance(s, ast.ChainDecl)]
        replacements.append((statement.span.line, statement.span.end_line, body))
    for first, last, body in reversed(replacements):
        lines[first - 1:last] = body
    text = "\n".join(lines)
    return format_source(text, file, fitting(text, limits))
