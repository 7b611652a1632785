"""Random linear RLC networks with sources, written both as a `.pog` network and as a SPICE netlist.

A network is a random tree over its nodes (capacitors and resistors, the first branch a voltage source
from the reference) and random branches across it (resistors, inductors, a current source), so that it
is a valid circuit with no dependent store: series-parallel or not as the draw falls (a bridge, a mesh).
Every node that the tree leaves with one branch gets a resistor to the reference, so none floats.  The
sources are piecewise linear, the same table in both languages.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

T_END = 1e-3
RAMPS = {"V": ((0.0, 0.0), (1e-4, 1.0), (4e-4, 1.0), (5e-4, -0.5)),
         "I": ((0.0, 0.0), (2e-4, 0.0), (3e-4, 0.02))}


@dataclass(frozen=True)
class Element:
    kind: str  # R, C, L, V, I
    name: str
    p: str
    q: str
    value: float = 0.0
    initial: float = 0.0  # a capacitor's voltage, an inductor's current at t = 0 (so that every store moves)


def draw(rng: np.random.Generator, nodes: int, extra: int, current_source: bool) -> list[Element]:
    names = [f"n{k}" for k in range(1, max(nodes, 2) + 1)]
    found: list[Element] = [Element("V", "V1", names[0], "0")]
    counts = {"R": 0, "C": 0, "L": 0}

    def add(kind: str, p: str, q: str) -> None:
        counts[kind] += 1
        low, high = {"R": (10.0, 100.0), "C": (1e-6, 1e-5), "L": (1e-3, 1e-2)}[kind]
        value = float(np.round(low * (high / low) ** rng.random(), 3 - int(np.floor(np.log10(low)))))
        initial = {"R": 0.0, "C": 0.5, "L": 0.005}[kind] * float(np.round(rng.uniform(-1, 1), 3))
        found.append(Element(kind, f"{kind}{counts[kind]}", p, q, value, initial))

    for k in range(1, nodes):
        parent = "0" if k == 1 else (["0", *names[:k]])[int(rng.integers(0, k + 1))]
        add("C" if k == 1 or rng.random() < 0.6 else "R", names[k], parent)  # one store at least
    for _ in range(extra):
        p, q = rng.choice(["0", *names], size=2, replace=False)
        add("L" if rng.random() < 0.5 else "R", str(p), str(q))
    if current_source:
        p, q = rng.choice(["0", *names], size=2, replace=False)
        found.append(Element("I", "I1", str(p), str(q)))
    degree: dict[str, int] = {}
    for element in found:
        for node in (element.p, element.q):
            degree[node] = degree.get(node, 0) + 1
    for node in names:
        if degree.get(node, 0) < 2:
            add("R", node, "0")
    return found


def pog_text(elements: list[Element], title: str = "random") -> str:
    lines = [f'model {title} "a random RLC network"']
    for element in elements:
        if element.kind in ("V", "I"):
            kind = "across" if element.kind == "V" else "through"
            lines.append(f"input {element.name}: {kind} = 0")
    lines.append("network circuit {")
    words = {"R": "resistor", "C": "capacitor", "L": "inductor"}
    for element in elements:
        nodes = f"({element.p}, {element.q})"
        if element.kind in ("V", "I"):
            lines.append(f"    {element.name} {nodes}")
        else:
            initial = f", init = {element.initial!r}" if element.kind in ("C", "L") else ""
            lines.append(f"    {element.name}: {words[element.kind]}({element.value!r}{initial}) {nodes}")
    lines.append("}")
    return "\n".join(lines) + "\n"


def spice_text(elements: list[Element], data_file: str, states: list[str], step: float) -> str:
    lines = ["* a random RLC network (pogc's tests)"]
    for element in elements:
        if element.kind in ("V", "I"):
            table = " ".join(f"{t!r} {v!r}" for t, v in RAMPS[element.kind])
            lines.append(f"{element.name} {element.p} {element.q} PWL({table})")
        else:
            initial = f" IC={element.initial!r}" if element.kind in ("C", "L") else ""
            lines.append(f"{element.name} {element.p} {element.q} {element.value!r}{initial}")
    by_name = {e.name: e for e in elements}
    probes = []
    for state in states:
        element = by_name[state]
        probes.append(f"i({state})" if element.kind == "L" else
                      f"v({element.p})" if element.q == "0" else f"v({element.p},{element.q})")
    lines += [".options reltol=1e-9 abstol=1e-15 vntol=1e-12 method=trap",
              f".tran {step!r} {T_END!r} 0 {step!r} uic",
              ".control", "run", f"wrdata {data_file} {' '.join(probes)}", ".endc", ".end"]
    return "\n".join(lines) + "\n"


def lcapy_text(elements: list[Element]) -> str:
    """The same circuit for lcapy, its sources as plain steps (the poles do not depend on them)."""
    lines = []
    for element in elements:
        if element.kind == "V":
            lines.append(f"{element.name} {element.p} {element.q} step 1")
        elif element.kind == "I":
            lines.append(f"{element.name} {element.p} {element.q} step 1")
        else:
            lines.append(f"{element.name} {element.p} {element.q} {element.value!r}")
    return "\n".join(lines)
