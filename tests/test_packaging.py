"""A plain `pip install .` carries the grammar and templates inside the package."""

from pathlib import Path

import pytest
from conftest import ROOT

import pogc
from pogc.resources import resource_dir


def test_grammar_and_templates_are_found():
    assert (resource_dir("grammars") / "pog.lark").is_file()
    assert resource_dir("templates").is_dir()


def test_installed_package_carries_its_resources():
    package = Path(pogc.__file__).resolve().parent
    if package.parent == ROOT:
        pytest.skip("pogc is imported from the source tree, not from an installed wheel")
    assert (package / "grammars" / "pog.lark").read_text() == (ROOT / "grammars" / "pog.lark").read_text()
    tables = Path("grammars") / "pog.lark.tables"
    assert (package / tables).read_bytes() == (ROOT / tables).read_bytes()
    assert (package / "templates").is_dir()
    from pogc.language import parser_tables, syntax
    if (package / tables).read_bytes().split(b"\n")[2] == parser_tables.environment_key():
        assert syntax._parser()[0].source_path == "<deserialized>"  # the installed tables are used
