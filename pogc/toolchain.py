"""The C compiler pogc builds with: the simulators (`simulation`) and the FMU's binary (`targets.fmu`)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from .language.diagnostics import Diagnostic, PogError

NO_COMPILER_HINT = "install gcc or clang, or set CC"


def compiler(hint: str = NO_COMPILER_HINT) -> str:
    """The first of $CC, cc, gcc, clang found on the PATH; a P507 error naming what to do if none is."""
    for candidate in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if candidate and shutil.which(candidate):
            return candidate
    raise PogError([Diagnostic("P507", "no C compiler found", None, hints=(hint,))])


def build(command: list[str], directory: Path, what: str, hint: str) -> None:
    """Run one compiler command in `directory`; not starting, or rejecting the sources, is one P507 error."""
    try:
        built = subprocess.run(command, cwd=directory, capture_output=True, text=True)
    except OSError as error:
        raise PogError([Diagnostic("P507", f"cannot run the C compiler `{command[0]}`: {error.strerror or error}",
                                   None, hints=(hint,))]) from None
    if built.returncode != 0:
        raise PogError([Diagnostic("P507", f"the C compiler rejected {what}:\n{built.stderr}", None,
                                   hints=("this is a bug in pogc: please report it with the model",))])
