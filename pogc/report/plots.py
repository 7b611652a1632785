"""The plots: the simulation plot of `pogc simulate --plot` (PNG) and the report's figures (SVG).

matplotlib is imported only when a plot is drawn.
"""

from __future__ import annotations

import io
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from pogc.report.analysis import Report
    from pogc.running.simulation import Trajectory


class _Figures:
    """The two calls of pyplot's that pogc uses, without pyplot: a `Figure` made directly needs no backend, so
    drawing a report in a notebook leaves the user's backend (and `plt.show()`) as it was."""

    def __init__(self) -> None:
        from matplotlib.figure import Figure

        self.figure = Figure

    def subplots(self, nrows: int = 1, ncols: int = 1, *, figsize=None, layout=None, sharex=False, squeeze=True):
        figure = self.figure(figsize=figsize, layout=layout)
        return figure, figure.subplots(nrows, ncols, sharex=sharex, squeeze=squeeze)

    def close(self, figure) -> None:
        """Nothing to release: no pyplot registry holds the figure."""


def _save_svg(figure, stream) -> None:
    """SVG with fixed element ids (a fixed hash salt), for the same bytes on every run; the user's settings kept."""
    import matplotlib

    with matplotlib.rc_context({"svg.hashsalt": "pogc"}):
        figure.savefig(stream, format="svg", metadata={"Date": None, "Creator": "pogc"})


def default_groups(model, limit: int = 4) -> list[str]:
    """Main states: the first two blocks, the first vector block storing an across variable, the last block.

    For the engine: Q_in, P_i, the cylinder pressures P_c and the shaft speed omega_m.
    """
    blocks = [model.block(b.name) for b in model.state_blocks]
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


def _columns_for(group: str, columns) -> list[str]:
    """A block's or an output's columns among `columns`: its own name, or its entries `name[k]`."""
    if group in columns:
        return [group]
    return [c for c in columns if c.startswith(group + "[")]


def _distinct_traces(trajectory: Trajectory, columns: list[str]) -> list[tuple[str, Any]]:
    """The columns to draw, those that coincide drawn once and labelled together (`P_c[0] = P_c[2]`)."""
    return _merged([(column, trajectory.column(column)) for column in columns])


def _merged(series) -> list[tuple[str, Any]]:
    """(label, values) pairs, those that coincide drawn once and labelled together.

    Two traces exactly on top of each other would otherwise look like one, with
    nothing to say where the other went (the engine's cylinders 0 and 2).
    """
    import numpy as np

    traces: list[tuple[list[str], Any]] = []
    for column, values in series:
        scale = max(float(np.ptp(values)), 1e-300)
        for names, drawn in traces:
            if np.max(np.abs(values - drawn)) <= 1e-9 * scale:
                names.append(column)
                break
        else:
            traces.append(([column], values))
    return [(" = ".join(names), values) for names, values in traces]


def plot(model, trajectory: Trajectory, groups: list[str] | None = None, banner: str = "") -> bytes:
    """The plot as PNG bytes (the banner goes into the PNG's description)."""
    plt = _Figures()
    groups = groups or default_groups(model)
    t = trajectory.column("t")
    figure, axes = plt.subplots(len(groups) + 1, 1, figsize=(8, 2.2 * (len(groups) + 1)), sharex=True,
                                layout="constrained")
    for axis, group in zip(axes, groups):
        traces = _distinct_traces(trajectory, _columns_for(group, trajectory.columns))
        for label, values in traces:
            axis.plot(t, values, label=label, linewidth=1)
        unit = model.unit(group)
        axis.set_ylabel(f"{group}" + (f" [{unit}]" if unit else ""))
        if len(traces) > 1 or " = " in traces[0][0]:  # beside the axes, not over the data
            axis.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
        axis.grid(alpha=0.3)
    energy = trajectory.column("E")
    stored = energy - energy[0]
    supplied, dissipated = trajectory.column("W_in"), trajectory.column("W_diss")
    balance = axes[-1]
    balance.plot(t, stored, label="stored energy change")
    balance.plot(t, supplied, label="supplied energy", linestyle="--")
    balance.plot(t, dissipated, label="dissipated energy", linestyle=":")
    balance.plot(t, stored - supplied + dissipated, label="balance residual", color="black", linewidth=0.8)
    # the integral of each section's across x through: J where every chain carries watts, else (a pseudo-power,
    # the full engine's Pa x kg/s x s) the integral itself
    balance.set_ylabel("energy [J]" if model.unit_table.energies_in_joules else "energy [∫ across·through dt]")
    balance.set_xlabel("time [s]")
    balance.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    balance.grid(alpha=0.3)
    figure.suptitle(f"{model.name}: simulation")
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110, metadata={"Description": banner, "Software": "pogc"})
    plt.close(figure)
    return buffer.getvalue()


def bode_figure(report: Report) -> str | None:
    """The magnitude of the first input-output pairs' frequency response, as SVG text."""
    if report.io is None or not report.io.pairs:
        return None
    plt = _Figures()
    figure, axis = plt.subplots(figsize=(8, 3.2), layout="constrained")
    for pair in report.io.pairs[:4]:
        axis.loglog(report.io.frequencies, pair.magnitude, label=f"{pair.input} → {pair.output}")
    axis.set(xlabel="frequency [rad/s]", ylabel="|G(jω)|", title="frequency response at the initial state")
    axis.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    buffer = io.StringIO()
    _save_svg(figure, buffer)
    plt.close(figure)
    text = buffer.getvalue()
    return text[text.index("<svg"):]


def _run_figure(report: Report, plt, finish) -> None:
    """The run itself: each signal that drove it (a tip-in), then the model's main states, one axis each."""
    simulation = report.simulation
    assert simulation is not None
    states = dict(simulation.states)
    unit_of = report.model.unit
    panels = [(name, [(name, values)], unit_of(name)) for name, values in simulation.driven]
    for group in default_groups(report.model):
        panels.append((group, [(name, states[name]) for name in _columns_for(group, states)], unit_of(group)))
    figure, axes = plt.subplots(len(panels), 1, figsize=(8, 1.7 * len(panels) + 0.6), sharex=True,
                                layout="constrained", squeeze=False)
    for axis, (label, series, unit) in zip(axes[:, 0], panels):
        traces = _merged(series)
        for name, values in traces:
            axis.plot(simulation.times, values, label=name, linewidth=1)
        axis.set_ylabel(label + (f" [{unit}]" if unit else ""), fontsize="small")
        if len(traces) > 1 or " = " in traces[0][0]:
            axis.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
        axis.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    axes[0, 0].set_title("the signals that drove the run, then the main states" if simulation.driven
                         else "the main states")
    finish(figure, "The run")


def report_figures(report: Report) -> list[tuple[str, str]]:
    """The report's figures of a simulated run: (title, SVG text) each."""
    plt = _Figures()
    simulation = report.simulation
    assert simulation is not None, "report_figures draws a report with a run"
    t = simulation.times
    figures = []

    def finish(figure, title):
        buffer = io.StringIO()
        _save_svg(figure, buffer)
        plt.close(figure)
        text = buffer.getvalue()
        figures.append((title, text[text.index("<svg"):]))

    _run_figure(report, plt, finish)
    # the change, not the level: a store holding 1e10 (a volume at ambient pressure) would flatten the
    # others, and a stacked plot would hide how each one moves
    figure, axis = plt.subplots(figsize=(8, 3.2), layout="constrained")
    for name, values in _merged([(name, values - values[0]) for name, values in simulation.stored]):
        axis.plot(t, values, label=name)
    axis.set(xlabel="time [s]", ylabel="E(t) − E(0) [∫ across·through dt]", title="change of stored energy by block")
    axis.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    finish(figure, "Stored energy by block")

    figure, axis = plt.subplots(figsize=(8, 3.2), layout="constrained")
    for name, values in _merged(simulation.dissipated):
        axis.plot(t, values, label=name)
    axis.set(xlabel="time [s]", ylabel="energy [∫ across·through dt]", title="energy dissipated by element")
    axis.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    finish(figure, "Dissipated energy by element")

    figure, axis = plt.subplots(figsize=(8, 3.2), layout="constrained")
    for name, values in _merged([(f"({label})", values) for label, values in simulation.section_power]):
        axis.plot(t, values, label=name, linewidth=0.8)
    axis.set(xlabel="time [s]", ylabel="power [across·through]", title="power through each section")
    axis.legend(fontsize="x-small", loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0,
                ncols=2 if len(simulation.section_power) > 10 else 1)
    finish(figure, "Power per section")

    figure, axis = plt.subplots(figsize=(8, 2.6), layout="constrained")
    axis.plot(t, simulation.residual, color="black", linewidth=0.8)
    axis.set(xlabel="time [s]", ylabel="ΔE − supplied + dissipated",
             title=f"energy balance residual ({simulation.method})")
    finish(figure, "Balance residual")
    return figures


def bode(matrix, banner: str = "") -> bytes:
    """A Bode plot (magnitude in dB, phase in degrees) of each entry of a `TransferMatrix`, at the defaults,
    over the decades its poles and zeros span; PNG bytes with the banner in the description."""
    import numpy as np

    plt = _Figures()
    corners = [abs(r) for e in matrix.entries for r in (*e.poles, *e.zeros) if abs(r) > 0]
    low = 10 ** (np.floor(np.log10(min(corners))) - 1) if corners else 1e-2
    high = 10 ** (np.ceil(np.log10(max(corners))) + 1) if corners else 1e2
    omega = np.logspace(np.log10(low), np.log10(high), 600)
    figure, (magnitude, phase) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, layout="constrained")
    for entry in matrix.entries:
        response = entry.response(omega)
        label = f"{entry.input} → {entry.output}"
        with np.errstate(divide="ignore"):
            magnitude.semilogx(omega, 20 * np.log10(np.abs(response)), label=label, linewidth=1)
        phase.semilogx(omega, np.degrees(np.unwrap(np.angle(response))), label=label, linewidth=1)
    magnitude.set_ylabel("magnitude [dB]")
    phase.set_ylabel("phase [deg]")
    phase.set_xlabel("angular frequency [rad/s]")
    for axis in (magnitude, phase):
        axis.grid(alpha=0.3, which="both")
    magnitude.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0)
    figure.suptitle(f"{matrix.model}: transfer functions (at the defaults)")
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110, metadata={"Description": banner, "Software": "pogc"})
    plt.close(figure)
    return buffer.getvalue()
