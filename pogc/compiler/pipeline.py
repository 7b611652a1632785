"""The compiler in one place: source text to a `Model`.

    source text -parse-> ast.Module -compose-> ast.Module (-read_units-> UnitTable)
        -check-> CheckedModel -lower-> Graph (-check_units-> UnitSummary) -derive-> StateSpace
    Model -generate-> {path: text | bytes}        (pogc.targets.generate, which imports the code generators)

What is done with a model past that (simulate, analyse, equilibrium, linearize, sweep, fit, scheme) is
`pogc.front.api`, which imports NumPy; this module does not, nor the targets, so `pogc check` starts light.
Every command is arguments -> these functions (or pogc.front.api's) -> the writer.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from fractions import Fraction
from pathlib import Path

from pogc.compiler.model import Model, Origin
from pogc.derivation.derive import derive
from pogc.derivation.lower import lower
from pogc.derivation.unit_check import check_units
from pogc.ground.diagnostics import Diagnostic, PogError, Span, shown_path
from pogc.ground.kinds import UnsupportedKind
from pogc.ground.limits import DEFAULT_LIMITS, Limits
from pogc.ground.reserved import reserved_names
from pogc.semantics.check import check, require_state
from pogc.semantics.compose import Parser, Reader, check_port_kinds, compose
from pogc.semantics.unit_table import read_units
from pogc.source import ast
from pogc.source.syntax import parse


def compile_source(text: str, file: str = "<string>", overrides: Mapping[str, object] | None = None,
                   limits: Limits = DEFAULT_LIMITS, search_path: Sequence[str] = (), root: str | None = None,
                   units: str = "off") -> Model:
    """Compile the text of a `.pog` file; raises `PogError` with positioned diagnostics.

    `search_path`: directories where `import` looks after the importing file's
    own (then `$POGC_PATH`, then pogc's block library).  `root`: where the
    model's relative imports may lead (default: the file's directory; see
    docs/trust.md).  `units`: "off", "check" (the units a model declares are
    checked, `Model.units` says how many) or "strict" (a quantity without one
    is an error too); see docs/language.md, "Units".
    """
    try:
        module = parse(text, file, limits)
    except PogError as error:
        raise PogError(error.diagnostics, {**error.sources, file: text}, error.omitted) from None
    return _compile_module(module, text, file, overrides, limits, search_path, root, units)


@dataclass(frozen=True)
class Imports:
    """How compose reads and parses the files a model imports, after the import rule admitted them."""

    parse: Parser
    read: Reader | None = None


def _compile_module(module, text: str, file: str, overrides, limits: Limits, search_path: Sequence[str],
                    root: str | None = None, units: str = "off", imports: Imports | None = None) -> Model:
    """The stages after parse, on the parsed module of `text`."""
    sources = {file: text}
    imports = imports or Imports(lambda source, name: parse(source, name, limits))
    try:
        composed = compose(module, imports.parse, tuple(search_path), overrides, limits, root, imports.read)
        sources.update(composed.sources)
        module = composed.module
        table = read_units(module)
        checked = check(module, overrides, reserved_names(), limits, table)
        require_state(module, checked)
        graph = lower(checked)
        check_port_kinds(composed, lambda label: graph.section(label).kind)
        summary = check_units(module, graph, table, units) if units != "off" else None
        space = derive(graph, limits)
    except PogError as error:
        raise PogError(error.diagnostics, {**error.sources, **sources}, error.omitted) from None
    except UnsupportedKind as error:  # only after check: the kinds come from its blocks
        raise PogError(error.at_first_block(checked.blocks).diagnostics, sources) from None
    origin = Origin(text, tuple(sorted((overrides or {}).items())), tuple(search_path), root)
    return Model(checked.name, checked.doc, file, checked, graph, space, composed.instances,
                 content_key(file, sources, overrides), composed.looked_at, origin, summary, table)


_KEYED_VALUES = (bool, int, float, str, Fraction)


def content_key(file: str, sources: Mapping[str, str], overrides: Mapping[str, object] | None) -> str:
    """A digest of everything a compilation reads: the file's name, the text of it and of every file it
    imported, the overrides.  pogc is deterministic, so equal keys mean equal models and generated code.  An
    override whose text would not tell its value apart (an arbitrary object) gives no key ("")."""
    settings = sorted((overrides or {}).items())
    if not all(isinstance(value, _KEYED_VALUES) for _, value in settings):
        return ""
    digest = hashlib.sha256()
    for part in (file, *(f"{path}\0{text}" for path, text in sorted(sources.items())),
                 *(f"{name}={type(value).__name__}:{value!r}" for name, value in settings)):
        digest.update(part.encode("utf-8", "surrogatepass") + b"\0\1")
    return digest.hexdigest()


def check_source(text: str, file: str, overrides: Mapping[str, object] | None = None, limits: Limits = DEFAULT_LIMITS,
                 search_path: Sequence[str] = (), root: str | None = None, units: str = "off",
                 imports: Imports | None = None) -> Model | int:
    """What `pogc check` does with a file: a model is compiled (the `Model`); a library of subsystems has
    each subsystem checked (how many).  Parsed once; raises `PogError` with every problem.  `imports`: how
    files are read and parsed, this one's text and its imports' (the language server's caches; by default
    parsed each time, imports read from disk)."""
    imports = imports or Imports(lambda source, name: parse(source, name, limits))
    try:
        module = imports.parse(text, file)
    except PogError as error:
        raise PogError(error.diagnostics, {**error.sources, file: text}, error.omitted) from None
    if _is_library(module):
        return _check_library(module, text, file, limits, search_path, root, units, imports)
    return _compile_module(module, text, file, overrides, limits, search_path, root, units, imports)


def _is_library(module) -> bool:
    """A file of subsystems and imports only, such as models/lib/fluid.pog."""
    depth, top, subsystems = 0, [], 0
    for statement in module.statements:
        if isinstance(statement, ast.SubsystemDecl):
            depth, subsystems = depth + 1, subsystems + 1
        elif isinstance(statement, ast.EndDecl):
            depth -= 1
        elif depth == 0:
            top.append(statement)
    return subsystems > 0 and all(isinstance(s, ast.ImportDecl) for s in top)


def _check_library(module, text: str, file: str, limits: Limits, search_path: Sequence[str],
                   root: str | None = None, units: str = "off", imports: Imports | None = None) -> int:
    """Every subsystem of a library, instantiated with its defaults between two sections, through compose and
    check; every problem in the file it is in.  Returns how many subsystems it checked.  With `units="strict"`
    a parameter without a unit is an error (P703): a library's parameters say what a value given without one
    is in."""
    names = [s.name.id for s in module.statements if isinstance(s, ast.SubsystemDecl)]
    sources = {file: text}
    problems: list[Diagnostic] = []
    if units == "strict":
        problems += [Diagnostic("P703", f"parameter `{name.id}` of `{s.name.id}` has no unit", name.span, "no unit",
                                ("write its unit after its default, `C: positive = 1 [m^3/Pa]`, or `[1]` for a "
                                 "pure number",))
                     for s in module.statements if isinstance(s, ast.SubsystemDecl)
                     for name, default, _ in s.params if not isinstance(default, ast.Quantity)]
    for name in names:
        where = Span.point(file, 1, 1)
        probe = (ast.BlockDecl(ast.Name("probe", where), None, ast.Name(name, where), (), "", "", where),
                 ast.ChainDecl(None, None, (ast.SectionRef("a", where), ast.SectionRef("b", where)),
                               (ast.Name("probe", where),), None, where))
        try:
            composed = compose(replace(module, statements=module.statements + probe),
                               imports.parse if imports else (lambda source, label: parse(source, label, limits)),
                               tuple(search_path), None, limits, root, imports.read if imports else None)
            sources.update(composed.sources)
            check(composed.module, None, reserved_names(), limits, read_units(composed.module))
        except PogError as error:
            sources.update(error.sources)
            problems.extend(d for d in error.diagnostics if d not in problems)
    if problems:
        raise PogError(problems, sources)
    return len(names)


def read_source(path: str | Path, limits: Limits = DEFAULT_LIMITS) -> str:
    """The text of a model file; at most a little more than the size limit is read, so `parse` can refuse it."""
    try:
        with open(path, "rb") as stream:
            data = stream.read(limits.source_size + 1)
        # past the limit the text is cut, maybe inside a character; `parse` refuses it by its size anyway
        return data.decode("utf-8", "replace" if len(data) > limits.source_size else "strict").removeprefix("\ufeff")
    except (OSError, UnicodeDecodeError, ValueError) as error:  # ValueError: a NUL in the path
        reason = error.strerror if isinstance(error, OSError) and error.strerror else str(error)
        raise PogError([Diagnostic("P501", f"cannot read `{shown_path(path)}`: {reason}", None,
                                   hints=("check the path; model files end in `.pog`",))]) from None


def load(path: str | Path, limits: Limits = DEFAULT_LIMITS, search_path: Sequence[str] = (), root: str | None = None,
         units: str = "off", **overrides) -> Model:
    """Load and compile a `.pog` file; keyword arguments override dims, params and input defaults
    (an instance's parameter by its dotted name: `**{"intake.throttle.A": 2e-4}`).  `units`: as for
    `compile_source` ("check" or "strict" check the model's units)."""
    return compile_source(read_source(path, limits), str(path), overrides, limits, search_path, root, units)

