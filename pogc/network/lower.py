"""A physical network becomes a POG: its elements blocks, its structure chains (docs/language.md, "Networks").

The states are the independent stores, found by a **normal tree**: a spanning tree of the network's graph
that takes, in this order, every across source, as many C-like stores as it can, one port of each
transformer, linear resistors where they are needed, and a resistor given by a law, an L-like store, a
through source or a gyrator's port only where nothing else connects (each then an error: the law cannot
be inverted, the store is dependent, the source's through has no way back).  The tree's branches carry
the across variables (`v_t`), the other branches (the co-tree) the through variables (`i_c`), and the
fundamental loops relate them: `v_c = Σ F[t, c] v_t` and
`i_t = -Σ F[t, c] i_c`, with F in {-1, 0, 1}.

In the POG each tree element `t` sits between two sections, `(t_in) t (t_out)`: what enters `t_in` from
the left and leaves `t_out` to the right is the through it receives, and it sends `v_t` back on both.  A
co-tree element `c` sits between `(c_a) c (c_b)`: it receives `Σ F v_t` and sends `i_c`.  An entry F = +1
is `c_a` = `t_out` (the element placed right after the tree element), F = -1 is `c_b` = `t_in` (placed
right before it): a ladder becomes one chain, `V -> (1) L1 (2) C1 (3) L2 ...`.  Any other
entry (a loop through several tree elements, a fan-out from a scalar node to `n` parallel branches) is a
connection block of gain F (or `ones(n)`), so a bridge or a mesh is chains joined by connection gains.  A
transformer is a connection block from the section of its tree port to its co-tree port's, a gyrator a
gyrator block between its two co-tree ports.  Every statement written here carries the span of the
network item it comes from, so a later error still points at the element's line.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from fractions import Fraction

from pogc.ground.diagnostics import DiagnosticSink, PogError, Span
from pogc.ground.reserved import fresh_name
from pogc.network.elements import ELEMENTS, ElementKind, ports_of
from pogc.network.printer import expression_text
from pogc.source import ast

REFERENCE = "0"
# The order a normal tree takes the branches in (docs/language.md, "Networks").
TREE_ORDER = ("V", "C", "T", "R", "W", "L", "I", "G")


@dataclass
class Branch:
    """One branch of the graph: an element, a port of a two-port, or a source placed between two nodes."""

    index: int
    element: str
    port: int
    role: str  # V (across source), C, T, R (linear static), L, W (static with a law), I (through source), G
    p: str
    q: str
    dims: str | None  # the text of its size, None for a scalar
    dims_expr: ast.Expr | None
    span: Span
    in_tree: bool = False
    coupled: bool = False  # a port of coupled inductors: an L-like branch of a two-port store
    section: str | None = None  # a subsystem's port: its section, the one section it is written with
    side: str | None = None  # and which side that is: "out" or "in" (an across port), "near" or "far" (through)

    @property
    def label(self) -> str:
        if self.section is not None:
            return f"port ({self.section})"
        single = self.port == 0 and self.role not in ("T", "G") and not self.coupled
        return self.element if single else f"{self.element}.{self.port + 1}"

    @property
    def in_only(self) -> bool:
        """A tree branch with an in section only: a transformer's tree port, a right port of through kind."""
        return self.role == "T" or self.side == "in"

    @property
    def out_only(self) -> bool:
        return self.side == "out"


@dataclass
class _Lowered:
    """What the network writes: blocks, the segments `(left) block (right)`, and the sources at section ends."""

    blocks: list[ast.BlockDecl] = field(default_factory=list)
    segments: list[tuple[str, str, str, Span]] = field(default_factory=list)
    left_ends: list[tuple[str, ast.EndSource]] = field(default_factory=list)
    right_ends: list[tuple[str, ast.EndSource]] = field(default_factory=list)


class _UnionFind:
    def __init__(self) -> None:
        self.parent: dict[str, str] = {}

    def find(self, node: str) -> str:
        self.parent.setdefault(node, node)
        root = node
        while self.parent[root] != root:
            root = self.parent[root]
        while self.parent[node] != root:
            self.parent[node], node = root, self.parent[node]
        return root

    def union(self, a: str, b: str) -> bool:
        ra, rb = self.find(a), self.find(b)
        if ra == rb:
            return False
        self.parent[ra] = rb
        return True


def _names(labels: Iterable[str]) -> str:
    items = [f"`{label}`" for label in labels]
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


class NetworkLowering:
    """One `network` statement, turned into the blocks and chains of its POG."""

    def __init__(self, decl: ast.NetworkDecl, inputs: dict[str, ast.InputDecl], taken_names: set[str],
                 taken_sections: set[str], sink: DiagnosticSink, ports: tuple[ast.PortDecl, ...] = ()):
        self.decl = decl
        self.ports = ports  # the ports of the subsystem the network is the body of, left then right
        self.inputs = inputs
        self.taken_names = taken_names
        self.taken_sections = taken_sections
        self.sink = sink
        self.node_dims: dict[str, tuple[str, ast.Expr]] = {}
        self.branches: list[Branch] = []
        self.element_blocks: dict[str, ast.BlockDecl] = {}
        self.gains: dict[str, ast.Expr] = {}  # a two-port's K
        self.out: _Lowered = _Lowered()
        self.section_uses: dict[str, list[int]] = {}  # label -> [blocks on its left, blocks on its right]
        self.fresh: dict[str, int] = {}
        self.order: list[tuple[int, int]] = []  # each segment's place in the written order
        self.current_item = 0
        self.placed = 0
        self.port_labels: set[str] = set()
        self.tree: dict[str, list[Branch]] = {}  # the normal tree's branches by node (build_tree)
        self.coupled: dict[str, list[tuple[str, str]]] = {}  # coupled inductors: each port's (near, far) sections

    # ---- reading the items ------------------------------------------------------------------------------
    def read(self) -> None:
        declared: dict[str, Span] = {}
        for item in self.decl.items:
            if isinstance(item, ast.NetworkNode):
                if item.name.id in self.node_dims or item.name.id == REFERENCE:
                    self.sink.error("P202", f"node `{item.name.id}` is declared twice", item.name.span,
                                    "declared again")
                self.node_dims[item.name.id] = (expression_text(item.dims), item.dims)
        for item in self.decl.items:
            if isinstance(item, ast.NetworkNode):
                continue
            if isinstance(item, ast.NetworkElement):
                if item.name.id in declared:
                    self.sink.error("P202", f"`{item.name.id}` is declared twice in network `{self.decl.name.id}`",
                                    item.name.span, "declared again", notes=(("first here", declared[item.name.id]),))
                    continue
                declared[item.name.id] = item.name.span
                self.read_element(item)
            elif isinstance(item, ast.NetworkPort):
                self.read_port(item)
            else:
                self.read_source(item)

    def read_port(self, item: ast.NetworkPort) -> None:
        """A subsystem's port between two nodes.  The left port receives its kind's signal from outside on
        the upper line, the right one on the lower line: a left across port or a right through one is an
        across source (a tree branch), the other two a through source."""
        label = item.section.label
        found = [k for k, port in enumerate(self.ports) if port.section.label == label]
        if not found:
            self.sink.error("P204", f"`({label})` is not a port of the subsystem this network is the body of",
                            item.section.span, "not a port",
                            (f"a network places its subsystem's ports: declare `port ({label}): across` (or "
                             "`through`) in the subsystem",))
            return
        port = self.ports[found[0]]
        kind = port.kind.id if port.kind is not None else None
        if kind not in ("across", "through"):
            self.sink.error("P309", f"port `({label})` placed in a network needs its kind", item.section.span,
                            "across or through?", (f"declare `port ({label}): across` (it brings a voltage, a "
                                                   "pressure) or `through` (a current, a flow)",),
                            notes=(("declared here", port.span),))
            return
        left = found[0] == 0
        side = {(True, "across"): "out", (True, "through"): "far", (False, "across"): "near",
                (False, "through"): "in"}[(left, kind)]
        role = "V" if side in ("out", "in") else "I"
        before = len(self.branches)
        self.add_branch(f"port_{label}", 0, role, item.terminals, self.port_dims(item.terminals), item.span)
        if len(self.branches) > before:
            self.branches[-1].section, self.branches[-1].side = label, side

    def read_source(self, item: ast.NetworkSource) -> None:
        decl = self.inputs.get(item.name.id)
        if decl is None:
            self.sink.error("P306", f"`{item.name.id}` placed between nodes is not an input", item.name.span,
                            "not an input", (f"a source is an input: declare `input {item.name.id}: across` (a "
                                             "voltage, a pressure, a velocity) or `through` (a current, a flow, "
                                             "a force)",))
            return
        kind = decl.attribute.id if decl.attribute is not None else None
        if kind not in ("across", "through"):
            self.sink.error("P306", f"input `{item.name.id}` has no kind, so the network cannot tell what it drives",
                            item.name.span, "across or through?",
                            (f"declare it `input {item.name.id}: across` (it sets v(P) - v(Q)) or `input "
                             f"{item.name.id}: through` (it drives a through from P to Q)",),
                            notes=(("declared here", decl.span),))
            return
        dims = (expression_text(decl.dims), decl.dims) if decl.dims is not None else (None, None)
        self.add_branch(item.name.id, 0, "V" if kind == "across" else "I", item.terminals, dims, item.span)

    def read_element(self, item: ast.NetworkElement) -> None:
        kind = ELEMENTS.get(item.kind.id)
        if kind is None:
            close = difflib.get_close_matches(item.kind.id, list(ELEMENTS), 1)
            self.sink.error("P206", f"`{item.kind.id}` is not a network element", item.kind.span, "unknown element",
                            ((f"did you mean `{close[0]}`?",) if close else ())
                            + ("a network element is one of " + ", ".join(ELEMENTS),))
            return
        if len(item.ports) != ports_of(kind):
            wanted = "two node pairs, `(P1, Q1) (P2, Q2)`" if ports_of(kind) == 2 else "one node pair, `(P, Q)`"
            self.sink.error("P205", f"a {kind.name} sits between {wanted}", item.ports[-1].span,
                            f"{len(item.ports)} pair{'s' if len(item.ports) > 1 else ''} here")
            return
        arguments = self.arguments(item, kind)
        if arguments is None:
            return
        if kind.role == "M":
            self.read_coupled(item, arguments)
            return
        role = self.role(item, kind, arguments)
        if role is None:
            return
        if role in ("T", "G"):
            if item.dims is not None:
                self.sink.error("P304", f"a {kind.name} takes its size from its nodes", item.dims.span,
                                "no size here", ("declare the nodes of its ports with `node NAME[DIM]`",))
                return
            gain = next((a.value for a in arguments if a.keyword is not None and a.keyword.id == "K"), None)
            if gain is None:
                self.sink.error("P205", f"{kind.name} `{item.name.id}` needs its gain K", item.kind.span, "no K",
                                (f"write `{kind.name}(K)`",))
                return
            self.gains[item.name.id] = gain
            for port, terminals in enumerate(item.ports):
                self.add_branch(item.name.id, port, role, terminals, self.port_dims(terminals), item.span)
            return
        block_kind = ast.Name(kind.block_kind, item.kind.span)
        self.element_blocks[item.name.id] = ast.BlockDecl(item.name, item.dims, block_kind, tuple(arguments),
                                                          item.unit, item.doc, item.span, item.unit_span)
        dims = (expression_text(item.dims), item.dims) if item.dims is not None else (None, None)
        self.add_branch(item.name.id, 0, role, item.ports[0], dims, item.span)

    def read_coupled(self, item: ast.NetworkElement, arguments: list[ast.Argument]) -> None:
        """Coupled inductors: one block of two through states, `dynamic(L = [L1, M; M, L2], state = through)`
        with `M = k sqrt(L1 L2)`, whose two ports are L-like branches (`write_coupled` joins them)."""
        named = {a.keyword.id: a.value for a in arguments if a.keyword is not None}
        span = item.kind.span
        missing = [name for name in ("L1", "L2", "k") if name not in named]
        if missing:
            self.sink.error("P205", f"coupled inductors `{item.name.id}` need {_names(missing)}", span,
                            "missing", ("write `coupled(L1, L2, k)`: the two inductances and the coupling "
                                        "coefficient, 0 < k <= 1",))
            return
        if item.dims is not None:
            self.sink.error("P304", "coupled inductors are one pair", item.dims.span, "no size here",
                            ("write one `coupled` element per pair",))
            return
        quantity = next((a for a in arguments if isinstance(a.value, ast.Quantity)), None)
        if quantity is not None and quantity.keyword is not None:
            self.sink.error("P705", f"`{quantity.keyword.id}` of coupled inductors cannot carry a unit",
                            quantity.value.span, "a unit here",
                            ("the pair's values sit in one matrix, where no unit can be written: give the number "
                             "in SI units (H, A), or a parameter that carries the unit",))
            return
        mutual = ast.Binary("*", named["k"], ast.Call(ast.Name("sqrt", span),
                                                      (ast.Binary("*", named["L1"], named["L2"], span),), span), span)
        block_args = [ast.Argument(ast.Name("L", span),
                                   ast.MatrixLiteral(((named["L1"], mutual), (mutual, named["L2"])), span), span)]
        zero = ast.Number(Fraction(0), "0", span)
        for block_name, pair in (("R", ("R1", "R2")), ("init", ("init1", "init2"))):
            if any(name in named for name in pair):
                column = tuple((named.get(name, zero),) for name in pair)
                block_args.append(ast.Argument(ast.Name(block_name, span), ast.MatrixLiteral(column, span), span))
        block_args.append(ast.Argument(ast.Name("state", span), ast.Name("through", span), span))
        two = ast.Number(Fraction(2), "2", span)
        self.element_blocks[item.name.id] = ast.BlockDecl(item.name, two, ast.Name("dynamic", span),
                                                          tuple(block_args), item.unit, item.doc, item.span,
                                                          item.unit_span)
        self.coupled[item.name.id] = []
        for port, terminals in enumerate(item.ports):
            before = len(self.branches)
            self.add_branch(item.name.id, port, "L", terminals, (None, None), item.span)
            if len(self.branches) > before:
                self.branches[-1].coupled = True

    def arguments(self, item: ast.NetworkElement, kind: ElementKind) -> list[ast.Argument] | None:
        """The element's arguments as the block's: positional ones named, names mapped, values converted."""
        given: list[ast.Argument] = []
        seen: set[str] = set()
        positional = list(kind.positional)
        for argument in item.args:
            if argument.keyword is None:
                if not positional or seen & set(positional[:1]):
                    self.sink.error("P205", f"too many positional arguments for a {kind.name}", argument.span,
                                    "one too many", (f"a {kind.name} takes {', '.join(kind.positional)} by position; "
                                                     "name the others",))
                    return None
                name = positional.pop(0)
                keyword = ast.Name(name, argument.span)
            else:
                name, keyword = argument.keyword.id, argument.keyword
                if name in positional:
                    positional = positional[positional.index(name) + 1:]
            if name not in kind.arguments:
                close = difflib.get_close_matches(name, list(kind.arguments), 1)
                self.sink.error("P206", f"a {kind.name} has no argument `{name}`", keyword.span, "unknown argument",
                                ((f"did you mean `{close[0]}`?",) if close else ())
                                + (f"a {kind.name} takes " + ", ".join(kind.arguments),))
                return None
            if name in seen:
                self.sink.error("P202", f"argument `{name}` is given twice", keyword.span, "given again")
                return None
            seen.add(name)
            value = kind.convert[name](argument.value) if name in kind.convert else argument.value
            given.append(ast.Argument(ast.Name(kind.arguments[name], keyword.span), value, argument.span))
        if kind.state is not None:
            given.append(ast.Argument(ast.Name("state", item.kind.span), ast.Name(kind.state, item.kind.span),
                                      item.kind.span))
        return given

    def role(self, item: ast.NetworkElement, kind: ElementKind, arguments: list[ast.Argument]) -> str | None:
        named = {a.keyword.id: a.value for a in arguments if a.keyword is not None}
        if kind.role == "?":
            state = named.get("state")
            if not isinstance(state, ast.Name) or state.id not in ("across", "through"):
                self.sink.error("P206", "a dynamic element in a network needs `state = across` or `state = through`",
                                item.kind.span, "which store?",
                                ("`state = across` stores the through variable and sends an across one (a "
                                 "capacitor); `state = through` the other way (an inductor)",))
                return None
            return "C" if state.id == "across" else "L"
        if kind.role == "R" and "law" in named:
            return "W"
        return kind.role

    def port_dims(self, terminals: ast.Terminals) -> tuple[str | None, ast.Expr | None]:
        for node in (terminals.positive.id, terminals.negative.id):
            if node in self.node_dims:
                return self.node_dims[node]
        return None, None

    def add_branch(self, element: str, port: int, role: str, terminals: ast.Terminals,
                   dims: tuple[str | None, ast.Expr | None], span: Span) -> None:
        p, q = terminals.positive.id, terminals.negative.id
        if p == q:
            self.sink.error("P801", f"both ends of `{element}` are node `{p}`", terminals.span, "one node twice",
                            ("an element between a node and itself carries nothing; give its other end another "
                             "node",))
            return
        for node in (terminals.positive, terminals.negative):
            node_dims = self.node_dims.get(node.id, (None, None))[0]
            if node_dims is not None and node_dims != dims[0]:
                size = f"holds {dims[0]}" if dims[0] is not None else "is one element"
                self.sink.error("P301", f"node `{node.id}` holds {node_dims} nodes, but `{element}` {size}",
                                node.span, f"a node of {node_dims}",
                                (f"give `{element}` the size of its node (`{element}[{node_dims}]`), or join it to "
                                 "a node of its own size",))
                return
        self.branches.append(Branch(len(self.branches), element, port, role, p, q, dims[0], dims[1], span))

    # ---- the normal tree -------------------------------------------------------------------------------
    def check_floating(self) -> None:
        ends: dict[str, list[Branch]] = {}
        for branch in self.branches:
            ends.setdefault(branch.p, []).append(branch)
            ends.setdefault(branch.q, []).append(branch)
        for node, touching in ends.items():
            if len(touching) == 1:
                branch = touching[0]
                self.sink.error("P802", f"node `{node}` is floating: only `{branch.label}` reaches it", branch.span,
                                f"`{node}` has nothing else",
                                ("join the node to another element, or end the element on a node that has "
                                 "one (the reference is `0`)",))

    def build_tree(self) -> bool:
        """Each branch marked in the tree or not; `self.tree` the tree's branches by node."""
        joined = _UnionFind()
        for branch in self.branches:
            joined.find(branch.p), joined.find(branch.q)
        tree_adjacency: dict[str, list[Branch]] = self.tree
        transformers: dict[str, list[Branch]] = {}
        for branch in self.branches:
            if branch.role == "T":
                transformers.setdefault(branch.element, []).append(branch)
        ok = True
        for role in TREE_ORDER:
            for branch in [b for b in self.branches if b.role == role]:
                if role == "T":
                    if branch.port != 0:
                        continue
                    ok &= self.take_transformer(transformers[branch.element], joined, tree_adjacency)
                    continue
                if self.parallel_bundle(branch):
                    if role in ("V", "C"):
                        ok = False
                        self.sink.error("P402", f"dependent states: the {branch.dims} elements of `{branch.label}` "
                                                f"sit in parallel between `{branch.p}` and `{branch.q}`",
                                        branch.span, "their acrosses are one",
                                        ("they hold one across: write one element of their sum, or give each "
                                         f"its own node with `node NAME[{branch.dims}]`",))
                    continue
                if joined.find(branch.p) == joined.find(branch.q):
                    if role in ("V", "C"):
                        ok = False
                        self.report_loop(branch, tree_adjacency)
                    continue
                if role in ("L", "W", "I", "G"):
                    ok = False
                    self.report_cut(branch, joined)
                joined.union(branch.p, branch.q)
                branch.in_tree = True
                tree_adjacency.setdefault(branch.p, []).append(branch)
                tree_adjacency.setdefault(branch.q, []).append(branch)
        return ok and self.check_vector_leaves()

    def parallel_bundle(self, branch: Branch) -> bool:
        """A sized element between two plain nodes: that many elements in parallel, never a tree's."""
        return branch.dims is not None and branch.p not in self.node_dims and branch.q not in self.node_dims

    def take_transformer(self, ports: list[Branch], joined: _UnionFind, adjacency) -> bool:
        for branch in ports:
            if joined.find(branch.p) != joined.find(branch.q):
                refused = branch.port == 1 and not self.scalar_gain(branch.element)
                joined.union(branch.p, branch.q)  # (refused or not: so that nothing else is blamed for it)
                branch.in_tree = True
                adjacency.setdefault(branch.p, []).append(branch)
                adjacency.setdefault(branch.q, []).append(branch)
                if refused:
                    self.sink.error("P805", f"transformer `{branch.element}`'s port 1 closes a loop of stores or "
                                            "sources, and port 2 could take the tree's place only by the inverse "
                                            "of its matrix gain", branch.span, "a matrix gain, port 1 tied",
                                    ("swap the transformer's ports and write the inverse gain, or put an "
                                     "inductor or a resistor in series with port 1",))
                    return False
                return True
        element = ports[0].element
        self.sink.error("P402", f"dependent states: both ports of transformer `{element}` close loops of stores or "
                                "sources, so the acrosses it ties are tied already", ports[0].span,
                        "ties two fixed acrosses",
                        ("one port of a transformer must be free to take the across the other one gives it: put "
                         "an inductor or a resistor in series with one port",))
        return False

    def scalar_gain(self, element: str) -> bool:
        gain = self.gains[element]
        return not isinstance(gain, (ast.MatrixLiteral, ast.Comprehension))

    def tree_path(self, start: str, goal: str, adjacency) -> list[tuple[Branch, int]]:
        """The tree branches from `start` to `goal` (the tree built so far), each with +1 where the path runs
        along it (from its P to its Q), found by a breadth-first search."""
        previous: dict[str, tuple[str, Branch] | None] = {start: None}
        queue = [start]
        for node in queue:
            if node == goal:
                break
            for branch in adjacency.get(node, ()):
                other = branch.q if branch.p == node else branch.p
                if other not in previous:
                    previous[other] = (node, branch)
                    queue.append(other)
        path: list[tuple[Branch, int]] = []
        node = goal
        while previous.get(node) is not None:
            before, branch = previous[node]  # type: ignore[misc]
            path.append((branch, 1 if branch.p == before else -1))
            node = before
        return path[::-1]

    def report_loop(self, branch: Branch, adjacency) -> None:
        loop = [b for b, _ in self.tree_path(branch.p, branch.q, adjacency)]
        names = _names([branch.label, *(b.label for b in loop)])
        if branch.role == "V":
            self.sink.error("P803", f"across sources in a loop: {names} fix the same across", branch.span,
                            "a loop of fixed acrosses",
                            ("two across sources in parallel (or a loop of them) leave no current defined; put a "
                             "resistor in series with one of them",))
            return
        self.sink.error("P402", f"dependent states: {names} form a loop", branch.span,
                        f"`{branch.label}`'s across is fixed by the others",
                        ("a capacitor in a loop of capacitors and across sources holds no state of its own: join "
                         "two of them into one, or put a resistor in series in the loop",),
                        notes=tuple((f"`{b.label}` is in the loop", b.span) for b in loop[:6]))

    def report_cut(self, branch: Branch, joined: _UnionFind) -> None:
        one, other = joined.find(branch.p), joined.find(branch.q)
        cut = [b for b in self.branches if {joined.find(b.p), joined.find(b.q)} == {one, other}]
        names = _names(b.label for b in cut)
        if branch.role == "L":
            self.sink.error("P402", f"dependent states: {names} form a cut-set", branch.span,
                            f"`{branch.label}`'s through is fixed by the others",
                            ("an inductor in series with only inductors and through sources holds no state of its "
                             "own: join two of them into one, or put a resistor or a capacitor across the node "
                             "between them",),
                            notes=tuple((f"`{b.label}` is in the cut-set", b.span) for b in cut[:6] if b is not branch))
        elif branch.role == "I":
            others = [b for b in cut if b is not branch]
            also = f" (only {_names(b.label for b in others)} beside it)" if others else ""
            self.sink.error("P804", f"through source `{branch.label}` is in series with nothing that takes its "
                                    f"through{also}", branch.span,
                            "its through has nowhere to go",
                            ("a through source needs a path for its through: put a resistor, a capacitor or an "
                             "across source beside it",))
        else:
            what = "a resistor given by a law" if branch.role == "W" else "a gyrator's port"
            self.sink.error("P805", f"`{branch.label}` is {what}, and it is all that joins its two nodes ({names})",
                            branch.span, "it must be given an across",
                            (f"{what} takes the across between its nodes and gives a through: put a capacitor, a "
                             "resistor or a source across one of its nodes",))

    def check_vector_leaves(self) -> bool:
        """A node of DIM nodes hangs from the tree by one branch: else DIM parallel paths would be loops."""
        ok = True
        for node, (dims, _) in self.node_dims.items():
            tree = [b for b in self.branches if b.in_tree and node in (b.p, b.q)]
            to_plain = [b for b in tree if (b.q if b.p == node else b.p) not in self.node_dims]
            if len(to_plain) > 1:
                ok = False
                self.sink.error("P806", f"node `{node}` holds {dims} nodes, and {dims} parallel paths pass through it "
                                        f"({_names(b.label for b in to_plain)}): pogc writes such a node as the "
                                        "end of its branches, not as a point paths pass through",
                                to_plain[1].span, "a second path through it",
                                (f"give the {dims} nodes a store of their own to the reference (a `capacitor` from "
                                 f"`{node}` to `0`), or write the {dims} paths one by one",))
        return ok

    # ---- the loops: F -----------------------------------------------------------------------------------
    def root_tree(self, tree: dict[str, list[Branch]]) -> None:
        """Each node's parent branch and depth in the finished tree (breadth first from the reference, then
        from the first node of each other part), so that a loop costs its own length, not the network's."""
        self.parent: dict[str, tuple[str, Branch] | None] = {}
        self.depth: dict[str, int] = {}
        first: dict[str, int] = {}
        for branch in self.branches:
            first.setdefault(branch.p, branch.index)
            first.setdefault(branch.q, branch.index)
        nodes = ([REFERENCE] if REFERENCE in first else []) + sorted(set(first) - {REFERENCE}, key=first.__getitem__)
        for root in nodes:
            if root in self.depth:
                continue
            self.parent[root], self.depth[root] = None, 0
            queue = [root]
            for node in queue:
                for branch in tree.get(node, ()):
                    other = branch.q if branch.p == node else branch.p
                    if other not in self.depth:
                        self.parent[other], self.depth[other] = (node, branch), self.depth[node] + 1
                        queue.append(other)

    def loop_entries(self, branch: Branch) -> list[tuple[Branch, int]]:
        """F's column of a co-tree branch: the tree branches of its loop, +1 where the path from its P to its Q
        through the tree runs along them (from their P to their Q)."""
        up_from_p: list[tuple[Branch, int]] = []  # steps from P towards the common ancestor
        down_to_q: list[tuple[Branch, int]] = []  # steps from Q towards it, reversed below
        a, b = branch.p, branch.q
        while a != b:
            if self.depth[a] >= self.depth[b]:
                above, step = self.parent[a]  # type: ignore[misc]
                up_from_p.append((step, 1 if step.p == a else -1))
                a = above
            else:
                above, step = self.parent[b]  # type: ignore[misc]
                down_to_q.append((step, 1 if step.p == above else -1))
                b = above
        return up_from_p + down_to_q[::-1]

    # ---- writing the POG -------------------------------------------------------------------------------
    def section(self, wanted: str) -> str:
        label = wanted
        count = self.fresh.get(wanted, 0)
        while label in self.taken_sections or label in self.section_uses:
            count += 1
            label = f"{wanted}_{count}"
        self.fresh[wanted] = count
        self.section_uses[label] = [0, 0]
        return label

    def block_name(self, wanted: str) -> str:
        return fresh_name(wanted, self.taken_names, first=1)

    def place(self, left: str, block: str, right: str, span: Span) -> None:
        """A block between two sections, in the order of the network's items (a link's connections on its near
        side just before it, those on its far side just after), so that chains read as the network is written."""
        self.placed += 1
        self.out.segments.append((left, block, right, span))
        self.order.append((self.current_item, self.placed))
        self.section_uses[left][1] += 1
        self.section_uses[right][0] += 1

    def source_end(self, name: str, span: Span) -> ast.EndSource:
        return ast.EndSource(1, ast.Name(name, span), span)

    def shape(self, tree: Branch, link: Branch, sign: int, transposed: bool) -> ast.Expr:
        """The gain of an entry F = sign between a tree branch and a co-tree one, shaped for their sizes: `sign`,
        or a fan `sign * ones(n)` (its transpose on the co-tree's far side)."""
        span = link.span
        number = ast.Number(Fraction(abs(sign)), str(abs(sign)), span)
        if tree.dims == link.dims:
            return number if sign > 0 else ast.Unary("-", number, span)
        assert tree.dims is None and link.dims_expr is not None, "a sized tree branch between single nodes"
        fan: ast.Expr = ast.Call(ast.Name("ones", span), (link.dims_expr,), span)
        if transposed:
            fan = ast.Unary("'", fan, span)
        return fan if sign > 0 else ast.Unary("-", fan, span)

    def connection(self, name: str, gain: ast.Expr, span: Span, doc: str) -> str:
        block = self.block_name(name)
        self.out.blocks.append(ast.BlockDecl(ast.Name(block, span), None, ast.Name("connection", span),
                                             (ast.Argument(ast.Name("K", span), gain, span),), "", doc, span))
        return block

    def write(self) -> None:
        first: dict[str, int] = {}
        for branch in self.branches:
            first.setdefault(branch.element, branch.index)
        columns = {b.index: self.loop_entries(b) for b in self.branches if not b.in_tree}
        shared = self.shared_sections(columns)
        sides: dict[int, tuple[str | None, str | None]] = {}  # a tree branch's (in, out) sections
        for branch in self.branches:
            if branch.in_tree:
                self.current_item = first[branch.element]
                sides[branch.index] = self.tree_sections(branch, shared)
        written: set[str] = set()
        for branch in self.branches:
            self.current_item = first[branch.element]
            if branch.element in self.element_blocks and branch.element not in written:
                written.add(branch.element)
                self.out.blocks.append(self.element_blocks[branch.element])
            if branch.in_tree or branch.role in ("T", "G"):
                continue  # a two-port is written whole, below
            self.write_link(branch, columns[branch.index], sides, shared)
        for element, ports in self.two_ports().items():
            self.current_item = first[element]
            self.write_two_port(element, ports, sides)
        self.close_tree_sides(sides)

    def shared_sections(self, columns: dict[int, list[tuple[Branch, int]]]) -> dict[tuple[str, int], str]:
        """Sections that tree and co-tree elements share in series, with no connection block between them.

        On their near side, co-tree elements whose entries are all +1 at the same tree elements K read
        `Σ v_t` from one section that those tree elements send into (`(t_in) t (K) c ...`); on their far side,
        entries all -1 likewise (`... c (K) t (t_out)`).  Several tree elements may share it only when
        nothing else attaches to them on that side (the section then sums them all).  The result maps
        ("near" | "far", branch index) to the section, for tree elements and co-tree ones alike."""
        keys: dict[str, dict[int, frozenset[int]]] = {"near": {}, "far": {}}
        for index, entries in columns.items():
            link = self.branches[index]
            if link.role in ("T", "G"):
                continue
            near, far = self.split(entries, self.only_side(link))
            if near and all(t.dims == link.dims and f > 0 and not t.in_only for t, f in near):
                keys["near"][index] = frozenset(t.index for t, _ in near)
            if far and all(f < 0 and t.dims == link.dims and not t.out_only and t.role != "T" for t, f in far):
                keys["far"][index] = frozenset(t.index for t, _ in far)
        found: dict[tuple[str, int], str] = {}
        for side, side_keys in keys.items():
            attached: dict[int, set[int]] = {}
            for index, entries in columns.items():
                near, far = self.split(entries, self.only_side(self.branches[index]))
                for tree, _ in (near if side == "near" else far):
                    attached.setdefault(tree.index, set()).add(index)
            changed = True
            while changed:
                changed = False
                members: dict[frozenset[int], set[int]] = {}
                for index, key in side_keys.items():
                    members.setdefault(key, set()).add(index)
                for key, group in members.items():
                    ports = [i for i in (*group, *key) if self.branches[i].section is not None]
                    if (len(key) > 1 and any(attached.get(t, set()) != group for t in key)) or len(ports) > 1:
                        for index in group:
                            del side_keys[index]
                        changed = True
            sharing: dict[frozenset[int], list[int]] = {}
            for index, key in side_keys.items():
                sharing.setdefault(key, []).append(index)
            for index, key in side_keys.items():
                anchor = ("near" if side == "near" else "far", min(key))
                if anchor not in found:
                    port = next((self.branches[i].section for i in (*key, *sharing[key])
                                 if self.branches[i].section is not None), None)
                    if port is not None:
                        found[anchor] = self.port_section(port)
                    else:
                        stem = self.branches[min(key)].element
                        found[anchor] = self.section(f"{stem}_{'out' if side == 'near' else 'in'}")
                    for tree_index in key:
                        found[(side, tree_index)] = found[anchor]
                found[(side, index)] = found[anchor]
        return found

    def only_side(self, branch: Branch) -> str | None:
        """The one side a co-tree branch is written with, where it has only one: a gyrator's port 1 and a
        right port of across kind read their across on the near side; a transformer's co-tree port, a
        gyrator's port 2 and a left port of through kind send their through on the far side."""
        if (branch.role == "G" and branch.port == 0) or branch.side == "near":
            return "a"
        if branch.role in ("T", "G") or branch.side == "far":
            return "b"
        return None

    def port_section(self, label: str) -> str:
        """A subsystem's port section, by its own label (what the outside joins on its other side)."""
        self.section_uses.setdefault(label, [0, 0])
        self.port_labels.add(label)
        return label

    def two_ports(self) -> dict[str, list[Branch]]:
        found: dict[str, list[Branch]] = {}
        for branch in self.branches:
            if branch.role in ("T", "G"):
                found.setdefault(branch.element, []).append(branch)
        return found

    def tree_sections(self, branch: Branch, shared) -> tuple[str | None, str | None]:
        stem = branch.element if branch.port == 0 else f"{branch.element}_{branch.port + 1}"
        if branch.role == "T":
            return self.section(f"{stem}_in"), None  # a transformer's tree port: the block sits on its right
        if branch.side == "out":  # a left port of across kind: the outside sends its across in from the left
            label = self.port_section(branch.section)  # type: ignore[arg-type]
            self.section_uses[label][0] += 1
            return None, label
        if branch.side == "in":  # a right port of through kind: the outside sends its across from the right
            label = self.port_section(branch.section)  # type: ignore[arg-type]
            self.section_uses[label][1] += 1
            return label, None
        inner = shared.get(("far", branch.index)) or self.section(f"{stem}_in")
        outer = shared.get(("near", branch.index)) or self.section(f"{stem}_out")
        if branch.role != "V":
            self.place(inner, branch.element, outer, branch.span)
        return inner, outer

    def split(self, entries: list[tuple[Branch, int]], only: str | None) -> tuple[list, list]:
        """The entries a co-tree branch takes on its near side (F = +1: from a tree element's out section) and
        on its far side (F = -1, and any entry of a transformer's tree port, which has only an in section)."""
        if only == "a":
            return entries, []
        if only == "b":
            return [], entries
        near = [(t, f) for t, f in entries if (f > 0 and not t.in_only) or t.out_only]
        far = [(t, f) for t, f in entries if not ((f > 0 and not t.in_only) or t.out_only)]
        return near, far

    def near_side(self, branch: Branch, near: list, sides, stem: str) -> tuple[str, int]:
        """The section a co-tree branch (or port) reads its across from, and the sign folded into it (a
        two-port's single entry of -1 becomes its gain's sign instead of a connection block)."""
        if len(near) == 1 and near[0][0].dims == branch.dims and branch.role in ("T", "G"):
            tree, sign = near[0]
            return sides[tree.index][1], sign
        label = self.port_section(branch.section) if branch.section is not None else self.section(f"{stem}_a")
        for tree, sign in near:
            out = sides[tree.index][1]
            if out is None:  # a gyrator's port across a transformer's tree port: no section to read from
                self.sink.error("P805", f"`{branch.label}` reads its across through transformer port "
                                        f"`{tree.label}`, which pogc cannot chain", branch.span, "not supported",
                                ("put a capacitor or a resistor across the gyrator's port",))
                continue
            name = self.connection(f"{branch.element}_from_{tree.element}", self.shape(tree, branch, sign, False),
                                   branch.span, f"the network's loop: `{tree.label}` to `{branch.label}`")
            self.place(out, name, label, branch.span)
        return label, 1

    def far_side(self, branch: Branch, far: list, sides, stem: str) -> tuple[str, int]:
        if len(far) == 1 and far[0][0].dims == branch.dims and branch.role in ("T", "G"):
            tree, sign = far[0]
            return sides[tree.index][0], -sign
        label = self.port_section(branch.section) if branch.section is not None else self.section(f"{stem}_b")
        for tree, sign in far:
            inner = sides[tree.index][0]
            if inner is None:  # a left port of across kind has no in section
                self.sink.error("P805", f"`{branch.label}` sends its through into {tree.label}, which pogc "
                                        "cannot chain", branch.span, "not supported",
                                ("put a capacitor or a resistor across the port",))
                continue
            name = self.connection(f"{branch.element}_to_{tree.element}", self.shape(tree, branch, -sign, True),
                                   branch.span, f"the network's loop: `{branch.label}` to `{tree.label}`")
            self.place(label, name, inner, branch.span)
        return label, 1

    def write_link(self, branch: Branch, entries, sides, shared) -> None:
        near, far = self.split(entries, self.only_side(branch))
        stem = branch.element
        left = shared.get(("near", branch.index))
        right = shared.get(("far", branch.index))
        if left is None and near:
            left = self.near_side(branch, near, sides, stem)[0]
        if right is None and far:
            right = self.far_side(branch, far, sides, stem)[0]
        if branch.section is not None:  # a port: the outside sends its through in on its free side
            label = left if branch.side == "near" else right
            if label is None:
                label = self.port_section(branch.section)
            self.section_uses[label][1 if branch.side == "near" else 0] += 1
            return
        if branch.role == "I":
            end = self.source_end(branch.element, branch.span)
            if left is not None:
                self.out.right_ends.append((left, end))
                self.section_uses[left][1] += 1
            if right is not None:
                self.out.left_ends.append((right, end))
                self.section_uses[right][0] += 1
            return
        if branch.coupled:
            port = f"{stem}_{branch.port + 1}"
            self.coupled[stem].append((left or self.section(f"{port}_a"), right or self.section(f"{port}_b")))
            if len(self.coupled[stem]) == 2:
                self.write_coupled(stem, branch.span)
            return
        self.place(left or self.section(f"{stem}_a"), branch.element, right or self.section(f"{stem}_b"), branch.span)

    def write_coupled(self, element: str, span: Span) -> None:
        """The pair's store between two sections of two entries, each port's sections joined to its entry by a
        connection of gain `[1; 0]` or `[0; 1]` (its transpose on the far side): the store reads `[v1; v2]`
        and sends `[i1; i2]`, each port what it would as a single inductor."""
        near, far = self.section(f"{element}_a"), self.section(f"{element}_b")
        one, zero = ast.Number(Fraction(1), "1", span), ast.Number(Fraction(0), "0", span)
        for port, (left, right) in enumerate(self.coupled[element]):
            column = ast.MatrixLiteral(((one,), (zero,)) if port == 0 else ((zero,), (one,)), span)
            into = self.connection(f"{element}_{port + 1}_in", column, span,
                                   f"port {port + 1} of `{element}`: its across into the pair")
            self.place(left, into, near, span)
            out = self.connection(f"{element}_{port + 1}_out", ast.Unary("'", column, span), span,
                                  f"port {port + 1} of `{element}`: its through out of the pair")
            self.place(far, out, right, span)
        self.place(near, element, far, span)

    def write_two_port(self, element: str, ports: list[Branch], sides) -> None:
        gain = self.gains[element]
        span = ports[0].span
        if ports[0].role == "T":
            tree_port = next(p for p in ports if p.in_tree)
            link = next(p for p in ports if not p.in_tree)
            left = sides[tree_port.index][0]
            right, sign = self.far_side(link, self.loop_entries(link), sides, f"{element}_{link.port + 1}")
            block_gain = self.transformer_gain(gain, tree_port.port, span)
        else:
            left, near_sign = self.near_side(ports[0], self.loop_entries(ports[0]), sides, f"{element}_1")
            right, sign = self.far_side(ports[1], self.loop_entries(ports[1]), sides, f"{element}_2")
            sign *= near_sign
            block_gain = ast.Unary("-", ast.Unary("'", gain, span), span)
        if sign < 0:
            block_gain = ast.Unary("-", block_gain, span)
        block_gain = _tidy_sign(block_gain)
        kind = ast.Name("gyrator" if ports[0].role == "G" else "connection", span)
        source = next(i for i in self.decl.items if isinstance(i, ast.NetworkElement) and i.name.id == element)
        self.out.blocks.append(ast.BlockDecl(source.name, None, kind, (ast.Argument(ast.Name("K", span), block_gain,
                                                                                    span),),
                                             source.unit, source.doc, source.span, source.unit_span))
        self.place(left, element, right, span)

    def transformer_gain(self, gain: ast.Expr, tree_port: int, span: Span) -> ast.Expr:
        """The block's gain: `-K'` from port 1's section when port 1 is in the tree, `-1/K` when port 2 is."""
        if tree_port == 0:
            return ast.Unary("-", ast.Unary("'", gain, span), span)
        one = ast.Number(Fraction(1), "1", span)
        return ast.Unary("-", ast.Binary("/", one, gain, span), span)

    def close_tree_sides(self, sides) -> None:
        for branch in self.branches:
            if not branch.in_tree:
                continue
            inner, outer = sides[branch.index]
            if branch.section is not None:
                continue  # a port: the outside is its source
            if branch.role == "V":
                end = self.source_end(branch.element, branch.span)
                if outer is not None and self.section_uses[outer][1]:
                    self.out.left_ends.append((outer, end))
                if inner is not None and self.section_uses[inner][0]:
                    self.out.right_ends.append((inner, end))
                continue
            zero = ast.EndSource(1, None, branch.span)
            if inner is not None and not self.section_uses[inner][0]:
                self.out.left_ends.append((inner, zero))
            if outer is not None and not self.section_uses[outer][1]:
                self.out.right_ends.append((outer, zero))
        has_left = {label for label, _ in self.out.left_ends}
        has_right = {label for label, _ in self.out.right_ends}
        for label, (left, right) in self.section_uses.items():
            if not left and not right:
                continue  # an across source's side that nothing reads
            if not left and label not in has_left:
                self.out.left_ends.append((label, ast.EndSource(1, None, self.decl.span)))
            if not right and label not in has_right:
                self.out.right_ends.append((label, ast.EndSource(1, None, self.decl.span)))

    # ---- chains ---------------------------------------------------------------------------------------
    def chains(self) -> list[ast.ChainDecl]:
        """The segments joined into chains, left to right in the order written: each chain runs on while the
        next unplaced segment starts where it ends; sources and zeros take the free ends."""
        ranked = sorted(range(len(self.out.segments)), key=lambda i: self.order[i])
        self.out.segments = [self.out.segments[i] for i in ranked]
        starting: dict[str, list[int]] = {}
        for index, (left, _, _, _) in enumerate(self.out.segments):
            starting.setdefault(left, []).append(index)
        used = [False] * len(self.out.segments)
        left_ends: dict[str, list[ast.EndSource]] = {}
        right_ends: dict[str, list[ast.EndSource]] = {}
        for grouped, listed in ((left_ends, self.out.left_ends), (right_ends, self.out.right_ends)):
            for label, source in listed:
                grouped.setdefault(label, []).append(source)
        chains: list[ast.ChainDecl] = []
        power, where = self.decl.power, self.decl.power_span
        for index, (left, _, _, span) in enumerate(self.out.segments):
            if used[index]:
                continue
            sections = [left]
            blocks: list[str] = []
            current = index
            while True:
                used[current] = True
                _, block, right, _ = self.out.segments[current]
                blocks.append(block)
                sections.append(right)
                following = [i for i in starting.get(right, ()) if not used[i]]
                if not following:
                    break
                current = following[0]
            first = left_ends.get(sections[0], [])
            last = right_ends.get(sections[-1], [])
            chains.append(self.chain(sections, blocks, first.pop(0) if first else None,
                                     last.pop(0) if last else None, span, power, where))
        for label, ends in left_ends.items():
            for end in ends:
                chains.append(self.chain([label], [], end, None, end.span, power, where))
        for label, ends in right_ends.items():
            for end in ends:
                chains.append(self.chain([label], [], None, end, end.span, power, where))
        driven = [chain.left is not None and chain.left.name is not None for chain in chains]
        return self.numbered([c for c, d in zip(chains, driven) if d] + [c for c, d in zip(chains, driven) if not d])

    def numbered(self, chains: list[ast.ChainDecl]) -> list[ast.ChainDecl]:
        """The sections numbered in the order the chains read them, as the paper numbers Fig. 4's (a number
        the model's other chains use is skipped)."""
        numbers: dict[str, str] = {}
        next_number = 1
        for chain in chains:
            for ref in chain.sections:
                if ref.label in self.port_labels:
                    numbers[ref.label] = ref.label
                elif ref.label not in numbers:
                    while str(next_number) in self.taken_sections:
                        next_number += 1
                    numbers[ref.label] = str(next_number)
                    next_number += 1
        self.section_uses = {numbers.get(label, label): uses for label, uses in self.section_uses.items()}
        return [replace(chain, sections=tuple(replace(ref, label=numbers[ref.label]) for ref in chain.sections))
                for chain in chains]

    def chain(self, sections: list[str], blocks: list[str], left, right, span: Span, power: str,
              where: Span | None) -> ast.ChainDecl:
        return ast.ChainDecl(None, left, tuple(ast.SectionRef(label, span) for label in sections),
                             tuple(ast.Name(block, span) for block in blocks), right, span, power, where)

    def run(self) -> list[ast.Statement]:
        errors = len(self.sink.items)
        self.read()
        if len(self.sink.items) > errors:
            return []
        self.check_floating()
        if len(self.sink.items) > errors or not self.build_tree():
            return []
        self.root_tree(self.tree)
        self.write()
        if len(self.sink.items) > errors:
            return []
        return [*self.out.blocks, *self.chains()]


def _tidy_sign(expression: ast.Expr) -> ast.Expr:
    """`--x` is `x`: the signs a gain collects on its way are cancelled in its text."""
    while (isinstance(expression, ast.Unary) and expression.op == "-" and isinstance(expression.operand, ast.Unary)
           and expression.operand.op == "-"):
        expression = expression.operand.operand
    return expression


def _declared_names(module: ast.Module) -> set[str]:
    names: set[str] = set()
    for statement in module.statements:
        name = getattr(statement, "name", None)
        if isinstance(name, ast.Name):
            names.add(name.id)
        if isinstance(statement, ast.NetworkDecl):
            names.update(item.name.id for item in statement.items
                         if isinstance(item, (ast.NetworkElement, ast.NetworkSource)))
    return names


def _section_labels(module: ast.Module) -> set[str]:
    return {ref.label for statement in module.statements if isinstance(statement, ast.ChainDecl)
            for ref in statement.sections}


def has_networks(module: ast.Module) -> bool:
    return any(isinstance(statement, ast.NetworkDecl) for statement in module.statements)


def _ports_around(module: ast.Module) -> list[tuple[ast.PortDecl, ...]]:
    """For each statement, the ports of the subsystem it is in (none outside a subsystem): the ports a
    network in a subsystem's body may place, wherever in the body they are declared."""
    regions: list[int] = []  # each statement's subsystem, counted from 1; 0 outside them
    found: dict[int, list[ast.PortDecl]] = {}
    count = inside = 0
    for statement in module.statements:
        if isinstance(statement, ast.SubsystemDecl):
            count += 1
            inside = count
        elif isinstance(statement, ast.EndDecl):
            inside = 0
        elif isinstance(statement, ast.PortDecl) and inside:
            found.setdefault(inside, []).append(statement)
        regions.append(inside)
    return [tuple(found.get(region, ())) for region in regions]


def lowered_statements(module: ast.Module) -> list[tuple[ast.Statement, list[ast.Statement]]]:
    """Each statement of the module with what it becomes: a `network`, the blocks and chains of its POG; any
    other statement, itself.  A network that is not a POG (a floating node, dependent stores, ...) is a
    `PogError` with every problem found."""
    inputs = {s.name.id: s for s in module.statements if isinstance(s, ast.InputDecl)}
    taken_names = _declared_names(module)
    taken_sections = _section_labels(module)
    sink = DiagnosticSink()
    result: list[tuple[ast.Statement, list[ast.Statement]]] = []
    for statement, ports in zip(module.statements, _ports_around(module)):
        if isinstance(statement, ast.NetworkDecl):
            lowering = NetworkLowering(statement, inputs, taken_names, taken_sections, sink, ports)
            written = lowering.run()
            taken_sections.update(lowering.section_uses)
            result.append((statement, written))
        else:
            result.append((statement, [statement]))
    if sink.items:
        raise PogError(sink.items)
    return result


def lower_networks(module: ast.Module) -> ast.Module:
    """The module with each `network` replaced by the blocks and chains of its POG (the same module when it
    has none)."""
    if not has_networks(module):
        return module
    statements = [written for _, lowered in lowered_statements(module) for written in lowered]
    return replace(module, statements=tuple(statements))

