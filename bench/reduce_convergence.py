"""The full model tends to the reduced one as its rigid element stiffens (docs/operations.md).

    python bench/reduce_convergence.py

For the drivetrain and the geared shaft of tests/models, the largest difference in the motor's speed
over 2 s between the model with its shaft stiffness times 10, 100, 1000 and the model `pogc reduce
--rigid tau_s` writes, as a fraction of the reduced run's range (implicit midpoint, 1e-4 s, C).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import pogc

ROOT = Path(__file__).resolve().parent.parent


def main() -> None:
    for path in (ROOT / "models" / "drivetrain.pog", ROOT / "tests" / "models" / "geared_shaft.pog"):
        model = pogc.load(path)
        reference = pogc.simulate(pogc.reduce(model, ["tau_s"]), "c", 2.0, 1e-4, "midpoint").column("w_1")
        errors = []
        for factor in (10, 100, 1000):
            stiff = pogc.load(path, k_s=model.params["k_s"] * factor)
            speed = pogc.simulate(stiff, "c", 2.0, 1e-4, "midpoint").column("w_1")
            errors.append(float(np.max(np.abs(speed - reference)) / np.ptp(reference)))
        shown = ", ".join(f"k x {f}: {e:.3%}" for f, e in zip((10, 100, 1000), errors))
        ratios = ", ".join(f"{a / b:.2f}" for a, b in zip(errors, errors[1:]))
        print(f"{path.name}: {shown}  (falls by {ratios} per decade; sqrt(10) = 3.16)")


if __name__ == "__main__":
    main()
