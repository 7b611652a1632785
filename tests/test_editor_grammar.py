"""The VS Code extension's TextMate grammar (editors/vscode): it names what
the language has, and its annotated samples pass a real grammar test tool."""

import json
import re
import subprocess
from pathlib import Path

import pytest

from pogc.ground import kinds
from pogc.network.elements import ELEMENTS
from pogc.semantics.expressions import BUILTIN_CONSTANTS, BUILTIN_FUNCTIONS

ROOT = Path(__file__).resolve().parent.parent
EXTENSION = ROOT / "editors" / "vscode"
GRAMMAR = json.loads((EXTENSION / "syntaxes" / "pog.tmLanguage.json").read_text())


def _patterns(node):
    """Every `match` and `begin` regex of the grammar, with its scope names."""
    if isinstance(node, dict):
        for key in ("match", "begin"):
            if key in node:
                yield node[key], json.dumps(node)
        for value in node.values():
            yield from _patterns(value)
    elif isinstance(node, list):
        for value in node:
            yield from _patterns(value)


def _alternatives_scoped(scope: str) -> set[str]:
    """The words of the `\\b(a|b|c)` groups in the patterns that give `scope`."""
    words: set[str] = set()
    for regex, text in _patterns(GRAMMAR["repository"]):
        if scope in text:
            for group in re.findall(r"\(((?:[a-z_0-9]+\|)+[a-z_0-9]+)\)", regex):
                words |= set(group.split("|"))
    return words


def test_the_grammar_knows_every_keyword_of_the_language():
    lark = (ROOT / "grammars" / "pog.lark").read_text()
    keywords = {word for word in re.findall(r'"([a-z]+)"', lark)}
    assert {"model", "block", "chain", "subsystem", "end", "import", "as"} <= keywords
    named = _alternatives_scoped("keyword.") | {
        word for regex, _ in _patterns(GRAMMAR["repository"]) for word in re.findall(r"\(([a-z]+)\)", regex)}
    assert keywords <= named, f"not coloured: {sorted(keywords - named)}"


def test_the_grammar_knows_every_block_kind_function_and_constant():
    # the block kinds, and the words a network's elements are written with (pogc.network.elements)
    assert set(kinds.KINDS) | set(ELEMENTS) == _alternatives_scoped("support.type.kind.pog")
    assert set(BUILTIN_FUNCTIONS) == _alternatives_scoped("support.function.builtin.pog")
    assert set(BUILTIN_CONSTANTS) == _alternatives_scoped("constant.language.pog")


def test_the_manifest_names_the_grammar_the_configuration_and_the_server():
    manifest = json.loads((EXTENSION / "package.json").read_text())
    language, = manifest["contributes"]["languages"]
    grammar, = manifest["contributes"]["grammars"]
    assert language["extensions"] == [".pog"]
    assert (EXTENSION / language["configuration"]).is_file()
    assert (EXTENSION / grammar["path"]).resolve() == (EXTENSION / "syntaxes" / "pog.tmLanguage.json")
    assert grammar["scopeName"] == GRAMMAR["scopeName"] == "source.pog"
    assert manifest["contributes"]["configuration"]["properties"]["pogc.command"]["default"] == ["pogc", "lsp"]
    configuration = json.loads((EXTENSION / language["configuration"]).read_text())
    assert configuration["comments"] == {"lineComment": "#"}


def test_the_annotated_samples_pass_vscode_tmgrammar_test():
    tool = EXTENSION / "node_modules" / ".bin" / "vscode-tmgrammar-test"
    if not tool.exists():
        pytest.skip("vscode-tmgrammar-test is not installed: `npm ci` in editors/vscode "
                    "(.ci/run does it when node and npm are present)")
    samples = sorted(EXTENSION.glob("tests/*.test.pog"))
    assert len(samples) >= 2
    done = subprocess.run([str(tool), "--grammar", "syntaxes/pog.tmLanguage.json", "tests/*.test.pog"],
                          cwd=EXTENSION, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    assert done.stdout.count("run successfuly") == len(samples), done.stdout
