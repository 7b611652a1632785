"""What the text means: imports and instances composed, units read, names, values and blocks checked.

`compose` turns a syntax tree with imports, subsystems and repetitions into one flat module;
`unit_table` reads its units; `check` (with `names`, `values`, `blocks`) gives the `CheckedModel` of
`checked`, whose expressions `expressions` built from the tree into sympy.  `navigation` answers what a
written name stands for, for the language server.  It imports `pogc.source` and `pogc.ground`.
"""
