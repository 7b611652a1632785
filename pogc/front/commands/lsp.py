"""`pogc lsp`: the language server, over stdio, for an editor to start (docs/editors.md)."""

from __future__ import annotations

import argparse

from pogc.front.commands import load
from pogc.front.commands.invocation import Invocation
from pogc.ground.diagnostics import Diagnostic, PogError

DESCRIPTION = ("Run pogc's Language Server Protocol server on standard input and output, as an editor starts it: "
               "diagnostics as you type, hover, go to definition, the outline, completion and formatting.  Needs "
               "pygls (pip install 'pogc[lsp]').")
EPILOG = "example (an editor's configuration runs):\n  pogc lsp"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    pass


def run(args, invocation: Invocation) -> int:
    try:
        lsp = load("pogc.front.lsp")  # pygls is imported only here: the other commands do without it
    except ImportError as error:  # pygls or lsprotocol missing
        invocation.report(PogError([Diagnostic("P502", f"`pogc lsp` needs pygls: {error}", None,
                                               hints=("pip install 'pogc[lsp]'",))]))
        return 2
    return lsp.main(lsp.Settings(invocation.search_path, invocation.root, invocation.limits))
