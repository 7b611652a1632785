"""The ground: what every layer speaks of, with no model in it.

Positions and errors (`diagnostics`: Span, Diagnostic, PogError), numbers written as text, the limits on
the work a model may ask for, the integration methods, the block kinds' facts, units, the words generated
languages reserve, where pogc's own files are, the private cache's primitives, the writer, the C
compiler, an order without recursion.  It imports nothing of pogc from outside this package, and nothing
heavier than the standard library at import time (pint on a unit cache miss only): a warm start and a
`pogc check` both stand on it.
"""
