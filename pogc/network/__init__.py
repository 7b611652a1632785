"""Physical networks: a `network` statement (elements between nodes, as the equivalent circuit is drawn)
becomes the blocks and chains of its POG before composition (`lower.lower_networks`, by a normal tree);
`elements` is the table of the words a network is written with, `printer` writes what it became as `.pog`
text.  It imports `pogc.source` and `pogc.ground`; `pogc.semantics.compose` calls it on every file it reads.
"""
