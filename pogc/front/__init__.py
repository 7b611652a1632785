"""The front ends: what a user touches.

`api` (every verb of the Python API past compilation), `views` (how its records print), `notebook`
(rich display in Jupyter), `lsp` (the language server), and the command line: `launch` (the process's
entry), `warm` (the warm start), `cli` (dispatch), `commands/` (one module per command).  It may import
every package; none imports it, except `pogc/__init__.py`'s lazy API.  Kept empty, so that a warm start
imports only the modules it names.
"""
