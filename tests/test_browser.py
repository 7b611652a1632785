"""#51 item 4: the playground and the interactive report in a real browser.

Debian's Chromium, driven by playwright-core from web/package.json with the system's browser (nothing is
downloaded), through web/test/browser.mjs.  The playground is built by web/build.py into the session's
temporary folder (its npm packages and wheels from the registries) and served by a static server on the
loopback; every other request is refused, so a page that reached for a CDN would fail here.  Screenshots are
kept in test-artifacts/browser/.  Skipped, with the reason, where Chromium, node or npm is missing, or where the
registries cannot be reached to build the playground.
"""

from __future__ import annotations

import fcntl
import functools
import http.server
import json
import os
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from conftest import MODELS

import pogc
from pogc.front.cli import main

ROOT = Path(__file__).resolve().parent.parent
WEB = ROOT / "web"
ARTEFACTS = ROOT / "test-artifacts" / "browser"
FETCH_FAILED = 3  # web/build.py's exit status when a registry could not be reached
CHROMIUM = next((shutil.which(n) for n in ("chromium", "chromium-browser") if shutil.which(n)), None)
NODE, NPM = shutil.which("node"), shutil.which("npm")

pytestmark = pytest.mark.skipif(
    CHROMIUM is None or NODE is None or NPM is None,
    reason="the browser test needs Chromium, node and npm (apt-get install chromium nodejs npm)")


@pytest.fixture(scope="session")
def built(tmp_path_factory) -> Path:
    """The playground, built once for the session (the parallel workers share it, under a lock)."""
    # under xdist each worker's folder is inside the session's own: their parent is this session's, and no other's
    base = tmp_path_factory.getbasetemp()
    shared = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    out = shared / "playground"
    with open(shared / "playground.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not (out / "index.html").exists():
            done = subprocess.run([sys.executable, str(WEB / "build.py"), "-o", str(out)], capture_output=True,
                                  text=True, timeout=900)
            if done.returncode == FETCH_FAILED:  # no registry here: nothing to build the page from
                pytest.skip(done.stderr.strip().splitlines()[-1])
            assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return out


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args) -> None:
        pass


@pytest.fixture(scope="session")
def served(built):
    handler = functools.partial(_QuietHandler, directory=str(built))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}/"
    server.shutdown()


def drive(*args: str) -> dict:
    ARTEFACTS.mkdir(parents=True, exist_ok=True)
    done = subprocess.run([NODE, str(WEB / "test" / "browser.mjs"), *args], capture_output=True, text=True,
                          timeout=600, env={**os.environ, "CHROMIUM": str(CHROMIUM)}, cwd=WEB)
    assert done.returncode == 0, done.stderr[-4000:]
    return json.loads(done.stdout)


def _worst(got: np.ndarray, wanted: np.ndarray) -> float:
    scale = np.ptp(wanted, axis=0)
    scale = np.where(scale > 0, scale, np.maximum(np.abs(wanted).max(axis=0), 1e-300))
    return float(np.max(np.abs(got - wanted) / scale))


def test_the_playground_checks_derives_draws_and_simulates_offline(served, tmp_path):
    text = (MODELS / "rlc.pog").read_text()
    broken = text.replace("dynamic(L, R, state", "dynamic(L, Rq, state")
    at = len(broken[:broken.index("Rq") + 2].encode("utf-16-le")) // 2
    scenario = {"broken": broken, "fix": {"at": at, "backspaces": 1},
                "run": {"t_end": 0.05, "dt": 1e-5, "method": "rk4"}}
    (tmp_path / "scenario.json").write_text(json.dumps(scenario))
    seen = drive("playground", served, str(tmp_path / "scenario.json"), str(ARTEFACTS))

    assert seen["blocked"] == [], "the page asked the network for something"
    assert seen["errors"] == [] and seen["console"] == []
    assert seen["loaded"]["python"]["python"].startswith("3.")
    # the error as the command line says it, at its span, listed and marked in the editor
    (diagnostic,) = seen["broken"]["diagnostics"]
    assert (diagnostic["code"], diagnostic["text"], diagnostic["hints"]) == ("P201", "Rq", ["did you mean `R`?"])
    assert seen["broken"]["listed"] == ["P201"] and seen["broken"]["marked"] == 1
    # fixed by a keystroke: the equations typeset, the scheme drawn, the energy tables filled, the text coloured
    fixed = seen["fixed"]
    assert fixed["diagnostics"] == 0 and fixed["text"] == text
    assert fixed["equations"] == 3 and fixed["katexErrors"] == 0
    assert fixed["scheme"]["width"] > 300 and fixed["scheme"]["height"] > 100
    assert fixed["energyRows"] == 2 + 1 + 1 + 1  # two stores, one resistance, one pair, one source
    assert fixed["colouredTokens"] > 20
    # the page's run is the C target's, to the last bits libm and V8 round apart
    run = seen["run"]
    assert run["error"] is None
    model = pogc.load(MODELS / "rlc.pog")
    c = pogc.simulate(model, "c", 0.05, 1e-5, "rk4", every=run["every"])
    rows = np.array(run["rows"], dtype=float)
    assert tuple(run["columns"]) == c.columns and rows.shape == c.data.shape
    assert np.ptp(c.data[:, 1]) > 0.01, "nothing moved"
    assert _worst(rows, c.data) < 1e-12
    # the slider moved R up from its default of 10 ohm, and the run followed
    assert seen["moved"]["p"]["R"] > 10 and seen["moved"]["last"] != run["rows"][-1]
    assert seen["link"].split("#")[1].startswith("src=") and seen["reopened"] == text


@pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler for the report's run")
def test_the_interactive_reports_slider_changes_its_plot_and_books(built, tmp_path):
    page = tmp_path / "rlc.html"
    code = main(["report", "models/rlc.pog", "--simulate", "--target", "c", "--t-end", "0.5", "--dt", "1e-4",
                      "--input", "V=pwl(0:0, 0.1:0, 0.1:1, 0.5:1)", "--interactive", "-o", str(page)])
    assert code == 0
    seen = drive("report", str(page), str(ARTEFACTS))
    assert seen["blocked"] == [] and seen["errors"] == [] and seen["console"] == []
    assert seen["name"] == "R" and seen["rows"] > 1000  # V is driven by the signal: its slider is disabled
    assert seen["before"]["points"] != seen["after"]["points"]
    assert seen["before"]["books"] != seen["after"]["books"]
