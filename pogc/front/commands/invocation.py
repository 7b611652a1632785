"""One run of `pogc`: what every command shares, in one record instead of process globals.

An `Invocation` holds the options every command takes (the limits, the import search path and
root, how errors are printed) and the text of each model read in this run, so that an error of a
later stage (generation, a simulation, the report) still shows the lines it points at.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

from pogc.compiler.model import Model
from pogc.compiler.overrides import parse_setting, read_overrides, settings
from pogc.compiler.pipeline import check_source, compile_source, read_source
from pogc.front.commands.options import limits_of
from pogc.ground.diagnostics import PogError, render_as
from pogc.ground.limits import Limits
from pogc.running.signals import read_data_file


@dataclass(frozen=True)
class Invocation:
    """What every command shares of the command line: limits, paths, error format."""

    limits: Limits
    search_path: tuple[str, ...] = ()  # --path: where `import` looks after the importing file's directory
    root: str | None = None  # --root: where a model's relative imports may lead
    error_format: str = "full"
    sources: dict[str, str] = field(default_factory=dict)  # each model file read in this run, by its path

    @classmethod
    def of(cls, args) -> Invocation:
        return cls(limits_of(args), tuple(args.path), args.root, args.error_format)

    def read(self, path: str) -> str:
        text = read_source(path, self.limits)
        self.sources[path] = text
        return text

    def compile(self, path: str, overrides: dict[str, Fraction | str]) -> Model:
        return compile_source(self.read(path), path, overrides, self.limits, self.search_path, self.root)

    def check(self, path: str, overrides: dict[str, Fraction | str], units: str = "off") -> Model | int:
        """A model (compiled), or how many subsystems a library holds (each checked)."""
        return check_source(self.read(path), path, overrides, self.limits, self.search_path, self.root, units)

    def overrides(self, args) -> dict[str, Fraction | str]:
        """--set-file's values, then --set's over them."""
        found: dict[str, Fraction | str] = {}
        path = getattr(args, "set_file", None)
        if path:
            # bounded and checked as a data file is: a regular file, at most the input-file-size limit, UTF-8
            text = read_data_file(Path(path), "--set-file", self.limits, "overrides")
            for name, value in read_overrides(text, path).items():
                found.update([parse_setting(f"{name}={value}")])
        found.update(settings(getattr(args, "set", None)))
        return found

    def report(self, error: PogError) -> None:
        sys.stderr.write(render_as(error, self.error_format, self.sources))
