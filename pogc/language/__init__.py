"""The language: source text -> syntax tree -> checked model -> POG graph -> state space.

One module per stage (`syntax`, `check`, `lower`, `derive`), each a function
over frozen dataclasses that never imports a later stage, nor anything of
`pogc.targets` or `pogc.report`.
"""
