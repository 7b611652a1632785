"""Draws each subsystem of models/lib as a POG scheme: docs/library/NAME.svg.

    python docs/library/draw.py          # write the drawings
    python docs/library/draw.py --check  # exit 1 naming the drawings that are not current

Each subsystem is placed between a source and a load (the first wrapper that
compiles: an across or a through source, a resistive load and a store), so the
drawing shows it as it sits in a scheme, expanded into its blocks.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LIBRARY = ROOT / "models" / "lib"
OUT = Path(__file__).resolve().parent

WRAPPERS = [
    ("input S: across = 1", "block c: dynamic(1, 1, state = across)", "chain {{ S -> (1) x (2) c (3) <- 0 }}"),
    ("input S: through = 1", "block c: dynamic(1, 1)", "chain {{ S -> (1) x (2) c (3) <- 0 }}"),
    ("input S: across = 1", "block c: dynamic(1, 1, state = through)", "chain {{ S -> (1) x (2) c (3) <- 0 }}"),
    ("input S: through = 1", "block c: dynamic(1, 1, state = across)", "chain {{ S -> (1) x (2) c (3) <- 0 }}"),
]


def subsystems() -> list[tuple[Path, str]]:
    return [(path, name) for path in sorted(LIBRARY.glob("*.pog"))
            for name in re.findall(r"^subsystem (\w+)\(", path.read_text(), re.M)]


def drawings() -> dict[Path, str]:
    sys.path.insert(0, str(ROOT))
    import pogc
    from pogc.targets.scheme import draw_scheme

    found = {}
    for path, name in subsystems():
        for source, blocks, chain in WRAPPERS:
            text = (f'model {name} "the library\'s `{name}` between a source and a load"\n'
                    f'import "lib/{path.name}" as lib\n{source}\nblock x: lib.{name}()\n{blocks}\n'
                    + chain.format() + "\n")
            try:
                model = pogc.compile_source(text, f"models/{name}_example.pog")
            except pogc.PogError:
                continue
            found[OUT / f"{name}.svg"] = draw_scheme(model, "python docs/library/draw.py")
            break
        else:
            raise SystemExit(f"no wrapper compiles for `{name}` of {path.name}")
    return found


def main(argv: list[str]) -> int:
    stale = []
    for path, text in drawings().items():
        if "--check" in argv:
            if not path.exists() or path.read_text() != text:
                stale.append(path)
        else:
            path.write_text(text)
    for path in stale:
        print(f"stale: {path.relative_to(ROOT)}")
    return 1 if stale else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
