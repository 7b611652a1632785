"""Where the grammar and templates live: inside the wheel, or in a source checkout."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def resource_dir(name: str) -> Path:
    """`grammars` or `templates`: packaged copy first, then the repository's."""
    for candidate in (_PACKAGE / name, _PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"pogc is installed without its {name}/ directory")


def grammar_text() -> str:
    return (resource_dir("grammars") / "pog.lark").read_text(encoding="utf-8")
