"""A plain `pip install .` carries the grammar and templates inside the package."""

from pathlib import Path

import pytest
from conftest import ROOT

import pogc
from pogc.ground.resources import resource_dir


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
    from pogc.source import parser_tables, syntax
    if (package / tables).read_bytes().split(b"\n")[2] == parser_tables.environment_key():
        assert syntax._parser()[0].source_path == "<deserialized>"  # the installed tables are used


def test_a_model_anywhere_imports_the_block_library_without_a_path(tmp_path, monkeypatch):
    """`import "lib/mechanical.pog"` worked only inside the checkout (or with --path <clone>/models, #31): the
    library is in the package and the last directory an import looks in."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("POGC_PATH", raising=False)
    model_file = tmp_path / "elsewhere" / "motor.pog"
    model_file.parent.mkdir()
    model_file.write_text((ROOT / "models" / "engine.pog").read_text(encoding="utf-8"), encoding="utf-8")
    assert not (model_file.parent / "lib").exists()
    model = pogc.load(model_file)
    assert model.states == pogc.load(ROOT / "models" / "engine.pog").states


def test_installed_package_carries_the_block_library():
    package = Path(pogc.__file__).resolve().parent
    if package.parent == ROOT:
        pytest.skip("pogc is imported from the source tree, not from an installed wheel")
    for source in sorted((ROOT / "models" / "lib").glob("*.pog")):
        assert (package / "models" / "lib" / source.name).read_text() == source.read_text()
