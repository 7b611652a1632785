"""The energy-dissipation report: `analysis` (pure data), `view` (text, Markdown, HTML), `plots`."""

from .analysis import DEFAULTS, NOT, PROVEN, Report, analyse, with_simulation

__all__ = ["DEFAULTS", "NOT", "PROVEN", "Report", "analyse", "with_simulation"]
