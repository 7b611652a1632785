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
