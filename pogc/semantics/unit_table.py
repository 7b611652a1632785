"""Stage 2a, units read: the composed `ast.Module` -> `UnitTable`, or positioned P701/P704 errors.

Every `[unit]` a model writes — after a declaration, a chain's power, a
value in a named argument (`volume(V = 2.5 [l])`), an analogy — is parsed
(by pint, through `pogc.ground.units` and its cache) before `check`, because what
a unit means is what a value written in it is: `check` converts values
written in `mH`, `deg` or `l` into SI units with this table, whatever
`--units` says.  The dimension check itself is stage 3b (`unit_check`).
"""

from __future__ import annotations

from pogc.ground import units as U
from pogc.ground.diagnostics import Diagnostic, PogError, Span
from pogc.source import ast

_HOW = ("units are pint's (https://pint.readthedocs.io): `[Pa]`, `[kg/s]`, `[N*m]`, `[ohm]`, `[m^3/s]`; "
        "`[1]` for a pure number")


def written_units(module: ast.Module) -> list[tuple[str, Span | None, str]]:
    """(text, where, whose) of every unit the module writes."""
    found: list[tuple[str, Span | None, str]] = []
    for decl in module.statements:
        if isinstance(decl, ast.AnalogyDecl):
            found += [(decl.base, decl.base_span, "analogy"), (decl.meaning, decl.meaning_span, "analogy")]
            continue
        if isinstance(decl, ast.ChainDecl):
            if decl.power:
                found.append((decl.power, decl.power_span, f"chain `{decl.name.id if decl.name else ''}`"))
            continue
        unit = getattr(decl, "unit", "")
        if unit:
            found.append((unit, getattr(decl, "unit_span", None), decl.name.id))  # type: ignore[union-attr]
        # a Quantity is only ever a whole value: an argument's, or a subsystem parameter's (as a let or param)
        values = [a.value for a in decl.args] if isinstance(decl, ast.BlockDecl) else (
            [decl.value] if isinstance(decl, (ast.ParamDecl, ast.LetDecl)) else [])
        for value in values:
            if isinstance(value, ast.Quantity):
                found.append((value.unit, value.unit_span, "a value"))
    return found


def unit_problem(found: U.UnitProblem, owner: str, span: Span | None) -> Diagnostic:
    hints = [f"did you mean {', '.join(f'`[{s}]`' for s in found.suggestions)}?"] if found.suggestions else []
    return Diagnostic("P701", f"the unit of `{owner}`: {found.message}" if owner != "a value" else found.message,
                      span, "not a unit", tuple(hints + [_HOW]))


def read_units(module: ast.Module) -> U.UnitTable:
    """The table of a module's units; every unit that is not one is an error at its span."""
    written = written_units(module)
    if not written:
        return U.NO_UNITS
    parsed = U.parse(text for text, _, _ in written)
    problems: list[Diagnostic] = []
    for text, span, owner in written:
        found = parsed[text]
        if isinstance(found, U.UnitProblem):
            problems.append(unit_problem(found, owner, span))
    units = {text: unit for text, unit in parsed.items() if isinstance(unit, U.Unit)}
    analogy, texts = _analogies(module, units, problems)
    if problems:
        raise PogError(problems)
    table = U.UnitTable(units, analogy, texts)
    powers = [units[c.power] for c in module.statements if isinstance(c, ast.ChainDecl) and c.power in units]
    return table._replace(pseudo_power=any(table.dimension(power) != U.WATT for power in powers))


def _analogies(module: ast.Module, units, problems: list[Diagnostic]):
    analogy: dict[int, U.Dimension] = {}
    texts: list[tuple[str, str]] = []
    for decl in module.statements:
        if not isinstance(decl, ast.AnalogyDecl):
            continue
        base, meaning = units.get(decl.base), units.get(decl.meaning)
        if base is None or meaning is None:
            continue  # reported above
        index = next((k for k, e in enumerate(base.dimension) if e), None)
        single = sum(1 for e in base.dimension if e) == 1 and index is not None and base.dimension[index] == 1
        if not single or index is None or U.BASE[index] in ("kg", "m", "s") or not base.is_coherent:
            problems.append(Diagnostic(
                "P704", f"`[{decl.base}]` cannot stand for another unit", decl.base_span,
                "not an SI base unit of its own", (
                    "an analogy renames one SI base unit that power does not involve: `[A]`, `[K]`, `[mol]` or "
                    "`[cd]` (`analogy [A] = [m^3/s]`: currents are volume flows, so volts, W/A, are pressures); "
                    "kg, m and s keep their meaning",)))
            continue
        if index in analogy:
            problems.append(Diagnostic("P704", f"a second analogy for `[{U.BASE[index]}]`", decl.span,
                                       "given again"))
            continue
        if not meaning.is_coherent:
            problems.append(Diagnostic("P704", f"`[{decl.meaning}]` is not an SI unit of its dimension",
                                       decl.meaning_span, "scaled",
                                       (f"write it in SI units: `[{U.dimension_text(meaning.dimension)}]`",)))
            continue
        analogy[index] = meaning.dimension
        texts.append((decl.base, decl.meaning))
    return tuple(sorted(analogy.items())), tuple(texts)
