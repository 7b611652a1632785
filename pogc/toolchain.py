"""The C compiler pogc builds with: the simulators (`simulation`) and the FMU's binary (`targets.fmu`)."""

from __future__ import annotations

import os
import shutil

from .language.diagnostics import Diagnostic, PogError

NO_COMPILER_HINT = "install gcc or clang, or set CC"


def compiler(hint: str = NO_COMPILER_HINT) -> str:
    """The first of $CC, cc, gcc, clang found on the PATH; a P507 error naming what to do if none is."""
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return candidate
    raise PogError([Diagnostic("P507", "no C compiler found", None, hints=(hint,))])
