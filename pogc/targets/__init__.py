"""The targets: one module per output language, each registering a `Target` (see `registry`).

Importing this package registers the built-in targets, below, in the order
of `pogc gen --help` and of `--target all`.
"""

from __future__ import annotations

from pogc.compiler.model import Model
from pogc.ground.kinds import UnsupportedKind
from pogc.targets import bdsim, c, fmu, fmu3, javascript, network, python, scheme, simulink, spice, state_space, xcos
from pogc.targets.registry import (
    BANNER_MARK,
    TARGETS,
    Files,
    Target,
    all_target_names,
    banner_text,
    is_generated,
    register,
    target_names,
    unregister,
)

# The built-in targets, in the order of `pogc gen --help` and `--target all`.
for _module in (python, c, javascript, fmu, fmu3, state_space, simulink, xcos, bdsim, scheme, network, spice):
    register(_module.TARGET)

__all__ = ["BANNER_MARK", "TARGETS", "Files", "Target", "all_target_names", "banner_text", "generate",
           "is_generated", "register", "render", "render_checked", "target_list", "target_names", "unregister"]


def render(model: Model, target: str) -> Files:
    """The files of one target, by path relative to the output directory."""
    try:
        return TARGETS[target].files(model)
    except KeyError:
        if target in TARGETS:
            raise
        raise ValueError(f"unknown target {target!r}; the targets are {', '.join(TARGETS)}") from None


def generate(model: Model, targets) -> Files:
    """The files of several targets, by path relative to the output directory; `all` means every registered
    one but those kept out of it (the FMU); a target named twice is rendered once.  A kind a target has no rule
    for is a `PogError` (P508)."""
    files: Files = {}
    for name in target_list(targets):
        files.update(render_checked(model, name))
    return files


def render_checked(model: Model, target: str) -> Files:
    """`render`, a kind the target has no rule for made the user's error (P508) at the first such block."""
    try:
        return render(model, target)
    except UnsupportedKind as error:
        raise error.at_first_block(model.blocks) from None


def target_list(targets) -> list[str]:
    """The registered targets these names mean, in order, each once (`all`: every one `all` takes)."""
    names: list[str] = []
    for target in targets:
        names += [name for name in (all_target_names() if target == "all" else (target,)) if name not in names]
    return names
