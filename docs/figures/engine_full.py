"""The full engine's tip-in / tip-out with the clutch down, drawn like the paper's Figs. 5 and 7.

    python docs/figures/engine_full.py            # writes docs/figures/engine_full_tipin.png

The run is `pogc simulate models/engine_full.pog --target c --t-end 2 --dt 2e-5 --input "alpha=..."` (the
same manoeuvre as tests/test_engine_full.py): the throttle opens from 7 to 30 degrees at 0.3 s and closes
at 1.0 s.  The air mass flow is shown as measured, and as its mean over each engine cycle (4 pi of crank).
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import pogc  # noqa: E402
from pogc.signals import parse_signal  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
MANOEUVRE = "pwl(0:7, 0.3:7, 0.35:30, 1.0:30, 1.05:7)"


def main() -> None:
    model = pogc.load(ROOT / "models" / "engine_full.pog")
    run = pogc.simulate(model, "c", 2.0, 2e-5, "rk4", {"alpha": parse_signal(MANOEUVRE, "--input")}, every=10)
    t, theta = run.column("t"), run.column("theta")
    flow = run.column("air_flow") * 1e3
    cycles = np.floor(theta / (4 * np.pi))
    mean_t, mean_flow = [], []
    for cycle in np.unique(cycles)[:-1]:
        inside = cycles == cycle
        mean_t.append(t[inside].mean())
        mean_flow.append(flow[inside].mean())
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    top.plot(t, flow, color="0.75", linewidth=0.6, label="air mass flow at the throttle")
    top.plot(mean_t, mean_flow, color="C0", linewidth=2, label="mean over each engine cycle")
    top.set_ylabel("air mass flow [g/s]")
    top.legend(loc="upper right")
    top.set_title("engine_full: tip-in at 0.3 s, tip-out at 1.0 s, clutch down (cf. the paper's Figs. 5 and 7)")
    bottom.plot(t, run.column("speed_rpm"), color="C3")
    bottom.set_ylabel("shaft speed [rpm]")
    bottom.set_xlabel("time [s]")
    for axis in (top, bottom):
        axis.axvspan(0.3, 1.0, color="C1", alpha=0.08)
        axis.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(ROOT / "docs" / "figures" / "engine_full_tipin.png", dpi=100,
                   metadata={"Software": "pogc docs/figures/engine_full.py"})


if __name__ == "__main__":
    main()
