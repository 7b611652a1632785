"""POG Modeler's text format for a physical scheme, read into a `Circuit` (docs/importing.md).

One branch a line, comma-separated: `**, KEY, VALUE, ...` options, `--, N1, N2` a wire, `XY, N1, N2, KEY,
VALUE, ...` an element of domain X (`e m r i`) and kind Y, `CB, [N1; N2], [M1; M2], Kn, RULE, ...` a
coupling two-port.  Our reading of the format, and the choices it leaves open, are in docs/importing.md:
the reference node is the wires' class of `0`, or else that of the first mass or inertia's second node; a
store is named by its state (`En` of an across store, `Fn` of a through store), a static element by its
named variable; `Kn, NAME=VALUE` is a parameter; a leading `-` on `Kn` or on the store's variable turns the
branch round; a through source drives its through into its first node (`Pin, 1`: out of it).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from pogc.ground.diagnostics import Diagnostic, PogError, Span
from pogc.ground.limits import DEFAULT_LIMITS, Limits, hint
from pogc.importing.circuit import Circuit, Names, Parameter, Part, Source, Value, node_text
from pogc.importing.expressions import number_text, read_number

FORMAT = "POG Modeler scheme"
DOMAINS = {"e": ("electrical", "V", "A"), "m": ("translational", "m/s", "N"), "r": ("rotational", "rad/s", "N*m"),
           "i": ("hydraulic", "Pa", "m^3/s")}


@dataclass(frozen=True)
class Kind:
    element: str  # the network element it becomes ("" for a source)
    argument: str  # the element's argument its Kn gives
    inverse: bool  # Kn is the reciprocal of that argument
    state: str  # "across", "through" (which variable names it), "" for a static element, "source"
    unit: str  # Kn's unit


def _kinds() -> dict[str, Kind]:
    table = {
        "eC": Kind("capacitor", "C", False, "across", "F"), "iC": Kind("volume", "C", False, "across", "m^3/Pa"),
        "iK": Kind("volume", "C", True, "across", "Pa/m^3"),
        "eL": Kind("inductor", "L", False, "through", "H"), "iL": Kind("inertance", "L", False, "through", "kg/m^4"),
        "mM": Kind("mass", "m", False, "across", "kg"), "rJ": Kind("inertia", "J", False, "across", "kg*m^2"),
        "mE": Kind("spring", "k", True, "through", "m/N"), "rE": Kind("spring", "k", True, "through", "rad/(N*m)"),
        "mK": Kind("spring", "k", False, "through", "N/m"), "rK": Kind("spring", "k", False, "through", "N*m/rad"),
        "eR": Kind("resistor", "R", False, "", "ohm"), "iR": Kind("resistor", "R", False, "", "Pa*s/m^3"),
        "eG": Kind("conductance", "G", False, "", "S"), "iG": Kind("conductance", "G", False, "", "m^3/(Pa*s)"),
        "mB": Kind("damper", "b", False, "", "N*s/m"), "rB": Kind("damper", "b", False, "", "N*m*s/rad"),
        "mD": Kind("damper", "b", True, "", "m/(N*s)"), "rD": Kind("damper", "b", True, "", "rad/(N*m*s)"),
    }
    for word in ("eV", "rW", "iP", "mV"):
        table[word] = Kind("", "", False, "source-across", "")
    for word in ("eI", "rT", "iQ", "mF"):
        table[word] = Kind("", "", False, "source-through", "")
    return table


KINDS = _kinds()
DRAWING = frozenset({"An", "Ln", "Sh", "La", "Tr", "Zm", "Lt", "Lw", "ShY", "FnY", "Dir"})
_ASSIGNMENT = re.compile(r"(-?)([A-Za-z_][A-Za-z0-9_]*)(?:\s*=\s*(\S+))?")
_RULE = re.compile(r"F2\s*=\s*([A-Za-z_][A-Za-z0-9_]*)\s*\*\s*(F1|E1)")
_PAIR = re.compile(r"\[\s*([^;\]]+?)\s*;\s*([^;\]]+?)\s*\]")


def _error(code: str, message: str, span: Span, label: str = "", hints: tuple[str, ...] = ()) -> PogError:
    return PogError([Diagnostic(code, message, span, label, tuple(hints))])


@dataclass(frozen=True)
class Field:
    text: str
    span: Span


def _fields(line: str, file: str, number: int) -> list[Field]:
    found: list[Field] = []
    start = 0
    for piece in line.split(","):
        stripped = piece.strip()
        column = start + (len(piece) - len(piece.lstrip())) + 1
        found.append(Field(stripped, Span(file, number, column, number, column + max(len(stripped), 1))))
        start += len(piece) + 1
    return found


class _Wires:
    def __init__(self) -> None:
        self.parent: dict[str, str] = {}

    def find(self, node: str) -> str:
        self.parent.setdefault(node, node)
        while self.parent[node] != node:
            self.parent[node] = self.parent[self.parent[node]]
            node = self.parent[node]
        return node

    def join(self, a: str, b: str) -> None:
        ra, rb = self.find(a), self.find(b)
        if ra != rb:
            self.parent[rb] = ra


class ModelerReader:
    def __init__(self, path: Path, text: str, shown: str, limits: Limits):
        self.path, self.text, self.file, self.limits = path, text, shown, limits
        self.names = Names(case_sensitive=True)
        self.nodes = Names(case_sensitive=True, words=False)
        self.parameters: list[Parameter] = []
        self.params: dict[str, str] = {}
        self.notes: list[str] = []
        self.wires = _Wires()
        self.transfer: list[str | None] = [None, None]

    def lines(self) -> list[tuple[int, list[Field]]]:
        found = []
        for number, raw in enumerate(self.text.split("\n"), start=1):
            line = raw.rstrip("\r")
            if len(line) > self.limits.line_length:
                raise _error("P615", f"line {number} is {len(line):_} characters long, longer than the limit of "
                                     f"{self.limits.line_length:_}", Span(self.file, number, 1, number, 2), "too long",
                             (hint("line_length"),))
            if not line.strip() or line.lstrip().startswith(("%", "#")):
                continue
            found.append((number, _fields(line, self.file, number)))
        return found

    def parameter(self, field: Field, unit: str, origin: str, default_one: bool = True) -> tuple[str, bool]:
        """`NAME=VALUE`, `-NAME=VALUE` or `NAME`: the parameter's identifier (declared once), and the `-`."""
        match = _ASSIGNMENT.fullmatch(field.text)
        if match is None:
            raise _error("P812", f"`{field.text}` is not `NAME=VALUE`", field.span, "not a parameter",
                         ("write `Kn, R_1=10`",))
        minus, name, value_text = match.groups()
        if name in self.params:
            if value_text is not None:
                raise _error("P202", f"parameter `{name}` is given a value twice", field.span, "again")
            return self.params[name], bool(minus)
        identifier = self.names.identifier(name, "p")
        self.params[name] = identifier
        if value_text is None:
            value = Value("1", unit, "1")
            self.notes.append(f"`{name}` has no value in the scheme; pogc gives it 1 (set it with "
                              f"--set {identifier}=...)")
        else:
            number = read_number(value_text)
            if number is None or number.prefix not in ("", None):
                raise _error("P812", f"`{value_text}` is not a number", field.span, "not a number",
                             ("a value is a plain number: `1e-4`, `0.5`",))
            text = number_text(number.value)
            value = Value(text, unit, text)
        self.parameters.append(Parameter(identifier, value, origin))
        return identifier, bool(minus)

    def variable(self, field: Field) -> tuple[str, str | None, bool]:
        match = _ASSIGNMENT.fullmatch(field.text)
        if match is None:
            raise _error("P812", f"`{field.text}` is not a variable's name", field.span, "not a name",
                         ("write `En, V_C=0` (a name, and an initial value for a store)",))
        minus, name, value = match.groups()
        if value is not None and read_number(value) is None:
            raise _error("P812", f"`{value}` is not a number", field.span, "not a number")
        return name, value, bool(minus)

    def read(self) -> Circuit:
        elements: list[tuple[int, list[Field]]] = []
        for number, fields in self.lines():
            head = fields[0].text
            if head == "**":
                self.options(fields)
            elif head == "--":
                if len(fields) != 3 or not fields[1].text or not fields[2].text:
                    raise _error("P812", "a wire is `--, N1, N2`", fields[0].span, "not a wire")
                self.wires.join(fields[1].text, fields[2].text)
            elif head == "CB" or head in KINDS:
                elements.append((number, fields))
            else:
                raise _error("P811", f"`{head}` is not an element of POG Modeler's text format", fields[0].span,
                             "unknown element", ("an element is a domain letter (e, m, r, i) and a kind (C, L, R, G, "
                                                 "M, J, K, E, B, D, V, I, F, W, T, P, Q), or CB, `--` or `**`",))
        reference = self.reference(elements)
        sources: list[Source] = []
        parts: list[Part] = []
        for number, fields in elements:
            origin = f"{self.file}:{number}"
            if fields[0].text == "CB":
                parts.append(self.coupling(fields, origin, reference))
                continue
            item = self.element(fields, origin, reference)
            if isinstance(item, Source):
                sources.append(item)
            else:
                parts.append(item)
        if self.transfer[0] is not None or self.transfer[1] is not None:
            if None in self.transfer:
                self.notes.append("the scheme names only one end of its transfer function (Hs_In, Hs_Out)")
        transfer = (self.transfer[0], self.transfer[1]) if None not in self.transfer else None
        name = Names().identifier(self.path.stem, "scheme")
        return Circuit(name, f"{self.path.name}, a POG Modeler scheme", self.file, FORMAT, tuple(self.parameters),
                       tuple(sources), tuple(parts), tuple(self.notes), None, transfer,  # type: ignore[arg-type]
                       ("pogc", "import", self.file))

    def options(self, fields: list[Field]) -> None:
        pairs = fields[1:]
        for key, value in zip(pairs[0::2], pairs[1::2]):
            if key.text == "Hs_In":
                self.transfer[0] = self.names.identifier(value.text, "u")
            elif key.text == "Hs_Out":
                self.transfer[1] = self.names.identifier(value.text, "y")

    def reference(self, elements: list[tuple[int, list[Field]]]) -> str:
        """The reference node's class: that of `0`, else of the first mass or inertia's second node, else of
        the first element's second node."""
        if "0" in self.wires.parent or any(f.text == "0" for _, fields in elements for f in fields[1:3]):
            return self.wires.find("0")
        for _, fields in elements:
            if fields[0].text in ("mM", "rJ") and len(fields) > 2:
                return self.wires.find(fields[2].text)
        for _, fields in elements:
            if fields[0].text != "CB" and len(fields) > 2:
                return self.wires.find(fields[2].text)
        return "0"

    def node(self, field: Field, reference: str) -> str:
        text = field.text
        if not text or "[" in text:
            raise _error("P812", f"`{text}` where a node was expected", field.span, "not a node")
        found = self.wires.find(text)
        return "0" if found == reference else node_text(found, self.nodes)

    def keys(self, fields: list[Field], start: int) -> dict[str, Field]:
        found: dict[str, Field] = {}
        rest = fields[start:]
        if len(rest) % 2:
            raise _error("P812", f"`{rest[-1].text}` has no value", rest[-1].span, "a key without a value",
                         ("keys come in pairs: `Kn, R_1=10, En, V_R1`",))
        for key, value in zip(rest[0::2], rest[1::2]):
            if key.text in found:
                raise _error("P202", f"key `{key.text}` is given twice", key.span, "again")
            found[key.text] = value
        return found

    def element(self, fields: list[Field], origin: str, reference: str) -> Source | Part:
        word = fields[0].text
        kind = KINDS[word]
        domain, across_unit, through_unit = DOMAINS[word[0]]
        if len(fields) < 3:
            raise _error("P812", f"`{word}` needs two nodes", fields[0].span, "no nodes",
                         (f"write `{word}, 1, 0, ...`",))
        p, q = self.node(fields[1], reference), self.node(fields[2], reference)
        keys = self.keys(fields, 3)
        if kind.state.startswith("source"):
            across = kind.state == "source-across"
            named = keys.get("En" if across else "Fn")
            if named is None:
                raise _error("P812", f"a source needs the name of its {'across (En)' if across else 'through (Fn)'}",
                             fields[0].span, "unnamed source", (f"write `{word}, {fields[1].text}, {fields[2].text}, "
                                                                f"{'En' if across else 'Fn'}, NAME`",))
            source_name, initial_text, minus = self.variable(named)
            identifier = self.names.identifier(source_name, "u")
            unit = across_unit if across else through_unit
            number = read_number(initial_text) if initial_text else None
            default = Value(number_text(number.value) if number is not None else "0", unit)
            power_in = keys.get("Pin")
            drawn_out = power_in is not None and power_in.text.strip() in ("1", "+1")
            if across:
                nodes = (q, p) if minus else (p, q)
            else:  # drives its through into its first node, unless it takes power in (`Pin, 1`)
                nodes = (p, q) if drawn_out != minus else (q, p)
            return Source(identifier, "across" if across else "through", nodes, default, unit, origin,
                          f"{domain} source")
        if "Kn" not in keys:
            raise _error("P812", f"`{word}` needs its parameter `Kn`", fields[0].span, "no Kn",
                         ("write `Kn, NAME=VALUE`",))
        parameter, reversed_branch = self.parameter(keys["Kn"], kind.unit, origin)
        value = Value(f"1 / {parameter}" if kind.inverse else parameter)
        args: list[tuple[str | None, Value]] = [(kind.argument, value)]
        name: str | None = None
        if kind.state:
            variable = keys.get("En" if kind.state == "across" else "Fn")
            if variable is not None:
                name, initial, minus = self.variable(variable)
                reversed_branch ^= minus
                if initial is not None:
                    unit = across_unit if kind.state == "across" else through_unit
                    start = read_number(initial)
                    assert start is not None  # `variable` checked it
                    args.append(("init", Value(number_text(start.value), unit)))
            state_unit = across_unit if kind.state == "across" else through_unit
        else:
            variable = keys.get("En") or keys.get("Fn")
            if variable is not None:
                name = self.variable(variable)[0]
            state_unit = ""
        identifier = self.names.identifier(name or f"{parameter}_e", "e")
        ports = ((q, p),) if reversed_branch else ((p, q),)
        return Part(identifier, kind.element, tuple(args), ports, state_unit, origin)

    def coupling(self, fields: list[Field], origin: str, reference: str) -> Part:
        if len(fields) < 5:
            raise _error("P812", "a coupling is `CB, [N1; N2], [M1; M2], Kn, RULE, ...`", fields[0].span, "too short")
        firsts, seconds = (_PAIR.fullmatch(f.text) for f in fields[1:3])
        for match, field in ((firsts, fields[1]), (seconds, fields[2])):
            if match is None:
                raise _error("P812", f"`{field.text}` is not a pair of nodes `[N1; N2]`", field.span, "not a pair")
        assert firsts is not None and seconds is not None
        keys = self.keys(fields, 3)
        rule_field = keys.get("Kn")
        if rule_field is None:
            raise _error("P812", "a coupling needs `Kn, F2=K*F1` or `Kn, F2=K*E1`", fields[0].span, "no rule")
        rule = _RULE.fullmatch(rule_field.text.replace(" ", ""))
        if rule is None:
            raise _error("P811", f"`{rule_field.text}` is not a rule pogc takes", rule_field.span, "unknown rule",
                         ("`F2=K*F1` is a transformer, `F2=K*E1` a gyrator",))
        gain_name, read = rule.groups()
        gain = self.parameter(Field(gain_name, rule_field.span), "", origin)[0]
        def at(field: Field, text: str) -> Field:
            return Field(text.strip(), field.span)
        port1 = (self.node(at(fields[1], firsts.group(1)), reference), self.node(at(fields[2], seconds.group(1)),
                                                                                 reference))
        port2 = (self.node(at(fields[1], firsts.group(2)), reference), self.node(at(fields[2], seconds.group(2)),
                                                                                 reference))
        kind = "transformer" if read == "F1" else "gyrator"
        identifier = self.names.identifier(f"{'T' if kind == 'transformer' else 'G'}_{gain}", "cb")
        return Part(identifier, kind, (("K", Value(gain)),), (port1, port2), "", origin)


def read_scheme(path: Path, text: str, shown: str, limits: Limits = DEFAULT_LIMITS) -> tuple[Circuit, dict[str, str]]:
    reader = ModelerReader(path, text, shown, limits)
    try:
        return reader.read(), {shown: text}
    except PogError as error:
        raise PogError(error.diagnostics, {shown: text}) from None


__all__ = ["read_scheme"]
