"""Generated test networks: long RC ladders, for the report's cost on many states."""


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
