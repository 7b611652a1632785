"""A model's text with each network replaced by the POG it became: `pogc derive --format pog`, `--target network`.

Everything else in the file stays as written; the result is laid out by `pogc fmt` and derives the same
L, A, B as the network (tests/test_networks.py)."""

from __future__ import annotations

from dataclasses import replace

from pogc.ground.limits import DEFAULT_LIMITS, Limits
from pogc.network.lower import has_networks, lowered_statements
from pogc.network.printer import statement_text
from pogc.source import ast
from pogc.source.formatter import format_source
from pogc.source.syntax import parse


def _comment(text: str) -> str:
    return " ".join(text.split())


def pog_text(source: str, file: str, limits: Limits | None = None) -> str | None:
    """The chain text of a model written with networks (None for a model without any).  `limits`: those the
    model was compiled under; by default, the defaults raised to this text's own size and lines, which a
    compile that made a model of it accepted already."""
    if limits is None:
        limits = replace(DEFAULT_LIMITS, source_size=max(DEFAULT_LIMITS.source_size, len(source.encode("utf-8"))),
                         statements=max(DEFAULT_LIMITS.statements, source.count("\n") + 1))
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
    return format_source("\n".join(lines), file)
