"""Statements printed back as `.pog` text: what `pogc derive --format pog` shows a network became.

Only what the network stage writes is printed here (blocks, chains, sections' docs); an expression is
printed from its tree with the fewest parentheses its precedence needs, numbers as they were written.
The depth of an expression is bounded by the limits before it gets here, and printing walks a stack.
"""

from __future__ import annotations

from pogc.source import ast

# Binding strength of each operator (higher binds tighter); a child weaker than its parent is parenthesised.
_STRENGTH = {"or": 1, "and": 2, "not": 3, "<": 4, "<=": 4, ">": 4, ">=": 4, "==": 4, "!=": 4,
             "+": 5, "-": 5, "*": 6, "/": 6, "neg": 7, "pos": 7, "^": 8, "'": 9}


def _strength(node: ast.Expr) -> int:
    if isinstance(node, ast.Binary):
        return _STRENGTH[node.op]
    if isinstance(node, ast.Unary):
        return {"-": 7, "+": 7, "not": 3, "'": 9}[node.op]
    return 10


def expression_text(node: ast.Expr) -> str:
    """The text of an expression, as the grammar reads it back to the same tree."""
    out: list[str] = []
    stack: list[ast.Expr | str] = [node]
    while stack:
        item = stack.pop()
        if isinstance(item, str):
            out.append(item)
            continue
        stack.extend(reversed(_pieces(item)))
    return "".join(out)


def _wrapped(child: ast.Expr, weaker_than: int, strictly: bool = False) -> list[ast.Expr | str]:
    strength = _strength(child)
    if strength < weaker_than or (strictly and strength == weaker_than):
        return ["(", child, ")"]
    return [child]


def _pieces(node: ast.Expr) -> list[ast.Expr | str]:
    if isinstance(node, ast.Number):
        return [node.text]
    if isinstance(node, ast.Name):
        return [node.id]
    if isinstance(node, ast.Quantity):
        return [node.value, f" [{node.unit}]"]
    if isinstance(node, ast.Unary):
        if node.op == "'":
            return [*_wrapped(node.operand, 9, strictly=True), "'"]
        word = "not " if node.op == "not" else node.op
        return [word, *_wrapped(node.operand, _strength(node))]
    if isinstance(node, ast.Binary):
        strength = _STRENGTH[node.op]
        spaced = f" {node.op} " if node.op != "^" else "^"
        if node.op == "^":  # right-associative: the left operand binds tighter
            return [*_wrapped(node.left, strength, strictly=True), spaced, *_wrapped(node.right, 7)]
        return [*_wrapped(node.left, strength), spaced, *_wrapped(node.right, strength, strictly=True)]
    if isinstance(node, ast.Call):
        pieces: list[ast.Expr | str] = [node.function.id, "("]
        for index, argument in enumerate(node.args):
            pieces.extend((", ", argument) if index else (argument,))
        return [*pieces, ")"]
    if isinstance(node, ast.MatrixLiteral):
        pieces = ["["]
        for r, row in enumerate(node.rows):
            if r:
                pieces.append("; ")
            for c, entry in enumerate(row):
                pieces.extend((", ", entry) if c else (entry,))
        return [*pieces, "]"]
    if isinstance(node, ast.Comprehension):
        return ["[", node.body, f" for {node.index.id} in range(", node.count, ")]"]
    raise TypeError(f"no text for {type(node).__name__}")


def _string(text: str) -> str:
    """A doc string as the grammar reads it back to the same text: one line, with `\\`, `\"`, `\n` and `\t`
    escaped (a triple-quoted string cannot hold every text: not one that ends in a quote)."""
    escaped = text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\t", "\\t")
    return f'"{escaped}"'


def _argument(argument: ast.Argument) -> str:
    value = expression_text(argument.value)
    return f"{argument.keyword.id} = {value}" if argument.keyword is not None else value


def block_text(block: ast.BlockDecl) -> str:
    dims = f"[{expression_text(block.dims)}]" if block.dims is not None else ""
    text = f"block {block.name.id}{dims}: {block.kind.id}({', '.join(_argument(a) for a in block.args)})"
    if block.unit:
        text += f" [{block.unit}]"
    if block.doc:
        text += f" {_string(block.doc)}"
    return text


def _end(end: ast.EndSource) -> str:
    if end.name is None:
        return "0"
    return ("-" if end.sign < 0 else "") + end.name.id


def chain_text(chain: ast.ChainDecl) -> str:
    parts = []
    if chain.left is not None:
        parts.append(f"{_end(chain.left)} ->")
    parts.append(f"({chain.sections[0].label})")
    for block, section in zip(chain.blocks, chain.sections[1:]):
        assert isinstance(block, ast.Name)
        parts.append(f"{block.id} ({section.label})")
    if chain.right is not None:
        parts.append(f"<- {_end(chain.right)}")
    head = "chain"
    if chain.name is not None:
        head += f" {chain.name.id}"
    if chain.power:
        head += f" [{chain.power}]"
    return f"{head} {{ {' '.join(parts)} }}"


def section_text(section: ast.SectionDecl) -> str:
    return f"section ({section.section.label}) {_string(section.doc)}"


def statement_text(statement: ast.Statement) -> str:
    if isinstance(statement, ast.BlockDecl):
        return block_text(statement)
    if isinstance(statement, ast.ChainDecl):
        return chain_text(statement)
    if isinstance(statement, ast.SectionDecl):
        return section_text(statement)
    raise TypeError(f"the network stage writes no {type(statement).__name__}")
