"""Where the grammar and templates live: inside the wheel, or in a source checkout."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parents[1]  # pogc/, this file being pogc/ground/resources.py


def resource_dir(name: str) -> Path:
    """`grammars` or `templates`: packaged copy first, then the repository's."""
    for candidate in (_PACKAGE / name, _PACKAGE.parent / name):
        if candidate.is_dir():
            return candidate
    raise FileNotFoundError(f"pogc is installed without its {name}/ directory")


def grammar_text() -> str:
    return (resource_dir("grammars") / "pog.lark").read_text(encoding="utf-8")


def library_root() -> Path | None:
    """The directory whose `lib/` is pogc's block library, so that `import "lib/fluid.pog" as fluid` resolves
    after an install as in the checkout: the packaged copy (`pogc/models/lib`), else the checkout's
    `models/lib`.  The last directory an import looks in."""
    for candidate in (_PACKAGE / "models", _PACKAGE.parent / "models"):
        if (candidate / "lib").is_dir():
            return candidate
    return None
