"""Checking names: every declaration named once, and no name the language or a target reserves.

The language reserves its keywords, built-ins and attribute words; the
generated languages reserve their own keywords, which the targets registry
hands to `check` (so this package never imports a target).
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from typing import Any

from pogc.ground.diagnostics import DiagnosticSink
from pogc.semantics.expressions import BUILTIN_CONSTANTS, BUILTIN_FUNCTIONS
from pogc.source import ast
from pogc.source.syntax import KEYWORDS

ATTRIBUTE_WORDS = frozenset({"across", "through", "positive", "nonnegative", "real"})
LANGUAGE_RESERVED = KEYWORDS | BUILTIN_FUNCTIONS | frozenset(BUILTIN_CONSTANTS) | ATTRIBUTE_WORDS
SETTABLE = (ast.DimDecl, ast.ParamDecl, ast.InputDecl)


def identifier(name: str) -> str:
    """A model name as an identifier of the generated languages: an instance's `intake.throttle.A` is
    `intake_throttle_A` (the checker refuses two names that come out the same)."""
    return name.replace(".", "_")


def why_reserved(name: str, reserved: Mapping[str, str]) -> str | None:
    """Who needs this name (a sentence fragment), or None when the name is free."""
    if name in LANGUAGE_RESERVED:
        return "the language"
    if name.startswith("__") or name.lower().startswith("pogc"):
        return "the generated code's own names"
    return reserved.get(name)


class Names:
    """The name-resolving part of the checker: declarations and `--set` names."""

    module: ast.Module
    overrides: dict[str, object]
    reserved: Mapping[str, str]
    sink: DiagnosticSink
    decls: dict[str, Any]  # the named statements (not chains or sections)
    order: list[str]

    def refuse_reserved(self, name: ast.Name, what: str) -> bool:
        owner = why_reserved(name.id, self.reserved)
        if owner is None:
            return False
        self.sink.error("P203", f"`{name.id}` is reserved and cannot name {what}", name.span,
                        f"reserved by {owner}", [f"pick another name: {owner} needs this one"])
        return True

    def declare_names(self) -> None:
        models = [s for s in self.module.statements if isinstance(s, ast.ModelDecl)]
        for extra in models[1:]:
            self.sink.error("P208", "more than one `model` declaration", extra.span, "second model name",
                            ["one file describes one model"], [("the first is", models[0].span)])
        for statement in self.module.statements:
            if not isinstance(statement, (ast.DimDecl, ast.ParamDecl, ast.InputDecl, ast.OutputDecl, ast.LetDecl,
                                          ast.FnDecl, ast.BlockDecl)):
                continue  # `compose` leaves no import, subsystem or port behind
            name = statement.name
            if self.refuse_reserved(name, "a model entity"):
                continue
            if name.id in self.decls:
                first = self.decls[name.id]
                self.sink.error("P202", f"`{name.id}` is declared twice", name.span, "declared again here",
                                ["rename one of them"], [("first declared", first.name.span)])
                continue
            self.decls[name.id] = statement
            self.order.append(name.id)
        for statement in self.module.statements:
            if isinstance(statement, ast.FnDecl):
                for local in statement.params:
                    self.refuse_reserved(local, "a function argument")
        self.refuse_identifier_clashes()
        self.refuse_conjugate_output_clashes()

    def refuse_conjugate_output_clashes(self) -> None:
        """Each input `V` has an output `y_V` (y = B'x) in every simulator, CSV and FMU: no other may take it."""
        for name in self.order:
            statement = self.decls[name]
            if not isinstance(statement, ast.InputDecl) or f"y_{name}" not in self.decls:
                continue
            other = self.decls[f"y_{name}"]
            self.sink.error("P202", f"`y_{name}` is the name of input `{name}`'s conjugate output", other.name.span,
                            "taken by the output y = B'x", [f"rename `y_{name}` or `{name}`"],
                            [("the input", statement.name.span)])

    def refuse_identifier_clashes(self) -> None:
        """Two names that become one identifier in generated code (`a.b` and `a_b`) are P202."""
        seen: dict[str, str] = {}
        for name in self.order:
            key = identifier(name)
            if key == name and "." not in name and key not in seen:
                seen[key] = name
                continue
            if key in seen and seen[key] != name:
                first = self.decls[seen[key]]
                self.sink.error("P202", f"`{name}` and `{seen[key]}` are both `{key}` in generated code",
                                self.decls[name].name.span, "the same identifier",
                                ["rename one of them: an instance's names become identifiers with `_` for `.`"],
                                [("the other one", first.name.span)])
                continue
            seen[key] = name
            if why_reserved(key, self.reserved) is not None and key != name:
                self.refuse_reserved(ast.Name(key, self.decls[name].name.span), "a model entity")

    def known_names(self) -> list[str]:
        return list(self.decls)

    def check_override_names(self) -> None:
        settable = [n for n, d in self.decls.items() if isinstance(d, SETTABLE)]
        for name in self.overrides:
            if isinstance(self.decls.get(name), SETTABLE):
                continue
            close = difflib.get_close_matches(name, settable, n=1)
            hint = [f"did you mean `{close[0]}`?"] if close else ["only `dim`, `param` and `input` values can be set"]
            if isinstance(self.decls.get(name), ast.BlockDecl):  # a state: where a run starts is not the model's
                hint = [f"`{name}` is a block: start a run elsewhere with `pogc simulate --init {name}=VALUE` (or "
                        "`--init equilibrium`), or set the parameter its `init` reads"]
            self.sink.error("P503", f"cannot set `{name}`: the model has no dim, param or input of that name",
                            None, hints=hint)
