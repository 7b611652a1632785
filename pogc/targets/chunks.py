"""The C target's long functions cut into parts, so that a C compiler's time grows with the model linearly.

GCC's optimiser is superlinear in the length of a function: a 12 500-state
ladder's right-hand side, its A and its L (each a straight run of one
assignment per entry) took `gcc -O2` 517 s and 3.4 GB (docs/performance.md,
`bench/c_compile.py`).  A function whose body is a straight run of more than
`MOST` simple statements is rewritten here as parts of at most `MOST`
statements each, `static` functions with the same parameters, called in turn.
Its temporaries (`const double _c3 = ...;`) cross the parts in an array the
function owns, `_w[k]`.  A function of the models this project ships is far
shorter, so their generated code is untouched.  (docs/simulators.md, "Large
models".)
"""

from __future__ import annotations

import re

MOST = 400  # statements per part (bench/c_compile.py: linear time per doubling with it)

_SIGNATURE = re.compile(r"^(?P<head>(?:static )?(?:void|int|double) (?P<name>\w+)\()(?P<params>[^)]*)\)$")
_TEMPORARY = re.compile(r"^const double (?P<name>_\w+) = (?P<value>.*);$")
_CAST = re.compile(r"^\(void\)\w+;(?: \(void\)\w+;)*$")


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


def _terms(expression: str) -> list[str]:
    """A sum cut at its top-level ` + ` and ` - ` (the printers' binary operators; a unary minus has no space
    after it), each piece after the first with its operator."""
    pieces, depth, start, k = [], 0, 0, 0
    while k < len(expression):
        character = expression[k]
        if character in "([":
            depth += 1
        elif character in ")]":
            depth -= 1
        elif depth == 0 and expression.startswith((" + ", " - "), k) and k > start:
            pieces.append(expression[start:k])
            start = k
            k += 3
            continue
        k += 1
    pieces.append(expression[start:])
    return pieces


def _accumulated(target: str, expression: str, most: int) -> list[str]:
    """`target = a + b + ...;` as statements of at most `most` terms each, `target = target + ...` after the
    first: the same additions in the same order, so the same double."""
    terms = _terms(expression)
    if len(terms) <= most:
        return [f"    {target} = {expression};"]
    statements = [f"    {target} = {''.join(terms[:most])};"]
    for start in range(most, len(terms), most):
        statements.append(f"    {target} = {target}{''.join(terms[start:start + most])};")
    return statements


_ASSIGNMENT = re.compile(r"^(?P<target>[\w\[\]>.-]+) = (?P<value>.*);$")


def _split(head: str, name: str, params: str, body: list[str], most: int) -> list[str]:
    """The parts of one function and the function that calls them."""
    names: dict[str, int] = {}
    statements: list[str] = []
    opening = [line for line in body if line.strip().startswith("memset(")]
    closing = [line for line in body if _CAST.match(line.strip())]
    for line in body:
        if line in opening or line in closing:
            continue
        found = _TEMPORARY.match(line.strip())
        if found:
            statements += _accumulated(f"_w[{len(names)}]", _renamed(found.group("value"), names), most)
            names[found.group("name")] = len(names)
            continue
        line = _renamed(line, names)
        assigned = _ASSIGNMENT.match(line.strip())
        statements += _accumulated(assigned.group("target"), assigned.group("value"), most) if assigned else [line]
    arguments = _parameter_names(params)
    casts = "    " + " ".join(f"(void){a};" for a in arguments + ["_w"])
    parts: list[str] = []
    calls: list[str] = []
    for number, start in enumerate(range(0, len(statements), most)):
        part = f"{name}_part{number}"
        parts += [f"POGC_PART {part}({params}, double *_w)", "{", *statements[start:start + most], casts, "}", ""]
        calls.append(f"    {part}({', '.join(arguments)}, _w);")
    scratch = f"    double _w[{max(len(names), 1)}];"
    return parts + [f"{head}{params})", "{", *opening, scratch, *calls, *closing, "}"]


# GCC inlines a static function called once (`-finline-functions-called-once`, on at -O1), which would make the
# parts one function again; other compilers get plain static functions.
PART_MACRO = ["#if defined(__GNUC__)", "#define POGC_PART __attribute__((noinline)) static void", "#else",
              "#define POGC_PART static void", "#endif", ""]


def split_long_functions(text: str, most: int | None = None) -> str:
    """The C text with every flat function longer than `most` (by default `MOST`) statements cut into parts."""
    most = MOST if most is None else most
    lines = text.split("\n")
    out: list[str] = []
    k = 0
    while k < len(lines):
        found = _SIGNATURE.match(lines[k])
        if found and k + 1 < len(lines) and lines[k + 1] == "{":
            end = lines.index("}", k + 2)
            body = [line for line in lines[k + 2:end] if line.strip()]
            if _flat(body) and sum(len(_terms(line)) for line in body) > most:
                if not any(line.startswith("#define POGC_PART") for line in out):
                    out += PART_MACRO
                out += _split(found.group("head"), found.group("name"), found.group("params"), body, most)
                k = end + 1
                continue
        out.append(lines[k])
        k += 1
    return "\n".join(out)
