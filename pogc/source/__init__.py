"""The source text: a `.pog` file as a person writes it, and its syntax tree.

The lark grammar's parse (`syntax`), the tree (`ast`), the scanner and stored tables the parse uses,
and the formatter, which rewrites text into text.  No meaning is given here: a name is a token, not a
parameter.  It imports only `pogc.ground`.
"""
