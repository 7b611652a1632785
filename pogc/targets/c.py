"""Target `c`: the model's simulator as a C99 library (`NAME.h`, `NAME.c`, its runs `NAME_run.c`) and a driver."""

from __future__ import annotations

from pogc.compiler.model import Model
from pogc.ground import reserved
from pogc.ground.limits import DEFAULT_ROWS
from pogc.targets.chunks import split_unit
from pogc.targets.codegen import SimulatorSpec, spec_for
from pogc.targets.registry import Comment, Target, visible
from pogc.targets.templates import escaper, render_template


@escaper("c_comment")
def comment(text: str) -> str:
    """Text inside a `//` or `/* */` comment: one line, no `*/` or `/*`, no trigraph, no line splice."""
    inert = visible(text).replace("\\\\", "\\x5c")  # a backslash followed by a newline would splice lines
    return inert.replace("*/", "* /").replace("/*", "/ *").replace("??", "? ?")


COMMENT = Comment("// ", escape=comment)
RESERVED = reserved.C


# The library's files (what the FMU wraps too), then the runs and the driver.
LIBRARY = (("c/model.h.j2", ".h"), ("c/model.c.j2", ".c"))
PROGRAM = (("c/run.c.j2", "_run.c"), ("c/main.c.j2", "_main.c"))


def sources(model: Model, spec: SimulatorSpec, banner: str, templates=LIBRARY + PROGRAM) -> dict[str, str]:
    """The C files of `model` from these templates, by file name (a long function cut into parts, in files of
    their own: `chunks`)."""
    context = dict(s=spec, c=spec.code, prefix=model.name, banner=banner, default_rows=DEFAULT_ROWS)
    files: dict[str, str] = {}
    for template, suffix in templates:
        name, text = f"{model.name}{suffix}", render_template(template, **context)
        files.update(split_unit(name[:-2], text, banner) if name.endswith(".c") else {name: text})
    return files


def _files(model: Model) -> dict[str, str | bytes]:
    return dict(sources(model, spec_for(model, "c"), TARGET.banner(model, ".c")))


TARGET = Target("c", "a C99 simulator library and its command-line driver", _files,
                         {".c": COMMENT, ".h": COMMENT}, RESERVED, "C")
