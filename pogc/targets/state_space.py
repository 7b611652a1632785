"""Target `state-space`: the derived model as text for a terminal, LaTeX for a paper, JSON for scripts.

All three are pure functions of a `Model` and print deterministically: terms in
the order of the state vector, sympy's canonical order inside each coefficient.
"""

from __future__ import annotations

import json
import re
import unicodedata

import sympy as sp

from pogc.compiler.model import Model
from pogc.derivation.sparse import Sparse
from pogc.ground.kinds import DELTA
from pogc.semantics.expressions import TIME, uniform_scalar
from pogc.targets.printers import OWN_SETTINGS, named_factor, over, product_parts, readable, sum_text, symbol_keys
from pogc.targets.printers import expr_text as printed
from pogc.targets.reader import read
from pogc.targets.registry import Target, visible


def _term(coefficient, variable: str, first: bool) -> str:
    parts = product_parts(coefficient)
    if parts is None:
        return _term_by_sympy(coefficient, variable, first)
    negative, numerator, denominator = parts  # as sympy's `fraction` and printer give them, without their cost
    body = "*".join([*numerator, variable]) + over(denominator)
    if first:
        return f"-{body}" if negative else body
    return f" - {body}" if negative else f" + {body}"


def _term_by_sympy(coefficient, variable: str, first: bool) -> str:
    negative = coefficient.could_extract_minus_sign()
    magnitude = -coefficient if negative else coefficient
    numerator, denominator = sp.fraction(magnitude)
    if numerator == 1:
        body = variable
    elif isinstance(numerator, sp.Add):
        body = f"({readable(numerator)})*{variable}"
    else:
        body = f"{readable(numerator)}*{variable}"
    if denominator != 1:
        shown = readable(denominator)
        body += f"/({shown})" if isinstance(denominator, (sp.Add, sp.Mul)) else f"/{shown}"
    if first:
        return f"-{body}" if negative else body
    return f" - {body}" if negative else f" + {body}"


def _linear_combination(pairs) -> str:
    text = ""
    for coefficient, variable in pairs:
        if coefficient != 0:
            text += _term(coefficient, variable, not text)
    return text or "0"


def equations(model: Model) -> list[str]:
    """One line per state: `L x_k' = sum of A x + B u (+ N_k)`, in the order of x (a walk over the nonzeros).

    A multiplies the power variables: the states, except for a store with
    `energy`, whose state is q and whose power variable is x_{block} = dE/dq.
    """
    states, inputs = model.states, model.inputs
    columns = [str(v) for v in model.space.power_variables]
    nonlinear = model.space.nonlinear
    lines = []
    for k, (l_row, a_row, b_row) in enumerate(zip(*(model.sparse(name).by_row for name in ("L", "A", "B")))):
        lhs = _linear_combination((value, f"{states[j]}'") for j, value in l_row)
        rhs = [(value, columns[j]) for j, value in a_row] + [(value, inputs[k]) for k, value in b_row]
        text = _linear_combination(rhs)
        extra = nonlinear.N.get(k, 0) if nonlinear is not None else 0
        if extra != 0:
            extras = extra.as_ordered_terms() if isinstance(extra, sp.Add) else [extra]
            text = sum_text(([] if text == "0" else [text]) + [readable(term) for term in extras], str)
        lines.append(f"{lhs} = {text}")
    return lines


def nonlinear_lines(model: Model) -> list[str]:
    """The nonlinear part of the text: each store's energy and power variable, each law in evaluation order."""
    nonlinear = model.space.nonlinear
    if nonlinear is None:
        return []
    out = []
    if nonlinear.stores:
        out.append("stores with a stored energy (state q, power variable x = dE/dq)")
        for store in nonlinear.stores:
            out.append(f"  {store.name}: E = {readable(store.energy)}")
            for variable, gradient in zip(store.power_variables, store.gradient):
                out.append(f"    {variable} = {readable(gradient)}")
            if store.modulation != 0:
                out.append(f"    modulation power dE/dt|q = {readable(store.modulation)}")
    if nonlinear.resistors:
        out.append("static blocks with a law, in evaluation order (y = f(Δ), Δ = x1 - x2)")
        for resistor in nonlinear.resistors:
            for output, delta, law in zip(resistor.outputs, resistor.deltas, resistor.laws):
                out.append(f"  {output} = f(Δ) = {readable(law)},  Δ = {readable(delta)}")
    if nonlinear.sources:
        out.append("nonlinear sources (in the summation of their block)")
        out.extend(f"  {name}: {readable(value)}" for name, row, value in nonlinear.sources)
    out.append("")
    return out


def _nonzero_pairs(model: Model, name: str) -> tuple[tuple[int, int, sp.Expr], ...]:
    return model.sparse(name).nonzeros


def regenerate_command(model: Model, fmt: str) -> str:
    return f"pogc derive {visible(model.file)}" + ("" if fmt == "text" else f" --format {fmt}")


def to_text(model: Model) -> str:
    out = [f"# derived by pogc; regenerate with: {regenerate_command(model, 'text')}", f"model {model.name}"]
    for line in model.doc.split("\n") if model.doc else ():
        out.append("  " + visible(line))
    if model.dims:
        out.append("dims       " + ", ".join(f"{k} = {v}" for k, v in model.dims.items()))
    out.append(f"states     x = [{', '.join(model.states)}]  ({len(model.states)})")
    out.append(f"inputs     u = [{', '.join(model.inputs)}]")
    for name, rate in model.kinematic.items():
        out.append(f"kinematic  {name}' = {readable(rate)}")
    for function in model.functions.values():
        args = ", ".join(p.name for p in function.params)
        out.append(f"function   {function.name}({args}) = {readable(function.body)}")
    out.append("")
    nonlinear = model.space.nonlinear
    out.append("state equations  L x' = A x + B u" + ("" if nonlinear is None else
                                                       " + N  (A acts on the power variables)"))
    out.extend("  " + line for line in equations(model))
    out.append("")
    out.extend(nonlinear_lines(model))
    out.append("energy matrix L (nonzero entries)")
    out.extend(f"  L[{model.states[i]}, {model.states[j]}] = {readable(v)}" for i, j, v in _nonzero_pairs(model, "L"))
    out.append("input matrix B (nonzero entries)")
    out.extend(f"  B[{model.states[i]}, {model.inputs[j]}] = {readable(v)}" for i, j, v in _nonzero_pairs(model, "B"))
    out.append("dissipation A_s (nonzero entries)")
    out.extend(f"  A_s[{model.states[i]}, {model.states[j]}] = {readable(v)}"
               for i, j, v in _nonzero_pairs(model, "A_s"))
    out.append("redistribution A_w (upper triangle; A_w' = -A_w)")
    out.extend(f"  A_w[{model.states[i]}, {model.states[j]}] = {readable(v)}"
               for i, j, v in _nonzero_pairs(model, "A_w") if i < j)
    out.append("")
    if model.has_feedthrough:  # a static block at a source: y = C x + D u, and C is not B'
        out.append("output matrix C (nonzero entries; it is B' where no static block touches a source)")
        out.extend(f"  C[{model.inputs[i]}, {model.states[j]}] = {readable(v)}"
                   for i, j, v in _nonzero_pairs(model, "C"))
        out.append("feedthrough D (nonzero entries)")
        out.extend(f"  D[{model.inputs[i]}, {model.inputs[j]}] = {readable(v)}"
                   for i, j, v in _nonzero_pairs(model, "D"))
        out.append("")
    out.append(f"stored energy  E = {sum_text(model.energy_terms, readable)}")
    out.append(f"dissipation    x' A_s x = {sum_text(model.dissipation_terms, readable)}")
    if nonlinear is not None:
        out.append("dissipated     P_d, block by block:")
        out.extend(f"  {name}: {readable(power)}" for name, power in nonlinear.block_dissipation)
        if nonlinear.supplied_terms:
            out.append(f"supplied       besides u' y: {sum_text(nonlinear.supplied_terms, readable)}")
        out.append(f"outputs        y = [{', '.join(readable(v) for v in model.y)}]")
    elif model.has_feedthrough:
        out.append("dissipated     P_d = -x' A_s x + u' (C - B') x + u' D_s u = "
                   + sum_text(model.dissipated_terms, readable))
        out.append(f"outputs        y = C x + D u = [{', '.join(readable(v) for v in model.y)}]")
    else:
        out.append(f"outputs        y = B' x = [{', '.join(readable(v) for v in model.y)}]")
    return "\n".join(out) + "\n"


# ---- JSON --------------------------------------------------------------------

def _assumptions(symbol) -> dict[str, bool]:
    return {key: True for key in ("positive", "nonnegative", "real") if getattr(symbol, f"is_{key}") is True} \
        if symbol.is_positive or symbol.is_nonnegative else ({"real": True} if symbol.is_real else {})


def symbol_table(model: Model) -> dict[str, dict]:
    """Every symbol and function the JSON's expressions use, by the key they are written with.

    `{"name": ..., "assumptions": {...}}` for a symbol, `{"function": ...}` for
    a model function (kept unevaluated, real-valued).  See `read_expression`.
    """
    symbols = list(model.z) + list(model.space.inputs) + [p.symbol for p in model.param_records] + [TIME]
    nonlinear = model.space.nonlinear
    if nonlinear is not None:  # the derivation's own symbols: power variables, the laws' outputs and delta
        symbols += [v for store in nonlinear.stores for v in store.power_variables]
        symbols += [y for resistor in nonlinear.resistors for y in resistor.outputs] + [DELTA]
    functions = list(model.functions.values())
    dummies = [p for f in functions for p in f.params]
    names = [s.name for s in symbols] + [f.name for f in functions] + [d.name for d in dummies]
    keys = symbol_keys(list(dict.fromkeys(names)))
    table: dict[str, dict] = {}
    # a state, an input or a parameter holds its value in its declared unit; t is in seconds
    declared = {s.name: model.unit(s.name) for s in symbols[:len(model.z) + len(model.space.inputs)
                                                            + len(model.param_records)]}
    declared[TIME.name] = "s" if model.unit_table.units else ""
    listed = set(symbols)  # a set: `in` on the list was a linear search per symbol, quadratic in all (#50)
    for symbol in symbols + dummies:
        entry = {"name": symbol.name, "assumptions": _assumptions(symbol)}
        if symbol.name in declared and symbol in listed:
            entry["unit"] = declared[symbol.name]
        table.setdefault(keys[symbol.name], entry)
    for function in functions:
        table[keys[function.name]] = {"function": function.name, "assumptions": {"real": True}}
    return table


def read_expression(text: str, table: dict[str, dict]):
    """An expression of the JSON back as sympy: exactly the model's, for any name (the documented reader).

    Nothing of the file runs: `reader.read` builds the expression from an allowlist (sympy's `parse_expr`
    would evaluate a tampered file's text as Python).  A text that is not such an expression is a
    `ValueError`."""
    local = {key: sp.Function(entry["function"], **entry["assumptions"]) if "function" in entry
             else sp.Symbol(entry["name"], **entry["assumptions"]) for key, entry in table.items()}
    return read(text, local)


def read_matrix(data: dict, table: dict[str, dict]) -> sp.ImmutableSparseMatrix:
    """A matrix of the JSON (`{"shape": [rows, cols], "entries": [[i, j, text], ...]}`) back as sympy."""
    rows, cols = data["shape"]
    entries = {(i, j): read_expression(text, table) for i, j, text in data["entries"]}
    return sp.ImmutableSparseMatrix(rows, cols, entries)


def to_json(model: Model) -> str:
    table = symbol_table(model)
    keys = {str(entry.get("name", entry.get("function"))): key for key, entry in table.items()}

    def expr_text(expr) -> str:
        return printed(expr, keys)

    def _sparse(name: str) -> dict:
        matrix = model.sparse(name)
        return {"shape": [matrix.rows, matrix.cols],
                "entries": [[i, j, expr_text(value)] for i, j, value in matrix.nonzeros]}

    data = {
        "generated_by": regenerate_command(model, "json"),
        "model": model.name,
        "doc": model.doc,
        "file": model.file,
        "dims": dict(model.dims),
        "params": {p.name: {"default": expr_text(p.default), "sign": p.sign, "unit": p.unit, "doc": p.doc}
                   for p in model.param_records},
        "inputs": [{"name": s.name, "block": i.name, "kind": i.kind, "unit": i.unit, "doc": i.doc,
                    "default": expr_text(d)}
                   for i in model.input_records for s, d in zip(i.symbols, i.default_entries)],
        "states": list(model.states),
        "kinematic": {name: expr_text(rate) for name, rate in model.kinematic.items()},
        "initial": {name: expr_text(value) for name, value in model.initial.items()},
        "functions": {f.name: {"params": [p.name for p in f.params], "body": expr_text(f.body)}
                      for f in model.functions.values()},
        "L": _sparse("L"),
        "A": _sparse("A"),
        "B": _sparse("B"),
        "A_s": _sparse("A_s"),
        "A_w": _sparse("A_w"),
        "C": _sparse("C"),
        "D": _sparse("D"),
        "D_s": _sparse("D_s"),
        "D_w": _sparse("D_w"),
        "energy": sum_text(model.energy_terms, expr_text),
        "dissipation": sum_text(model.dissipation_terms, expr_text),
        "dissipated": sum_text(model.dissipated_terms, expr_text),
        "y": [expr_text(v) for v in model.y],
        "symbols": table,
    }
    nonlinear = model.space.nonlinear
    if nonlinear is not None:
        N = nonlinear.N
        del data["symbols"]  # added again below: the table stays last
        data["nonlinear"] = {
            "power_variables": [expr_text(v) for v in nonlinear.power_variables],
            "stores": [{"block": store.name, "energy": expr_text(store.energy),
                        "power_variables": [expr_text(v) for v in store.power_variables],
                        "gradient": [expr_text(g) for g in store.gradient],
                        "modulation": expr_text(store.modulation)} for store in nonlinear.stores],
            "laws": [{"block": r.name, "outputs": [expr_text(y) for y in r.outputs],
                      "delta": [expr_text(d) for d in r.deltas], "law": [expr_text(f) for f in r.laws],
                      "value": [expr_text(v) for v in r.values]} for r in nonlinear.resistors],
            "N": {"shape": [N.rows, N.cols], "entries": [[i, j, expr_text(v)] for i, j, v in N.nonzeros]},
            "sources": [{"block": name, "row": row, "value": expr_text(value)}
                        for name, row, value in nonlinear.sources],
            "dissipated_by_block": {name: expr_text(power) for name, power in nonlinear.block_dissipation},
            "supplied_besides_inputs": [expr_text(term) for term in nonlinear.supplied_terms],
        }
        data["symbols"] = table
    text = json.dumps(data, indent=2, ensure_ascii=False)
    # separators and bidi controls are legal in JSON strings but not in JavaScript or an editor: escape them
    # (all of them are outside ASCII, so only those characters are looked at)
    return _NON_ASCII.sub(_escape_invisible, text) + "\n"


_NON_ASCII = re.compile(r"[^\x00-\x7f]")


def _escape_invisible(match: re.Match) -> str:
    c = match.group()
    return f"\\u{ord(c):04x}" if unicodedata.category(c) in ("Cf", "Zl", "Zp") else c


# ---- LaTeX ---------------------------------------------------------------------

def _latex(expr) -> str:
    return sp.latex(expr, **OWN_SETTINGS)


def bold_name(name: str) -> str:
    """`Q_i` -> `\\mathbf{Q}_{i}`; greek letters get `\\boldsymbol`."""
    base, _, sub = name.partition("_")
    rendered = _latex(sp.Symbol(base))
    head = f"\\boldsymbol{{{rendered}}}" if rendered.startswith("\\") else f"\\mathbf{{{rendered}}}"
    return head + (f"_{{{_latex(sp.Symbol(sub))}}}" if sub else "")


def _scaled_latex(coefficient, body: str) -> str:
    if coefficient == 1:
        return body
    if coefficient == -1:
        return "-" + body
    text = _latex(coefficient)
    if isinstance(coefficient, sp.Add):
        text = f"\\left({text}\\right)"
    return f"{text} {body}"


def _is_zero(block) -> bool:
    return all(v == 0 for v in block)


def _match_named(block, named) -> str | None:
    found = named_factor(block, named)
    if found is None:
        return None
    factor, name, transposed = found
    return _scaled_latex(factor, bold_name(name) + ("^{T}" if transposed else ""))


def _block_latex(block, label: str, named) -> str:
    if block.shape == (1, 1):
        return _latex(block[0, 0])
    if _is_zero(block):
        return "0"
    diagonal = uniform_scalar(block)
    if diagonal is not None:
        return _scaled_latex(diagonal, f"\\mathbf{{I}}_{{{label}}}")
    found = _match_named(block, named)
    if found is not None:
        return found
    rows = [" & ".join(_latex(block[i, j]) for j in range(block.cols)) for i in range(block.rows)]
    return "\\begin{bmatrix} " + " \\\\ ".join(rows) + " \\end{bmatrix}"


def _block_matrix(matrix: Sparse, row_groups, col_groups, named) -> str:
    """The matrix by blocks of the state and input groups, from its nonzero entries only."""
    row_group = [k for k, (_, dim, _) in enumerate(row_groups) for _ in range(dim)]
    col_group = [k for k, (_, dim, _) in enumerate(col_groups) for _ in range(dim)]
    cells: dict[tuple[int, int], dict] = {}
    for i, j, value in matrix.nonzeros:
        r, c = row_group[i], col_group[j]
        cells.setdefault((r, c), {})[(i - row_groups[r][0], j - col_groups[c][0])] = value
    lines = []
    for r, (_, rdim, rlabel) in enumerate(row_groups):
        row = []
        for c, (_, cdim, _) in enumerate(col_groups):
            entries = cells.get((r, c))
            row.append("0" if entries is None else
                       _block_latex(sp.Matrix(sp.SparseMatrix(rdim, cdim, entries)), rlabel, named))
        lines.append("  " + " & ".join(row))
    return "\\begin{bmatrix}\n" + " \\\\\n".join(lines) + "\n\\end{bmatrix}"


# amsmath's matrices take at most 10 columns (its MaxMatrixCols); a model with more state blocks
# is written as its state equations, one line per state, which is also what a reader can follow
MAX_MATRIX_COLUMNS = 10


def _vector(entries: list[str]) -> str:
    if len(entries) <= MAX_MATRIX_COLUMNS:
        return "\\begin{bmatrix} " + " & ".join(entries) + " \\end{bmatrix}^{T}"
    return "\\begin{bmatrix} " + " \\\\ ".join(entries) + " \\end{bmatrix}"


def _latex_combination(pairs) -> str:
    text = ""
    for value, variable in pairs:
        term = _scaled_latex(value, variable)
        text = term if not text else (f"{text} - {term[1:]}" if term.startswith("-") else f"{text} + {term}")
    return text or "0"


def _latex_equations(model: Model) -> list[str]:
    states = [_latex(sp.Symbol(name)) for name in model.states]
    inputs = [_latex(sp.Symbol(name)) for name in model.inputs]
    lines = []
    for l_row, a_row, b_row in zip(*(model.sparse(name).by_row for name in ("L", "A", "B"))):
        lhs = _latex_combination((value, f"\\dot{{{states[j]}}}") for j, value in l_row)
        rhs = _latex_combination([(value, states[j]) for j, value in a_row]
                                 + [(value, inputs[k]) for k, value in b_row])
        lines.append(f"{lhs} &= {rhs}")
    return ["\\begin{align}", " \\\\\n".join(lines), "\\end{align}"]


def to_latex(model: Model) -> str:
    state_groups = [(b.offset, b.dim, model.block(b.name).dim_label) for b in model.state_blocks]
    input_groups, offset = [], 0
    for model_input in model.input_records:
        input_groups.append((offset, model_input.dim, str(model_input.dim)))
        offset += model_input.dim
    named = model.matrix_lets

    def vector(names_dims) -> str:
        return _vector([bold_name(n) if d > 1 else _latex(sp.Symbol(n)) for n, d in names_dims])

    x = vector([(b.name, b.dim) for b in model.state_blocks])
    u = vector([(i.name, i.dim) for i in model.input_records])
    out = [f"% {model.name}: derived by pogc; regenerate with: {regenerate_command(model, 'latex')}",
           "% state space  L \\dot{x} = A x + B u,  y = B^T x",
           "\\begin{equation}",
           f"\\mathbf{{x}} = {x}, \\qquad \\mathbf{{u}} = {u}",
           "\\end{equation}"]
    if len(state_groups) > MAX_MATRIX_COLUMNS:
        out += _latex_equations(model)
    else:
        L = _block_matrix(model.sparse("L"), state_groups, state_groups, named)
        B = _block_matrix(model.sparse("B"), state_groups, input_groups, named)
        A = _block_matrix(model.sparse("A"), state_groups, state_groups, named)
        out += ["\\begin{equation}",
                f"\\mathbf{{L}} = {L},",
                f"\\qquad \\mathbf{{B}} = {B}",
                "\\end{equation}",
                "\\begin{equation}",
                f"\\mathbf{{A}} = {A}",
                "\\end{equation}"]
    if model.has_feedthrough:
        out[1] = "% state space  L \\dot{x} = A x + B u,  y = C x + D u"
        C = _block_matrix(model.sparse("C"), input_groups, state_groups, named)
        D = _block_matrix(model.sparse("D"), input_groups, input_groups, named)
        out += ["\\begin{equation}", f"\\mathbf{{C}} = {C},", f"\\qquad \\mathbf{{D}} = {D}", "\\end{equation}"]
    where = []
    for name, value in model.matrix_lets:
        entries = " \\\\ ".join(" & ".join(_latex(value[i, j]) for j in range(value.cols))
                                for i in range(value.rows))
        where.append(f"{bold_name(name)} = \\begin{{bmatrix}} {entries} \\end{{bmatrix}}")
    for function in model.functions.values():
        call = sp.Function(function.name)(*[sp.Symbol(p.name) for p in function.params])
        body = function.body.xreplace({p: sp.Symbol(p.name) for p in function.params})
        where.append(f"{_latex(call)} = {_latex(body)}")
    for symbol, rate in model.space.kinematic:
        where.append(f"\\dot{{{_latex(symbol)}}} = {_latex(rate)}")
    nonlinear = model.space.nonlinear
    if nonlinear is not None:
        out[1] = out[1].replace("= A x + B u", "= A x + B u + N") + " (A acts on the power variables)"
        # a column, one state's terms to a line: a row of them runs off the page
        terms = " \\\\\n  ".join(_latex(nonlinear.N.get(k, 0)) for k in range(len(model.states)))
        out += ["\\begin{equation}", f"\\mathbf{{N}} = \\begin{{bmatrix}}\n  {terms}\n\\end{{bmatrix}}",
                "\\end{equation}"]
        delta = sp.Symbol("Delta")
        for store in nonlinear.stores:
            where.append(f"E_{{{_latex(sp.Symbol(store.name))}}} = {_latex(store.energy)}")
            where.extend(f"{_latex(v)} = {_latex(g)}" for v, g in zip(store.power_variables, store.gradient))
        for resistor in nonlinear.resistors:
            where.extend(f"{_latex(y)} = {_latex(f.xreplace({DELTA: delta}))}, \\quad \\Delta = {_latex(d)}"
                         for y, f, d in zip(resistor.outputs, resistor.laws, resistor.deltas))
    if where:
        out.append("% where")
        out.append("\\begin{gather}")
        out.append(" \\\\\n".join(where))
        out.append("\\end{gather}")
    return "\n".join(out) + "\n"


FORMATS = {"text": to_text, "latex": to_latex, "json": to_json}
EXTENSIONS = {"text": "txt", "latex": "tex", "json": "json"}


def _files(model: Model) -> dict[str, str | bytes]:
    return {f"{model.name}_state_space.{EXTENSIONS[fmt]}": render(model) for fmt, render in FORMATS.items()}


_OPENINGS = {".txt": "# derived by pogc; regenerate with: pogc derive ",
             ".tex": "% {name}: derived by pogc; regenerate with: pogc derive ",
             ".json": '"generated_by": "pogc derive '}


def _recognise(path: str, head: str) -> bool:
    # the state space carries the command that prints it (`pogc derive`), not `pogc gen`
    for suffix, opening in _OPENINGS.items():
        if path.endswith(suffix):
            prefix, _, rest = opening.partition("{name}")
            lines = [line.strip() for line in head.splitlines()[:3]]
            return any(line.startswith(prefix) and rest in line for line in lines)
    return False


TARGET = Target("state-space", "the state space L, A, B, A_s, A_w as text, LaTeX and JSON", _files,
                         {}, recognise=_recognise)
