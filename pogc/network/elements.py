"""The elements a network is written with, by the domain's own words, and the block each one is.

One table, `ELEMENTS`: each element's role in the network (which variable it stores or relates), the
arguments it takes (positional order first), and how they become the arguments of the block kind that
the rest of pogc knows (`dynamic`, `static`, `connection`, `gyrator`).  The raw kinds `dynamic` and
`static` are elements too, for what the table has no word for (a store given by `energy`, a `source`).

Roles, in the order a normal tree takes them (docs/language.md, "Networks"):

    C   a store of the through variable, which sends an across one (a capacitor, a mass, an inertia, a
        gas volume): its state is its across
    L   a store of the across variable (an inductor, a spring, a fluid inertance): its state is its through
    R   a static element, linear (a resistor, a damper) or given by a law (`law = f(delta)`, the through as
        a function of the across: an orifice)
    T   a transformer (two ports): `across(port 1) = K across(port 2)`, `through(port 2) = -K' through(port 1)`
    G   a gyrator (two ports): `through(port 1) = K across(port 2)`, `through(port 2) = -K' across(port 1)`
    M   coupled inductors (two ports, each L-like): one store of two throughs with the inductance matrix
        `[L1, M; M, L2]`, `M = k sqrt(L1 L2)` (SPICE's `K` card)
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction

from pogc.source import ast


def _inverse(value: ast.Expr) -> ast.Expr:
    """`1 / value`: a spring's compliance from its stiffness."""
    one = ast.Number(Fraction(1), "1", value.span)
    return ast.Binary("/", one, value, value.span)


@dataclass(frozen=True)
class ElementKind:
    """One word a network element is written with."""

    name: str
    role: str  # C, L, R, T or G (above)
    block_kind: str  # the block it becomes
    positional: tuple[str, ...]  # the element's own argument names, in positional order
    arguments: dict[str, str] = field(default_factory=dict)  # element argument -> block argument
    convert: dict[str, Callable[[ast.Expr], ast.Expr]] = field(default_factory=dict)  # a value rewritten
    state: str | None = None  # `state = across|through` the block is given
    summary: str = ""


_STORE_C = {"init": "init", "energy": "energy", "source": "source", "G": "R"}
_STORE_L = {"init": "init", "energy": "energy", "source": "source", "R": "R"}

ELEMENTS: dict[str, ElementKind] = {kind.name: kind for kind in (
    ElementKind("capacitor", "C", "dynamic", ("C",), {"C": "L", **_STORE_C}, state="across",
                summary="a capacitance C (F) to its other node; `G` a leakage in parallel"),
    ElementKind("mass", "C", "dynamic", ("m",), {"m": "L", **_STORE_C}, state="across",
                summary="a mass m (kg) to the inertial reference (its velocity is its state)"),
    ElementKind("inertia", "C", "dynamic", ("J",), {"J": "L", "b": "R", **_STORE_C}, state="across",
                summary="a rotational inertia J (kg·m²) to the reference; `b` a viscous friction to it"),
    ElementKind("volume", "C", "dynamic", ("C",), {"C": "L", **_STORE_C}, state="across",
                summary="a hydraulic or gas capacity C (m³/Pa, or kg/Pa for a mass flow) to the reference"),
    ElementKind("inductor", "L", "dynamic", ("L", "R"), {"L": "L", **_STORE_L}, state="through",
                summary="an inductance L (H); `R` a resistance in series with it"),
    ElementKind("inertance", "L", "dynamic", ("L", "R"), {"L": "L", **_STORE_L}, state="through",
                summary="a fluid column's inertance L (Pa·s²/m³); `R` its resistance in series"),
    ElementKind("spring", "L", "dynamic", ("k",), {"k": "L", "init": "init", "energy": "energy"},
                {"k": _inverse}, state="through",
                summary="a spring of stiffness k (N/m, or N·m/rad for a torsion spring): its force is its state"),
    ElementKind("resistor", "R", "static", ("R",), {"R": "R", "law": "law"},
                summary="a resistance R (Ω, Pa·s/m³), or `law = f(delta)`: the through as a function of the across"),
    ElementKind("conductance", "R", "static", ("G",), {"G": "G", "law": "law"},
                summary="a conductance G (S): through = G · across"),
    ElementKind("damper", "R", "static", ("b",), {"b": "G", "law": "law"},
                summary="a damper b (N·s/m, N·m·s/rad): force = b · velocity, or `law = f(delta)`"),
    ElementKind("transformer", "T", "connection", ("K",), {"K": "K"},
                summary="across(port 1) = K · across(port 2), through(port 2) = -K' · through(port 1)"),
    ElementKind("gyrator", "G", "gyrator", ("K",), {"K": "K"},
                summary="through(port 1) = K · across(port 2), through(port 2) = -K' · across(port 1)"),
    ElementKind("coupled", "M", "dynamic", ("L1", "L2", "k"),
                {"L1": "L1", "L2": "L2", "k": "k", "R1": "R1", "R2": "R2", "init1": "init1", "init2": "init2"},
                summary="two inductors L1 (port 1) and L2 (port 2) coupled by k (0 < k <= 1): `M = k sqrt(L1 L2)`; "
                        "`R1`, `R2` their windings, `init1`, `init2` their currents"),
    ElementKind("dynamic", "?", "dynamic", ("L", "R"),
                {"L": "L", "R": "R", "init": "init", "energy": "energy", "source": "source", "state": "state"},
                summary="a store as a block: `state = across` is C-like, `state = through` L-like"),
    ElementKind("static", "R", "static", ("R",), {"R": "R", "G": "G", "law": "law"},
                summary="a static block: a resistance, a conductance or a law"),
)}


def ports_of(kind: ElementKind) -> int:
    return 2 if kind.role in ("T", "G", "M") else 1
