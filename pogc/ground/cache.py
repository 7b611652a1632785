"""pogc's private cache: where generated simulators, their builds and the run cards live.

Light on purpose (the standard library only): a warm `pogc simulate` reads
its run card and library from here before anything of the compiler is
imported.  Everything found here is checked against a digest recorded when
pogc wrote it; a file that does not match is a miss, never an input.
"""

from __future__ import annotations

import functools
import hashlib
import os
import secrets
import stat
from pathlib import Path

from pogc.ground.diagnostics import Diagnostic, PogError
from pogc.ground.resources import resource_dir


def cache_dir() -> Path:
    root = os.environ.get("POGC_CACHE_DIR") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"), "pogc")
    return Path(root)


def cache_error(root: Path, why: str) -> PogError:
    return PogError([Diagnostic("P505", f"cannot use the simulator cache `{root}`: {why}", None,
                                hints=("set POGC_CACHE_DIR to a directory of your own",))])


def private_cache() -> Path:
    """The cache root, created private to the user; refused when others could write into it.

    pogc runs what it finds there (a compiled simulator), so a directory
    another user can write is never trusted.
    """
    root = cache_dir()
    try:
        root.mkdir(mode=0o700, parents=True, exist_ok=True)
        info = root.stat()
    except OSError as error:
        raise cache_error(root, error.strerror or str(error)) from None
    if hasattr(os, "getuid") and info.st_uid != os.getuid():
        raise cache_error(root, "it belongs to another user")
    if info.st_mode & 0o022:
        raise cache_error(root, "other users can write into it (`chmod go-w` it, or pick another)")
    _check_parents(root)
    return root


def _check_parents(root: Path) -> None:
    """Each directory above the cache belongs to the user or to root, and not everyone can rename what is in it
    (not writable by all, or sticky as /tmp is): else another user could put a cache of theirs in place.  A
    group-writable parent is let be (a home under umask 002 has one, its group the user's own)."""
    if not hasattr(os, "getuid"):
        return
    for parent in root.resolve().parents:
        try:
            info = parent.stat()
        except OSError as error:
            raise cache_error(root, f"`{parent}`: {error.strerror or error}") from None
        if info.st_uid not in (0, os.getuid()):
            raise cache_error(root, f"`{parent}` above it belongs to another user")
        if info.st_mode & 0o002 and not info.st_mode & stat.S_ISVTX:
            raise cache_error(root, f"other users can write into `{parent}` above it, and so replace the cache")


def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def payload(text: str | bytes) -> bytes:
    return text.encode("utf-8") if isinstance(text, str) else text


def has_digest(path: Path, recorded: str) -> bool:
    try:
        return digest(path.read_bytes()) == recorded
    except OSError:
        return False


def verified(executable: Path, recorded: Path) -> bool:
    """Whether the cached executable is the one pogc built (its hash was recorded at build time)."""
    try:
        return has_digest(executable, recorded.read_text(encoding="ascii").strip())
    except (OSError, UnicodeDecodeError):
        return False


@functools.lru_cache(maxsize=1)
def code_digest() -> str:
    """A digest of pogc's own code, templates and grammar: what, with a model, decides the generated text."""
    package = Path(__file__).resolve().parents[1]  # the whole of pogc/, not only pogc/ground/
    found = hashlib.sha256()
    for folder, pattern in ((package, "*.py"), (resource_dir("templates"), "*"), (resource_dir("grammars"), "*")):
        for path in sorted(p for p in folder.rglob(pattern) if p.is_file() and "__pycache__" not in p.parts):
            found.update(str(path.relative_to(folder)).encode() + b"\0" + path.read_bytes() + b"\0")
    return found.hexdigest()


def put(folder: Path, name: str, text: str) -> None:
    """Put a whole file in place under the cache (written aside, then renamed); a file that cannot be written
    costs the work it would have saved next time, no more."""
    scratch = folder / f".{os.getpid()}-{secrets.token_hex(4)}.tmp"
    try:
        folder.mkdir(mode=0o700, exist_ok=True)
        scratch.write_text(text, encoding="utf-8")
        os.replace(scratch, folder / name)
    except OSError:
        scratch.unlink(missing_ok=True)


def read_small(path: Path, size: int = 1 << 20) -> str | None:
    """The text of a cache record, or None (missing, unreadable, not UTF-8, larger than a record can be)."""
    try:
        with open(path, encoding="utf-8") as stream:
            text = stream.read(size + 1)
    except (OSError, UnicodeDecodeError):
        return None
    return text if len(text) <= size else None
