"""Target `scheme`: the POG scheme drawn as in the paper's figures, as SVG (`pogc scheme FILE -o scheme.svg`).

pogc lays the scheme out on the POG grid itself: each chain is a row, read left
to right; every section is a dashed vertical line with its number, crossing the
upper line (signals travelling right) and the lower line (travelling left).
An elaboration block is a summation circle, whose minus input (from the lower
line) carries the black dot, and a box with its transfer function; its output
leaves on the upper line to the right and on the lower line to the left.  A
connection block is a box across both lines: K forward on top, K' backward
below.  A chain that starts at a section of another chain (a parallel branch)
is drawn below it, joined to that section.
"""

from __future__ import annotations

from html import escape

import sympy as sp

from pogc.compiler.model import Model
from pogc.ground.kinds import DispatchTable
from pogc.semantics.expressions import is_matrix, uniform_scalar
from pogc.targets.printers import named_factor, readable
from pogc.targets.registry import Comment, Target

ROW = 230  # vertical distance between chains
GAP = 60  # distance between the upper and the lower line
ELABORATION_WIDTH, CONNECTION_WIDTH, SOURCE_WIDTH = 190, 110, 70


def _text(value) -> str:
    return readable(value).replace("**", "^")


def _gain_label(model: Model, gain: sp.Expr) -> str:
    named = model.matrix_lets
    if is_matrix(gain) and named:
        found = named_factor(sp.Matrix(gain), named)
        if found is not None:
            factor, name, transposed = found
            body = name + ("ᵀ" if transposed else "")
            return body if factor == 1 else f"-{body}" if factor == -1 else f"{_text(factor)}·{body}"
    if is_matrix(gain):
        return f"{gain.rows}×{gain.cols} matrix"
    return _text(gain)


def _store_transfer(block) -> str:
    if block.arg("energy") is not None:  # integrate to q, then x = dE/dq
        return "∂E/∂q ∘ 1/s"
    L = uniform_scalar(block.arg("L").value)
    storage = "L s" if L is None else _text(L * sp.Symbol("s"))
    R = block.arg("R")
    resistance = None if R is None else uniform_scalar(R.value)
    if R is not None and resistance is None:
        return f"1/({storage} + R)"
    return f"1/({storage})" if resistance in (None, 0) else f"1/({storage} + {_text(resistance)})"


def _static_transfer(block) -> str:
    if block.arg("law") is not None:
        return "f(Δ)"
    if block.arg("G") is not None:
        return _text(block.arg("G").value)
    return f"1/{_text(block.arg('R').value)}"


# The transfer function written in an elaboration block's box.
TRANSFER: DispatchTable = DispatchTable("the scheme drawing (transfer functions)", {
    "dynamic": _store_transfer, "static": _static_transfer}, applies_to=lambda kind: kind.is_elaboration)


def _transfer(model: Model, block) -> str:
    return TRANSFER[block.kind](block)


class _Canvas:
    def __init__(self) -> None:
        self.items: list[str] = []
        self.width = 0.0
        self.height = 0.0

    def grow(self, x: float, y: float) -> None:
        self.width, self.height = max(self.width, x), max(self.height, y)

    def line(self, x1, y1, x2, y2, arrow=False, dashed=False, css="wire") -> None:
        extra = ' marker-end="url(#arrow)"' if arrow else ""
        dash = ' stroke-dasharray="5,4"' if dashed else ""
        self.items.append(f'<line class="{css}" x1="{x1:g}" y1="{y1:g}" x2="{x2:g}" y2="{y2:g}"{dash}{extra}/>')
        self.grow(max(x1, x2), max(y1, y2))

    def path(self, points, arrow=False, dashed=False, css="wire") -> None:
        d = " ".join(("M" if k == 0 else "L") + f"{x:g},{y:g}" for k, (x, y) in enumerate(points))
        extra = (' stroke-dasharray="5,4"' if dashed else "") + (' marker-end="url(#arrow)"' if arrow else "")
        self.items.append(f'<path class="{css}" d="{d}"{extra}/>')
        for x, y in points:
            self.grow(x, y)

    def rect(self, x, y, w, h, css="box") -> None:
        self.items.append(f'<rect class="{css}" x="{x:g}" y="{y:g}" width="{w:g}" height="{h:g}"/>')
        self.grow(x + w, y + h)

    def circle(self, x, y, r, css="sum") -> None:
        self.items.append(f'<circle class="{css}" cx="{x:g}" cy="{y:g}" r="{r:g}"/>')
        self.grow(x + r, y + r)

    def text(self, x, y, content, css="label", anchor="middle") -> None:
        self.items.append(f'<text class="{css}" x="{x:g}" y="{y:g}" text-anchor="{anchor}">{escape(content)}</text>')
        self.grow(x + 4 * len(content), y)


def draw_scheme(model: Model, command: str | None = None) -> str:
    """The SVG text of the model's POG scheme; `command` is what regenerates it (for the banner)."""
    # `diagram` is the older name of `pogc scheme`; kept here so the checked-in reports stay byte-identical
    command = command or f"pogc diagram {model.file} -o FILE"
    canvas = _Canvas()
    section_x: dict[str, float] = {}
    section_row: dict[str, int] = {}
    placed: dict[str, tuple[float, float, float]] = {}  # each drawn block: left, right, its upper line
    chains = model.checked.chains
    for row, chain in enumerate(chains):
        top = 70 + ROW * row
        first = chain.sections[0].label
        x = section_x.get(first, 40 + (SOURCE_WIDTH if chain.left is not None else 0))
        shared = first in section_x
        if shared:  # a parallel branch: the upper signal is copied down, the lower one summed up
            parent_top = 70 + ROW * section_row[first]
            canvas.path([(x + 8, parent_top), (x + 8, top - 50), (x + 8, top), (x + 14, top)], arrow=True)
            canvas.path([(x + 14, top + GAP), (x - 8, top + GAP), (x - 8, parent_top + GAP + 4)], arrow=True)
            canvas.circle(x + 8, parent_top, 3, "dot")
            canvas.circle(x - 8, parent_top + GAP, 3, "dot")
        positions = [x]
        for name in chain.blocks:
            element = model.element(name.name)
            x += _width(model, element)
            positions.append(x)
        last = chain.sections[-1].label
        shared_end = last in section_x and len(chain.sections) > 1
        if shared_end:  # the branch ends at another chain's section: align with it where it is further right
            goal = section_x[last]
            if goal > positions[-1]:
                scale = (goal - positions[0]) / (positions[-1] - positions[0])
                positions = [positions[0] + (p - positions[0]) * scale for p in positions]
            end, parent_top = positions[-1], 70 + ROW * section_row[last]
            canvas.path([(end, top), (end + 8, top), (end + 8, parent_top + 4)], arrow=True)
            canvas.circle(end + 8, parent_top, 3, "dot")
            canvas.path([(end + 16, parent_top + GAP), (end + 16, top + GAP), (end, top + GAP)], arrow=True)
            canvas.circle(end + 16, parent_top + GAP, 3, "dot")
        for ref, px in zip(chain.sections, positions):
            section_x.setdefault(ref.label, px)
            section_row.setdefault(ref.label, row)
        for index, name in enumerate(chain.blocks):
            DRAWING[element_kind(model, name.name)](canvas, model, model.element(name.name), positions[index],
                                                    positions[index + 1], top)
            placed.setdefault(name.name, (positions[index], positions[index + 1], top))
        for index, (ref, px) in enumerate(zip(chain.sections, positions)):
            if (index == 0 and shared) or (index == len(positions) - 1 and shared_end):
                continue  # drawn with the chain it belongs to
            canvas.line(px, top - 28, px, top + GAP + 22, dashed=True, css="section")
            canvas.circle(px, top - 40, 11, "number")
            canvas.text(px, top - 36, ref.label, "number-text")
        if chain.left is not None:
            label = "0" if chain.left.name is None else ("-" if chain.left.sign < 0 else "") + chain.left.name
            canvas.line(positions[0] - SOURCE_WIDTH + 10, top, positions[0], top, arrow=True)
            canvas.line(positions[0], top + GAP, positions[0] - SOURCE_WIDTH + 10, top + GAP, arrow=True)
            canvas.text(positions[0] - SOURCE_WIDTH + 6, top + 4, label, "source", anchor="end")
        if chain.right is not None:
            label = "0" if chain.right.name is None else ("-" if chain.right.sign < 0 else "") + chain.right.name
            end = positions[-1]
            canvas.line(end, top, end + SOURCE_WIDTH - 10, top, arrow=True)
            canvas.line(end + SOURCE_WIDTH - 10, top + GAP, end, top + GAP, arrow=True)
            canvas.text(end + SOURCE_WIDTH - 4, top + GAP + 4, label, "source", anchor="start")
        canvas.text(20, top + GAP + 45, (chain.name if chain.name else f"chain {row + 1}"), "chain", "start")
    _couplings(canvas, model, placed)
    width, height = canvas.width + 80, canvas.height + 30
    style = ("<style>.wire{stroke:#222;stroke-width:1.3;fill:none}.box{fill:#fff;stroke:#222;stroke-width:1.3}"
             ".cbox{fill:#f4f4f4;stroke:#222;stroke-width:1.3}.sum{fill:#fff;stroke:#222;stroke-width:1.3}"
             ".dot{fill:#000}.section{stroke:#777;stroke-width:1}.number{fill:#fff;stroke:#777}"
             "text{font-family:sans-serif;font-size:12px;fill:#111}.number-text{font-size:11px}"
             ".state{font-style:italic;font-size:13px}.source{font-weight:bold}.chain{fill:#777;font-size:11px}"
             ".gain{font-size:12px}.coupling{stroke:#1f5fa8;stroke-width:1.1;fill:none}"
             ".coupling-text{fill:#1f5fa8;font-size:11px}</style>")
    defs = ('<defs><marker id="arrow" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" markerHeight="7" '
            'orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="#222"/></marker></defs>')
    title = f"<title>POG scheme of {escape(model.name)} (pogc)</title>"
    return (f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:g}" height="{height:g}" '
            f'viewBox="0 0 {width:g} {height:g}">\n<desc>generated by pogc from {escape(model.file)}: do not edit; '
            f'regenerate with `{escape(command)}`</desc>\n{title}{style}{defs}\n'
            + "\n".join(canvas.items) + "\n</svg>\n")


def _source_label(model: Model, block) -> str:
    """`source = TEXT` as the model spells it where that is short (a `let`'s name), else `source`."""
    span = block.required("source").span
    lines = (model.origin.source if model.origin is not None else "").splitlines()
    if span.file == model.file and span.line == span.end_line and span.line <= len(lines):
        text = lines[span.line - 1][span.column - 1:span.end_column - 1].strip()
        if 0 < len(text) <= 24:
            return f"source = {text}"
    return "source"


def _couplings(canvas: _Canvas, model: Model, placed: dict[str, tuple[float, float, float]]) -> None:
    """Dashed signal lines for what a `source =` reads from another chain: the coupling no section shows (the
    full engine's cylinder pressures in the crank torque on the shaft, its shaft speed in the combustion).

    Each runs from the block read, through the gap between the two chains' rows, to the block whose source
    it is: into its summation from above when that row is lower, up to just below its lower line otherwise
    (the summation's lower input is the chain's own)."""
    owners = {symbol: block.name for block in model.blocks for symbol in block.symbols}
    for lane_index, block in enumerate(b for b in model.blocks if b.arg("source") is not None and b.name in placed):
        left, _, top = placed[block.name]
        source = block.required("source")
        read = sorted(name for name in {owners[s] for s in model.inline(sp.sympify(source.value)).free_symbols
                                        if s in owners} if name in placed and placed[name][2] != top)
        for k, name in enumerate(read):
            other_left, other_right, other_top = placed[name]
            x0 = (other_left + other_right) / 2 + 14 + 6 * k
            if other_top < top:  # from a row above: down its gap, into the summation from above
                lane = top - 68 - 6 * lane_index
                points = [(x0, other_top + GAP + 26), (x0, lane), (left + 30, lane), (left + 30, top - 9)]
                label_at = (left + 36, lane - 4)
            else:  # from a row below: up its gap, to just under the block's lower line
                lane = other_top - 68 - 6 * lane_index
                points = [(x0, other_top - 17), (x0, lane), (left + 30 + 6 * k, lane),
                          (left + 30 + 6 * k, top + GAP + 8)]
                label_at = (left + 36 + 6 * k, top + GAP + 20)
            canvas.path(points, arrow=True, dashed=True, css="coupling")
            canvas.text(*label_at, f"{_source_label(model, block)} ← {name}", "coupling-text", "start")


def element_kind(model: Model, name: str) -> str:
    return model.element(name).kind


def _width(model: Model, element) -> float:
    if element.is_connection:
        return CONNECTION_WIDTH
    text = _transfer(model, model.block(element.name))
    return max(ELABORATION_WIDTH, 7.2 * len(text) + 110)


def _connection(canvas: _Canvas, model: Model, element, left: float, right: float, top: float) -> None:
    """A box across both lines: K forward on top, K' backward below."""
    bottom = top + GAP
    width = right - left - 30
    canvas.line(left, top, left + 15, top, arrow=True)
    canvas.line(right - 15, top, right, top, arrow=True)
    canvas.line(right, bottom, right - 15, bottom, arrow=True)
    canvas.line(left + 15, bottom, left, bottom, arrow=True)
    canvas.rect(left + 15, top - 16, width, GAP + 32, "cbox")
    label = _gain_label(model, element.gain if element.gain.shape != (1, 1) else element.gain[0, 0])
    scalar = element.gain.shape[0] == element.gain.shape[1] and element.gain == element.gain[0, 0] * sp.eye(
        element.gain.shape[0])
    if scalar:
        label = _text(element.gain[0, 0])
    back = label if scalar else (label[:-1] if label.endswith("ᵀ") else label + "ᵀ")
    canvas.text(left + 15 + width / 2, top + 4, label, "gain")
    canvas.text(left + 15 + width / 2, bottom + 4, back, "gain")
    swaps = " (gyrator)" if model.block(element.name).facts.swaps else ""
    canvas.text(left + 15 + width / 2, bottom + 30, element.name + swaps, "chain")


def _elaboration(canvas: _Canvas, model: Model, element, left: float, right: float, top: float) -> None:
    """A summation circle (the minus input with the black dot) and a box with the transfer function."""
    bottom = top + GAP
    block = model.block(element.name)
    vector = f"[{block.dim_label}]" if block.dim > 1 else ""
    sum_x = left + 30
    box_left, box_right = left + 50, right - 40
    node = right - 25
    canvas.line(left, top, sum_x - 9, top, arrow=True)
    canvas.circle(sum_x, top, 9)
    canvas.line(sum_x + 9, top, box_left, top, arrow=True)
    canvas.rect(box_left, top - 17, box_right - box_left, 34)
    if model.is_nonlinear(block):  # a double border marks a nonlinear block, as in the POG papers
        canvas.rect(box_left + 3, top - 14, box_right - box_left - 6, 28)
    canvas.text((box_left + box_right) / 2, top + 4, _transfer(model, block), "gain")
    canvas.line(box_right, top, right, top, arrow=True)
    canvas.circle(node, top, 2.5, "dot")
    canvas.path([(node, top), (node, bottom), (left, bottom)], arrow=True)  # the output, leftwards
    # the lower-line input from the right enters the summation from below, with the minus dot
    canvas.path([(right, bottom), (right - 8, bottom), (right - 8, top + GAP / 2), (sum_x, top + GAP / 2),
                 (sum_x, top + 10)], arrow=True)
    canvas.circle(sum_x - 5, top + 14, 3, "dot")
    name = element.name + vector if block.facts.stores_state else element.name
    canvas.text((box_left + box_right) / 2, top - 24, name, "state" if block.facts.stores_state else "gain")


DRAWING: DispatchTable = DispatchTable("the scheme drawing", {
    "dynamic": _elaboration, "static": _elaboration, "connection": _connection, "gyrator": _connection},
    applies_to=lambda kind: kind.in_chain)

SVG_BANNER = Comment("<desc>", "</desc>")


def _files(model: Model) -> dict[str, str | bytes]:
    return {f"{model.name}_scheme.svg": draw_scheme(model, f"pogc gen {model.file} --target scheme")}


def _recognise(path: str, head: str) -> bool:
    # `pogc scheme -o` writes the same banner with its own command, so any command is accepted
    return path.endswith(".svg") and any(line.startswith("<desc>generated by pogc from ") and
                                         line.endswith("</desc>") for line in head.splitlines()[:3])


TARGET = Target("scheme", "the POG scheme drawn as SVG, as in the paper's figures", _files,
                         {".svg": SVG_BANNER}, recognise=_recognise)
