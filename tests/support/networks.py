"""Generated test networks: long RC and LC ladders, for the cost of many states."""


def rc_ladder(sections: int) -> str:
    """A source, then `sections` times (series conductance, capacity): `sections` states, each static between two."""
    lines = ['model ladder "an RC ladder"', "input V: across = 1"]
    chain = ["V ->"]
    for k in range(sections):
        lines.append(f"param G_{k}: positive = {1 + k % 7}")
        lines.append(f"param C_{k}: positive = {1 + k % 5}")
        lines.append(f"block g{k}: static(G = G_{k})")
        lines.append(f"block c{k}: dynamic(C_{k}, state = across)")
        chain.append(f"({2 * k}) g{k} ({2 * k + 1}) c{k}")
    chain.append(f"({2 * sections}) <- 0")
    lines.append("chain { " + " ".join(chain) + " }")
    return "\n".join(lines) + "\n"


def lc_ladder(n: int) -> str:
    """`n` energy stores, inductors with series resistance alternating with capacitors, one modulated coupling.

    The ladder of `bench/derive_ladder.py`.
    """
    lines = ["model ladder", "input V: across = 1"]
    chain = ["V -> (0)"]
    for k in range(n):
        if k % 2 == 0:
            lines += [f"param L{k}: positive = 1", f"param R{k}: positive = 0.1",
                      f"block x{k}: dynamic(L{k}, R{k}, state = through)"]
        else:
            lines += [f"param C{k}: positive = 1", f"block x{k}: dynamic(C{k}, state = across)"]
        chain.append(f"x{k} ({k + 1})")
        if k == n // 2:
            lines.append(f"block k{k}: connection(1 + cos(t)/2)")
            chain.append(f"k{k} (m{k})")
    lines.append("chain { " + " ".join(chain) + " <- 0 }")
    return "\n".join(lines) + "\n"


def network_ladder(elements: int) -> str:
    """A voltage source through `elements` elements written as a network: series inductors (with their
    resistance) and shunt capacitors alternating, a load resistor at the end."""
    lines = ['model network_ladder "an LC ladder, as a network"', "input V: across = 1", "network ladder {",
             "    V (n0, 0)"]
    node = 0
    for k in range(elements - 1):
        if k % 2 == 0:
            lines.append(f"    L{k}: inductor({1 + k % 3}e-3, R = 0.1) (n{node}, n{node + 1})")
            node += 1
        else:
            lines.append(f"    C{k}: capacitor({1 + k % 5}e-6) (n{node}, 0)")
    lines.append(f"    R_load: resistor(50) (n{node}, 0)")
    lines.append("}")
    return "\n".join(lines) + "\n"


def rc_grid(side: int) -> str:
    """A `side` x `side` grid of nodes, each with a capacitor to the reference, resistors between
    neighbours, driven at a corner through a resistor: a mesh, not series-parallel."""
    lines = ['model rc_grid "a resistor-capacitor grid, as a network"', "input V: across = 1", "network grid {",
             "    V (source, 0)", "    R_in: resistor(10) (source, g0_0)"]
    for row in range(side):
        for column in range(side):
            here = f"g{row}_{column}"
            lines.append(f"    C{row}_{column}: capacitor({1 + (row + column) % 4}e-6) ({here}, 0)")
            if column + 1 < side:
                lines.append(f"    Rh{row}_{column}: resistor({10 + (row * column) % 7}) ({here}, g{row}_{column + 1})")
            if row + 1 < side:
                lines.append(f"    Rv{row}_{column}: resistor({12 + (row + column) % 5}) ({here}, g{row + 1}_{column})")
    lines.append("}")
    return "\n".join(lines) + "\n"
