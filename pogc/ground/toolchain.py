"""The C compiler pogc builds with: the simulators (`simulation`) and the FMU's binary (`targets.fmu`)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from pogc.ground.diagnostics import Diagnostic, PogError

NO_COMPILER_HINT = "install gcc or clang, or set CC"


def find_compiler() -> str | None:
    """The first of $CC, cc, gcc, clang found on the PATH, or None."""
    return next((c for c in (os.environ.get("CC"), "cc", "gcc", "clang") if c and shutil.which(c)), None)


def compiler(hint: str = NO_COMPILER_HINT) -> str:
    """The first of $CC, cc, gcc, clang found on the PATH; a P507 error naming what to do if none is."""
    found = find_compiler()
    if found is None:
        raise PogError([Diagnostic("P507", "no C compiler found", None, hints=(hint,))])
    return found


def build(command: list[str], directory: Path, what: str, hint: str) -> None:
    """Run one compiler command in `directory`; not starting, or rejecting the sources, is one P507 error."""
    try:
        built = subprocess.run(command, cwd=directory, capture_output=True, text=True)
    except OSError as error:
        raise PogError([Diagnostic("P507", f"cannot run the C compiler `{command[0]}`: {error.strerror or error}",
                                   None, hints=(hint,))]) from None
    if built.returncode != 0:
        if _out_of_space(built.stderr):  # the machine's trouble, not the sources'
            raise PogError([Diagnostic("P505", f"cannot build {what} in `{directory}`: no space left on the device",
                                       None, hints=("free some space, or set POGC_CACHE_DIR to another disk",))])
        raise PogError([Diagnostic("P507", f"the C compiler rejected {what}:\n{built.stderr[:20_000]}", None,
                                   hints=("this is a bug in pogc: please report it with the model",))])


def _out_of_space(errors: str) -> bool:
    # gcc, clang and ld say it in their own words; each names ENOSPC's text or the disk being full
    lowered = errors.lower()
    return "no space left on device" in lowered or "disk full" in lowered or "enospc" in lowered
