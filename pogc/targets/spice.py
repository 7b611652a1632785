"""Target `spice`: a model's linear networks as a netlist ngspice runs (`pogc gen FILE --target spice`).

Every element of the model's `network` statements becomes its SPICE card by its analogy (a mass or an
inertia a capacitor, a spring an inductor of 1/k, a damper a resistor of 1/b, the domain stated in the
header), its inputs the sources (`DC` at their defaults, or the `PULSE`/`PWL`/`SIN` an imported source
recorded in its doc), its parameters `.param` cards, and a `.tran` over five of the slowest time constants
at a fiftieth of the fastest.  A transformer is the usual E and F pair (with a 0 V sense source), a gyrator
two G sources, coupled inductors two L and a K.  What SPICE cannot say (a law, a stored energy, a source
term, a gain or a value that moves with a state, a sized element) is refused at the element, positioned.
Not in `--target all`: a model of chains has no netlist.
"""

from __future__ import annotations

import math
import re
from decimal import Decimal
from fractions import Fraction

import sympy as sp

from pogc.compiler.model import Model
from pogc.ground import units
from pogc.ground.diagnostics import Diagnostic, PogError, Span
from pogc.ground.limits import fitting
from pogc.importing.expressions import PREFIX_SUFFIX, number_text, read_number
from pogc.network.lower import has_networks
from pogc.network.printer import expression_text
from pogc.source import ast
from pogc.source.syntax import parse
from pogc.targets.registry import Comment, Target, banner_text

SPICE_COMMENT = Comment("* ")
# The element words by the SPICE card they become, with the unit their value is in.
C_LIKE = {"capacitor": ("C", "F"), "mass": ("m", "kg"), "inertia": ("J", "kg*m^2"), "volume": ("C", "m^3/Pa")}
L_LIKE = {"inductor": ("L", "H"), "inertance": ("L", "kg/m^4")}
UNIT_BASES = ("ohm", "F", "H", "V", "A", "S", "kg", "N", "Pa")
_FUNCTIONS = {"sqrt": "sqrt", "exp": "exp", "log": "ln", "sin": "sin", "cos": "cos", "tan": "tan", "atan": "atan",
              "abs": "abs", "min": "min", "max": "max", "sinh": "sinh", "cosh": "cosh", "tanh": "tanh"}
_SIGNAL_DOC = re.compile(r"(PULSE|PWL|SIN)\(([-+0-9.A-Za-z ]*)\)")


def _refuse(message: str, span: Span | None, label: str, advice: str) -> PogError:
    return PogError([Diagnostic("P811", message, span, label, (advice,))])


class _Writer:
    def __init__(self, model: Model, module: ast.Module):
        self.model = model
        self.module = module
        self.lines: list[str] = []
        self.used: dict[str, str] = {}  # a card or parameter name in lower case -> the name it is for
        self.states = {name.split("[")[0] for name in model.states}

    def name(self, wanted: str, letter: str, span: Span) -> str:
        card = wanted if wanted[0].lower() == letter.lower() else f"{letter}{wanted}"
        key = card.lower()
        if key in self.used and self.used[key] != wanted:
            raise _refuse(f"`{wanted}` and `{self.used[key]}` would be one name in SPICE, which ignores case",
                          span, "the same name in SPICE", "rename one of them")
        self.used[key] = wanted
        return card

    # ---- values -----------------------------------------------------------------------------------------
    def expression(self, node: ast.Expr) -> str:
        """A `.pog` expression as SPICE's: every operand parenthesised, `^` as `pow`, `log` as `ln`."""
        if isinstance(node, ast.Number):
            return node.text
        if isinstance(node, ast.Name):
            if node.id in self.states or node.id == "t":
                raise _refuse(f"`{node.id}` moves with the simulation: SPICE's elements hold fixed values", node.span,
                              "a state or the time", "a modulated element has no netlist: give it a fixed value")
            return node.id
        if isinstance(node, ast.Unary) and node.op == "-":
            return f"(-{self.expression(node.operand)})"
        if isinstance(node, ast.Binary) and node.op in "+-*/":
            return f"({self.expression(node.left)}{node.op}{self.expression(node.right)})"
        if isinstance(node, ast.Binary) and node.op == "^":
            return f"pow({self.expression(node.left)}, {self.expression(node.right)})"
        if isinstance(node, ast.Call) and node.function.id in _FUNCTIONS:
            return f"{_FUNCTIONS[node.function.id]}(" + ", ".join(self.expression(a) for a in node.args) + ")"
        raise _refuse(f"`{expression_text(node)}` cannot be written in a netlist", node.span, "not in SPICE",
                      "a netlist's values are numbers and expressions of parameters (+ - * / ^ and the usual "
                      "functions)")

    def value(self, node: ast.Expr, reciprocal: bool = False) -> str:
        """A value as SPICE text: a number in a unit with its suffix (`1 [kohm]` is `1k`), in SI otherwise."""
        if isinstance(node, ast.Quantity):
            text = self.quantity(node)
            return f"{{1/{text}}}" if reciprocal else text
        if isinstance(node, ast.Number) and not reciprocal:
            return node.text
        inner = self.expression(node)
        return f"{{1/{inner}}}" if reciprocal else f"{{{inner}}}"

    def quantity(self, node: ast.Quantity) -> str:
        if not isinstance(node.value, ast.Number):
            raise _refuse("a value with a unit in a netlist is a number", node.span, "not a number",
                          "write the number in its unit, or a parameter")
        for base in UNIT_BASES:
            prefix = node.unit[:-len(base)] if node.unit.endswith(base) else None
            if prefix == "":
                return node.value.text
            if prefix in PREFIX_SUFFIX:
                return f"{node.value.text}{PREFIX_SUFFIX[prefix]}"
        parsed = units.parse_one(node.unit)
        if not isinstance(parsed, units.Unit) or parsed.offset:
            raise _refuse(f"`[{node.unit}]` cannot be converted into SI units here", node.span, "unit",
                          "write the value in SI units")
        return _number(node.value.value * parsed.factor)

    # ---- the cards --------------------------------------------------------------------------------------
    def header(self) -> None:
        self.lines.append(_title(self.model))
        self.lines.append(f"* the networks of `{_comment(self.model.name)}`, by the mobility analogy where they are "
                          "not electrical: across = voltage, through = current")
        for statement in self.module.statements:
            if isinstance(statement, ast.ParamDecl):
                self.lines.append(f".param {self.name(statement.name.id, statement.name.id[0], statement.span)}="
                                  + self.value(statement.value if not statement.unit
                                               else ast.Quantity(statement.value, statement.unit, statement.span,
                                                                 statement.span)))
            elif isinstance(statement, ast.LetDecl):
                self.lines.append(f".param {self.name(statement.name.id, statement.name.id[0], statement.span)}="
                                  + self.value(statement.value))

    def network(self, decl: ast.NetworkDecl, inputs: dict[str, ast.InputDecl]) -> None:
        for item in decl.items:
            if isinstance(item, ast.NetworkNode):
                raise _refuse(f"node `{item.name.id}` holds several nodes: a netlist writes each branch", item.span,
                              "a sized node", "write the branches one by one")
            if isinstance(item, ast.NetworkPort):
                raise _refuse("a subsystem's network has no netlist of its own", item.span, "a port",
                              "generate the netlist of the model that places the subsystem")
            if isinstance(item, ast.NetworkSource):
                self.source(item, inputs[item.name.id])
            elif isinstance(item, ast.NetworkElement):
                self.element(item)

    def source(self, item: ast.NetworkSource, decl: ast.InputDecl) -> None:
        kind = decl.attribute.id if decl.attribute is not None else "across"
        letter = "V" if kind == "across" else "I"
        p, q = _nodes(item.terminals)
        default = "0"
        if decl.value is not None:
            default = self.value(ast.Quantity(decl.value, decl.unit, decl.span, decl.span) if decl.unit else decl.value)
        card = f"{self.name(item.name.id, letter, item.span)} {p} {q} DC {default}"
        signal = _SIGNAL_DOC.fullmatch(decl.doc.strip()) if decl.doc else None
        if signal is not None and all(_is_number(word) for word in signal.group(2).split()):
            card += f" {signal.group(1)}({' '.join(signal.group(2).split())})"
        self.lines.append(card)

    def element(self, item: ast.NetworkElement) -> None:
        if item.dims is not None:
            raise _refuse(f"`{item.name.id}` is {expression_text(item.dims)} elements: a netlist writes each",
                          item.dims.span, "a sized element", "write the elements one by one")
        args = self.arguments(item)
        kind = item.kind.id
        for refused in ("law", "energy", "source"):
            if refused in args:
                raise _refuse(f"`{item.name.id}`'s `{refused}` cannot be written in a netlist", args[refused].span,
                              "not linear", "a netlist holds linear elements: a resistor, a capacitor, an inductor, "
                                            "a transformer, a gyrator")
        name = item.name.id
        if kind in C_LIKE:
            p, q = _nodes(item.ports[0])
            self.lines.append(f"{self.name(name, 'C', item.span)} {p} {q} {self.value(args[C_LIKE[kind][0]])}"
                              + self.initial(args))
            leak = args.get("G") or args.get("b")
            if leak is not None:
                self.lines.append(f"{self.name(f'R{name}_leak', 'R', item.span)} {p} {q} {self.value(leak, True)}")
        elif kind in L_LIKE or kind == "spring":
            p, q = _nodes(item.ports[0])
            series = args.get("R")
            inner = f"{name}_series" if series is not None else q
            value = self.value(args["k"], True) if kind == "spring" else self.value(args[L_LIKE[kind][0]])
            self.lines.append(f"{self.name(name, 'L', item.span)} {p} {inner} {value}" + self.initial(args))
            if series is not None:
                self.lines.append(f"{self.name(f'R{name}_series', 'R', item.span)} {inner} {q} {self.value(series)}")
        elif kind in ("resistor", "conductance", "damper"):
            p, q = _nodes(item.ports[0])
            word = {"resistor": "R", "conductance": "G", "damper": "b"}[kind]
            self.lines.append(f"{self.name(name, 'R', item.span)} {p} {q} {self.value(args[word], word != 'R')}")
        elif kind == "coupled":
            self.coupled(item, args)
        elif kind in ("transformer", "gyrator"):
            self.two_port(item, args, kind)
        else:
            raise _refuse(f"`{name}` is a `{kind}` element, which has no netlist", item.kind.span, "no netlist",
                          "write it with the network's element words (capacitor, inductor, resistor, ...)")

    def arguments(self, item: ast.NetworkElement) -> dict[str, ast.Expr]:
        from_position = {"capacitor": ("C",), "mass": ("m",), "inertia": ("J",), "volume": ("C",),
                         "inductor": ("L", "R"), "inertance": ("L", "R"), "spring": ("k",), "resistor": ("R",),
                         "conductance": ("G",), "damper": ("b",), "transformer": ("K",), "gyrator": ("K",),
                         "coupled": ("L1", "L2", "k")}.get(item.kind.id, ())
        found: dict[str, ast.Expr] = {}
        positional = list(from_position)
        for argument in item.args:
            if argument.keyword is None:
                found[positional.pop(0) if positional else "?"] = argument.value
            else:
                found[argument.keyword.id] = argument.value
        return found

    def initial(self, args: dict[str, ast.Expr], name: str = "init") -> str:
        return f" IC={self.value(args[name])}" if name in args else ""

    def coupled(self, item: ast.NetworkElement, args: dict[str, ast.Expr]) -> None:
        card = self.name(item.name.id, "K", item.span)
        windings = []
        for index, terminals in enumerate(item.ports, start=1):
            p, q = _nodes(terminals)
            winding = self.name(f"L{card}_{index}", "L", item.span)
            series = args.get(f"R{index}")
            inner = f"{card}_{index}_series" if series is not None else q
            self.lines.append(f"{winding} {p} {inner} {self.value(args[f'L{index}'])}"
                              + self.initial(args, f"init{index}"))
            if series is not None:
                self.lines.append(f"{self.name(f'R{card}_{index}', 'R', item.span)} {inner} {q} {self.value(series)}")
            windings.append(winding)
        self.lines.append(f"{card} {windings[0]} {windings[1]} {self.value(args['k'])}")

    def two_port(self, item: ast.NetworkElement, args: dict[str, ast.Expr], kind: str) -> None:
        gain = args.get("K")
        if gain is None:
            raise _refuse(f"{kind} `{item.name.id}` has no gain", item.span, "no K", "write its K")
        if isinstance(gain, (ast.MatrixLiteral, ast.Comprehension)):
            raise _refuse(f"{kind} `{item.name.id}`'s gain is a matrix", gain.span, "a matrix gain",
                          "a netlist couples two single ports")
        k = self.value(gain)
        negative = f"{{-({k.strip('{}')})}}"
        (p1, q1), (p2, q2) = (_nodes(t) for t in item.ports)
        name = item.name.id
        # the cards' names open with their letter and then the element's, which the importer reads back
        if kind == "transformer":  # across(1) = K across(2): E at port 1; through(2) = -K through(1): F at port 2
            sense = self.name(f"V{name}_sense", "V", item.span)
            self.lines.append(f"{self.name(f'E{name}', 'E', item.span)} {p1} {name}_sense {p2} {q2} {k}")
            self.lines.append(f"{sense} {name}_sense {q1} DC 0")
            self.lines.append(f"{self.name(f'F{name}', 'F', item.span)} {p2} {q2} {sense} {negative}")
        else:  # through(1) = K across(2), through(2) = -K across(1)
            self.lines.append(f"{self.name(f'G{name}_1', 'G', item.span)} {p1} {q1} {p2} {q2} {k}")
            self.lines.append(f"{self.name(f'G{name}_2', 'G', item.span)} {p2} {q2} {p1} {q1} {negative}")

    def transient(self) -> None:
        """`.tran` over five of the slowest time constants, at a fiftieth of the fastest (at the defaults)."""
        import numpy as np  # only here: `pogc check` and `derive` import the targets, and never NumPy

        try:
            L = np.array(sp.Matrix(self.model.L).subs(self.model.numeric_defaults).evalf(), dtype=float)
            A = np.array(sp.Matrix(self.model.A).subs(self.model.numeric_defaults).evalf(), dtype=float)
            rates = np.abs(np.linalg.eigvals(np.linalg.solve(L, A)))
        except (TypeError, ValueError, np.linalg.LinAlgError):
            rates = np.array([])
        rates = rates[np.isfinite(rates) & (rates > 0)]
        fastest, slowest = (float(rates.max()), float(rates.min())) if rates.size else (1.0, 1.0)
        step = _round(1 / fastest / 50)
        end = _round(5 / slowest)
        self.lines.append("* the run: five of the slowest time constants, at a fiftieth of the fastest; initial "
                          "values as the model's (uic)")
        self.lines.append(f".tran {step!r} {end!r} uic")


def _round(value: float) -> float:
    digits = -int(math.floor(math.log10(value))) + 1
    return float(round(value, digits)) if math.isfinite(value) and value > 0 else 1.0


def _number(value: Fraction) -> str:
    return number_text(Decimal(value.numerator) / Decimal(value.denominator))


def _is_number(word: str) -> bool:
    return read_number(word) is not None


def _nodes(terminals: ast.Terminals) -> tuple[str, str]:
    return terminals.positive.id, terminals.negative.id


def _comment(text: str) -> str:
    return re.sub(r"[^\x20-\x7e]", "?", " ".join(text.split()))[:200]


def _title(model: Model) -> str:
    return f"{_comment(model.doc or model.name)}"


def _files(model: Model) -> dict[str, str | bytes]:
    assert model.origin is not None, "a compiled model keeps its source"
    module = parse(model.origin.source, model.file, fitting(model.origin.source))
    if not has_networks(module):
        raise _refuse(f"model `{model.name}` has no network: a netlist is written from a `network` statement",
                      None, "", "write the model's circuit as a `network` (docs/language.md, \"Networks\"), or "
                                "import a netlist with `pogc import`")
    writer = _Writer(model, module)
    inputs = {s.name.id: s for s in module.statements if isinstance(s, ast.InputDecl)}
    writer.header()
    for statement in module.statements:
        if isinstance(statement, ast.NetworkDecl):
            writer.network(statement, inputs)
    writer.transient()
    writer.lines.append(".end")
    title, *rest = writer.lines
    text = "\n".join([title, SPICE_COMMENT.wrap(_banner(model)), *rest]) + "\n"
    return {f"{model.name}.cir": text}


def _banner(model: Model) -> str:
    return banner_text(model, "spice")


TARGET = Target("spice", "a model's linear networks as a SPICE netlist ngspice runs (.cir)", _files,
                {".cir": SPICE_COMMENT}, in_all=False)
