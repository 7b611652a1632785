"""Build the pogc playground into a static folder: `python web/build.py [-o web/dist]`.

Everything the page loads is put in the folder, so that it runs with no network
and no server code (any static file server will do, `python -m http.server`):

* the page's JavaScript, bundled by esbuild from web/src with CodeMirror,
  KaTeX, uPlot, vscode-textmate and vscode-oniguruma (all from npm, at the
  versions web/package-lock.json pins; `npm ci` installs them);
* Pyodide's runtime, from its npm package;
* the wheels pogc runs on in the browser: pogc's own, built from this checkout,
  and its pure-Python dependencies at the versions below, from PyPI
  (MarkupSafe publishes no pure wheel, so its pure fallback is built from its
  source archive with no C compiler);
* the project's TextMate grammar, the shipped models as examples.

The build needs node, npm and pip, and the npm and PyPI registries (or their
caches); the built folder needs neither.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

WEB = Path(__file__).resolve().parent
ROOT = WEB.parent

# What pogc's check, derivation and code generation import, pure Python all (numpy and scipy are not among
# them), pinned so that a build is repeatable.
WHEELS = ["sympy==1.14.0", "mpmath==1.3.0", "lark==1.3.1", "jinja2==3.1.6", "pint==0.25.3", "flexcache==0.3",
          "flexparser==0.4", "platformdirs==4.16.0", "typing_extensions==4.16.0"]
BUILT_FROM_SOURCE = ["markupsafe==3.0.2"]

PYODIDE_FILES = ["pyodide.js", "pyodide.asm.js", "pyodide.asm.wasm", "python_stdlib.zip", "pyodide-lock.json"]

# The run each example opens with: the horizon, step and method of the README's and the docs' commands where
# there is one (rlc, dc_motor, duffing, engine; engine_full's first 0.2 s of its 2 s), short runs that show
# the model move otherwise.
EXAMPLE_RUNS = {
    "rlc": {"t_end": 0.5, "dt": 1e-4, "method": "rk4"},
    "msd": {"t_end": 10, "dt": 1e-3, "method": "rk4"},
    "dc_motor": {"t_end": 0.1, "dt": 1e-4, "method": "rk4"},
    "duffing": {"t_end": 20, "dt": 0.01, "method": "gradient"},
    "pendulum": {"t_end": 10, "dt": 1e-3, "method": "rk4"},
    "engine": {"t_end": 1, "dt": 1e-5, "method": "midpoint"},
    "engine_full": {"t_end": 0.2, "dt": 2e-5, "method": "rk4"},
}
DEFAULT_RUN = {"t_end": 1, "dt": 1e-3, "method": "adaptive"}


FETCH_FAILED = 3  # the exit status when a registry could not be reached (the browser test skips on it)


def run(command: list[str], cwd: Path = ROOT, env: dict | None = None) -> None:
    print("+", " ".join(command), flush=True)
    subprocess.run(command, cwd=cwd, check=True, env=env)


def fetch(command: list[str], cwd: Path = ROOT, env: dict | None = None) -> None:
    """A step that downloads from the npm registry or PyPI: its failure is said as such."""
    try:
        run(command, cwd, env)
    except subprocess.CalledProcessError:
        print(f"could not fetch packages: `{' '.join(command)}` failed (is the registry reachable?)",
              file=sys.stderr)
        raise SystemExit(FETCH_FAILED) from None


def node_packages() -> None:
    """npm ci when web/node_modules is missing or older than the lock file."""
    marker = WEB / "node_modules" / ".package-lock.json"
    if not marker.exists() or marker.stat().st_mtime < (WEB / "package-lock.json").stat().st_mtime:
        fetch(["npm", "ci", "--no-audit", "--no-fund"], cwd=WEB)


def bundle(out: Path) -> None:
    esbuild = str(WEB / "node_modules" / ".bin" / "esbuild")
    common = ["--bundle", "--minify", "--legal-comments=external", "--log-level=warning"]
    run([esbuild, "src/main.js", "--format=esm", f"--outfile={out / 'main.js'}",
         "--loader:.woff2=file", "--loader:.woff=file", "--loader:.ttf=file", "--asset-names=fonts/[name]",
         *common], cwd=WEB)
    run([esbuild, "src/worker.js", "--format=iife", f"--outfile={out / 'worker.js'}", *common], cwd=WEB)


def wheels(out: Path) -> list[str]:
    folder = out / "wheels"
    folder.mkdir()
    pip = [sys.executable, "-m", "pip", "--disable-pip-version-check", "--quiet"]
    fetch([*pip, "download", "--no-deps", "--only-binary", ":all:", "-d", str(folder), *WHEELS])
    no_compiler = {**os.environ, "CC": "/bin/false", "CXX": "/bin/false"}
    fetch([*pip, "wheel", "--no-deps", "--no-binary", ":all:", "-w", str(folder), *BUILT_FROM_SOURCE],
          env=no_compiler)
    with tempfile.TemporaryDirectory() as scratch:  # pogc's wheel (its build backend from PyPI) from the checkout
        fetch([*pip, "wheel", "--no-deps", "-w", str(folder), str(ROOT)], cwd=Path(scratch))
    built = sorted(p.name for p in folder.glob("*.whl"))
    impure = [name for name in built if not name.endswith("-none-any.whl")]
    if impure:
        raise SystemExit(f"not pure-Python wheels, which Pyodide cannot load from PyPI: {', '.join(impure)}")
    (folder / "index.json").write_text(json.dumps(built))
    return built


def examples(out: Path) -> None:
    models = sorted((ROOT / "models").glob("*.pog"))
    records = [{"name": p.stem, "text": p.read_text(encoding="utf-8"), "run": EXAMPLE_RUNS.get(p.stem, DEFAULT_RUN)}
               for p in models]
    (out / "examples.json").write_text(json.dumps(records))


def build(out: Path) -> None:
    node_packages()
    staging = out.with_name(out.name + ".partial")
    shutil.rmtree(staging, ignore_errors=True)
    staging.mkdir(parents=True)
    bundle(staging)
    (staging / "pyodide").mkdir()
    for name in PYODIDE_FILES:
        shutil.copy2(WEB / "node_modules" / "pyodide" / name, staging / "pyodide" / name)
    shutil.copy2(WEB / "node_modules" / "vscode-oniguruma" / "release" / "onig.wasm", staging / "onig.wasm")
    shutil.copy2(ROOT / "editors" / "vscode" / "syntaxes" / "pog.tmLanguage.json", staging / "pog.tmLanguage.json")
    for name in ("index.html", "style.css"):
        shutil.copy2(WEB / name, staging / name)
    built = wheels(staging)
    examples(staging)
    # the folder is replaced whole: a failed build leaves the last good one
    shutil.rmtree(out, ignore_errors=True)
    staging.rename(out)
    print(f"built {out} ({len(built)} wheels); serve it with: python -m http.server --directory {out}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("-o", "--out", type=Path, default=WEB / "dist", help="the folder to build (replaced)")
    build(parser.parse_args().out.resolve())


if __name__ == "__main__":
    main()
