"""Running a model: simulators built and run, run cards, signals.

`simulation` builds a generated simulator (C through ctypes, or Python) and runs it; `runtime` is a
built library with no model (the warm start's); `runs` is one `pogc simulate` once a simulator is at
hand; `runcard` keeps what a command line read, for the next warm start; `signals` reads `--input`.
It imports `pogc.targets`, `pogc.compiler` and below.
"""
