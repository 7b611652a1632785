"""Golden files: a rendering pinned in a file, refreshed with `pytest --update-generated`."""

from __future__ import annotations

from pathlib import Path


def check_golden(folder: Path, stem: str, rendered: dict[str, str], update: bool) -> None:
    """Each rendering (by suffix) equals `folder/stem+suffix`; with `update`, the files are written first."""
    for suffix, text in rendered.items():
        golden = folder / (stem + suffix)
        if update:
            golden.parent.mkdir(parents=True, exist_ok=True)
            golden.write_text(text)
        assert golden.read_text() == text, f"{golden} differs: refresh with `pytest --update-generated`"
