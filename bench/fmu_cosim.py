"""The FMU's Co-Simulation at an importer's usual interval (#48 item 15): fmpy's `simulate_fmu(...,
fmi_type="CoSimulation", output_interval=H)` at pogc.max_step's default (RK4's stable step, estimated when
initialisation ends), against pogc's own RK4 at a step 1 000 times smaller, in the same run; the error is of
the last state's range.  The same interval with one step per communication step (pogc.max_step = H) is the
baseline: where it is unstable it ends far off, or fails.

    python bench/fmu_cosim.py
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import pogc  # noqa: E402

RUNS = (("ladder", 0.05, 1e-2), ("rlc", 0.2, 0.05), ("engine", 0.2, 0.01), ("tank_orifice", 20.0, 1.0),
        ("dc_motor", 0.5, 0.05))


def error_of(fmu: Path, state: str, t_end: float, interval: float, reference: np.ndarray, start: dict) -> str:
    try:
        run = simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=t_end, output_interval=interval,
                           start_values=start, output=[state])
    except Exception as error:  # noqa: BLE001 - fmpy raises on fmi2Error: the baseline's way of failing
        return f"failed ({type(error).__name__})"
    return f"{np.max(np.abs(run[state] - reference)) / np.ptp(reference):.2e}"


def main() -> int:
    folder = Path(tempfile.mkdtemp(prefix="pogc-cosim-"))
    print("model         interval  default max_step  one step per interval  (error / range of the last state)")
    for name, t_end, interval in RUNS:
        model = pogc.load(ROOT / "models" / f"{name}.pog")
        fmu = folder / f"{name}.fmu"
        fmu.write_bytes(pogc.generate(model, ["fmu"])[f"{name}.fmu"])
        state = (model.states + model.kinematic_states)[-1]
        reference = pogc.simulate(model, "c", t_end, interval / 1000, "rk4", every=1000).column(state)
        auto = error_of(fmu, state, t_end, interval, reference, {})
        single = error_of(fmu, state, t_end, interval, reference, {"pogc.max_step": interval})
        print(f"{name:13s} {interval:<9g} {auto:17s} {single}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
