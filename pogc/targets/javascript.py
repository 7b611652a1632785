"""Target `js`: the model's simulator as one ECMAScript module (`NAME.mjs`), for node and the browser."""

from __future__ import annotations

import json

from pogc.compiler.model import Model
from pogc.targets.codegen import spec_for
from pogc.targets.registry import Comment, Target, visible
from pogc.targets.templates import escaper, render_template


@escaper("js_comment")
def comment(text: str) -> str:
    """Text for the rest of a `//` comment line: one line, no line terminator JavaScript knows (U+2028 too)."""
    return visible(text).replace("\u2028", " ").replace("\u2029", " ")


@escaper("js_string")
def string(text: str) -> str:
    """A JavaScript string literal of any text: JSON's, with `<` escaped so that no `</script>` closes a page."""
    return json.dumps(str(text), ensure_ascii=True).replace("<", "\\u003c")


@escaper("js_array")
def array(names) -> str:
    return "[" + ", ".join(string(n) for n in names) + "]"


COMMENT = Comment("// ", escape=comment)


def _files(model: Model) -> dict[str, str | bytes]:
    spec = spec_for(model, "js")
    text = render_template("js/simulator.mjs.j2", s=spec, c=spec.code, banner=TARGET.banner(model, ".mjs"))
    return {f"{model.name}.mjs": text}


TARGET = Target("js", "an ECMAScript module simulator for node and the browser (RK4, midpoint, gradient, adaptive)",
                _files,
                {".mjs": COMMENT}, frozenset(), "JavaScript")
