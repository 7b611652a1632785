"""The full engine's Xcos diagram driven through its throttle's input block over the README's tip-in and tip-out,
simulated by Scilab, against pogc's run of the same manoeuvre (#49 item 5).

    python bench/xcos_drive.py                 # the whole 2 s (about an hour of Scilab on this machine)
    python bench/xcos_drive.py --t-end 0.5     # its first half second: the tip-in at 0.3 s

The diagram is `pogc gen models/engine_full.pog --target xcos`, with one edit a user would make: the block
`u_alpha` (the throttle angle, a constant from the context) made an EXPRESSION of the time that a TIME_f clock
feeds, the README's `pwl(0:7, 0.3:7, 0.35:30, 1.0:30, 1.05:7)` (tests/support/xcos_drive.py).  Scilab runs it
with the diagram's own tolerances; pogc's reference is its C simulator, RK4 at 2.5e-7 s.  Printed: each
energy store's largest difference as a share of the range it moves, the shaft speed at the end in both.
Before #49 item 5 the fuel relay read `alpha` from the context, and the fuel was cut at an open throttle:
1479 rpm against 1721 at 0.2 s.  Needs scilab-adv-cli and xvfb-run.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from support.xcos_drive import drive_input  # noqa: E402

import pogc  # noqa: E402
from pogc.running.signals import parse_signal  # noqa: E402
from pogc.targets import render  # noqa: E402
from pogc.targets.block_diagram import diagram_name  # noqa: E402

MANOEUVRE = "pwl(0:7, 0.3:7, 0.35:30, 1.0:30, 1.05:7)"
# the same manoeuvre as Scilab's EXPRESSION of the time u1: 7, up by 23 over 0.3-0.35 s, down over 1.0-1.05 s
THROTTLE = "7 + 23*(min(max((u1 - 0.3)/0.05, 0), 1) - min(max((u1 - 1)/0.05, 0), 1))"
DT = 2.5e-7
SAMPLE = 1e-3  # the diagram's output period


def scilab_states(model, t_end: float, directory: Path) -> dict[str, np.ndarray]:
    (name, text), = render(model, "xcos").items()
    path = directory / name
    path.write_text(drive_input(text, "alpha", THROTTLE))
    writes = []
    for block in model.space.blocks:
        variable = f"x_{diagram_name(block.name)}"
        writes.append(f'csvWrite([{variable}.time, {variable}.values], "{directory / (block.name + ".csv")}");')
    script = directory / "run.sce"
    script.write_text("\n".join([
        "loadXcosLibs(); loadScicos(); funcprot(0);",
        'function messagebox(t, varargin), mprintf("POGC-DIALOG %s\\n", strcat(string(t), " | ")), endfunction',
        "try",
        f'if ~importXcosDiagram("{path}") then mprintf("IMPORT-FAILED\\n"); end',
        f"scs_m.props.tf = {t_end!r};",
        "Info = scicos_simulate(scs_m, list(), 'nw');",
        *writes,
        'mprintf("POGC-DONE\\n");',
        "catch", ' mprintf("POGC-FAILED %s\\n", lasterror());', "end", "exit;"]) + "\n")
    done = subprocess.run(["xvfb-run", "-a", "scilab-adv-cli", "-nb", "-f", str(script)], capture_output=True,
                          text=True, stdin=subprocess.DEVNULL)
    if "POGC-DONE" not in done.stdout:
        raise SystemExit("Scilab did not finish: " + done.stdout[-2000:] + done.stderr[-2000:])
    return {block.name: np.loadtxt(directory / f"{block.name}.csv", delimiter=",", ndmin=2)
            for block in model.space.blocks}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--t-end", type=float, default=2.0, help="how much of the manoeuvre (default: all 2 s)")
    args = parser.parse_args()
    if not (shutil.which("scilab-adv-cli") and shutil.which("xvfb-run")):
        raise SystemExit("needs Scilab and xvfb (apt-get install scilab xvfb)")
    model = pogc.load(ROOT / "models" / "engine_full.pog")
    signals = {"alpha": parse_signal(MANOEUVRE, "--input")}
    every = int(round(SAMPLE / DT))
    reference = pogc.simulate(model, "c", args.t_end, DT, "rk4", signals, every=every)
    began = time.perf_counter()
    with tempfile.TemporaryDirectory() as scratch:
        states = scilab_states(model, args.t_end, Path(scratch))
    seconds = time.perf_counter() - began
    keys = {round(t / SAMPLE): k for k, t in enumerate(reference.column("t"))}
    worst = []
    for block in model.space.blocks:
        data = states[block.name]
        rows = [(keys[round(t / SAMPLE)], k) for k, t in enumerate(data[:, 0]) if round(t / SAMPLE) in keys]
        columns = [s.name for s in model.checked.block(block.name).symbols]
        wanted = np.column_stack([reference.column(c) for c in columns])[[r for r, _ in rows]]
        got = data[[k for _, k in rows], 1:]
        moved = np.where(np.ptp(wanted, axis=0) > 0, np.ptp(wanted, axis=0), np.abs(wanted).max(axis=0) + 1e-300)
        worst.append((float(np.max(np.abs(got - wanted) / moved)), block.name))
    speed = states["omega_m"][-1, 1] * 30 / np.pi
    print(f"Scilab ran {args.t_end} s of the manoeuvre in {seconds:.0f} s; largest difference of a store from pogc, "
          f"as a share of its range: {max(worst)[0]:.2g} ({max(worst)[1]}); shaft speed at "
          f"{states['omega_m'][-1, 0]:.3g} s: Scilab {speed:.0f} rpm, pogc "
          f"{np.interp(states['omega_m'][-1, 0], reference.column('t'), reference.column('speed_rpm')):.0f} rpm")


if __name__ == "__main__":
    main()
