"""Stage 3, lower: `CheckedModel` -> `Graph`, the POG scheme as sections and elements.

Chains are read left to right into power sections, each with what is attached
on its left and on its right.  This stage infers the dimension of every section,
checks that every section is connected on both sides and that every block is
used exactly once, and checks the across/through alternation that keeps the
states independent.
"""

from __future__ import annotations

import difflib
from collections import deque
from dataclasses import dataclass, field

import sympy as sp

from pogc.ground.diagnostics import DiagnosticSink, Span
from pogc.ground.kinds import KINDS, SOURCE
from pogc.semantics.checked import ChainEnd, CheckedModel, Placement, SectionRef
from pogc.semantics.expressions import describe_shape, is_matrix


@dataclass(frozen=True)
class Element:
    """A block or an end source placed in the scheme, between two sections."""

    id: str
    kind: str  # a block kind (`pogc.ground.kinds.KINDS`) or `pogc.ground.kinds.SOURCE`
    name: str  # block name, input name, or "0" for a zero source
    left: str | None  # section label
    right: str | None
    sign: int  # sources: +1 or -1
    gain: sp.ImmutableMatrix | None  # connections: K as a matrix of the section dimensions
    span: Span  # where the element is placed in a chain

    @property
    def is_source(self) -> bool:
        return self.kind == SOURCE

    @property
    def left_section(self) -> str:
        """The section on its left: a block always has one (an end source has one side only)."""
        assert self.left is not None, f"`{self.name}` ends the chain on its left"
        return self.left

    @property
    def right_section(self) -> str:
        assert self.right is not None, f"`{self.name}` ends the chain on its right"
        return self.right

    @property
    def connection_gain(self) -> sp.ImmutableMatrix:
        """K of a connection block, as a matrix of its two sections' dimensions (`lower` sets it)."""
        assert self.gain is not None, f"`{self.name}` is not a connection block"
        return self.gain

    @property
    def is_elaboration(self) -> bool:
        return not self.is_source and KINDS[self.kind].is_elaboration

    @property
    def is_connection(self) -> bool:
        return not self.is_source and KINDS[self.kind].is_connection

    @property
    def stores_energy(self) -> bool:
        return not self.is_source and KINDS[self.kind].stores_energy


@dataclass(frozen=True)
class Section:
    """A power section: its size, its across/through kind and the elements on each side."""

    label: str
    dim: int
    kind: str | None  # kind of the upper-line signal: across, through, or unknown
    left: tuple[str, ...]  # ids of the elements attached on the left
    right: tuple[str, ...]
    doc: str
    span: Span  # first place the section appears


@dataclass(frozen=True)
class Graph:
    """The scheme as sections and elements, what derive reads."""

    model: CheckedModel
    sections: tuple[Section, ...]
    elements: tuple[Element, ...]

    def element(self, element_id: str) -> Element:
        return self._elements[element_id]

    def section(self, label: str) -> Section:
        return self._sections[label]

    _elements: dict[str, Element] = field(init=False, repr=False, compare=False)
    _sections: dict[str, Section] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_elements", {e.id: e for e in self.elements})
        object.__setattr__(self, "_sections", {s.label: s for s in self.sections})

    @property
    def chains(self) -> tuple[tuple[str, ...], ...]:
        """The section labels of each chain, left to right (for layouts)."""
        return tuple(tuple(s.label for s in chain.sections) for chain in self.model.chains)


def _article(kind: str) -> str:
    return f"an {kind}" if kind == "across" else f"a {kind}"


def _label(section: str) -> str:
    return f"({section})"


class _Lowerer:
    def __init__(self, model: CheckedModel):
        self.model = model
        self.sink = DiagnosticSink()
        self.blocks = {b.name: b for b in model.blocks}
        self.inputs = {i.name: i for i in model.inputs}
        self.elements: list[Element] = []
        self.section_spans: dict[str, Span] = {}
        self.left: dict[str, list[str]] = {}
        self.right: dict[str, list[str]] = {}
        self.placed: dict[str, Span] = {}

    # ---- placing chains ----------------------------------------------------------

    def see_section(self, ref: SectionRef) -> str:
        self.section_spans.setdefault(ref.label, ref.span)
        self.left.setdefault(ref.label, [])
        self.right.setdefault(ref.label, [])
        return ref.label

    def place_source(self, source: ChainEnd, section: str, side: str) -> None:
        if source.name is None:
            name, element_id = "0", f"0@{section}:{side}"
        else:
            name = source.name
            if name not in self.inputs:
                known = [n for n in self.inputs]
                close = difflib.get_close_matches(name, known, n=1)
                what = "is not an input" if name in self.blocks or any(
                    p.name == name for p in self.model.params) else "is not declared"
                self.sink.error("P306", f"`{name}` {what}: a chain can only start or end with an input",
                                source.name_span, "not an input",
                                [f"did you mean `{close[0]}`?" if close else
                                 "declare it with `input NAME = VALUE`, or end the chain with `0`"])
                return
            element_id = f"{name}@{section}:{side}"
        left, right = (None, section) if side == "left" else (section, None)
        self.elements.append(Element(element_id, SOURCE, name, left, right, source.sign, None, source.span))
        (self.left if side == "left" else self.right)[section].append(element_id)

    def place_block(self, name: Placement, left: str, right: str) -> None:
        block = self.blocks.get(name.name)
        if block is None:
            close = difflib.get_close_matches(name.name, list(self.blocks), n=1)
            declared = any(n == name.name for n in [p.name for p in self.model.params] + list(self.inputs))
            message = f"`{name.name}` is not a block" if declared else f"unknown block `{name.name}`"
            self.sink.error("P201", message, name.span, "not a block",
                            [f"did you mean `{close[0]}`?" if close else "declare it with `block NAME: KIND(...)`"])
            return
        if not block.facts.in_chain:
            self.sink.error("P204", f"`{name.name}` is a {block.kind} block and cannot sit in a chain", name.span,
                            block.kind, [f"{block.facts.doc}: it is not part of the scheme"])
            return
        if name.name in self.placed:
            self.sink.error("P303", f"block `{name.name}` is used twice in the scheme", name.span, "used again",
                            ["each block sits between exactly one pair of sections; declare a second block"],
                            [("first used", self.placed[name.name])])
            return
        self.placed[name.name] = name.span
        self.elements.append(Element(name.name, block.kind, name.name, left, right, 1, None, name.span))
        self.right[left].append(name.name)
        self.left[right].append(name.name)

    def place_chains(self) -> None:
        for chain in self.model.chains:
            labels = [self.see_section(ref) for ref in chain.sections]
            if chain.left is not None:
                self.place_source(chain.left, labels[0], "left")
            for index, name in enumerate(chain.blocks):
                self.place_block(name, labels[index], labels[index + 1])
            if chain.right is not None:
                self.place_source(chain.right, labels[-1], "right")
        for block in self.model.blocks:
            if block.facts.in_chain and block.name not in self.placed:
                self.sink.error("P303", f"block `{block.name}` is declared but not used in any chain", block.span,
                                "never used", ["place it between two sections in a `chain`, or remove it"])

    def check_documented_sections(self) -> None:
        for statement in self.model.section_docs:
            label = statement.label
            if label not in self.section_spans:
                close = difflib.get_close_matches(label, list(self.section_spans), n=1)
                self.sink.error("P201", f"section `{_label(label)}` is not in any chain", statement.span,
                                "unknown section", [f"did you mean `{_label(close[0])}`?" if close else
                                                    "document the sections that the chains use"])

    def check_connected(self) -> None:
        for label, span in self.section_spans.items():
            for side, attached in (("left", self.left[label]), ("right", self.right[label])):
                if attached:
                    continue
                end = "start the chain with `INPUT ->`" if side == "left" else "end the chain with `<- INPUT`"
                self.sink.error("P302", f"section `{_label(label)}` has nothing on its {side}", span,
                                f"open on the {side}",
                                [f"{end} (or `0` for a signal held at zero), or continue another chain from "
                                 f"`{_label(label)}`"])

    # ---- dimensions -----------------------------------------------------------

    def infer_dims(self) -> dict[str, int]:
        fixed: dict[str, tuple[int, str, Span]] = {}
        parent = {label: label for label in self.section_spans}

        def find(label: str) -> str:
            while parent[label] != label:
                parent[label] = parent[parent[label]]
                label = parent[label]
            return label

        def fix(label: str, dim: int, why: str, span: Span) -> None:
            root = find(label)
            if root in fixed:
                have, have_why, have_span = fixed[root]
                if have != dim:
                    self.sink.error("P301", f"dimension mismatch at section `{_label(label)}`: {why}, but "
                                            f"{have_why}", span, f"{dim} here, {have} there",
                                    ["to join a vector to a scalar, put a fan-out or fan-in connection between "
                                     "them, e.g. `connection(ones(n))` and `connection(ones(n)')`"],
                                    [(f"{have} set here", have_span)])
                return
            fixed[root] = (dim, why, span)

        def union(a: str, b: str, span: Span, why: str) -> None:
            ra, rb = find(a), find(b)
            if ra == rb:
                return
            parent[rb] = ra
            if rb in fixed:
                dim, fix_why, fix_span = fixed.pop(rb)
                fix(ra, dim, fix_why, fix_span)

        for element in self.elements:
            if element.is_elaboration:
                block = self.blocks[element.name]
                n = block.dim
                why = f"`{block.name}` has {n} element{'s' if n > 1 else ''}"
                fix(element.left_section, n, why, element.span)
                fix(element.right_section, n, why, element.span)
            elif element.is_source and element.name != "0":
                n = self.inputs[element.name].dim
                section = element.right_section if element.left is None else element.left
                fix(section, n, f"input `{element.name}` has {n} entr{'ies' if n > 1 else 'y'}", element.span)
        for element in self.elements:
            if element.is_connection:
                gain = self.blocks[element.name].required("K").value
                if is_matrix(gain):
                    rows, cols = gain.shape
                    what = f"`{element.name}` (K is {describe_shape(gain)})"
                    fix(element.left_section, cols, f"{what} takes {cols} on its left", element.span)
                    fix(element.right_section, rows, f"{what} gives {rows} on its right", element.span)
                else:
                    union(element.left_section, element.right_section, element.span,
                          f"`{element.name}` has a scalar gain")
        return {label: (fixed[find(label)][0] if find(label) in fixed else 1) for label in self.section_spans}

    # ---- across / through alternation ----------------------------------------------

    def infer_kinds(self) -> dict[str, str | None]:
        """Each section's upper-line kind; a contradiction means dependent states."""
        union = _KindUnion(list(self.section_spans), self.report_contradiction,
                           lambda a, b: len(self.path_between(a, b)))
        other = {"across": "through", "through": "across"}
        for element in self.elements:
            if not element.is_source:
                union.relate(element.left_section, element.right_section, 1 if KINDS[element.kind].swaps else 0)
        for element in self.elements:
            if element.stores_energy:
                block = self.blocks[element.name]
                if block.state_kind:
                    origin = f"`{block.name}` stores {_article(block.state_kind)} state"
                    union.anchor(element.right_section, block.state_kind, origin, element.span, block.state_kind,
                                 element.id)
            elif element.is_source and element.name != "0":
                kind = self.inputs[element.name].kind
                if kind:
                    origin = f"input `{element.name}` is {_article(kind)} variable"
                    if element.left is None:
                        union.anchor(element.right_section, kind, origin, element.span, None, element.id)
                    else:
                        union.anchor(element.left, other[kind], origin, element.span, None, element.id)
        return {label: union.kind_of(label) for label in self.section_spans}

    def report_contradiction(self, new: tuple, old: tuple) -> None:
        """Two declarations that give one section both kinds: dependent states, or a kind that contradicts.

        Two stores of the same kind joined only by connection blocks (or side
        by side) hold dependent states (P402).  Anything else is a declared kind
        that contradicts its neighbours (P309): said at a gyrator on the way
        between them if there is one (the likeliest mislabel), else at the
        later declaration, with the other as the secondary location.
        """
        origin, span, stored, label, name = new
        other_origin, other_span, other_stored, other_label, other_name = old
        path = self.path_between(other_name, name)
        between = [self.element_by_id(e) for e in path]
        if stored and stored == other_stored and all(e.is_connection and not KINDS[e.kind].swaps for e in between):
            joined = (" and are joined only by connection block" + ("s " if len(between) > 1 else " ")
                      + ", ".join(f"`{e.name}`" for e in between)) if between else " and sit side by side"
            self.sink.error("P402", f"dependent states: {other_origin.split(' ')[0]} and {origin.split(' ')[0]} both "
                                    f"store {_article(stored)} state{joined}", span,
                            "their states are tied algebraically",
                            ["merge them into one block, or put a static (dissipative) block, a store of the "
                             "other kind, or a `gyrator(...)` (which turns across into through) between them"],
                            [("the other store", other_span)])
            return
        gyrators = [e for e in between if e.kind == "gyrator"]
        if gyrators:
            blamed = gyrators[0]
            self.sink.error("P309", f"variable kinds contradict at gyrator `{blamed.name}`: {other_origin} and "
                                    f"{origin}, which with `{blamed.name}` turning across into through cannot both "
                                    "hold", blamed.span, "a gyrator swaps across and through",
                            [f"if `{blamed.name}` only scales its variable (a transformer, a motor constant "
                             f"between current and torque), declare it `connection(...)`"],
                            [(f"{other_origin}", other_span), (f"{origin}", span)])
            return
        self.sink.error("P309", f"variable kinds contradict: {origin}, but {other_origin}, and the blocks between "
                                "them do not turn one kind into the other", span, "contradicts its neighbours",
                        ["check the `state = across|through` of the two, or the input's kind; an energy store "
                         "takes the other kind than it stores, so two stores of one kind need a block of the "
                         "other kind or a `gyrator(...)` between them"],
                        [(other_origin, other_span)])

    def element_by_id(self, element_id: str) -> Element:
        return next(e for e in self.elements if e.id == element_id)

    def path_between(self, start: str, goal: str) -> list[str]:
        """The elements strictly between two elements of the scheme, along the shortest path of sections."""
        first = self.element_by_id(start)
        by_section: dict[str, list[Element]] = {}
        for element in self.elements:
            for label in (element.left, element.right):
                if label is not None:
                    by_section.setdefault(label, []).append(element)
        starts = [label for label in (first.left, first.right) if label is not None]
        queue: deque[tuple[str, list[str]]] = deque((label, []) for label in starts)
        seen: set[str] = set()
        while queue:
            label, via = queue.popleft()
            if label in seen:
                continue
            seen.add(label)
            for element in by_section.get(label, []):
                if element.id == goal:
                    return via
                if element.id == start or element.is_source:
                    continue
                following = element.right if element.left == label else element.left
                if following is not None:
                    queue.append((following, via + [element.id]))
        return []

    # ---- result ---------------------------------------------------------------

    def run(self) -> Graph:
        self.place_chains()
        self.check_documented_sections()
        if not self.sink:
            self.check_connected()
        if self.sink:
            self.sink.raise_if_any()
        dims = self.infer_dims()
        kinds = self.infer_kinds()
        self.sink.raise_if_any()
        elements = []
        for element in self.elements:
            if element.is_connection:
                gain = self.blocks[element.name].required("K").value
                if not is_matrix(gain):
                    gain = sp.ImmutableMatrix(sp.eye(dims[element.left_section]) * gain)
                element = Element(element.id, element.kind, element.name, element.left, element.right,
                                  element.sign, sp.ImmutableMatrix(gain), element.span)
            elements.append(element)
        docs = {d.label: d.doc for d in self.model.section_docs}
        sections = tuple(Section(label, dims[label], kinds[label], tuple(self.left[label]), tuple(self.right[label]),
                                 docs.get(label, ""), span) for label, span in self.section_spans.items())
        return Graph(self.model, sections, tuple(elements))


def lower(model: CheckedModel) -> Graph:
    """Build the POG graph of a checked model; raises `PogError` on structural errors."""
    return _Lowerer(model).run()


class _KindUnion:
    """Sections joined by the blocks between them, each with its parity to its component's root (a block that
    swaps across and through flips it); a component anchored to a kind by a store or an input gives every
    section of it a kind, and two anchors that disagree are one contradiction (reported once per component)."""

    def __init__(self, labels: list[str], report, distance):
        self.parent: dict[str, tuple[str, int]] = {label: (label, 0) for label in labels}
        # per component: (value at the root, description, span, stored kind of a store or None, section, element)
        self.anchors: dict[str, list[tuple[int, str, Span, str | None, str, str]]] = {}
        self.broken: set[str] = set()  # components already reported: one error each, not a cascade
        self.report = report
        self.distance = distance  # between two elements, along the scheme

    def find(self, label: str) -> tuple[str, int]:
        path, root = [], label
        while self.parent[root][0] != root:
            path.append(root)
            root = self.parent[root][0]
        parity = 0
        for node in reversed(path):  # compress: each node on the path now points at the root
            parity ^= self.parent[node][1]
            self.parent[node] = (root, parity)
        return root, self.parent[label][1] if path else 0

    def relate(self, a: str, b: str, flip: int) -> None:
        (ra, pa), (rb, pb) = self.find(a), self.find(b)
        if ra == rb:
            return
        self.parent[rb] = (ra, pa ^ pb ^ flip)
        if rb in self.broken:
            self.broken.add(ra)
        for value, origin, span, stored, label, name in self.anchors.pop(rb, []):
            self.anchor_root(ra, value ^ pa ^ pb ^ flip, origin, span, stored, label, name)

    def anchor_root(self, root: str, value: int, origin: str, span: Span, stored: str | None, label: str,
                    name: str) -> None:
        if root in self.broken:
            return
        existing = self.anchors.setdefault(root, [])
        # the anchors of a component not yet broken all agree, so the first stands for them all
        if existing and existing[0][0] != value:
            self.broken.add(root)
            # the nearest contradicting declaration, a store of the same kind first
            nearest = min(existing, key=lambda a: (not (stored and a[3] == stored), self.distance(a[5], name)))
            self.report((origin, span, stored, label, name), nearest[1:])
            return
        existing.append((value, origin, span, stored, label, name))

    def anchor(self, label: str, kind: str, origin: str, span: Span, stored: str | None = None, name: str = "") -> None:
        root, parity = self.find(label)
        self.anchor_root(root, (kind == "through") ^ parity, origin, span, stored, label, name)

    def kind_of(self, label: str) -> str | None:
        root, parity = self.find(label)
        return ("across", "through")[self.anchors[root][0][0] ^ parity] if self.anchors.get(root) else None
