"""A network drawn as the schematic a person draws: nodes along a rail, elements between them, the
reference as a ground rail below (`pogc gen --target network`, docs/diagrams.md).

The layout is computed here, not guessed by a tool: the nodes other than the reference stand in the order
they are first named, left to right; an element to the reference hangs from its node down to the ground
rail (several side by side); an element between two nodes next to each other lies on the rail between
them, one between nodes further apart (or a second one between the same two) on a level above, with wires
down to its nodes.  A two-port is drawn as its two ports, each where a one-port would be, joined by a
dashed line and named once.  Every text is escaped for SVG.
"""

from __future__ import annotations

import math
from html import escape

from pogc.ground.diagnostics import visible
from pogc.network.printer import expression_text
from pogc.source import ast

COLUMN = 120  # between two elements that hang from the rail
GAP = 150  # the room for an element on the rail between two nodes
RAIL, GROUND, LEVEL = 150, 330, 95  # heights: the rail, the ground rail, each level above the rail
SYMBOL = 56  # an element symbol's length along its wire

_WORDS = {"capacitor": "C", "mass": "C", "inertia": "C", "volume": "C", "inductor": "L", "inertance": "L",
          "spring": "L", "resistor": "R", "conductance": "R", "damper": "R", "static": "R", "transformer": "T",
          "gyrator": "G", "coupled": "L"}


class _Canvas:
    def __init__(self) -> None:
        self.items: list[str] = []

    def line(self, x1, y1, x2, y2, dashed: bool = False) -> None:
        style = ' stroke-dasharray="5,4"' if dashed else ""
        self.items.append(f'<line x1="{x1:.1f}" y1="{y1:.1f}" x2="{x2:.1f}" y2="{y2:.1f}"{style}/>')

    def path(self, points, closed: bool = False) -> None:
        data = " ".join(f"{'M' if k == 0 else 'L'}{x:.1f},{y:.1f}" for k, (x, y) in enumerate(points))
        self.items.append(f'<path d="{data}{" Z" if closed else ""}" fill="none"/>')

    def circle(self, x, y, r, filled: bool = False) -> None:
        fill = "#222" if filled else "white"
        self.items.append(f'<circle cx="{x:.1f}" cy="{y:.1f}" r="{r}" fill="{fill}"/>')

    def text(self, x, y, text: str, css: str = "label", anchor: str = "middle") -> None:
        shown = escape(visible(text))  # model text: control characters are not even valid XML
        self.items.append(f'<text x="{x:.1f}" y="{y:.1f}" class="{css}" text-anchor="{anchor}">{shown}</text>')


def _symbol(canvas: _Canvas, kind: str, x1, y1, x2, y2) -> None:
    """An element's symbol on the straight wire from (x1, y1) to (x2, y2), the wire drawn up to it."""
    length = ((x2 - x1) ** 2 + (y2 - y1) ** 2) ** 0.5 or 1.0
    ux, uy = (x2 - x1) / length, (y2 - y1) / length  # along the wire
    nx, ny = -uy, ux  # across it
    mx, my = (x1 + x2) / 2, (y1 + y2) / 2
    half = SYMBOL / 2
    a = (mx - ux * half, my - uy * half)
    b = (mx + ux * half, my + uy * half)
    canvas.line(x1, y1, *a)
    canvas.line(*b, x2, y2)

    def at(along: float, across: float) -> tuple[float, float]:
        return a[0] + ux * along + nx * across, a[1] + uy * along + ny * across

    if kind == "R":
        canvas.path([at(0, 0)] + [at(SYMBOL * (k + 0.5) / 8, 9 if k % 2 == 0 else -9) for k in range(8)]
                    + [at(SYMBOL, 0)])
    elif kind == "C":
        canvas.line(*at(0, 0), *at(half - 4, 0))
        canvas.line(*at(half + 4, 0), *at(SYMBOL, 0))
        canvas.line(*at(half - 4, -14), *at(half - 4, 14))
        canvas.line(*at(half + 4, -14), *at(half + 4, 14))
    elif kind == "L":
        points = [at(0, 0)]
        for bump in range(4):
            for step in range(9):
                angle = math.pi * step / 8
                centre = SYMBOL * (bump + 0.5) / 4
                points.append(at(centre - SYMBOL / 8 * math.cos(angle),
                                 10 * math.sin(angle)))
        points.append(at(SYMBOL, 0))
        canvas.path(points)
    elif kind in ("V", "I"):
        canvas.line(*at(0, 0), *at(half - 16, 0))
        canvas.line(*at(half + 16, 0), *at(SYMBOL, 0))
        canvas.circle(mx, my, 16)
        if kind == "V":
            canvas.text(*at(half - 8, 0)[:1], at(half - 8, 0)[1] + 4, "+", "sign")
            canvas.text(*at(half + 8, 0)[:1], at(half + 8, 0)[1] + 4, "−", "sign")
        else:  # the arrow: the through flows from the element's first node to its second
            canvas.path([at(half - 9, 0), at(half + 9, 0)])
            canvas.path([at(half + 3, -5), at(half + 9, 0), at(half + 3, 5)])
    else:  # a box: a two-port's port, a store given by its energy, a law
        canvas.path([at(0, -14), at(SYMBOL, -14), at(SYMBOL, 14), at(0, 14)], closed=True)
        canvas.text(mx, my + 4, {"T": "T", "G": "G", "P": "⇄"}.get(kind, "f"), "sign")


def _kind_of(item: ast.NetworkItem, inputs: dict[str, ast.InputDecl]) -> str:
    if isinstance(item, ast.NetworkPort):
        return "P"
    if isinstance(item, ast.NetworkSource):
        decl = inputs.get(item.name.id)
        return "I" if decl is not None and decl.attribute is not None and decl.attribute.id == "through" else "V"
    assert isinstance(item, ast.NetworkElement)
    word = _WORDS.get(item.kind.id, "?")
    if word == "R" and any(a.keyword is not None and a.keyword.id == "law" for a in item.args):
        return "?"
    if item.kind.id == "dynamic":
        state = next((a.value for a in item.args if a.keyword is not None and a.keyword.id == "state"), None)
        word = "C" if isinstance(state, ast.Name) and state.id == "across" else "L"
    if any(a.keyword is not None and a.keyword.id == "energy" for a in item.args):
        return "?"
    return word


def _value(item: ast.NetworkItem) -> str:
    if not isinstance(item, ast.NetworkElement) or not item.args:
        return ""
    first = item.args[0]
    text = expression_text(first.value)
    return text if len(text) <= 18 else text[:17] + "…"


def draw_network(network: ast.NetworkDecl, inputs: dict[str, ast.InputDecl], banner: str) -> str:
    """The schematic of one network, as an SVG document."""
    pieces: list[tuple[ast.NetworkItem, int, ast.Terminals]] = []  # (item, port, its nodes)
    for item in network.items:
        if isinstance(item, (ast.NetworkSource, ast.NetworkPort)):
            pieces.append((item, 0, item.terminals))
        elif isinstance(item, ast.NetworkElement):
            pieces.extend((item, port, terminals) for port, terminals in enumerate(item.ports))
    order: list[str] = []
    for _, _, terminals in pieces:
        for node in (terminals.positive.id, terminals.negative.id):
            if node != "0" and node not in order:
                order.append(node)
    sized = {item.name.id: expression_text(item.dims) for item in network.items if isinstance(item, ast.NetworkNode)}
    hanging: dict[str, list[tuple[ast.NetworkItem, int, ast.Terminals]]] = {node: [] for node in order}
    spanning: list[tuple[ast.NetworkItem, int, ast.Terminals]] = []
    for piece in pieces:
        p, q = piece[2].positive.id, piece[2].negative.id
        if "0" in (p, q):
            hanging[p if q == "0" else q].append(piece)
        else:
            spanning.append(piece)
    # x of each node, and of each element hanging from it
    x_of: dict[str, float] = {}
    x = 60.0
    for k, node in enumerate(order):
        if k and any({t.positive.id, t.negative.id} == {order[k - 1], node} for _, _, t in spanning):
            x += GAP
        x_of[node] = x
        x += COLUMN * max(len(hanging[node]), 1)
    width = x + 40
    canvas = _Canvas()
    for node in order:
        left = x_of[node]
        count = max(len(hanging[node]), 1)
        canvas.line(left, RAIL, left + COLUMN * (count - 1), RAIL)
        for k, (item, port, terminals) in enumerate(hanging[node]):
            column = left + COLUMN * k
            down = terminals.negative.id == "0"  # its first node is the rail: drawn from the rail down
            _symbol(canvas, _kind_of(item, inputs), column, RAIL if down else GROUND, column,
                    GROUND if down else RAIL)
            _label(canvas, item, port, column + 22, (RAIL + GROUND) / 2 - 6)
        label = node + (f"[{sized[node]}]" if node in sized else "")
        canvas.circle(left, RAIL, 4, filled=True)
        canvas.text(left, RAIL - 12, label, "node")
    levels: dict[tuple[str, str], int] = {}
    for item, port, terminals in spanning:
        p, q = terminals.positive.id, terminals.negative.id
        pair = (min(p, q), max(p, q))
        adjacent = abs(order.index(p) - order.index(q)) == 1
        level = levels.get(pair, 0 if adjacent else 1)
        levels[pair] = level + 1
        x1, x2 = x_of[p], x_of[q]
        if p in hanging and hanging[p] and x1 < x2:
            x1 += COLUMN * (len(hanging[p]) - 1)
        if q in hanging and hanging[q] and x2 < x1:
            x2 += COLUMN * (len(hanging[q]) - 1)
        y = RAIL - LEVEL * level
        if level:
            canvas.line(x1, RAIL, x1, y)
            canvas.line(x2, RAIL, x2, y)
        _symbol(canvas, _kind_of(item, inputs), x1, y, x2, y)
        _label(canvas, item, port, (x1 + x2) / 2, y - 22)
    highest = max((level - 1 for level in levels.values()), default=0)  # the levels above the rail in use
    top = RAIL - LEVEL * highest - 30
    canvas.line(40, GROUND, width - 40, GROUND)
    for k in range(3):
        canvas.line(width / 2 - 18 + 6 * k, GROUND + 8 + 6 * k, width / 2 + 18 - 6 * k, GROUND + 8 + 6 * k)
    canvas.text(width / 2 + 28, GROUND + 20, "0", "node", "start")
    _two_port_links(canvas, network, hanging, spanning, x_of)
    title = f"network {network.name.id}" + (f": {network.doc}" if network.doc else "")
    canvas.text(20, top - 10, title, "title", "start")
    height = GROUND + 50 - (top - 40)
    style = ("line,path,circle{stroke:#222;stroke-width:1.6}text{font-family:sans-serif}"
             ".label{font-size:12px}.value{font-size:11px;fill:#555}.node{font-size:13px;font-weight:bold}"
             ".sign{font-size:13px}.title{font-size:15px}")
    body = "\n".join(canvas.items)
    return (f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 {top - 40:.0f} {width:.0f} {height:.0f}" '
            f'width="{width:.0f}" height="{height:.0f}">\n<desc>{escape(visible(banner))}</desc>\n'
            f"<style>{style}</style>\n{body}\n</svg>\n")


def _label(canvas: _Canvas, item: ast.NetworkItem, port: int, x: float, y: float) -> None:
    if isinstance(item, ast.NetworkPort):
        canvas.text(x, y, f"port ({item.section.label})", "label", "start" if y > RAIL else "middle")
        return
    name = item.name.id + (f" ({port + 1})" if isinstance(item, ast.NetworkElement) and len(item.ports) == 2 else "")
    if isinstance(item, ast.NetworkElement) and item.dims is not None:
        name += f"[{expression_text(item.dims)}]"
    canvas.text(x, y, name, "label", "start" if y > RAIL else "middle")
    value = _value(item)
    if value:
        canvas.text(x, y + 14, value, "value", "start" if y > RAIL else "middle")


def _two_port_links(canvas: _Canvas, network, hanging, spanning, x_of) -> None:
    """A dashed line between the two ports of each two-port that hangs from the rail."""
    where: dict[tuple[str, int], float] = {}
    for node, pieces in hanging.items():
        for k, (item, port, _) in enumerate(pieces):
            where[(item.name.id, port)] = x_of[node] + COLUMN * k
    for item in network.items:
        if isinstance(item, ast.NetworkElement) and len(item.ports) == 2:
            ends = [where.get((item.name.id, port)) for port in (0, 1)]
            if None not in ends:
                canvas.line(ends[0], (RAIL + GROUND) / 2 + 24, ends[1], (RAIL + GROUND) / 2 + 24, dashed=True)
