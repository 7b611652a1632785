"""`pogc gen FILE... --target T -o DIR`: write the generated files of each model, all or none."""

from __future__ import annotations

import argparse
import glob
import os
from pathlib import Path

from pogc.front.commands.invocation import Invocation
from pogc.front.commands.options import add_overrides
from pogc.ground.diagnostics import Diagnostic, PogError, terminal_text
from pogc.ground.writer import remove_generated, stale_files, write_files
from pogc.targets import TARGETS, Files, all_target_names, target_names
from pogc.targets.chunks import is_obsolete_part
from pogc.targets.forked import generate_forked

EPILOG = ("examples:\n  pogc gen models/engine.pog --target all -o generated\n"
          "  pogc gen models/engine.pog --target c --target state-space -o out\n"
          "  pogc gen big.pog --target all --jobs 2 -o out\n"
          "  pogc gen models/*.pog --target all -o generated --check")


def description() -> str:
    """The targets as the registry has them (a target registered at run time is listed too)."""
    targets = "\n".join(f"  {name:<12} {target.summary}" for name, target in TARGETS.items())
    return ("Write the generated files of each model for one target, or all of them.\n\ntargets:\n" + targets
            + "\n  all          every target above but "
            + ", ".join(n for n in target_names() if n not in all_target_names()))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.description = description()
    parser.add_argument("files", nargs="+", metavar="FILE", help="model files")
    parser.add_argument("--target", choices=target_names() + ("all",), action="append",
                        help="what to generate (default: all); given more than once, each of them from one compile "
                             "(`--target c --target state-space`: a large model is compiled once, not twice)")
    parser.add_argument("-o", "--output", default="generated", metavar="DIR",
                        help="output directory (default: ./generated, relative to where pogc runs: in a project "
                             "that keeps its own generated/ there, pass -o; pogc never overwrites a file it did not "
                             "write)")
    parser.add_argument("-j", "--jobs", type=int, default=1, metavar="N",
                        help="render the targets in N processes forked from the one that compiled the model "
                             "(default 1; where the system cannot fork, 1): `--target all` of a large model in "
                             "about 0.6 of the time on two cores, each process holding its own copy of what it "
                             "reads of the model")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 and name the files that differ from what would be written")
    add_overrides(parser)


def run(args, invocation: Invocation) -> int:
    if args.jobs < 1:
        raise PogError([Diagnostic("P502", f"`--jobs {args.jobs}` is not a positive count", None,
                                   hints=("--jobs 2, or leave it out for one process",))])
    settings = invocation.overrides(args)
    files: Files = {}
    seen: dict[str, str] = {}
    for path in args.files:
        model = invocation.compile(path, settings)
        if model.name in seen:  # their files would have the same names: one would silently replace the other
            raise PogError([Diagnostic("P509", f"`{seen[model.name]}` and `{path}` both declare model "
                                               f"`{model.name}`", None,
                                       hints=("rename one model, or generate them into different `-o` "
                                              "directories",))])
        seen[model.name] = path
        files.update(generate_forked(model, tuple(args.target or ["all"]), args.jobs))
    directory = Path(args.output)
    obsolete = _obsolete_parts(files, directory)
    if args.check:
        stale = stale_files(files, directory) + [str(path) for path in obsolete]
        for path in stale:
            print(f"stale: {terminal_text(path)}")
        return 1 if stale else 0
    for path in write_files(files, directory):
        print(f"wrote {terminal_text(path)}")
    for path in remove_generated(obsolete):
        print(f"removed {terminal_text(path)} (no longer generated)")
    return 0


def _obsolete_parts(files: Files, directory: Path) -> list[Path]:
    """The part files of the C units being written that the directory holds and these files no longer have."""
    found = []
    for name in sorted(files):
        # os.path.isdir: a path the system cannot stat (a name too long) is no directory here; writing there
        # is what reports it (P505)
        if not name.endswith(".c") or not os.path.isdir((directory / name).parent):
            continue
        for path in sorted((directory / name).parent.glob(glob.escape(Path(name).name[:-2]) + "_part*.c")):
            relative = path.relative_to(directory).as_posix()
            try:
                head = path.read_bytes()[:4096].decode("utf-8", "replace")
            except OSError:
                continue
            if is_obsolete_part(relative, head, files):
                found.append(path)
    return found
