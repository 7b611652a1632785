"""The full engine's full-load curve, and its calibration against the published ratings (docs/engine.md).

    python bench/full_load.py                    # the curve at the model's defaults, and its checks
    python bench/full_load.py --write            # and the table and plot in docs/engine.md
    python bench/full_load.py --search           # step 1: the breathing's shape (Nelder-Mead, about 10 min)
    python bench/full_load.py --fit [-o F.pog]   # step 2: the levels, by pogc fit on a dynamometer run

A point of the curve is a C run (RK4, 2e-5 s) of models/engine_full.pog at a wide-open throttle with the
shaft held at the speed, as an engine dynamometer holds it (an inertia of 1e4 kg m^2): the means over the
last engine cycle of `HELD_SECONDS`.  Brake torque is the pistons' indicated torque less the rubbing
friction; volumetric efficiency the air the engine draws per cycle over the swept volume of ambient air.
The speeds of a curve are one batch call (`pogc.simulate_batch`), each run with its own parameters.

The published ratings (docs/engine-data.md, [S3]) are two points, 175 N m at 2800 rpm and 82 kW at
5500 rpm; the checks are the issue's: peak torque at 2800 +- 300 rpm within 3 % of 175 N m, peak power
at 5500 +- 300 rpm within 3 % of 82 kW, volumetric efficiency in 0.85-0.95 from 1500 to 5500 rpm, and the
wide-open manifold pressure at 2800 rpm in 95-99 kPa.

The calibration is two steps, because two ratings cannot fix a shape:

1. `--search` moves the breathing's parameters (inlet closing, valve and runner sizes, the runners'
   friction, the air filter, the exhaust's area factor, the wall heat's fall with speed) to put the
   peaks where the ratings are, by a Nelder-Mead search over a penalty: how far each speed's torque
   stands above the torque at 2800 rpm, and each speed's power above the power at 5500 rpm, outside
   the +- 300 rpm of the ratings; how far the volumetric efficiency leaves 0.85-0.95; the ratio of the
   two ratings' torques.  It prints the values found, which the model's defaults then take.
2. `--fit` runs `pogc fit` on a dynamometer run, the shaft held at 2800 rpm, then at 5500 rpm: the
   measured column is the dynamometer's torque reading (a second-order low-pass of the brake torque
   over `METER_SECONDS`, as a dynamometer's display reads it, added to a copy of the model for this
   run only), 175 N m over the last cycles at 2800 rpm and 82 kW / omega at 5500 rpm.  It fits the wall
   heat share `q_wall` (the level) and the share of Heywood's friction `k_f` (the tilt), and prints the
   estimates with their intervals.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import pogc  # noqa: E402
from pogc.analyses.studies import override_file  # noqa: E402
from pogc.front.views import fit_text  # noqa: E402
from pogc.running.signals import parse_signal  # noqa: E402

MODEL = ROOT / "models" / "engine_full.pog"
DT = 2e-5
HELD_SECONDS = 0.3
CYCLE = 4 * math.pi
RPM = math.pi / 30
SPEEDS = (1000, 1500, 2000, 2500, 2800, 3100, 3500, 4000, 4500, 5000, 5500, 6000, 6500)
HELD_INERTIA = 1e4
WOT_MANIFOLD = 95000.0
AMBIENT_DENSITY = 101325 / (287 * 298)
TORQUE_RATING = (2800, 175.0)
POWER_RATING = (5500, 82.0)
RATING_SPAN = 300
ETA_SPAN = (1500, 5500)
ETA_RANGE = (0.85, 0.95)
MANIFOLD_RANGE = (95.0, 99.0)
MARKERS = ("<!-- full-load: made by bench/full_load.py -->", "<!-- /full-load -->")
FIGURE = ROOT / "docs" / "figures" / "full_load.png"

# The breathing's parameters the search moves, with the bounds of a physical engine of this size.
SHAPE = {"IVC": (230.0, 290.0), "D_iv": (0.028, 0.042), "k_ev": (2.0, 8.0), "l_run": (0.15, 0.8),
         "R_run": (0.0, 1e5), "A_filter": (4e-4, 2e-3), "x_heat": (0.0, 0.4), "q_wall": (0.15, 0.45)}


@dataclass(frozen=True)
class Point:
    rpm: float
    brake: float        # N m
    power: float        # kW
    eta_v: float        # 1
    manifold: float     # kPa


def held_model(path: Path = MODEL, **overrides):
    """The model at a wide-open throttle on a dynamometer that holds its speed."""
    return pogc.load(path, J_e=HELD_INERTIA, alpha=90, **overrides)


def swept_volume(model) -> float:
    values = {p.name: float(p.default) for p in model.param_records}
    return model.dims["n"] * math.pi * values["B"] ** 2 / 4 * 2 * values["l_1"]


def curve(model, values: dict[str, float] | None = None, speeds=SPEEDS, seconds: float = HELD_SECONDS) -> list[Point]:
    """The full-load curve: one run per speed, with `values` over the model's defaults (in their declared units,
    as a batch takes them: `omega_0` in rpm)."""
    sets = [{**(values or {}), "omega_0": rpm, "p_i0": WOT_MANIFOLD} for rpm in speeds]
    batch = pogc.simulate_batch(model, "c", seconds, DT, "rk4", sets, every=5)
    swept = swept_volume(model)
    points = []
    for k, rpm in enumerate(speeds):
        run = batch.run(k)
        theta = run.column("theta")
        last = theta >= theta[-1] - CYCLE
        omega = run.column("omega_m")[last].mean()
        brake = (run.column("torque") - run.column("friction_torque"))[last].mean()
        air = run.column("air_flow")[last].mean()
        points.append(Point(rpm, brake, brake * omega / 1e3, air / (AMBIENT_DENSITY * swept * omega / CYCLE),
                            run.column("p_manifold")[last].mean() / 1e3))
    return points


def peak(points: list[Point], attribute: str) -> tuple[float, float]:
    """The speed and value of a quantity's maximum, refined by a parabola through the grid's top three."""
    values = [getattr(p, attribute) for p in points]
    k = int(np.argmax(values))
    if 0 < k < len(points) - 1:
        x = np.array([points[k - 1].rpm, points[k].rpm, points[k + 1].rpm])
        a, b, c = np.polyfit(x, values[k - 1:k + 2], 2)
        if a < 0:
            top = -b / (2 * a)
            return float(top), float(np.polyval([a, b, c], top))
    return points[k].rpm, values[k]


def checks(points: list[Point]) -> list[tuple[str, str, bool]]:
    """(what, the model's figure, within the published range) for each check of the issue."""
    at = {p.rpm: p for p in points}
    (t_rpm, t_max), (p_rpm, p_max) = peak(points, "brake"), peak(points, "power")
    etas = [p.eta_v for p in points if ETA_SPAN[0] <= p.rpm <= ETA_SPAN[1]]
    manifold = at[TORQUE_RATING[0]].manifold
    return [
        ("peak torque speed [rpm]", f"{t_rpm:.0f}", abs(t_rpm - TORQUE_RATING[0]) <= RATING_SPAN),
        ("peak torque [N m]", f"{t_max:.1f}", abs(t_max / TORQUE_RATING[1] - 1) <= 0.03),
        ("peak power speed [rpm]", f"{p_rpm:.0f}", abs(p_rpm - POWER_RATING[0]) <= RATING_SPAN),
        ("peak power [kW]", f"{p_max:.1f}", abs(p_max / POWER_RATING[1] - 1) <= 0.03),
        ("volumetric efficiency, 1500-5500 rpm", f"{min(etas):.3f}-{max(etas):.3f}",
         ETA_RANGE[0] <= min(etas) and max(etas) <= ETA_RANGE[1]),
        ("manifold pressure at 2800 rpm [kPa]", f"{manifold:.1f}", MANIFOLD_RANGE[0] <= manifold <= MANIFOLD_RANGE[1]),
    ]


def penalty(points: list[Point]) -> float:
    """How far a curve is from the ratings' shape (0 when every check of the shape holds)."""
    at = {p.rpm: p for p in points}
    torque, power = at[TORQUE_RATING[0]].brake, at[POWER_RATING[0]].power
    total = 0.0
    for p in points:
        if abs(p.rpm - TORQUE_RATING[0]) > RATING_SPAN:
            total += max(0.0, p.brake / torque - 0.99) ** 2
        if abs(p.rpm - POWER_RATING[0]) > RATING_SPAN:
            total += max(0.0, p.power / power - 0.995) ** 2
        if ETA_SPAN[0] <= p.rpm <= ETA_SPAN[1]:
            total += max(0.0, ETA_RANGE[0] + 0.01 - p.eta_v) ** 2 + max(0.0, p.eta_v - ETA_RANGE[1] + 0.01) ** 2
    ratio = (POWER_RATING[1] / (POWER_RATING[0] * RPM) * 1e3) / TORQUE_RATING[1]
    total += (at[POWER_RATING[0]].brake / torque / ratio - 1) ** 2
    total += (torque / TORQUE_RATING[1] - 1) ** 2
    manifold = at[TORQUE_RATING[0]].manifold
    below, above = MANIFOLD_RANGE[0] + 0.5 - manifold, manifold - MANIFOLD_RANGE[1] + 0.5
    total += (max(0.0, below) / 10) ** 2 + (max(0.0, above) / 10) ** 2
    return total


def _unit_box(x: np.ndarray) -> dict[str, float]:
    """The search's coordinates (each in 0..1 over its bounds, reflected at the walls) as parameter values."""
    values = {}
    for (name, (low, high)), u in zip(SHAPE.items(), x):
        u = abs(u) % 2.0
        u = 2.0 - u if u > 1.0 else u
        values[name] = low + (high - low) * u
    return values


def search(model, iterations: int) -> dict[str, float]:
    from scipy.optimize import minimize

    defaults = {p.name: float(p.default) for p in model.param_records}
    start = np.array([(defaults[name] - low) / (high - low) for name, (low, high) in SHAPE.items()])
    best: list = [math.inf, None]
    began = time.perf_counter()

    def objective(x: np.ndarray) -> float:
        values = _unit_box(x)
        try:
            value = penalty(curve(model, values))
        except pogc.PogError:
            value = 1e3
        if value < best[0]:
            best[:] = [value, values]
            print(f"{time.perf_counter() - began:7.1f} s  penalty {value:.3e}  "
                  + " ".join(f"{k}={v:.4g}" for k, v in values.items()), flush=True)
        return value

    minimize(objective, start, method="Nelder-Mead",
             options={"maxfev": iterations, "xatol": 1e-3, "fatol": 1e-7, "initial_simplex": _simplex(start)})
    return best[1]


def _simplex(start: np.ndarray) -> np.ndarray:
    steps = np.eye(len(start)) * 0.15
    return np.vstack([start, start + steps])


# The dynamometer's torque reading, for the fit: a second-order low-pass of the brake torque.
METER_SECONDS = 0.03
METER = f"""
# The dynamometer's reading (bench/full_load.py --fit): the brake torque through a second-order low-pass.
let tau_meter = {METER_SECONDS} [s]
block meter_1: kinematic((tau_gas - rubbing(omega_m) - meter_1) / tau_meter, init = 0) [N*m]  "first stage"
block meter_2: kinematic((meter_1 - meter_2) / tau_meter, init = 0) [N*m]  "the reading"
output brake_reading = meter_2 [N*m]  "the dynamometer's brake torque reading"
"""
FIT_PLATEAU = 0.6     # s at each speed
FIT_SHIFT = 0.1       # s the dynamometer takes from one speed to the other
FIT_SAMPLES = 8       # readings over the last cycles of each plateau


def dynamometer_run(path: Path, directory: Path):
    """A copy of the model with the reading, in `directory`, held at 2800 rpm, then moved to 5500 rpm:
    (file, the load's signal, the measured times and readings)."""
    copy = directory / path.name
    copy.write_text(path.read_text() + METER)
    low, high = TORQUE_RATING[0] * RPM, POWER_RATING[0] * RPM
    drive = -HELD_INERTIA * (high - low) / FIT_SHIFT
    start, end = FIT_PLATEAU, FIT_PLATEAU + FIT_SHIFT
    load = f"pwl(0:0, {start}:0, {start + 1e-4}:{drive}, {end}:{drive}, {end + 1e-4}:0)"
    first = np.linspace(FIT_PLATEAU - 0.05, FIT_PLATEAU - 0.005, FIT_SAMPLES)
    second = first + FIT_PLATEAU + FIT_SHIFT
    times = np.concatenate([first, second])
    torque_at_power = POWER_RATING[1] * 1e3 / high
    readings = np.concatenate([np.full(FIT_SAMPLES, TORQUE_RATING[1]), np.full(FIT_SAMPLES, torque_at_power)])
    return copy, load, times, readings


def fit_levels(path: Path, out: Path | None) -> None:
    with tempfile.TemporaryDirectory(prefix="pogc-dyno-") as scratch:
        copy, load, times, readings = dynamometer_run(path, Path(scratch))
        model = pogc.load(copy, J_e=HELD_INERTIA, alpha=90, omega_0=f"{TORQUE_RATING[0]} rpm", p_i0=WOT_MANIFOLD)
        signals = {"tau_load": parse_signal(load, "--input")}
        result = pogc.fit(model, times, {"brake_reading": readings}, ["q_wall", "k_f"], DT,
                          bounds={"q_wall": (0.05, 0.6), "k_f": (0.3, 1.5)}, signals=signals)
    print(fit_text(result, ("brake_reading",)), end="")
    if out is not None:
        out.write_text(override_file(result, f"python bench/full_load.py --fit -o {out.name}"))
        print(f"wrote {out}")


def table(points: list[Point]) -> str:
    lines = ["| speed [rpm] | brake torque [N m] | power [kW] | volumetric efficiency | manifold [kPa] |",
             "|---:|---:|---:|---:|---:|"]
    lines += [f"| {p.rpm:.0f} | {p.brake:.1f} | {p.power:.1f} | {p.eta_v:.3f} | {p.manifold:.1f} |" for p in points]
    return "\n".join(lines) + "\n"


def check_table(rows: list[tuple[str, str, bool]]) -> str:
    lines = ["| check | model | published | in range |", "|---|---:|---|---|"]
    published = {"peak torque speed [rpm]": "2800 ± 300", "peak torque [N m]": "175 ± 3 %",
                 "peak power speed [rpm]": "5500 ± 300", "peak power [kW]": "82 ± 3 %",
                 "volumetric efficiency, 1500-5500 rpm": "0.85–0.95",
                 "manifold pressure at 2800 rpm [kPa]": "95–99"}
    lines += [f"| {what} | {value} | {published[what]} | {'yes' if ok else 'NO'} |" for what, value, ok in rows]
    return "\n".join(lines) + "\n"


def plot(points: list[Point], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rpm = [p.rpm for p in points]
    fig, torque_axis = plt.subplots(figsize=(7, 4))
    torque_axis.plot(rpm, [p.brake for p in points], "o-", color="tab:blue", label="brake torque")
    torque_axis.plot(*TORQUE_RATING, "s", color="tab:blue", mfc="none", ms=10, label="rating: 175 N m")
    torque_axis.set_xlabel("speed [rpm]")
    torque_axis.set_ylabel("brake torque [N m]", color="tab:blue")
    power_axis = torque_axis.twinx()
    power_axis.plot(rpm, [p.power for p in points], "o-", color="tab:red", label="power")
    power_axis.plot(*POWER_RATING, "s", color="tab:red", mfc="none", ms=10, label="rating: 82 kW")
    power_axis.set_ylabel("power [kW]", color="tab:red")
    fig.legend(loc="lower center", ncol=4, fontsize=8)
    torque_axis.set_title("models/engine_full.pog at a wide-open throttle (python bench/full_load.py --write)",
                          fontsize=9)
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    fig.savefig(path, dpi=110)
    plt.close(fig)


def write(points: list[Point], rows) -> None:
    path = ROOT / "docs" / "engine.md"
    doc = path.read_text()
    start, end = doc.index(MARKERS[0]) + len(MARKERS[0]), doc.index(MARKERS[1])
    body = (f"\n\n{table(points)}\n{check_table(rows)}\n![the full-load curve](figures/{FIGURE.name})\n\n"
            "(`python bench/full_load.py --write`, at the model's defaults.)\n\n")
    path.write_text(doc[:start] + body + doc[end:])
    plot(points, FIGURE)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--write", action="store_true", help="put the curve, its checks and its plot into docs/")
    parser.add_argument("--search", action="store_true", help="search the breathing's parameters (step 1)")
    parser.add_argument("--iterations", type=int, default=400, help="the search's evaluations (default 400)")
    parser.add_argument("--fit", action="store_true", help="fit q_wall and k_f by pogc fit (step 2)")
    parser.add_argument("-o", type=Path, help="with --fit: write the estimates as an override file")
    parser.add_argument("--model", type=Path, default=MODEL, help="another version of the engine (default: the model)")
    args = parser.parse_args()
    if args.search:
        found = search(held_model(args.model), args.iterations)
        print("found: " + " ".join(f"{k}={v:.4g}" for k, v in found.items()))
        return
    if args.fit:
        fit_levels(args.model, args.o)
        return
    began = time.perf_counter()
    points = curve(held_model(args.model))
    rows = checks(points)
    print(table(points) + "\n" + check_table(rows), end="")
    print(f"({len(points)} speeds in {time.perf_counter() - began:.1f} s)")
    if args.write:
        write(points, rows)
    if not all(ok for _, _, ok in rows):
        sys.exit(1)


if __name__ == "__main__":
    main()
