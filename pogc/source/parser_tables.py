"""The LALR tables of the grammar, stored next to it so that a process does not rebuild them (70 ms of 0.6 s).

`grammars/pog.lark.tables` holds lark's own serialisation of the parser
(`Lark.memo_serialize`: plain dicts, lists, strings and numbers, written with
`marshal`, which builds no objects but those), under two keys: one of the
grammar text and the parser options, one of the lark and Python versions.  A
file whose keys do not match — an edited grammar, another lark — is ignored and
the parser is built in memory; nothing is written at run time.  `tests/test_stages.py`
checks that the stored tables are current; `pytest --update-generated`
rewrites them (`write()`), with the golden files.
"""

from __future__ import annotations

import hashlib
import marshal
import sys

import lark
from lark import Lark
from lark.grammar import Rule
from lark.lexer import TerminalDef

from pogc.ground.resources import grammar_text, resource_dir
from pogc.source.lexer import RootFirstLexer

OPTIONS = dict(parser="lalr", lexer="contextual", propagate_positions=True, maybe_placeholders=True)
_HEADER = b"pogc parser tables\n"
_PLUGINS = {"ContextualLexer": RootFirstLexer}  # the same tokens, from fewer compiled scanners (lexer.py)


def tables_path():
    return resource_dir("grammars") / "pog.lark.tables"


def grammar_key() -> bytes:
    """Of the grammar and the options: a stored file with another one is stale (refresh it)."""
    text = grammar_text() + "\0" + repr(sorted(OPTIONS.items()))
    return hashlib.sha256(text.encode("utf-8")).hexdigest().encode("ascii")


def environment_key() -> bytes:
    """Of the lark and Python versions the file was written with: another one only means building instead."""
    text = f"{lark.__version__}\0{sys.version_info[0]}.{sys.version_info[1]}"
    return hashlib.sha256(text.encode("utf-8")).hexdigest().encode("ascii")


def _head() -> bytes:
    return _HEADER + grammar_key() + b"\n" + environment_key() + b"\n"


def build(postlex) -> Lark:
    return Lark(grammar_text(), postlex=postlex, _plugins=_PLUGINS, **OPTIONS)


def serialised(postlex) -> bytes:
    data, memo = build(postlex).memo_serialize([TerminalDef, Rule])
    given_on_load = ("postlex", "_plugins")
    data["options"] = {k: v for k, v in data["options"].items() if k not in given_on_load}
    return _head() + marshal.dumps({"data": data, "memo": memo})


def load(postlex) -> Lark:
    """The parser from the stored tables when they are current, else built from the grammar."""
    try:
        blob = tables_path().read_bytes()
    except OSError:
        return build(postlex)
    head = _head()
    if not blob.startswith(head):
        return build(postlex)
    try:
        return Lark.__new__(Lark)._load(marshal.loads(blob[len(head):]), postlex=postlex, _plugins=_PLUGINS)
    except (ValueError, EOFError, TypeError, KeyError):
        return build(postlex)


def write(postlex) -> None:
    """Rewrite the stored tables if they are stale.

    lark numbers the tokens in an order that changes from process to process
    (any numbering parses the same), so tables that are current are left as
    they are: refreshing twice writes the same bytes.
    """
    try:
        if tables_path().read_bytes().startswith(_head()):
            return
    except OSError:
        pass
    tables_path().write_bytes(serialised(postlex))
