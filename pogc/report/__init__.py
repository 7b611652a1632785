"""The energy-dissipation report: `analysis` (pure data), `view` (text, Markdown, HTML), `plots`."""

from __future__ import annotations

from collections.abc import Mapping

from .analysis import DEFAULTS, NOT, PROVEN, Report, analyse, with_trajectory

__all__ = ["DEFAULTS", "NOT", "PROVEN", "Report", "analyse", "with_simulation", "with_trajectory"]


def with_simulation(report: Report, target: str, t_end: float, dt: float, method: str,
                    signals: Mapping | None = None, every: int = 1) -> Report:
    """Simulate the report's model, then add the energy books of that run (`pogc.pipeline` in one call)."""
    from ..pipeline import simulate

    signals = dict(signals or {})
    return with_trajectory(report, simulate(report.model, target, t_end, dt, method, signals, every), signals)
