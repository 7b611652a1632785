"""The C compiler pogc builds with: the simulators (`simulation`) and the FMU's binary (`targets.fmu`)."""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from concurrent.futures import ThreadPoolExecutor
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


def build_program(cc: str, flags: tuple[str, ...], sources: list[str], product: Path, shared: bool,
                  directory: Path, what: str, hint: str) -> None:
    """Compile each of `sources` (in `directory`) to an object, on as many processes as this machine has
    cores, then link them into `product` (a shared library if `shared`); errors as `build`'s.  A large
    model's library is many files (`targets.chunks`): one compiler call would build them one after another."""
    position = ("-fPIC",) if shared else ()
    with tempfile.TemporaryDirectory(prefix=".objects-", dir=directory) as scratch:
        objects = [str(Path(scratch) / f"{k}-{Path(source).stem}.o") for k, source in enumerate(sources)]
        commands = [[cc, *flags, *position, "-c", source, "-o", built] for source, built in zip(sources, objects)]
        with ThreadPoolExecutor(max_workers=max(1, min(len(commands), len(os.sched_getaffinity(0))))) as pool:
            for finished in [pool.submit(build, command, directory, what, hint) for command in commands]:
                finished.result()  # the first file's error in their order, after every compiler has stopped
        link = ("-shared", *position) if shared else ()
        build([cc, *flags, *link, "-o", str(product), *objects, "-lm"], directory, what, hint)


def _out_of_space(errors: str) -> bool:
    # gcc, clang and ld say it in their own words; each names ENOSPC's text or the disk being full
    lowered = errors.lower()
    return "no space left on device" in lowered or "disk full" in lowered or "enospc" in lowered
