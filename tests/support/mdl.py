"""A reader for the Simulink `.mdl` files pogc writes, and a MATLAB-expression evaluator for their values.

The reader follows the documented structure (sections `Name { key value ... }`,
`Line` with `Branch`es) and turns a model into the block dicts of
`tests/support/blocks.py`, so that the diagram can be re-simulated without
MATLAB.  The evaluator is a small recursive-descent parser of the MATLAB
subset pogc prints: numbers, workspace names, + - * / ^ and their element-wise
forms, unary minus, parentheses, function calls, `u(k)` and `[a, b; c, d]`.
"""

from __future__ import annotations

import re

import numpy as np

TOKEN = re.compile(r'"(?:\\.|[^"\\])*"|\[[^\]]*\]|[{}]|[^\s{}"\[\]]+')


def parse_mdl(text: str):
    tokens = TOKEN.findall(text)
    position = 0

    def section():
        nonlocal position
        entries = []
        while tokens[position] != "}":
            key = tokens[position]
            if tokens[position + 1] == "{":
                position += 2
                entries.append((key, section()))
                position += 1
            else:
                value = tokens[position + 1]
                entries.append((key, value[1:-1] if value.startswith('"') else value))
                position += 2
        return entries

    assert tokens[0] == "Model" and tokens[1] == "{"
    position = 2
    model = section()
    return model


def system_of(model):
    return next(value for key, value in model if key == "System")


def _own_blocks_and_lines(system):
    blocks, lines = [], []
    for key, value in system:
        if key == "Block":
            blocks.append(value)
        elif key == "Line":
            entries = dict((k, v) for k, v in value if k != "Branch")
            source = (entries["SrcBlock"], int(entries["SrcPort"]))
            if "DstBlock" in entries:
                lines.append((*source, entries["DstBlock"], int(entries["DstPort"])))
            for k, branch in value:
                if k == "Branch":
                    branch = dict(branch)
                    lines.append((*source, branch["DstBlock"], int(branch["DstPort"])))
    return blocks, lines


def levels(system, where: str = ""):
    """Each system of the model as (where it is below the top: "" or "/cell_1", its block names, its lines)."""
    raw_blocks, lines = _own_blocks_and_lines(system)
    names = [dict(b)["Name"] for b in raw_blocks]
    yield where, names, lines
    for raw in raw_blocks:
        block = dict(raw)
        if block["BlockType"] == "SubSystem":
            yield from levels(block["System"], f"{where}/{block['Name']}")


def blocks_and_lines(system, top: bool = True):
    """The blocks and lines of a system with its SubSystems flattened: a line into a SubSystem's port k goes
    to its Inport k, one out of port k comes from its Outport k (both then pass the signal through, as the
    `outport` kind of blocks.py does); names are unique across the levels, as pogc writes them."""
    raw_blocks, lines = _own_blocks_and_lines(system)
    blocks, inports, outports = [], {}, {}
    for raw in raw_blocks:
        block = dict((k, v) for k, v in raw if k != "System")
        if block["BlockType"] != "SubSystem":
            if block["BlockType"] == "Inport":
                block = {**block, "BlockType": "Outport", "Ports": "[1, 1]", "Passthrough": "in"}
            blocks.append(block)
            continue
        inner = next(v for k, v in raw if k == "System")
        inner_blocks, inner_lines = blocks_and_lines(inner, top=False)
        for b in inner_blocks:
            if b.get("Passthrough") == "in" and b.get("Level") is None:
                inports[(block["Name"], int(b["Port"]))] = b["Name"]
            if b["BlockType"] == "Outport" and b.get("Passthrough") is None and b.get("Level") is None:
                outports[(block["Name"], int(b["Port"]))] = b["Name"]
        blocks.extend({**b, "Level": b.get("Level", block["Name"])} for b in inner_blocks)
        lines.extend(inner_lines)
    resolved = []
    for source, port, target, target_port in lines:
        if (source, port) in outports:
            source, port = outports[(source, port)], 1
        if (target, target_port) in inports:
            target, target_port = inports[(target, target_port)], 1
        resolved.append((source, port, target, target_port))
    return blocks, resolved


class MatlabExpression:
    # numpy's, so that a value follows IEEE arithmetic as Simulink's does: `sqrt(-1)` is NaN, `exp(1000)` is
    # Inf, and NaN propagates (0*NaN is NaN)
    FUNCTIONS = {"sin": np.sin, "cos": np.cos, "tan": np.tan, "sqrt": np.sqrt, "exp": np.exp, "log": np.log,
                 "ln": np.log, "log10": np.log10, "abs": np.abs, "fabs": np.abs, "sgn": np.sign, "tanh": np.tanh,
                 "sinh": np.sinh, "cosh": np.cosh, "atan": np.arctan, "asin": np.arcsin, "acos": np.arccos,
                 "floor": np.floor, "ceil": np.ceil, "atan2": np.arctan2, "pow": np.power, "power": np.power,
                 "hypot": np.hypot, "rem": np.fmod}
    TOKENS = re.compile(r"\s*(\d+\.?\d*(?:[eE][-+]?\d+)?|\.\d+(?:[eE][-+]?\d+)?|[A-Za-z_]\w*|\.\*|\./|\.\^"
                        r"|==|!=|~=|<=|>=|&&|\|\||[-+*/^(),;\[\]<>!~&|])")
    COMPARE = {"==": np.equal, "!=": np.not_equal, "~=": np.not_equal, "<": np.less, "<=": np.less_equal,
               ">": np.greater, ">=": np.greater_equal}

    # Simulink's Fcn block: scalar operators and these functions only (its documentation's list)
    FCN_FUNCTIONS = {"abs", "acos", "asin", "atan", "atan2", "ceil", "cos", "cosh", "exp", "fabs", "floor",
                     "hypot", "ln", "log", "log10", "pow", "power", "rem", "sgn", "sin", "sinh", "sqrt", "tan",
                     "tanh"}

    def __init__(self, text: str, fcn: bool = False):
        self.tokens = [t for t in self.TOKENS.findall(text)]
        assert "".join(self.tokens).replace(" ", "") == text.replace(" ", ""), f"cannot read {text!r}"
        self.text = text
        self.compiled = None
        self.fcn = fcn
        if fcn:  # what Simulink would reject in a Fcn block
            for token in self.tokens:
                assert token not in (".*", "./", ".^", "[", "]", ";", "~", "&", "|"), \
                    f"{token!r} is not allowed in a Fcn: {text!r}"
            called = {t for t, following in zip(self.tokens, self.tokens[1:] + [""]) if following == "("
                      and re.fullmatch(r"[A-Za-z_]\w*", t)}
            assert called <= self.FCN_FUNCTIONS | {"u"}, f"{called - self.FCN_FUNCTIONS} not in a Fcn: {text!r}"

    def evaluate(self, workspace: dict, u=None):
        if self.compiled is None:  # translated once: a re-simulation evaluates each Fcn many times
            self.position, self.constants = 0, []
            source = self.disjunction()
            assert self.position == len(self.tokens), f"trailing input in {self.text!r}"
            scope = {"np": np, "F": self.FUNCTIONS, "c": self.constants, "times": self._times}
            self.compiled = eval(f"lambda w, u: {source}", scope)  # noqa: S307 (the text this parser wrote)
        with np.errstate(all="ignore"):
            return self.compiled(workspace, u)

    def peek(self):
        return self.tokens[self.position] if self.position < len(self.tokens) else None

    def take(self, expected=None):
        token = self.peek()
        assert expected is None or token == expected, f"expected {expected} in {self.text!r}"
        self.position += 1
        return token

    # Each rule returns the Python (numpy) text of what it read, `w` the workspace and `u` the Fcn's input.
    # Simulink's Fcn: || below &&, below the comparisons (which give 1 or 0), below + and -
    def disjunction(self):
        value = self.conjunction()
        while self.peek() in ("||", "|"):
            self.take()
            value = f"np.logical_or({value}, {self.conjunction()}).astype(float)"
        return value

    def conjunction(self):
        value = self.comparison()
        while self.peek() in ("&&", "&"):
            self.take()
            value = f"np.logical_and({value}, {self.comparison()}).astype(float)"
        return value

    def comparison(self):
        value = self.sum()
        if self.peek() in self.COMPARE:
            operator = self.COMPARE[self.take()]
            value = f"np.{operator.__name__}({value}, {self.sum()}).astype(float)"
        return value

    def sum(self):
        value = self.product()
        while self.peek() in ("+", "-"):
            operator = self.take()
            value = f"({value} {operator} {self.product()})"
        return value

    def product(self):
        value = self.unary()
        while self.peek() in ("*", "/", ".*", "./"):
            op = self.take()
            right = self.unary()
            if op == "*" and not self.fcn:  # a gain's `*` may be a matrix product; a Fcn's operands are scalars
                value = f"times({value}, {right})"
            else:
                value = f"({value} {'*' if op in ('*', '.*') else '/'} {right})"
        return value

    @staticmethod
    def _times(a, b):
        return a @ b if np.ndim(a) == 2 and np.ndim(b) == 2 else a * b

    def unary(self):
        if self.peek() in ("!", "~"):
            self.take()
            return f"np.logical_not({self.unary()}).astype(float)"
        if self.peek() == "-":
            self.take()
            return f"(-{self.unary()})"
        if self.peek() == "+":
            self.take()
            return self.unary()
        return self.power()

    def power(self):
        value = self.atom()
        if self.peek() in ("^", ".^"):
            self.take()
            return f"({value} ** {self.unary()})"
        return value

    def atom(self):
        token = self.take()
        if token == "(":
            value = self.disjunction()
            self.take(")")
            return value
        if token == "[":
            rows, row = [], [self.sum()]
            while self.peek() in (",", ";"):
                if self.take() == ";":
                    rows.append(row)
                    row = []
                row.append(self.sum())
            rows.append(row)
            self.take("]")
            return "np.array([" + ", ".join("[" + ", ".join(r) + "]" for r in rows) + "], dtype=float)"
        if re.match(r"[\d.]", token):
            self.constants.append(np.float64(token))  # not a Python float: its 1/0 raises, (-1)^0.5 is complex
            return f"c[{len(self.constants) - 1}]"
        if self.peek() == "(":
            self.take("(")
            arguments = [self.disjunction()]
            while self.peek() == ",":
                self.take(",")
                arguments.append(self.disjunction())
            self.take(")")
            if token == "u":
                return f"u[int({arguments[0]}) - 1]"
            assert token in self.FUNCTIONS, f"unknown function {token!r} in {self.text!r}"
            return f"F[{token!r}]({', '.join(arguments)})"
        if token == "pi":
            return "np.pi"
        assert re.fullmatch(r"[A-Za-z_]\w*", token), f"cannot read {token!r} in {self.text!r}"
        return f"w[{token!r}]"


def read_init(text: str) -> dict:
    """The `NAME = EXPR;` lines of an init script, evaluated in order."""
    workspace = {}
    for line in text.splitlines():
        line = line.split("%", 1)[0].strip()
        if "=" in line:
            name, expression = line.rstrip(";").split("=", 1)
            workspace[name.strip()] = MatlabExpression(expression.strip()).evaluate(workspace)
    return workspace


KINDS = {"Constant": "constant", "Clock": "clock", "Sum": "sum", "Gain": "gain", "Integrator": "integrator",
         "Fcn": "fcn", "Mux": "mux", "Product": "product", "Switch": "switch", "Outport": "outport"}


def to_block_system(mdl_text: str, init_text: str):
    """Blocks and lines of an .mdl as the dicts of tests/support/blocks.py, values evaluated."""
    workspace = read_init(init_text)
    blocks, lines = blocks_and_lines(system_of(parse_mdl(mdl_text)))
    result = {}
    for block in blocks:
        kind = KINDS[block["BlockType"]]
        inputs = int(block["Ports"].strip("[]").split(",")[0])
        params = {"inputs": inputs}
        if kind == "constant":
            params["value"] = MatlabExpression(block["Value"]).evaluate(workspace)
        elif kind == "sum":
            signs = block["Inputs"].replace("|", "")
            params["signs"] = "" if inputs == 1 else signs
        elif kind == "gain":
            gain = MatlabExpression(block["Gain"]).evaluate(workspace)
            params["gain"] = gain if block.get("Multiplication") == "Matrix(K*u)" else gain
        elif kind == "integrator":
            params["x0"] = np.ravel(MatlabExpression(block["InitialCondition"]).evaluate(workspace))
        elif kind == "fcn":
            params["expression"] = MatlabExpression(block["Expr"], fcn=True)
        elif kind == "switch":  # the only criterion pogc writes; a Switch of another would be misread
            assert block["Criteria"] == "u2 ~= 0" and block["ZeroCross"] == "off", block
        result[block["Name"]] = (kind, params)
    fcn = lambda params, u: float(params["expression"].evaluate(workspace, u))
    return result, lines, fcn
