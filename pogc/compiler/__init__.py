"""The compiler: the stages chained into a `Model`, and the questions back ends ask of it.

`pipeline` runs parse, compose, check, lower and derive over a file (and the `--set` overrides that
`overrides` reads); `model` is the compiled `Model`.  It loads no code generator and no NumPy, so
`pogc check` and `pogc derive` start light.  It imports the language packages and `pogc.ground`.
"""
