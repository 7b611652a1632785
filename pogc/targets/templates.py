"""The jinja2 environment of every template in `templates/`: strict, no autoescape, trailing newline kept.

Templates receive plain data (strings and tuples) and only lay it out; the
filters here are the few shapes several templates share.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import lru_cache
from typing import TYPE_CHECKING

from pogc.ground.resources import resource_dir
from pogc.semantics.names import identifier

if TYPE_CHECKING:  # jinja2 is imported when a template is first rendered: `pogc check` needs none
    import jinja2

    from pogc.targets.codegen import Code


def _code_lines(code: Code, indent: str, terminator: str = "", declare: str = "") -> str:
    return "\n".join(f"{indent}{declare}{name} = {value}{terminator}" for name, value in code.temporaries)


def _results(code: Code) -> str:
    return ", ".join(code.results)


def _pytuple(names) -> str:
    items = [repr(str(n)) for n in names]
    return "(" + ", ".join(items) + ("," if len(items) == 1 else "") + ")"


def _cstring(text: str) -> str:
    escaped = text.replace("\\", "\\\\").replace('"', '\\"').replace("?", "\\?")  # `\?` stops trigraphs
    return '"' + "".join(c if c.isprintable() else "".join(f"\\{b:03o}" for b in c.encode()) for c in escaped) + '"'


# Escaping filters, one per context of a generated language, defined by the target that owns the
# language (`py_doc` in python.py, `c_comment` in c.py, ...) and applied in the templates to every
# piece of model text: docs, units, the file name.
FILTERS: dict[str, Callable[[str], str]] = {}


def escaper(name: str) -> Callable[[Callable[[str], str]], Callable[[str], str]]:
    """Register an escaping function as the template filter `name`."""
    def register(function: Callable[[str], str]) -> Callable[[str], str]:
        FILTERS[name] = function
        if environment.cache_info().currsize:  # registered after the environment was built
            environment().filters[name] = function
        return function
    return register


@lru_cache(maxsize=1)
def environment() -> jinja2.Environment:
    import jinja2

    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(resource_dir("templates"))),
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                             autoescape=False)
    env.globals.update(code_lines=_code_lines, results=_results)
    env.filters.update(pytuple=_pytuple, cstring=_cstring, ident=identifier, **FILTERS)
    return env


def render_template(path: str, **context) -> str:
    return environment().get_template(path).render(**context)
