"""The energy-dissipation report: `analysis` (pure data), `view` (text, Markdown, HTML), `plots`.

A report with the energy books of a run is `pogc.analyse(model, pogc.simulate(model, ...), signals)`.
"""

from __future__ import annotations

from pogc.report.analysis import DEFAULTS, NOT, PROVEN, Report, analyse, with_trajectory

__all__ = ["DEFAULTS", "NOT", "PROVEN", "Report", "analyse", "with_trajectory"]
