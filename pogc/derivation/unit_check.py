"""Stage 3b, units: the composed `ast.Module` and its `Graph` -> `UnitSummary`, or positioned unit errors.

Every `[unit]` is parsed (by pint, through `pogc.ground.units`); then the dimension
of every expression follows from the dimensions of the names in it (a sum
of two different dimensions is an error at the sum), and the dimension of
every signal of every power section follows from the scheme: each block
kind relates the signals of its two sections (`RULES`, one rule per kind),
a source gives its section the unit of its input, and every section's
across x through is one power.  The signals are solved as a weighted
union-find over dimensions, so what one block says about a section reaches
every block on that section, and a contradiction names the block that
closed it, the two units and where each came from.

What has no unit is not checked (it is counted, and `--units strict` makes
it an error).  A number written in an expression adapts to the dimension
around it.  What a value written in `mH` or `deg` is in SI units is
`check`'s business (it converts with the same table, `unit_table`); this
stage counts those conversions.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from fractions import Fraction
from typing import Any, NamedTuple

from pogc.derivation.lower import Element, Graph
from pogc.ground import units as U
from pogc.ground.diagnostics import Diagnostic, PogError, Span
from pogc.ground.kinds import KINDS, SOURCE, DispatchTable
from pogc.ground.order import dependency_order
from pogc.source import ast

FREE = "free"  # a number: takes the dimension it meets
Dim = U.Dimension | str | None  # a dimension, FREE, or None (unknown: not checked)

SECOND: U.Dimension = (0, 0, 1, 0, 0, 0, 0)
POWER: U.Dimension = U.WATT
ENERGY: U.Dimension = (1, 2, -2, 0, 0, 0, 0)
_BOOLEAN_OPS = ("and", "or")
_COMPARE_OPS = ("<", "<=", ">", ">=", "==", "!=")
_PURE = ("sin", "cos", "tan", "asin", "acos", "atan", "sinh", "cosh", "tanh", "exp", "log")
MAX_FUNCTION_DEPTH = 32  # fns calling fns deeper than this are not checked (the work stays bounded)
STRICT = "strict"


# NamedTuples, not dataclasses: every command imports this module, and a dataclass costs ~0.8 ms to create
class UnitSummary(NamedTuple):
    """How much of a model its units checked."""

    quantities: int = 0
    checked: int = 0
    missing: tuple[str, ...] = ()  # quantities with no unit, declared or found
    converted: tuple[tuple[str, str], ...] = ()  # (name, unit) declared in a unit that is not SI-coherent
    analogy: tuple[tuple[str, str], ...] = ()  # (base unit, what it stands for)

    def text(self) -> str:
        if not self.quantities:
            return "units: no quantities"
        said = f"units: {self.checked} of {self.quantities} quantities"
        if self.missing:
            shown = ", ".join(self.missing[:5]) + (", ..." if len(self.missing) > 5 else "")
            said += f", {len(self.missing)} without a unit ({shown})"
        if self.converted:
            names = sorted({unit for _, unit in self.converted})
            said += f"; {len(self.converted)} converted from {', '.join(f'[{n}]' for n in names)} to SI"
        return said


_unit_text = U.named_text


class Origin(NamedTuple):
    """Where a dimension came from, for the secondary labels of an error."""

    what: str
    span: Span | None


class _Signals:
    """The weighted union-find: dim(v) = dim(parent[v]) * offset[v]; a root may have a known dimension."""

    def __init__(self) -> None:
        self.parent: dict = {}
        self.offset: dict = {}
        self.known: dict = {}  # root -> (Dimension, Origin)
        # the roots a reported contradiction joined: what follows from them repeats that error, and is not said
        self.poisoned: set = set()

    def poison(self, *nodes) -> None:
        self.poisoned.update(self.find(v)[0] for v in nodes)

    def is_poisoned(self, *nodes) -> bool:
        return any(self.find(v)[0] in self.poisoned for v in nodes)

    def find(self, v) -> tuple[object, U.Dimension]:
        path = []
        while self.parent.get(v, v) != v:
            path.append(v)
            v = self.parent[v]
        root, total = v, U.DIMENSIONLESS
        for node in reversed(path):  # from the root down: each node's offset to the root
            total = U.multiply(total, self.offset[node])
            self.parent[node], self.offset[node] = root, total
        return root, (self.offset[path[0]] if path else U.DIMENSIONLESS)

    def value(self, v) -> tuple[U.Dimension, Origin] | None:
        root, offset = self.find(v)
        found = self.known.get(root)
        return None if found is None else (U.multiply(found[0], offset), found[1])

    def fact(self, v, dimension: U.Dimension, origin: Origin) -> tuple[U.Dimension, Origin] | None:
        """dim(v) = dimension; the value it contradicts, if any."""
        root, offset = self.find(v)
        at_root = U.divide(dimension, offset)
        found = self.known.get(root)
        if found is None:
            self.known[root] = (at_root, origin)
            return None
        return None if found[0] == at_root else (U.multiply(found[0], offset), found[1])

    def relate(self, a, b, ratio: U.Dimension) -> tuple[U.Dimension, U.Dimension, Origin, Origin] | None:
        """dim(a) = dim(b) * ratio; on a contradiction (a's value, a's value through b, their origins)."""
        ra, oa = self.find(a)
        rb, ob = self.find(b)
        link = U.divide(U.multiply(ob, ratio), oa)  # dim(ra) = dim(rb) * link
        if ra == rb:
            if link == U.DIMENSIONLESS:
                return None
            return self._contradiction(a, b, ratio)
        ka, kb = self.known.get(ra), self.known.get(rb)
        if ka is not None and kb is not None and ka[0] != U.multiply(kb[0], link):
            return self._contradiction(a, b, ratio)
        self.parent[ra], self.offset[ra] = rb, link
        self.parent.setdefault(rb, rb)
        if ra in self.poisoned:
            self.poisoned.add(rb)
        if kb is None and ka is not None:
            self.known[rb] = (U.divide(ka[0], link), ka[1])
        self.known.pop(ra, None)
        return None

    def _contradiction(self, a, b, ratio):
        va, vb = self.value(a), self.value(b)
        if va is None or vb is None:
            return None  # a cycle of unknowns that disagrees: nothing to name (only FREE gains can do this)
        return va[0], U.multiply(vb[0], ratio), va[1], vb[1]


class _Units:
    def __init__(self, module: ast.Module, graph: Graph, mode: str, table: U.UnitTable):
        self.module = module
        self.graph = graph
        self.mode = mode
        self.table = table
        self.problems: list[Diagnostic] = []
        self.decls: dict[str, Any] = {}  # the declarations that hold a name (dims, params, ... blocks)
        self.fns: dict[str, ast.FnDecl] = {}
        self.dims: dict[str, Dim] = {}  # every name's dimension
        self.origins: dict[str, Origin] = {}
        self.declared: dict[str, U.Unit] = {}
        self.power: dict[str, tuple[U.Dimension, Origin]] = {}  # a section's power, where it is not W
        self.signals = _Signals()
        self.fn_depth = 0
        self.calls: dict[tuple, Dim] = {}  # a fn's result by (name, its arguments' dimensions)
        self.laws: list[tuple[Element, object, object, str]] = []  # (block, its law's input, output, bound name)
        self.reported: set[tuple[str, Span | None]] = set()

    # ---- diagnostics ---------------------------------------------------------------

    def error(self, code: str, message: str, span: Span | None, label: str = "", hints=(), notes=()) -> None:
        if (message, span) in self.reported:
            return
        self.reported.add((message, span))
        kept = tuple(dict.fromkeys((what, where) for what, where in notes if where is not None))
        self.problems.append(Diagnostic(code, message, span, label, tuple(hints), kept))

    # ---- declared units --------------------------------------------------------------

    def dimension(self, unit: U.Unit) -> U.Dimension:
        return self.table.dimension(unit)

    def read_powers(self) -> None:
        """Each section's power: W, or the pseudo-power a chain declares (`chain gas [Pa*kg/s]`), which reaches
        every chain that shares a section with it (a subsystem's inner chains meet the outer one at its ports)."""
        chains = [s for s in self.module.statements if isinstance(s, ast.ChainDecl)]
        find, labels = joined_sections(chains)
        declared: dict[str, tuple[U.Dimension, Origin]] = {}
        for chain in chains:
            unit = self.table.get(chain.power)
            if unit is None or not chain.sections:
                continue
            root, power = find(chain.sections[0].label), self.dimension(unit)
            origin = Origin(f"chain `{chain.name.id if chain.name else ''}` carries [{chain.power}]", chain.power_span)
            before = declared.setdefault(root, (power, origin))
            if before[0] != power:
                self.error("P702", f"chains that share a section carry different powers: {_unit_text(power)} and "
                                   f"{_unit_text(before[0])}", chain.power_span, "a second power",
                           ["the chains that meet at a section carry one power: declare it once, on one of them"],
                           [(before[1].what, before[1].span)])
        for label in labels:
            found = declared.get(find(label))
            if found is not None:
                self.power[label] = found

    def power_of(self, label: str) -> U.Dimension:
        found = self.power.get(label)
        return POWER if found is None else found[0]

    # ---- the names and their dimensions ---------------------------------------------

    def read_declarations(self) -> None:
        for decl in self.module.statements:
            if isinstance(decl, ast.FnDecl):
                self.fns[decl.name.id] = decl
            elif isinstance(decl, (ast.DimDecl, ast.ParamDecl, ast.InputDecl, ast.OutputDecl, ast.LetDecl,
                                   ast.BlockDecl)):
                self.decls[decl.name.id] = decl
                unit = self.table.get(getattr(decl, "unit", ""))
                if unit is not None:
                    self.declared[decl.name.id] = unit

    def declared_dim(self, name: str) -> U.Dimension | None:
        unit = self.declared.get(name)
        return None if unit is None else self.dimension(unit)

    def resolve_values(self) -> None:
        """Each name's dimension, in dependency order: declared, or found from its value."""
        def value_of(name: str) -> ast.Expr | None:
            decl = self.decls.get(name)
            if isinstance(decl, (ast.ParamDecl, ast.LetDecl, ast.OutputDecl, ast.InputDecl)):
                return decl.value
            return None

        def depends(name: str):
            if name in self.fns:  # a fn's dimension follows from the names its body reads
                value: ast.Expr | None = self.fns[name].body
            else:
                value = value_of(name)
            return [n for n in _names_in(value) if n in self.decls or n in self.fns] if value is not None else []

        for name in dependency_order(sorted(self.decls), depends, lambda start, path: None):
            if name not in self.decls:
                continue
            decl = self.decls[name]
            declared = self.declared_dim(name)
            if isinstance(decl, ast.DimDecl):
                self.dims[name] = FREE
                continue
            value = value_of(name)
            found = self.infer(value) if value is not None else None
            if declared is not None:
                self.dims[name] = declared
                self.origins[name] = Origin(f"`{name}` is declared in [{decl.unit}]", decl.unit_span)
                if isinstance(found, tuple) and found != declared and value is not None:
                    self.error("P702", f"`{name}` is declared in [{decl.unit}] ({U.dimension_text(declared)}), but its "
                                       f"value is in {_unit_text(found)}", _span_of(value), "this value",
                               [f"declare it in [{U.dimension_text(found)}], or change the value"],
                               [("declared here", decl.unit_span)])
            elif isinstance(decl, ast.BlockDecl):
                self.dims[name] = None
            elif isinstance(found, tuple):
                self.dims[name] = found  # a let, an output, or a parameter computed from others
                self.origins[name] = Origin(f"`{name}` is in {_unit_text(found)} by its value", decl.name.span)
            elif found == FREE and isinstance(decl, ast.LetDecl):
                self.dims[name] = FREE  # a number, written as an expression of numbers: it adapts as one
            else:
                self.dims[name] = None

    # ---- expressions --------------------------------------------------------------------

    def infer(self, node: ast.Expr | None, local: Mapping[str, Dim] | None = None) -> Dim:
        """The dimension of an expression, each node after its operands (no recursion: it may be deep)."""
        if node is None:
            return None
        local = dict(local or {})
        for index in _comprehension_indices(node):
            local.setdefault(index, FREE)
        results: dict[int, Dim] = {}
        stack: list[tuple[ast.Expr, bool]] = [(node, False)]
        while stack:
            current, ready = stack.pop()
            if id(current) in results:
                continue
            children = ast.operands(current)
            if not ready and children:
                stack.append((current, True))
                stack.extend((child, False) for child in children)
                continue
            results[id(current)] = self.combine(current, [results.get(id(c)) for c in children], local)
        return results[id(node)]

    def combine(self, node: ast.Expr, operands: list[Dim], local: Mapping[str, Dim]) -> Dim:
        if isinstance(node, ast.Number):
            return FREE
        if isinstance(node, ast.Name):
            if node.id in local:
                return local[node.id]
            if node.id == "pi":
                return FREE
            if node.id == "t":
                return SECOND
            if node.id in self.dims:
                return self.dims[node.id]
            return None
        if isinstance(node, ast.Unary):
            return U.DIMENSIONLESS if node.op == "not" else operands[0]
        if isinstance(node, ast.Binary):
            return self.binary(node, operands[0], operands[1])
        if isinstance(node, ast.MatrixLiteral):
            entries = list(zip(operands, (e for row in node.rows for e in row)))
            return self.agree(entries, node, "a matrix's entries")
        if isinstance(node, ast.Comprehension):
            return operands[0]
        if isinstance(node, ast.Call):
            return self.call(node, operands)
        if isinstance(node, ast.Quantity):  # `2.5 [l]` (check requires a number before the unit)
            unit = self.table.get(node.unit)
            return None if unit is None else self.dimension(unit)
        return None

    def agree(self, entries: list[tuple[Dim, ast.Expr]], node: ast.Expr, what: str) -> Dim:
        """The one dimension of several operands that must share it (FREE and unknown ones adapt)."""
        first: tuple[U.Dimension, ast.Expr] | None = None
        free = False
        for dim, expression in entries:
            if dim == FREE:
                free = True
            elif isinstance(dim, tuple):
                if first is None:
                    first = (dim, expression)
                elif dim != first[0]:
                    self.error("P702", f"{what} are in different units: {_unit_text(first[0])} and "
                                       f"{_unit_text(dim)}", _span_of(node), "units disagree",
                               ["quantities added, compared or chosen between must have one dimension"],
                               [(f"in {_unit_text(first[0])}", _span_of(first[1])),
                                (f"in {_unit_text(dim)}", _span_of(expression))])
                    return None
        if first is not None:
            return first[0]
        return FREE if free else None

    def binary(self, node: ast.Binary, left: Dim, right: Dim) -> Dim:
        op = node.op
        if op in ("+", "-"):
            return self.agree([(left, node.left), (right, node.right)], node, f"the two sides of `{op}`")
        if op in _COMPARE_OPS:
            self.agree([(left, node.left), (right, node.right)], node, f"the two sides of `{op}`")
            return U.DIMENSIONLESS
        if op in _BOOLEAN_OPS:
            return U.DIMENSIONLESS
        if op in ("*", "/"):
            if left is None or right is None:
                return None
            if left == FREE and right == FREE:
                return FREE
            a = U.DIMENSIONLESS if left == FREE else left
            b = U.DIMENSIONLESS if right == FREE else right
            assert isinstance(a, tuple) and isinstance(b, tuple)
            return U.multiply(a, b) if op == "*" else U.divide(a, b)
        if op == "^":
            return self.raise_to(node, left, right)
        return None

    def raise_to(self, node: ast.Binary, base: Dim, exponent: Dim) -> Dim:
        if isinstance(exponent, tuple) and exponent != U.DIMENSIONLESS:
            self.error("P702", f"an exponent in {_unit_text(exponent)}", _span_of(node.right), "not a pure number",
                       ["an exponent is a pure number"])
            return None
        if base in (None, FREE) or base == U.DIMENSIONLESS:
            return base
        assert isinstance(base, tuple)
        number = _constant(node.right)
        if number is None:
            self.error("P702", f"a quantity in {_unit_text(base)} raised to a power that is not a number",
                       _span_of(node), "its unit would depend on the exponent's value",
                       ["write the exponent as a number (`x^2`, `x^0.5`), or raise a pure number"])
            return None
        return U.power(base, number)

    def call(self, node: ast.Call, args: list[Dim]) -> Dim:
        name = node.function.id
        pairs = list(zip(args, node.args))
        if name in _PURE:
            if args and isinstance(args[0], tuple) and args[0] != U.DIMENSIONLESS:
                self.error("P702", f"`{name}` of a quantity in {_unit_text(args[0])}", _span_of(node.args[0]),
                           "not a pure number", [f"the argument of `{name}` is a pure number (an angle in rad is "
                                                 "one): divide by a reference quantity of its unit"])
            return U.DIMENSIONLESS
        if name == "sqrt":
            if args and isinstance(args[0], tuple):
                return U.power(args[0], Fraction(1, 2))
            return args[0] if args else None
        if name in ("abs", "diag") and args:
            return args[0]
        if name == "sign":
            return U.DIMENSIONLESS
        if name in ("min", "max", "sat"):
            return self.agree(pairs, node, f"the arguments of `{name}`")
        if name == "atan2":
            self.agree(pairs, node, "the arguments of `atan2`")
            return U.DIMENSIONLESS
        if name == "if":
            return self.agree(pairs[1:], node, "the two branches of `if`")
        if name in ("ones", "zeros", "eye"):
            return FREE
        if name == "entry":
            return args[0] if args else None
        function = self.fns.get(name)
        if function is None or self.fn_depth >= MAX_FUNCTION_DEPTH:
            return None
        key = (name, tuple(args))
        if key not in self.calls:  # once per fn and argument units: fns calling fns twice do not double the work
            self.fn_depth += 1
            try:
                self.calls[key] = self.infer(function.body, {p.id: a for p, a in zip(function.params, args)})
            finally:
                self.fn_depth -= 1
        return self.calls[key]

    # ---- the scheme -------------------------------------------------------------------

    def arg(self, element: Element, name: str) -> ast.Expr | None:
        decl = self.decls.get(element.name)
        if not isinstance(decl, ast.BlockDecl):
            return None
        kind = KINDS[decl.kind.id]
        positional = [a for a in decl.args if a.keyword is None]
        for argument in decl.args:
            if argument.keyword is not None and argument.keyword.id == name:
                return argument.value
        if name in kind.positional and kind.positional.index(name) < len(positional):
            return positional[kind.positional.index(name)].value
        return None

    def called(self, element: Element, name: str) -> str:
        """An argument as a message names it: `R`, or `R = b` where it is one name."""
        value = self.arg(element, name)
        return f"{name} = `{value.id}`" if isinstance(value, ast.Name) and value.id != name else name

    def arg_dim(self, element: Element, name: str, local: Mapping[str, Dim] | None = None) -> Dim:
        return self.infer(self.arg(element, name), local)

    def state_var(self, element: Element) -> object:
        return ("state", element.name)

    def slot(self, section: str, kind: str) -> object:
        return ("slot", section, kind)

    def check_scheme(self) -> None:
        for element in self.graph.elements:
            if not element.is_source and element.name in self.declared:
                declared = self.declared_dim(element.name)
                assert declared is not None
                block = self.graph.model.block(element.name)
                target = self.state_var(element) if block.facts.stores_state else ("output", element.name)
                self.signals.fact(target, declared, self.origins[element.name])
        # the sources and elaboration blocks first, the gains last: a contradiction is found at the block that
        # closes it, and a gain between two sides whose units the rest of the scheme fixed is the likeliest one
        for element in sorted(self.graph.elements, key=lambda e: e.is_connection):
            rule = RULES[SOURCE if element.is_source else element.kind]
            rule(self, element)
        self.deferred()
        for section in self.graph.sections:
            across = self.signals.value(self.slot(section.label, "across"))
            through = self.signals.value(self.slot(section.label, "through"))
            power = self.power_of(section.label)
            if across and through and U.multiply(across[0], through[0]) != power \
                    and not self.signals.is_poisoned(self.slot(section.label, "across"),
                                                     self.slot(section.label, "through")):
                product = U.multiply(across[0], through[0])
                pseudo = section.label in self.power
                self.error("P702", f"section ({section.label}) carries {_unit_text(across[0])} x "
                                   f"{_unit_text(through[0])} = {_unit_text(product)}, which is not "
                                   f"{'its chain' + chr(39) + 's power' if pseudo else 'a power'}, "
                                   f"{_unit_text(power)}", section.span, "not a power section",
                           ["the across and through signals of a power section multiply to a power (W); in an "
                            "electrical analogy, declare it: `analogy [A] = [m^3/s]`; a pseudo-power (pressure "
                            "times mass flow) is declared on its chain: `chain gas [Pa*kg/s] {...}`"],
                           [(f"the across signal, from: {across[1].what}", across[1].span),
                            (f"the through signal, found through the scheme from: {through[1].what}",
                             through[1].span)])

    def deferred(self) -> None:
        """The laws (their output follows once their input is known) and the power of half-known sections."""
        pending = list(self.laws)
        for _ in range(len(pending) + len(self.graph.sections) + 1):
            progress = False
            for item in list(pending):
                element, given, wanted, local_name = item
                value = self.signals.value(given)
                if value is None:
                    continue
                pending.remove(item)
                progress = True
                if local_name == "delta":
                    found = self.arg_dim(element, "law", {"delta": value[0]})
                    if isinstance(found, tuple):
                        self.relation_fact(element, wanted, found, f"the law of `{element.name}`")
                    continue
                energy = self.arg_dim(element, "energy", {"q": value[0]})
                if not isinstance(energy, tuple):
                    continue
                due = U.multiply(self.power_of(element.left_section), SECOND)
                if energy != due:
                    what = "an energy" if due == ENERGY else "its chain's power times a second"
                    needed = f"J ({U.dimension_text(due)})" if due == ENERGY else _unit_text(due)
                    self.error("P702", f"the stored energy of `{element.name}` is in {_unit_text(energy)}, not "
                                       f"{what}, {needed}",
                               _span_of(self.arg(element, "energy")),
                               "not an energy", ["E(q) is an energy: the state's unit times its section's other "
                                                 "signal's, times s"], [(value[1].what, value[1].span)])
                    continue
                self.relation_fact(element, wanted, U.divide(energy, value[0]), f"dE/dq of `{element.name}`")
            for section in self.graph.sections:
                across = self.signals.value(self.slot(section.label, "across"))
                through = self.signals.value(self.slot(section.label, "through"))
                if (across is None) != (through is None):
                    known, other = (across, "through") if across else (through, "across")
                    assert known is not None
                    self.signals.fact(self.slot(section.label, other), U.divide(self.power_of(section.label),
                                                                                  known[0]),
                                      Origin(f"the power of section ({section.label})", section.span))
                    progress = True
            if not progress:
                return

    def relation_fact(self, element: Element, var, dimension: U.Dimension, what: str) -> None:
        if self.signals.is_poisoned(var):
            return
        clash = self.signals.fact(var, dimension, Origin(what, element.span))
        if clash is not None:
            self.signals.poison(var)
            self.mismatch(element, what, dimension, clash[0], clash[1])

    def relation(self, element: Element, a, b, ratio: Dim, what: str, argument: str | None = None) -> None:
        """dim(a) = dim(b) * ratio, said by `what` (the block's `argument`, where the ratio is one)."""
        if not isinstance(ratio, tuple):
            return  # unknown, or a number written in place (it adapts: nothing to check)
        if self.signals.is_poisoned(a, b):
            self.signals.relate(a, b, ratio)  # joined still, so that what follows from it stays unsaid
            self.signals.poison(a, b)
            return
        clash = self.signals.relate(a, b, ratio)
        if clash is not None:
            self.signals.poison(a, b)
            here, through_b, origin_a, origin_b = clash
            hints = [_hint(element, what)]
            if argument is not None:
                needed = U.divide(U.multiply(ratio, here), through_b)
                hints.append(f"with the other units as they are, {self.called(element, argument)} would be in "
                             f"[{U.spelled(needed)}]")
            self.error("P702", f"units disagree at `{element.name}`: {what} gives {_describe(a)} "
                               f"{_unit_text(through_b)}, but it is {_unit_text(here)}", element.span,
                       "units disagree here", hints,
                       [*self.argument_units(element), (origin_b.what, origin_b.span), (origin_a.what, origin_a.span),
                        self.instance_of(element)])

    def mismatch(self, element: Element, what: str, found: U.Dimension, known: U.Dimension, origin: Origin) -> None:
        self.error("P702", f"units disagree at `{element.name}`: {what} is in {_unit_text(found)}, but "
                           f"{_unit_text(known)} is needed", element.span, "units disagree here",
                   [_hint(element, what)],
                   [*self.argument_units(element), (origin.what, origin.span), self.instance_of(element)])

    def argument_units(self, element: Element) -> list[tuple[str, Span | None]]:
        """A label at the unit of each parameter, input or let the block's arguments name: one of them is
        likeliest the unit that is wrong."""
        decl = self.decls.get(element.name)
        if not isinstance(decl, ast.BlockDecl):
            return []
        named = sorted({name for argument in decl.args for name in _names_in(argument.value)} & set(self.origins))
        return [(self.origins[name].what, self.origins[name].span) for name in named
                if not isinstance(self.decls.get(name), ast.BlockDecl)]

    def instance_of(self, element: Element) -> tuple[str, Span | None]:
        """Where the block was declared, when that is not where it is placed: the instance of a subsystem, whose
        ports join the sections of the model that uses it (no label otherwise)."""
        decl = self.decls.get(element.name)
        if not isinstance(decl, ast.BlockDecl) or decl.name.span is None or decl.span is None:
            return ("", None)
        name, body = decl.name.span, decl.span
        # an instance's own block (`self`) takes the instance's name, whose span is outside the block's statement
        inside = name.file == body.file and body.line <= name.line <= body.end_line
        return ("", None) if inside else (f"instance `{element.name}`: its ports join these sections", name)

    # ---- counting ------------------------------------------------------------------------

    def summary(self) -> UnitSummary:
        quantities, missing, converted = 0, [], []
        for name, decl in self.decls.items():
            if isinstance(decl, ast.DimDecl):
                continue
            if isinstance(decl, ast.BlockDecl):
                facts = KINDS.get(decl.kind.id)
                if facts is None or not facts.stores_state:
                    continue
                known = self.signals.value(("state", name)) is not None or name in self.declared
            else:
                known = isinstance(self.dims.get(name), tuple) or (isinstance(decl, ast.LetDecl)
                                                                   and self.dims.get(name) == FREE)
            quantities += 1
            if not known:
                missing.append(name)
            unit = self.declared.get(name)
            if unit is not None and not unit.is_coherent:
                converted.append((name, unit.text))
        if self.mode == STRICT:
            for name in missing:
                decl = self.decls[name]
                self.error("P703", f"`{name}` has no unit", decl.name.span, "no unit",
                           ["write its unit after its value, `[Pa]`, or `[1]` for a pure number (`--units "
                            "strict` asks every quantity for one)"])
        return UnitSummary(quantities, quantities - len(missing), tuple(missing), tuple(converted),
                           self.table.analogy_texts)


def joined_sections(chains) -> tuple[Callable[[str], str], Iterable[str]]:
    """The sections of chains that share one, joined: (each section's representative, every section's label).
    A chain's power reaches every section joined to its own (a subsystem's inner chains meet the outer one at
    its ports); `chains` are the syntax tree's or the checked model's, whatever has `.sections` of `.label`."""
    parent: dict[str, str] = {}

    def find(label: str) -> str:
        while parent.setdefault(label, label) != label:
            parent[label] = parent[parent[label]]
            label = parent[label]
        return label

    for chain in chains:
        for ref in chain.sections[1:]:
            parent[find(ref.label)] = find(chain.sections[0].label)
    return find, parent


def _describe(var) -> str:
    if var[0] == "slot":
        return f"the {var[2]} signal of section ({var[1]})"
    if var[0] == "state":
        return f"the state `{var[1]}`"
    return f"the output of `{var[1]}`"


def _hint(element: Element, what: str) -> str:
    return (f"check the units of `{element.name}`'s arguments and of what its sections join; {what} must agree "
            "with both sections")


# ---- the rules of each block kind ------------------------------------------------------------

def _other(kind: str) -> str:
    return "through" if kind == "across" else "across"


def _received(check: _Units, element: Element) -> str | None:
    """The kind of signal an elaboration block receives (its left section's upper line)."""
    return check.graph.section(element.left_section).kind


def _source(check: _Units, element: Element) -> None:
    if element.name == "0" or element.name not in check.dims:
        return
    dim = check.dims[element.name]
    if not isinstance(dim, tuple):
        return
    section = check.graph.section(element.right if element.left is None else element.left)  # type: ignore[arg-type]
    declared = check.graph.model.input(element.name).kind
    kind = declared or (section.kind if element.left is None else _other(section.kind) if section.kind else None)
    if kind is None:
        return
    origin = check.origins.get(element.name, Origin(f"input `{element.name}`", element.span))
    if check.signals.is_poisoned(check.slot(section.label, kind)):
        return
    clash = check.signals.fact(check.slot(section.label, kind), dim, origin)
    if clash is not None:
        check.signals.poison(check.slot(section.label, kind))
        check.error("P702", f"units disagree at source `{element.name}`: it gives the {kind} signal of section "
                            f"({section.label}) {_unit_text(dim)}, but it is {_unit_text(clash[0])}", element.span,
                    "units disagree here", ["the input's unit is that of the signal it drives"],
                    [(clash[1].what, clash[1].span), (origin.what, origin.span)])


def _dynamic(check: _Units, element: Element) -> None:
    received = _received(check, element) or _other(check.graph.model.block(element.name).state_kind or "")
    if received not in ("across", "through"):
        return
    stored = _other(received)
    state = check.state_var(element)
    left, right = element.left_section, element.right_section
    if check.arg(element, "energy") is not None:
        check.laws.append((element, state, check.slot(left, stored), "q"))
        check.relation(element, check.slot(left, received), state, U.divide(U.DIMENSIONLESS, SECOND),
                       "the rate q'")
        check.relation(element, check.slot(right, stored), check.slot(left, stored), U.DIMENSIONLESS,
                       "its output, the same on both sides,")
    else:
        check.relation(element, check.slot(left, stored), state, U.DIMENSIONLESS, "its state")
        check.relation(element, check.slot(right, stored), state, U.DIMENSIONLESS, "its state")
        coefficient = check.arg_dim(element, "L")
        if isinstance(coefficient, tuple):
            check.relation(element, check.slot(left, received), state, U.divide(coefficient, SECOND),
                           f"{check.called(element, 'L')} times the state's rate", "L")
    check.relation(element, check.slot(right, received), check.slot(left, received), U.DIMENSIONLESS,
                   "its summation, the same on both sides,")
    if check.arg(element, "energy") is None:
        check.relation(element, check.slot(left, received), state, check.arg_dim(element, "R"),
                       f"{check.called(element, 'R')} times the state", "R")
    source = check.arg_dim(element, "source")
    if isinstance(source, tuple):
        check.relation_fact(element, check.slot(left, received), source, f"the source of `{element.name}`")


def _static(check: _Units, element: Element) -> None:
    left, right = element.left_section, element.right_section
    for kind in ("across", "through"):
        check.relation(element, check.slot(right, kind), check.slot(left, kind), U.DIMENSIONLESS,
                       f"the {kind} signal, the same on both sides,")
    resistance, conductance = check.arg_dim(element, "R"), check.arg_dim(element, "G")
    if isinstance(resistance, tuple):
        check.relation(element, check.slot(left, "across"), check.slot(left, "through"), resistance,
                       f"{check.called(element, 'R')} (across = R through)", "R")
    if isinstance(conductance, tuple):
        check.relation(element, check.slot(left, "through"), check.slot(left, "across"), conductance,
                       f"{check.called(element, 'G')} (through = G across)", "G")
    received = _received(check, element)
    if received is None:
        return
    sent = _other(received)
    if element.name in check.declared:
        check.relation(element, check.slot(left, sent), ("output", element.name), U.DIMENSIONLESS,
                       "its declared unit")
    if check.arg(element, "law") is not None:
        check.laws.append((element, check.slot(left, received), check.slot(left, sent), "delta"))


def _connection(check: _Units, element: Element, swaps: bool) -> None:
    upper = _received(check, element)
    if upper is None:
        return
    gain = check.arg_dim(element, "K")
    if gain is None:
        return
    left, right = element.left_section, element.right_section
    lower = _other(upper)
    upper_right = lower if swaps else upper
    check.relation(element, check.slot(right, upper_right), check.slot(left, upper), gain,
                   f"the gain {check.called(element, 'K')}", "K")
    check.relation(element, check.slot(left, lower), check.slot(right, _other(upper_right)), gain,
                   f"the gain {check.called(element, 'K')} (transposed)")


# a kinematic block is in no chain: `_check_kinematics` checks its rate
RULES: DispatchTable[Callable[[_Units, Element], None]] = DispatchTable(
    "the unit check", {SOURCE: _source, "dynamic": _dynamic, "static": _static,
                       "connection": lambda c, e: _connection(c, e, False),
                       "gyrator": lambda c, e: _connection(c, e, True)}, applies_to=lambda kind: kind.in_chain)


def _check_kinematics(check: _Units) -> None:
    for decl in check.decls.values():
        if not isinstance(decl, ast.BlockDecl) or decl.kind.id != "kinematic":
            continue
        state = check.declared_dim(decl.name.id)
        rate_arg = next((a.value for a in decl.args if a.keyword is None or a.keyword.id == "rate"), None)
        rate = check.infer(rate_arg)
        if isinstance(state, tuple) and isinstance(rate, tuple) and rate != U.divide(state, SECOND):
            check.error("P702", f"the rate of `{decl.name.id}` is in {_unit_text(rate)}, but its state is in "
                                f"[{decl.unit}]: the rate must be in {_unit_text(U.divide(state, SECOND))}",
                        _span_of(rate_arg), "units disagree", ["x' = rate: the rate is the state's unit per second"],
                        [("declared here", decl.unit_span)])


# ---- helpers over the syntax tree ---------------------------------------------------------

def _span_of(node) -> Span | None:
    return getattr(node, "span", None)


def _names_in(node: ast.Expr) -> set[str]:
    found, stack = set(), [node]
    while stack:
        current = stack.pop()
        if isinstance(current, ast.Name):
            found.add(current.id)
        elif isinstance(current, ast.Call):
            found.add(current.function.id)
        stack.extend(ast.operands(current))
    return found


def _comprehension_indices(node: ast.Expr) -> set[str]:
    found, stack = set(), [node]
    while stack:
        current = stack.pop()
        if isinstance(current, ast.Comprehension):
            found.add(current.index.id)
        stack.extend(ast.operands(current))
    return found


def _constant(node: ast.Expr | None) -> Fraction | None:
    """The value of an exponent written as a number (`2`, `-1`, `0.5`, `1/3`), else None."""
    if isinstance(node, ast.Number):
        return node.value
    if isinstance(node, ast.Unary) and node.op in "+-":
        inner = _constant(node.operand) if isinstance(node.operand, ast.Number) else None
        return None if inner is None else (inner if node.op == "+" else -inner)
    if isinstance(node, ast.Binary) and node.op == "/" and isinstance(node.left, ast.Number) \
            and isinstance(node.right, ast.Number) and node.right.value != 0:
        return node.left.value / node.right.value
    return None


def check_units(module: ast.Module, graph: Graph, table: U.UnitTable, mode: str = "check") -> UnitSummary:
    """The units of a composed module checked through its scheme; raises `PogError` with every mismatch.
    `table`: the module's units, read by `unit_table.read_units`."""
    check = _Units(module, graph, mode, table)
    check.read_powers()
    check.read_declarations()
    check.resolve_values()
    for decl in module.statements:  # what no name holds: block arguments are read by the rules
        if isinstance(decl, ast.FnDecl) and not decl.params:
            check.infer(decl.body)
    _check_kinematics(check)
    check.check_scheme()
    summary = check.summary()
    if check.problems:
        raise PogError(check.problems)
    return summary
