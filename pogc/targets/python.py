"""Target `python`: the model's simulator as one NumPy module (RK4, the midpoint rule, adaptive, a batch axis)."""

from __future__ import annotations

from pogc.compiler.model import Model
from pogc.ground import reserved
from pogc.targets.codegen import specs_for
from pogc.targets.registry import Comment, Target, visible
from pogc.targets.templates import escaper, render_template


@escaper("py_comment")
def comment(text: str) -> str:
    """Text for the rest of a `#` comment line: one line, nothing Python's tokenizer reads as a line end."""
    return visible(text)


@escaper("py_doc")
def docstring(text: str) -> str:
    """Text inside a `\"\"\"` docstring: newlines kept, quotes and backslashes escaped, so it cannot close it."""
    return visible(text, keep_newlines=True).replace('"', '\\"')


COMMENT = Comment("# ", escape=comment)
RESERVED = reserved.PYTHON


def _files(model: Model) -> dict[str, str | bytes]:
    vector, scalar = specs_for(model, "numpy", "python")
    text = render_template("python/simulator.py.j2", s=vector, c=vector.code, c_scalar=scalar.code,
                           module=f"{model.name}_sim", banner=TARGET.banner(model, ".py"))
    return {f"{model.name}_sim.py": text}


TARGET = Target("python", "a Python simulator module (NumPy; RK4, midpoint, adaptive, batches)", _files,
                         {".py": COMMENT}, RESERVED, "Python")
