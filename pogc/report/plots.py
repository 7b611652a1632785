"""The simulation plot: the main states, one panel each, and a power-balance panel."""

from __future__ import annotations

import io

from ..simulate import Trajectory


def default_groups(model, limit: int = 4) -> list[str]:
    """Main states: the first two blocks, the first vector block storing an across variable, the last block.

    For the engine: Q_in, P_i, the cylinder pressures P_c and the shaft speed omega_m.
    """
    blocks = [model.checked.block(b.name) for b in model.space.blocks]
    vectors = [b for b in blocks if b.dim > 1]
    across = [b for b in vectors if b.state_kind == "across"] or vectors
    picked = blocks[:2] + across[:1] + blocks[-1:]
    names = list(dict.fromkeys(b.name for b in picked))
    for block in blocks:
        if len(names) >= min(limit, len(blocks)):
            break
        if block.name not in names:
            names.append(block.name)
    return names[:limit]


def _columns_for(group: str, trajectory: Trajectory) -> list[str]:
    if group in trajectory.columns:
        return [group]
    return [c for c in trajectory.columns if c.startswith(group + "[")]


def plot(model, trajectory: Trajectory, groups: list[str] | None = None, banner: str = "") -> bytes:
    """The plot as PNG bytes (the banner goes into the PNG's description)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = groups or default_groups(model)
    units = {b.name: b.unit for b in model.checked.blocks}
    t = trajectory.column("t")
    figure, axes = plt.subplots(len(groups) + 1, 1, figsize=(8, 2.2 * (len(groups) + 1)), sharex=True,
                                layout="constrained")
    for axis, group in zip(axes, groups):
        for column in _columns_for(group, trajectory):
            axis.plot(t, trajectory.column(column), label=column, linewidth=1)
        unit = units.get(group, "")
        axis.set_ylabel(f"{group}" + (f" [{unit}]" if unit else ""))
        if len(_columns_for(group, trajectory)) > 1:
            axis.legend(fontsize="small", ncols=4)
        axis.grid(alpha=0.3)
    energy = trajectory.column("E")
    stored = energy - energy[0]
    supplied, dissipated = trajectory.column("W_in"), trajectory.column("W_diss")
    balance = axes[-1]
    balance.plot(t, stored, label="stored energy change")
    balance.plot(t, supplied, label="supplied energy", linestyle="--")
    balance.plot(t, dissipated, label="dissipated energy", linestyle=":")
    balance.plot(t, stored - supplied + dissipated, label="balance residual", color="black", linewidth=0.8)
    balance.set_ylabel("energy")
    balance.set_xlabel("time [s]")
    balance.legend(fontsize="small", ncols=2)
    balance.grid(alpha=0.3)
    figure.suptitle(f"{model.name}: simulation")
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110, metadata={"Description": banner, "Software": "pogc"})
    plt.close(figure)
    return buffer.getvalue()
