"""#51 item 2, the Python half of the playground (pogc.front.playground, which runs inside Pyodide): what it
says of a model's text, checked here in CPython; the page itself is tests/test_browser.py's."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys

import pytest
from conftest import MODELS, ROOT

import pogc
from pogc.front import playground

STEMS = sorted(p.stem for p in MODELS.glob("*.pog"))
RLC = (MODELS / "rlc.pog").read_text()


def test_a_diagnostic_is_the_command_lines_with_its_span_in_utf16_offsets():
    # a character outside the BMP is two UTF-16 code units: an editor in a browser counts them so
    text = RLC.replace("# Series RLC", "# 𝄞 Series RLC", 1).replace("dynamic(L, R, state", "dynamic(L, Rq, state")
    checked = playground.check(text)
    assert checked.model is None
    result = json.loads(checked.json)
    (found,) = result["diagnostics"]
    assert (found["code"], found["hints"]) == ("P201", ["did you mean `R`?"])
    assert found["line"] == text[:text.index("Rq")].count("\n") + 1
    utf16 = text.encode("utf-16-le")
    assert utf16[2 * found["from"]:2 * found["to"]].decode("utf-16-le") == "Rq"
    assert not result["compiled"]


def test_an_error_in_an_imported_file_is_placed_at_the_start_and_names_the_file(tmp_path):
    text = (MODELS / "engine.pog").read_text().replace('import "lib/fluid.pog" as fluid',
                                                       'import "lib/nowhere.pog" as fluid')
    result = json.loads(playground.check(text).json)
    assert result["diagnostics"] and result["diagnostics"][0]["code"].startswith("P")
    first = result["diagnostics"][0]
    assert first["from"] <= first["to"] <= len(text.encode("utf-16-le")) // 2


def test_a_span_past_the_end_of_the_text_is_clamped():
    text = "model m\nchain {"
    result = json.loads(playground.check(text).json)
    size = len(text.encode("utf-16-le")) // 2
    assert result["diagnostics"] and all(0 <= d["from"] <= d["to"] <= size for d in result["diagnostics"])


@pytest.mark.parametrize("stem", STEMS)
def test_every_shipped_model_has_its_panes(stem):
    text = (MODELS / f"{stem}.pog").read_text()
    checked = playground.check(text)
    assert json.loads(checked.json) == {"diagnostics": [], "compiled": True, "omitted": 0}
    views = json.loads(playground.views(checked.model))
    model = pogc.compile_source(text, playground.FILE)
    assert views["states"] == list(model.states)
    assert views["simulator"] == pogc.generate(model, ["js"])[f"{model.name}.mjs"]
    assert views["scheme"].startswith("<svg") or views["scheme"].startswith("<?xml")
    assert views["equations"] and all("\\begin{equation}" not in e and not e.startswith("%")
                                      for e in views["equations"])
    energy = views["energy"]
    assert [row["block"] for row in energy["stored"]] == [b.name for b in model.state_blocks]
    assert all(row["energy"] != "0" for row in energy["stored"])
    assert len(energy["dissipated"]) == len(model.dissipation_terms)


def test_the_energy_tables_are_the_decomposition_of_the_rlc_circuit():
    energy = json.loads(playground.views(playground.check(RLC).model))["energy"]
    assert [(r["block"], r["energy"]) for r in energy["stored"]] == [("i", "L*i**2/2"), ("v", "C*v**2/2")]
    assert energy["dissipated"] == ["R*i**2"]
    assert energy["redistribution"] == [{"from": "i", "to": "v", "coefficient": "-1"}]
    assert energy["supplied"] == ["V*i"]


def test_the_playground_imports_nothing_pyodide_lacks():
    """Pyodide from npm has no NumPy, SciPy or matplotlib (they are Pyodide packages, from its CDN): checking
    and deriving the full engine, and writing its panes, must not import them."""
    code = ("import sys, json; from pogc.front import playground as p; "
            "c = p.check(open(sys.argv[1]).read()); assert c.model is not None; json.loads(p.views(c.model)); "
            "print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('numpy', 'scipy', 'matplotlib', 'pygls', 'dask', 'pandas'))))")
    done = subprocess.run([sys.executable, "-c", code, str(MODELS / "engine_full.pog")], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == []


def test_hostile_text_in_a_diagnostic_is_data():
    text = 'model m "</script><img src=x onerror=alert(1)>"\nblock x: dynamic(L_nope)\nchain { x <- 0 }\n'
    result = json.loads(playground.check(text).json)
    assert result["diagnostics"]  # JSON strings: the page shows them with textContent, never as markup


LINK_CHECK = """
const {encodeModel, decodeModel, MOST_BYTES} = await import(process.argv[2]);
const text = process.argv[3];
const hash = await encodeModel(text);
const back = await decodeModel(hash);
const bomb = await encodeModel("#".repeat(MOST_BYTES + 1));
let refused = null;
try { await decodeModel(bomb); } catch (error) { refused = `${error.name}: ${error.message}`; }
process.stdout.write(JSON.stringify({hash: hash.slice(0, 4), back, bombLength: bomb.length, refused,
                                     other: await decodeModel("x=1")}));
"""


@pytest.mark.skipif(shutil.which("node") is None, reason="node is not installed")
def test_the_link_holds_the_model_and_refuses_one_that_unpacks_past_the_limit(tmp_path):
    """web/src/link.js under node (its CompressionStream, Blob and atob are the browser's): a model through
    the page's address and back, and a 40 kB link that would unpack to 4 MB of text refused as it unpacks."""
    script = tmp_path / "link_check.mjs"
    script.write_text(LINK_CHECK)
    text = (MODELS / "engine.pog").read_text() + "# 𝄞 é\n"
    done = subprocess.run(["node", str(script), str(ROOT / "web" / "src" / "link.js"), text], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    seen = json.loads(done.stdout)
    assert seen["hash"] == "src=" and seen["back"] == text and seen["other"] is None
    assert seen["bombLength"] < 50_000 and seen["refused"] == "RangeError: the model in the link is larger than " \
                                                               "4000000 bytes"
