"""From the checked model to the state space: the POG graph, its units, and L, A, B with their split.

`lower` places every element between its power sections (`Graph`), `unit_check` solves the sections'
dimensions over it, `derive` gives the `StateSpace`, whose matrices `sparse` holds by their nonzeros.
It imports `pogc.semantics`, `pogc.source` and `pogc.ground`.
"""
