"""The compiler in one place: source text -> parse -> check -> lower -> derive -> Model."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

from .language.check import check
from .language.derive import derive
from .language.diagnostics import Diagnostic, PogError
from .language.lower import lower
from .model import Model
from .language.syntax import parse


def compile_source(text: str, file: str = "<string>", overrides: Mapping[str, object] | None = None) -> Model:
    """Compile the text of a `.pog` file; raises `PogError` with positioned diagnostics."""
    try:
        module = parse(text, file)
        checked = check(module, overrides)
        graph = lower(checked)
        space = derive(graph)
    except PogError as error:
        raise PogError(error.diagnostics, {file: text}) from None
    return Model(checked.name, checked.doc, file, checked, graph, space)


def read_source(path: str | Path) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        reason = error.strerror if isinstance(error, OSError) and error.strerror else str(error)
        raise PogError([Diagnostic("P501", f"cannot read `{path}`: {reason}", None,
                                   hints=("check the path; model files end in `.pog`",))]) from None


def load(path: str | Path, **overrides) -> Model:
    """Load and compile a `.pog` file; keyword arguments override dims, params and input defaults."""
    return compile_source(read_source(path), str(path), overrides)
