"""Numerics against units and signals (#32): the figures of docs/simulators.md and docs/control.md.

    python bench/numerics.py                      # this checkout
    python bench/numerics.py --tree /tmp/base     # another one (git worktree add /tmp/base REV), same models

Printed: the pipe and tank's equilibrium against its closed form in three sets of units; the largest
relative energy drift of the undamped hardening spring (tests/models/undamped_duffing.pog) over 5 s at
dt 1e-3, C simulator, with its elongation in units of s metres, for the gradient and the midpoint methods;
and the friction drive (models/friction_drive.pog) under a pwl and a step torque with the adaptive method,
C against Python and C against solve_ivp run between the signal's points at rtol 1e-12, each as a fraction
of the speed's range.  The models are this checkout's; `--tree` only chooses the compiler.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def equilibria(pogc) -> None:
    import importlib

    solve = pogc.equilibrium if "equilibrium" in pogc.__all__ else importlib.import_module("pogc.linearize").equilibrium
    supply, resistance, k = 2e6, 3.75e9, 1.352e-7
    b = resistance * k
    root = (-b + math.sqrt(b * b + 4 * supply)) / 2
    p, q = root * root, k * root
    for a, flow in ((1.0, 1.0), (1e-6, 1e3), (1e3, 1e-6)):
        values = {"L": 1e8 * a / flow, "R_p": resistance * a / flow, "C": 5e-13 * flow / a,
                  "k": k * flow / math.sqrt(a)}
        for p0 in (0.0, 1e6):
            try:
                point = solve(pogc.load(ROOT / "tests/models/pipe_tank.pog", **values, p0=p0 * a),
                              {"P_s": supply * a})
                found = (f"p {point.states['tank'] / (p * a) - 1:+.1e}, q {point.states['pipe'] / (q * flow) - 1:+.1e}"
                         + (f", free {point.free}" if point.free else ""))
            except pogc.PogError as error:
                found = error.diagnostics[0].code
            print(f"  pressure x{a:g}, flow x{flow:g}, from p0 = {p0:g} Pa: {found}")


def drifts(pogc, np) -> None:
    for s in (1.0, 1e-2, 1e-4, 1e-6, 1e3):
        model = pogc.load(ROOT / "tests/models/undamped_duffing.pog", m=1 / s**2, k1=1 / s**2, k3=0.5 / s**4,
                          q0=1.5 * s)
        found = []
        for method in ("gradient", "midpoint"):
            energy = pogc.simulate(model, "c", 5.0, 1e-3, method).column("E")
            found.append(f"{method} {np.max(np.abs(energy - energy[0])) / energy[0]:.2e}")
        print(f"  elongation in units of {s:g} m: " + ", ".join(found))


def signals(pogc, np) -> None:
    from scipy.integrate import solve_ivp

    from pogc.running.signals import parse_signal

    inertia, coulomb, smooth, viscous = 0.01, 0.5, 0.05, 0.02
    model = pogc.load(ROOT / "models/friction_drive.pog")
    for spec in ("pwl(0:0, 0.3:1.2, 0.31:-0.8, 0.7:0.4, 1.5:0.4)", "step(0.4,1,-1)"):
        signal = parse_signal(spec, "--input")
        c, python = (pogc.simulate(model, target, 2.0, 1e-3, "adaptive", {"tau": signal}) for target in ("c", "python"))
        speed, times = c.column("w"), c.data[:, 0]
        reference, start = np.empty_like(times), 0.0
        points = sorted({0.0, 2.0, *(float(t) for t in signal.times if 0 < t < 2)})
        for a, b in zip(points, points[1:]):
            middle = (a + b) / 2

            def value(t, a=a, b=b, middle=middle):
                if signal.times[0] == signal.times[-1]:
                    return float(signal.values[0] if middle < signal.times[0] else signal.values[-1])
                return float(np.interp(min(max(t, a), b), signal.times, signal.values))

            def rate(t, w, value=value):
                return [(value(t) - coulomb * np.tanh(w[0] / smooth) - viscous * w[0]) / inertia]

            inside = (times >= a) & (times <= b)
            reference[inside] = solve_ivp(rate, (a, b), [start], t_eval=times[inside], rtol=1e-12, atol=1e-14,
                                          method="DOP853").y[0]
            start = solve_ivp(rate, (a, b), [start], rtol=1e-12, atol=1e-14, method="DOP853").y[0, -1]
        span = float(np.ptp(speed))
        print(f"  {spec}: C - Python {np.max(np.abs(python.column('w') - speed)) / span:.1e}, "
              f"C - solve_ivp {np.max(np.abs(speed - reference)) / span:.1e} of the range")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--tree", type=Path, default=ROOT, help="the checkout whose pogc runs (default: this one)")
    args = parser.parse_args()
    sys.path.insert(0, str(args.tree.resolve()))
    import numpy as np

    import pogc

    print(f"pogc from {Path(pogc.__file__).parent}")
    print("equilibrium of the pipe and tank against its closed form:")
    equilibria(pogc)
    print("energy drift of the undamped hardening spring, 5 s at dt 1e-3 (C):")
    drifts(pogc, np)
    print("friction drive, adaptive, 2 s (output every 1e-3):")
    signals(pogc, np)


if __name__ == "__main__":
    main()
