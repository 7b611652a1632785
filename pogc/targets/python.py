"""Target `python`: the model's simulator as one NumPy module (RK4, the midpoint rule, adaptive, a batch axis)."""

from __future__ import annotations

import keyword

from ..model import Model
from .codegen import spec_for
from .registry import Comment, Target
from .templates import render_template

COMMENT = Comment("# ")
RESERVED = frozenset(keyword.kwlist)


def _files(model: Model) -> dict[str, str | bytes]:
    vector = spec_for(model, "numpy")
    text = render_template("python/simulator.py.j2", s=vector, c=vector.code, c_scalar=spec_for(model, "python").code,
                           module=f"{model.name}_sim", banner=TARGET.banner(model, ".py"))
    return {f"{model.name}_sim.py": text}


TARGET = Target("python", "a Python simulator module (NumPy; RK4, midpoint, adaptive, batches)", _files,
                         {".py": COMMENT}, RESERVED, "Python")
