"""A small block-diagram simulator for the checks: Constant, Clock, Sum, Gain, Integrator, Fcn, Mux,
Product, Switch, Outport.  Independent of pogc's own simulators: it only follows the lines.

Blocks come as dicts {name: (kind, params)} with numeric params, lines as (src, port, dst, port).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


class BlockSystem:
    def __init__(self, blocks: dict, lines: list, fcn=None):
        self.blocks = blocks
        self.fcn = fcn  # evaluates an Fcn's params on its input vector
        self.inputs = {name: {} for name in blocks}
        for src, sport, dst, dport in lines:
            assert dport not in self.inputs[dst], f"input {dst}/{dport} is connected twice"
            self.inputs[dst][dport] = (src, sport)
        for name, (_, params) in blocks.items():
            count = params.get("inputs", 0)
            for port in range(1, count + 1):
                assert port in self.inputs[name], f"input {name}/{port} is not connected"
        self.integrators = [n for n, (k, _) in blocks.items() if k == "integrator"]
        sizes = [np.size(blocks[n][1]["x0"]) for n in self.integrators]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(int)

    def initial(self) -> np.ndarray:
        return np.concatenate([np.ravel(np.asarray(self.blocks[n][1]["x0"], dtype=float)) for n in self.integrators])

    def order(self) -> list[str]:
        """The blocks that are not integrators, each after those it reads (found once: an algebraic loop
        is an error)."""
        if getattr(self, "_order", None) is None:
            order, done, active = [], set(self.integrators), set()

            def visit(name):
                if name in done:
                    return
                if name in active:
                    raise RuntimeError(f"algebraic loop at {name}")
                active.add(name)
                for port in sorted(self.inputs[name]):
                    visit(self.inputs[name][port][0])
                active.discard(name)
                done.add(name)
                order.append(name)
            for name in self.blocks:
                visit(name)
            self._order = order
        return self._order

    def evaluate(self, t: float, x: np.ndarray) -> dict:
        values = {}
        for k, name in enumerate(self.integrators):
            values[name] = x[self.offsets[k]:self.offsets[k + 1]]
        for name in self.order():
            kind, params = self.blocks[name]
            ins = [values[self.inputs[name][p][0]] for p in range(1, params.get("inputs", 0) + 1)]
            if kind == "constant":
                result = np.atleast_1d(np.asarray(params["value"], dtype=float)).ravel()
            elif kind == "clock":
                result = np.array([t])
            elif kind == "sum":
                signs = params["signs"]
                if not signs:
                    result = np.array([np.sum(ins[0])])
                else:
                    result = sum((1 if s == "+" else -1) * v for s, v in zip(signs, ins))
            elif kind == "gain":
                K = np.asarray(params["gain"], dtype=float)
                result = K @ ins[0] if K.ndim == 2 else K * ins[0]
            elif kind == "fcn":
                result = np.array([self.fcn(params, ins[0])])
            elif kind == "mux":
                result = np.concatenate(ins)
            elif kind == "product":
                result = ins[0] * ins[1]
            elif kind == "switch":  # Simulink's `u2 ~= 0`: the first input where the second is not zero
                result = ins[0] if ins[1][0] != 0 else ins[2]
            elif kind == "outport":
                result = ins[0]
            else:
                raise ValueError(kind)
            values[name] = np.atleast_1d(result).astype(float)
        return values

    def derivative(self, t, x):
        values = self.evaluate(t, x)
        return np.concatenate([np.atleast_1d(values[self.inputs[n][1][0]]) for n in self.integrators])

    def simulate(self, t_end: float, times, rtol=1e-10, atol=1e-10):
        solution = solve_ivp(self.derivative, (0, t_end), self.initial(), t_eval=times, rtol=rtol, atol=atol,
                             method="DOP853")
        assert solution.success, solution.message
        return {name: solution.y[self.offsets[k]:self.offsets[k + 1]].T for k, name in enumerate(self.integrators)}
