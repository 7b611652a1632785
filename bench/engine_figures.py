"""The full engine against the published figures of its engine (docs/engine-data.md): idle, part load, WOT.

    python bench/engine_figures.py            # prints the table docs/engine.md shows
    python bench/engine_figures.py --write    # and puts it into docs/engine.md, between its markers
    python bench/engine_figures.py --model OLD.pog --settle-seconds 40   # an earlier version of the model

Each operating point is a C run of models/engine_full.pog (RK4, 2e-5 s):

* idle: throttle closed (7 degrees), the shaft free (engine and dynamometer inertia, no load), from the
  closed-throttle balance of the model's defaults; the means over the last 1.5 s of `IDLE_SECONDS`;
* part load and wide-open throttle: the shaft held at a speed (an inertia of 1e4 kg m^2 and a manifold
  started near its pressure), the means over the last engine cycle of `HELD_SECONDS`.

* the idle's settling: from 1200 rpm, throttle closed, the time after which the speed stays within
  `SETTLED_RPM` of where it ends (`SETTLE_SECONDS` on).

Brake torque is the pistons' indicated torque less the rubbing friction (the model's outputs `torque` and
`friction_torque`); power is brake torque times speed; bmep is 4 pi times brake torque over the swept volume.
Then the full-load curve and its checks against the ratings (bench/full_load.py), which `--write` puts
into docs/engine.md as well.  tests/test_engine_full.py runs `operating_points` on shorter runs and holds
the model to the published ranges.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import full_load  # noqa: E402
import numpy as np  # noqa: E402

import pogc  # noqa: E402

DT = 2e-5
IDLE_SECONDS = 8.0
HELD_SECONDS = 0.6
CYCLE = 4 * math.pi
SETTLE_SECONDS = 12.0
SETTLED_RPM = 20.0
MARKERS = ("<!-- engine-figures: made by bench/engine_figures.py -->", "<!-- /engine-figures -->")

# (operating point, quantity, unit, the published value as shown, its range (low, high) or None, source)
PUBLISHED = [
    ("idle", "speed", "rpm", "800 (780–1000)", (780, 1000), "[S1]"),
    ("idle", "air flow", "g/s", "about 3 (2.5–4)", (2.5, 4.0), "[S10], derived"),
    ("idle", "manifold pressure", "kPa", "30–40", (30, 40), "[S11]"),
    ("part load, 15°, 2000 rpm", "air flow", "g/s", "—", None, ""),
    ("part load, 15°, 2000 rpm", "manifold pressure", "kPa", "—", None, ""),
    ("part load, 15°, 2000 rpm", "brake torque", "N m", "—", None, ""),
    ("WOT, 2800 rpm", "air flow", "g/s", "about 45", (40, 50), "derived (speed-density)"),
    ("WOT, 2800 rpm", "manifold pressure", "kPa", "95–99", (95, 99), "derived"),
    ("WOT, 2800 rpm", "brake torque", "N m", "175", (175 * 0.9, 175 * 1.1), "[S3]"),
    ("WOT, 2800 rpm", "bmep", "bar", "about 12.2", (11.0, 13.4), "[S3], derived"),
    ("WOT, 5500 rpm", "power", "kW", "82", (82 * 0.85, 82 * 1.15), "[S3]"),
    ("idle, from 1200 rpm", "settled within 20 rpm [s]", "s", "a few seconds", (0, 6),
     "choice (an ECU's idle control)"),
]


def _held(model_path: Path, alpha: float, rpm: float, seconds: float, manifold: float) -> dict[str, float]:
    model = pogc.load(model_path, J_e=1e4, omega_0=f"{rpm} rpm", p_i0=manifold, alpha=alpha)
    run = pogc.simulate(model, "c", seconds, DT, "rk4", every=5)
    theta = run.column("theta")
    last = theta >= theta[-1] - CYCLE
    omega = run.column("omega_m")[last].mean()
    brake = (run.column("torque") - run.column("friction_torque"))[last].mean()
    swept = full_load.swept_volume(model)
    return {"air flow": 1e3 * run.column("air_flow")[last].mean(),
            "manifold pressure": run.column("p_manifold")[last].mean() / 1e3,
            "brake torque": brake, "power": brake * omega / 1e3,
            "bmep": CYCLE * brake / swept / 1e5}


def _idle(model_path: Path, seconds: float) -> dict[str, float]:
    model = pogc.load(model_path)
    run = pogc.simulate(model, "c", seconds, DT, "rk4", every=50)
    last = run.column("t") >= seconds - 1.5
    return {"speed": run.column("speed_rpm")[last].mean(), "air flow": 1e3 * run.column("air_flow")[last].mean(),
            "manifold pressure": run.column("p_manifold")[last].mean() / 1e3}


def _settling(model_path: Path, seconds: float) -> dict[str, float]:
    """From 1200 rpm at a closed throttle: when the speed last leaves the band of SETTLED_RPM around its end."""
    model = pogc.load(model_path, omega_0="1200 rpm")
    run = pogc.simulate(model, "c", seconds, DT, "rk4", every=100)
    t, speed = run.column("t"), run.column("speed_rpm")
    final = speed[t > seconds - 1].mean()
    outside = np.nonzero(np.abs(speed - final) > SETTLED_RPM)[0]
    return {"settled within 20 rpm [s]": float(t[outside[-1]]) if len(outside) else 0.0}


def operating_points(model_path: Path = ROOT / "models" / "engine_full.pog", idle_seconds: float = IDLE_SECONDS,
                     held_seconds: float = HELD_SECONDS, settle_seconds: float = SETTLE_SECONDS,
                     ) -> dict[str, dict[str, float]]:
    """The model's figures at each operating point of PUBLISHED."""
    return {"idle": _idle(model_path, idle_seconds),
            "idle, from 1200 rpm": _settling(model_path, settle_seconds),
            "part load, 15°, 2000 rpm": _held(model_path, 15, 2000, held_seconds, 50000),
            "WOT, 2800 rpm": _held(model_path, 90, 2800, held_seconds, 95000),
            "WOT, 5500 rpm": _held(model_path, 90, 5500, held_seconds, 95000)}


def table(points: dict[str, dict[str, float]]) -> str:
    lines = ["| operating point | quantity | model | published | source (engine-data.md) |", "|---|---|---:|---|---|"]
    for point, quantity, unit, shown, _, source in PUBLISHED:
        value = points[point][quantity]
        label = quantity if quantity.endswith("]") else f"{quantity} [{unit}]"
        lines.append(f"| {point} | {label} | {value:.3g} | {shown} | {source} |")
    return "\n".join(lines) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--write", action="store_true", help="put the table into docs/engine.md")
    parser.add_argument("--model", type=Path, default=ROOT / "models" / "engine_full.pog",
                        help="another version of the engine (`git show REV:models/engine_full.pog > F`)")
    parser.add_argument("--settle-seconds", type=float, default=SETTLE_SECONDS,
                        help=f"the run from 1200 rpm whose end the idle settles to (default {SETTLE_SECONDS:g})")
    args = parser.parse_args()
    if args.write and args.model != ROOT / "models" / "engine_full.pog":
        parser.error("--write writes the model's own figures: no --model with it")
    points = operating_points(args.model, settle_seconds=args.settle_seconds)
    text = table(points)
    print(text, end="")
    outside = [f"{point}: {quantity}" for point, quantity, _, _, span, _ in PUBLISHED
               if span is not None and not span[0] <= points[point][quantity] <= span[1]]
    curve = full_load.curve(full_load.held_model(args.model))
    rows = full_load.checks(curve)
    print("\nfull load (bench/full_load.py):\n" + full_load.table(curve) + "\n" + full_load.check_table(rows), end="")
    outside += [what for what, _, ok in rows if not ok]
    if outside:
        print("outside the published range: " + ", ".join(outside))
    if args.write:
        full_load.write(curve, rows)
        path = ROOT / "docs" / "engine.md"
        doc = path.read_text()
        start, end = doc.index(MARKERS[0]) + len(MARKERS[0]), doc.index(MARKERS[1])
        command = "python bench/engine_figures.py --write"
        path.write_text(doc[:start] + f"\n\n{text}\n(`{command}`, at the model's defaults.)\n\n" + doc[end:])
    if outside:
        sys.exit(1)


if __name__ == "__main__":
    main()
