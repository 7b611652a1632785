"""The C target's long functions cut into parts, and the parts put in files of their own, so that a C
compiler's time grows with the model linearly and its files build in parallel.

GCC's optimiser is superlinear in the length of a function: a 12 500-state ladder's right-hand side, its A
and its L (each a straight run of one assignment per entry) took `gcc -O2` 517 s and 3.4 GB
(docs/performance.md, `bench/c_compile.py`).  A function whose body is a straight run of more than `MOST`
terms is rewritten here as parts of at most `MOST` terms each (a statement's terms: the top-level terms of the
sum it assigns; a longer sum is accumulated over several statements first), functions with the same
parameters, called in turn.  Its temporaries (`const double _c3 = ...;`) cross the parts in an array the
function owns, `_w[k]`.

The parts leave the translation unit: `STEM_part0.c`, `STEM_part1.c`, ... of about `FILE_MOST` terms each
and at most `FILES` of them, built in parallel.  Whole, the 100 000-state ladder's `NAME.c` took gcc 14
minutes and 3 GB.  A function of the models this project ships is far shorter, so their generated code is
untouched.  (docs/simulators.md, "Large models".)
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from dataclasses import dataclass
from typing import TypeVar

MOST = 100  # terms per part (bench/c_compile.py: gcc's passes over a function's stores grow with its length)
FILE_MOST = 40_000  # terms per file of parts, in at most FILES files: each file parses the model's header,
FILES = 16  # whose parameters' struct grows with the model, so a number of files that grew too would be quadratic

_SIGNATURE = re.compile(r"^(?P<head>(?:static )?(?:void|int|double) (?P<name>\w+)\()(?P<params>[^)]*)\)$")
_TEMPORARY = re.compile(r"^const double (?P<name>_\w+) = (?P<value>.*);$")
_CAST = re.compile(r"^\(void\)\w+;(?: \(void\)\w+;)*$")
T = TypeVar("T")
_ASSIGNMENT = re.compile(r"^(?P<target>[\w\[\]>.-]+) = (?P<value>.*);$")


@dataclass(frozen=True)
class Part:
    """One part of a long function: a function of the caller's parameters and its temporaries' array."""

    name: str
    params: str
    body: tuple[str, ...]
    cost: int  # its terms

    @property
    def signature(self) -> str:
        return f"void {self.name}({self.params}, double *_w)"

    def definition(self) -> list[str]:
        casts = "    " + " ".join(f"(void){a};" for a in _parameter_names(self.params) + ["_w"])
        return [self.signature, "{", *self.body, casts, "}"]


@dataclass(frozen=True)
class Cut:
    """A C file with each long function's body replaced by a loop over its parts, and the parts in order."""

    text: str
    parts: tuple[Part, ...]


def _parameter_names(params: str) -> list[str]:
    return [re.findall(r"\w+", p)[-1] for p in params.split(",") if p.strip() and p.strip() != "void"]


def _flat(body: list[str]) -> bool:
    """One simple statement per line, at the function's own level: no block, no declaration but a temporary."""
    for line in body:
        if not line.startswith("    ") or line.startswith("     ") or not line.endswith(";"):
            return False
        text = line.strip()
        if "{" in text or "}" in text or text.startswith(("return", "double ", "int ", "static ")):
            return False
    return True


def _renamed(line: str, names: dict[str, int]) -> str:
    if not names:
        return line
    return re.sub(r"(?<![\w>.])_\w+", lambda m: f"_w[{names[m.group(0)]}]" if m.group(0) in names else m.group(0),
                  line)


# What `_terms` reads: a bracket with no bracket inside (`x[12]`, which leaves the depth as it is), a bracket
# alone, and where an operator starts.
_TERM_MARKS = re.compile(r"\[[^()\[\]]*\]|\([^()\[\]]*\)|[()\[\]]|(?= [+-] )")


def _terms(expression: str) -> list[str]:
    """A sum cut at its top-level ` + ` and ` - ` (the printers' binary operators; a unary minus has no space
    after it), each piece after the first with its operator."""
    pieces, depth, start, after = [], 0, 0, 0
    for mark in _TERM_MARKS.finditer(expression):
        at = mark.start()
        text = mark.group()
        if len(text) == 1:
            depth += 1 if text in "([" else -1
        elif text:
            continue
        elif depth == 0 and at > start and at >= after:  # an operator just cut ends at `after`
            pieces.append(expression[start:at])
            start, after = at, at + 3
    pieces.append(expression[start:])
    return pieces


def _accumulated(target: str, expression: str, most: int) -> list[tuple[str, int]]:
    """`target = a + b + ...;` as statements of at most `most` terms each, `target = target + ...` after the
    first: the same additions in the same order, so the same double.  Each with its terms."""
    terms = _terms(expression)
    statements = [(f"    {target} = {''.join(terms[:most])};", min(len(terms), most))]
    for start in range(most, len(terms), most):
        chunk = terms[start:start + most]
        statements.append((f"    {target} = {target}{''.join(chunk)};", len(chunk)))
    return statements


def _statements(body: list[str], most: int) -> tuple[list[tuple[str, int]], int]:
    """The body's statements with their terms, its temporaries renamed into `_w`; and how many there are."""
    names: dict[str, int] = {}
    statements: list[tuple[str, int]] = []
    for line in body:
        found = _TEMPORARY.match(line.strip())
        if found:
            statements += _accumulated(f"_w[{len(names)}]", _renamed(found.group("value"), names), most)
            names[found.group("name")] = len(names)
            continue
        line = _renamed(line, names)
        assigned = _ASSIGNMENT.match(line.strip())
        statements += _accumulated(assigned.group("target"), assigned.group("value"), most) if assigned \
            else [(line, 1)]
    return statements, len(names)


def _grouped(items: list[tuple[T, int]], most: int) -> list[tuple[list[T], int]]:
    """Consecutive (item, terms) in groups of at most `most` terms (an item of more is a group alone), each
    with its terms."""
    groups: list[tuple[list[T], int]] = []
    for item, terms in items:
        if not groups or groups[-1][1] + terms > most:
            groups.append(([], 0))
        group, cost = groups[-1]
        group.append(item)
        groups[-1] = (group, cost + terms)
    return groups


def _split(head: str, name: str, params: str, body: list[str], most: int) -> tuple[list[str], list[Part]]:
    """The function that calls the parts of one function, and the parts.  It calls them from a table: a
    function of one call per part grows with the model too (1 250 calls in the A of a 50 000-state ladder)."""
    opening = [line for line in body if line.strip().startswith("memset(")]
    closing = [line for line in body if _CAST.match(line.strip())]
    statements, temporaries = _statements([line for line in body if line not in opening and line not in closing],
                                          most)
    parts = [Part(f"{name}_part{number}", params, tuple(lines), cost)
             for number, (lines, cost) in enumerate(_grouped(statements, most))]
    table = [f"    static void (*const parts[{len(parts)}])({params}, double *_w) = {{",
             *(f"        {part.name}," for part in parts), "    };"]
    call = f"        parts[k]({', '.join(_parameter_names(params) + ['_w'])});"
    loop = [f"    for (int k = 0; k < {len(parts)}; ++k) {{", call, "    }"]
    scratch = f"    double _w[{max(temporaries, 1)}];"
    prototypes = [f"{part.signature};" for part in parts]
    return [*prototypes, "", f"{head}{params})", "{", *table, *opening, scratch, *loop, *closing, "}"], parts


def cut_long_functions(text: str, most: int | None = None) -> Cut:
    """The C text with every flat function of more than `most` (by default `MOST`) terms cut into parts, the
    parts' prototypes before the function that calls them."""
    most = MOST if most is None else most
    lines = text.split("\n")
    out: list[str] = []
    parts: list[Part] = []
    k = 0
    while k < len(lines):
        found = _SIGNATURE.match(lines[k])
        if found and k + 1 < len(lines) and lines[k + 1] == "{":
            end = lines.index("}", k + 2)
            body = [line for line in lines[k + 2:end] if line.strip()]
            if _flat(body) and sum(len(_terms(line)) for line in body) > most:
                caller, cut = _split(found.group("head"), found.group("name"), found.group("params"), body, most)
                out += caller
                parts += cut
                k = end + 1
                continue
        out.append(lines[k])
        k += 1
    return Cut("\n".join(out), tuple(parts))


def _files_of(parts: tuple[Part, ...], most: int) -> list[list[Part]]:
    """The parts in order, in at most `FILES` files of at least `most` terms each where there are that many.

    A file is closed when the next part would pass its bound, so a closed file holds more than the bound less
    one part: with the bound the total's share of a file plus the largest part, `FILES` files hold them all
    (with the share alone, 18 files of a 100 000-state ladder)."""
    share = -(-sum(part.cost for part in parts) // FILES) + max((part.cost for part in parts), default=0)
    return [group for group, _ in _grouped([(part, part.cost) for part in parts], max(most, share))]


def split_unit(stem: str, text: str, banner: str, most: int | None = None,
               file_most: int | None = None) -> dict[str, str]:
    """The C file `STEM.c` as files by name: itself with its long functions cut, and (if any was) the parts'
    files `STEM_part0.c`, ...; each includes what `STEM.c` does and declares its own parts."""
    cut = cut_long_functions(text, most)
    if not cut.parts:
        return {f"{stem}.c": text}
    includes = [line for line in text.split("\n") if line.startswith("#include ")]
    files = {f"{stem}.c": cut.text}
    for number, group in enumerate(_files_of(cut.parts, FILE_MOST if file_most is None else file_most)):
        lines = [banner, *includes, "", *(f"{part.signature};" for part in group), ""]
        for part in group:
            lines += part.definition() + [""]
        files[f"{stem}_part{number}.c"] = "\n".join(lines)
    return files


def unit_sources(file: str, names: Iterable[str]) -> list[str]:
    """The C file `STEM.c` and its parts' files (`split_unit`) among these file names, in the order to build
    them."""
    stem = file.removesuffix(".c")
    pattern = re.compile(re.escape(stem) + r"_part(\d+)\.c")
    numbered = sorted((int(found.group(1)), name) for name in names if (found := pattern.fullmatch(name)))
    return [file] + [name for _, name in numbered]


def is_obsolete_part(name: str, head: str, names: Iterable[str]) -> bool:
    """Whether a file `name` (its first lines `head`) is the part file of a C unit among `names` that `names`
    no longer has: a model generated again with fewer parts, whose last part files would stay behind (and a
    build of the directory's `*.c` would link them).  A part file includes its unit's header; a model whose
    name ends in `_partK` has a header of its own."""
    found = re.fullmatch(r"(?P<stem>.+)_part\d+\.c", name)
    return (found is not None and name not in names and f"{found.group('stem')}.c" in names
            and f'#include "{found.group("stem").rsplit("/", 1)[-1]}.h"' in head.split("\n")[:3])
