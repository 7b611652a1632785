"""Target `c`: the model's simulator as a C99 library (`NAME.h`, `NAME.c`, its runs `NAME_run.c`) and a driver."""

from __future__ import annotations

from ..model import Model
from .codegen import spec_for
from .registry import Comment, Target, visible
from .templates import escaper, render_template


@escaper("c_comment")
def comment(text: str) -> str:
    """Text inside a `//` or `/* */` comment: one line, no `*/` or `/*`, no trigraph, no line splice."""
    inert = visible(text).replace("\\\\", "\\x5c")  # a backslash followed by a newline would splice lines
    return inert.replace("*/", "* /").replace("/*", "/ *").replace("??", "? ?")


COMMENT = Comment("// ", escape=comment)
RESERVED = frozenset("""auto break case char const continue default do double else enum extern float for
goto if inline int long register restrict return short signed sizeof static struct switch typedef union
unsigned void volatile while _Bool _Complex _Imaginary NAN INFINITY main errno""".split())


def _files(model: Model) -> dict[str, str | bytes]:
    spec = spec_for(model, "c")
    context = dict(s=spec, c=spec.code, prefix=model.name, banner=TARGET.banner(model, ".c"))
    return {f"{model.name}.h": render_template("c/model.h.j2", **context),
            f"{model.name}.c": render_template("c/model.c.j2", **context),
            f"{model.name}_run.c": render_template("c/run.c.j2", **context),
            f"{model.name}_main.c": render_template("c/main.c.j2", **context)}


TARGET = Target("c", "a C99 simulator library and its command-line driver", _files,
                         {".c": COMMENT, ".h": COMMENT}, RESERVED, "C")
