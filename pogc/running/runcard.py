"""Run cards: what a warm `pogc simulate` needs, kept from the cold run of the same command line.

A card is keyed by everything on the command line and in the environment that decides the model (the
file as named, the working directory, `--set`, `--set-file`, `--limit`, `--path`, `--root`, `$POGC_PATH`,
`$CC`) and by pogc's own code.  It lists every file the compilation read or looked for, each with what
was there (its real path and digest, or nothing), the built library with its digest, and the model's
names and sizes (`runtime.Kernel`) with what each parameter may be (`numbers.Bound`).  A card is used only
when its own digest holds (a damaged card is no card), every one of those files is as it was, the library
is the one recorded, and the names and sizes it gives are the ones that library declares
(`runtime.library_facts`): the buffers of a run are sized by the card.  Anything else is a miss, and the
run is cold (compiled, then carded).  Cards live in the private cache (`pogc.ground.cache`), which no other
user can write.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from pogc.ground import cache
from pogc.ground.diagnostics import PogError
from pogc.ground.numbers import Bound
from pogc.ground.writer import CSV_BOOKS
from pogc.running.runtime import Kernel, library_facts

CARD_HEADER = "pogc run card 3"  # 2: the columns' units; 3: its digest, the bounds
_TARGET = "c"  # the warm start runs the C library; the Python target compiles every time


def card_key(args) -> str:
    parts = [CARD_HEADER, cache.code_digest(), os.getcwd(), args.file, _TARGET, args.set or [],
             getattr(args, "set_file", None), args.limit or [], args.path or [], args.root,
             os.environ.get("POGC_PATH", ""), os.environ.get("CC", "")]
    return cache.digest(json.dumps(parts).encode("utf-8", "surrogatepass"))


def file_state(path: str) -> str:
    """What is at `path` now: nothing, or the file it leads to (links followed) and its content's digest."""
    if not os.path.lexists(path):
        return "absent"
    try:
        with open(path, "rb") as stream:
            return f"{os.path.realpath(path)}\0{cache.digest(stream.read())}"
    except OSError as error:
        return f"unreadable\0{error.errno}"


def _read_by(args, model) -> list[str]:
    """Every file the compilation of this command line read or looked for."""
    paths = [args.file] + ([args.set_file] if getattr(args, "set_file", None) else [])
    return paths + [p for p in model.looked_at if p not in paths]


def record(args, model, kernel: Kernel) -> None:
    """Keep the card of this command line's model (a model without a content key gets none)."""
    if not model.key:
        return
    try:
        library = cache.digest(kernel.path.read_bytes())
        folder = cache.private_cache() / "cards"
    except (OSError, PogError):
        return
    body = {"files": [[path, file_state(path)] for path in _read_by(args, model)],
            "library": [str(kernel.path), library], "names": list(model.inputs + tuple(model.params)),
            "bounds": {name: list(bound) for name, bound in model.value_bounds.items()},
            "kernel": {"name": kernel.name, "params": list(kernel.params), "inputs": list(kernel.inputs),
                       "n_energy": kernel.n_energy, "n_z": kernel.n_z, "columns": list(kernel.columns),
                       "nonlinear": kernel.nonlinear, "units": list(kernel.units)}}
    card = {"header": CARD_HEADER, "digest": _digest(body), "body": body}
    cache.put(folder, card_key(args), json.dumps(card, indent=1) + "\n")


def _digest(body: dict) -> str:
    return cache.digest(json.dumps(body, sort_keys=True).encode("utf-8", "surrogatepass"))


def find(args) -> tuple[Kernel, tuple[str, ...], dict[str, Bound]] | None:
    """The kernel, the signal names (inputs, then parameters) and their bounds of this command line's model, if
    its card holds: whole, every file as it was, the library as built and as the card describes it.  None
    otherwise (or when the cache is not private)."""
    try:
        root = cache.private_cache()
    except PogError:
        return None
    text = cache.read_small(root / "cards" / card_key(args))
    if text is None:
        return None
    try:
        card = json.loads(text)
        return _held(card, root)
    except (ValueError, KeyError, TypeError, AttributeError, IndexError):
        return None  # not a card this pogc wrote: a miss


def _held(card: dict, root: Path) -> tuple[Kernel, tuple[str, ...], dict[str, Bound]] | None:
    if card["header"] != CARD_HEADER or card["digest"] != _digest(card["body"]):
        return None
    body = card["body"]
    for path, state in body["files"]:
        if file_state(str(path)) != state:
            return None
    path, digest = Path(body["library"][0]), str(body["library"][1])
    if not path.resolve().is_relative_to(root.resolve()) or not cache.has_digest(path, digest):
        return None
    facts = body["kernel"]
    kernel = Kernel(str(facts["name"]), path, _names(facts["params"]), _names(facts["inputs"]),
                    int(facts["n_energy"]), int(facts["n_z"]), _names(facts["columns"]), bool(facts["nonlinear"]),
                    _names(facts["units"]))
    if not _as_built(kernel):
        return None
    bounds = {str(name): Bound(str(sign), float(factor), float(offset))
              for name, (sign, factor, offset) in body["bounds"].items()}
    return kernel, _names(body["names"]), bounds


def _as_built(kernel: Kernel) -> bool:
    """Whether the kernel's names and sizes are the ones its library declares."""
    facts = library_facts(kernel.path, kernel.name)
    if facts is None:
        return False
    (n_states, n_z, _, _, _), (z_names, inputs, params, outputs) = facts
    return (kernel.n_energy == n_states and kernel.n_z == n_z and kernel.inputs == inputs
            and kernel.params == params and kernel.columns == ("t", *z_names, *outputs, *CSV_BOOKS)
            and len(kernel.units) in (0, len(kernel.columns)))


def _names(items) -> tuple[str, ...]:
    if not isinstance(items, list) or not all(isinstance(item, str) for item in items):
        raise TypeError("not a list of names")
    return tuple(items)
