"""Modified nodal analysis of a linear RLC circuit, written independently of pogc for its tests.

The unknowns are the node voltages (the node "0" is the reference), the inductor currents and the
voltage sources' currents; the circuit is the descriptor system `E x' = -M x + b(t)`.  Its poles are the
finite generalised eigenvalues of (-M, E), which no choice of states changes: the referee for the states
pogc chooses by its normal tree.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg


@dataclass
class Circuit:
    elements: list[tuple[str, str, str, str, float]] = field(default_factory=list)  # kind, name, p, q, value

    def resistor(self, name, p, q, value):
        self.elements.append(("R", name, p, q, value))

    def capacitor(self, name, p, q, value):
        self.elements.append(("C", name, p, q, value))

    def inductor(self, name, p, q, value):
        self.elements.append(("L", name, p, q, value))

    def voltage_source(self, name, p, q):
        self.elements.append(("V", name, p, q, 0.0))

    def current_source(self, name, p, q):
        self.elements.append(("I", name, p, q, 0.0))

    def matrices(self) -> tuple[np.ndarray, np.ndarray]:
        nodes = sorted({n for _, _, p, q, _ in self.elements for n in (p, q)} - {"0"})
        index = {node: k for k, node in enumerate(nodes)}
        extra = [e for e in self.elements if e[0] in ("L", "V")]
        size = len(nodes) + len(extra)
        E, M = np.zeros((size, size)), np.zeros((size, size))

        def stamp(matrix, p, q, value):
            for a, sa in ((p, 1), (q, -1)):
                for b, sb in ((p, 1), (q, -1)):
                    if a != "0" and b != "0":
                        matrix[index[a], index[b]] += sa * sb * value

        row = len(nodes)
        for kind, _, p, q, value in self.elements:
            if kind == "R":
                stamp(M, p, q, 1.0 / value)
            elif kind == "C":
                stamp(E, p, q, value)
            elif kind in ("L", "V"):
                for node, sign in ((p, 1), (q, -1)):
                    if node != "0":
                        M[index[node], row] += sign  # the branch current leaves p, enters q
                        M[row, index[node]] -= sign  # L i' = v_p - v_q, or 0 = v_p - v_q - V
                if kind == "L":
                    E[row, row] = value
                row += 1
        return E, M

    def poles(self) -> np.ndarray:
        E, M = self.matrices()
        values = scipy.linalg.eigvals(-M, E)
        return values[np.isfinite(values) & (np.abs(values) < 1e12)]
