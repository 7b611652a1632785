// The playground's Python: Pyodide, pogc's wheel and its pure-Python dependencies, all from the built
// folder (nothing from a CDN). A classic worker, so that a long derivation never blocks the editor.
//
// Messages in:  {kind: "check", id, text}
// Messages out: {kind: "ready", seconds, python} once pogc is imported;
//               {kind: "checked", id, result, milliseconds}, then, when the text compiled,
//               {kind: "views", id, result, milliseconds};  {kind: "failed", id, message} on an internal error.
/* global importScripts, loadPyodide */

importScripts("pyodide/pyodide.js");

const started = performance.now();

async function install(pyodide) {
  const wheels = await (await fetch("wheels/index.json")).json();
  const folder = "/tmp/wheels";
  pyodide.FS.mkdirTree(folder);
  for (const wheel of wheels) {
    const bytes = new Uint8Array(await (await fetch(`wheels/${wheel}`)).arrayBuffer());
    pyodide.FS.writeFile(`${folder}/${wheel}`, bytes);
  }
  // A pure-Python wheel is a zip of its packages: unpacking it into site-packages installs it.
  pyodide.runPython(`
import pathlib, site, zipfile
target = site.getsitepackages()[0]
for wheel in sorted(pathlib.Path("${folder}").glob("*.whl")):
    with zipfile.ZipFile(wheel) as archive:
        archive.extractall(target)
`);
}

const ready = (async () => {
  const pyodide = await loadPyodide({indexURL: "pyodide/"});
  await install(pyodide);
  const playground = pyodide.pyimport("pogc.front.playground");
  const python = pyodide.runPython("import sys; sys.version.split()[0]");
  postMessage({kind: "ready", seconds: (performance.now() - started) / 1000, python});
  return playground;
})();

let pending = null; // the latest text not yet checked: keystrokes that arrive during a check coalesce
let busy = false;
// The panes (the derivation's LaTeX, the scheme, the simulator's code) take longer than a check: they are built
// once the typing pauses this long, so that a keystroke's diagnostics never wait behind the last one's panes.
const PANES_AFTER_MS = 300;
let wake = null; // ends the pause early: a new text has arrived
const pause = (ms) => new Promise((resolve) => {
  const timer = setTimeout(resolve, ms);
  wake = () => { clearTimeout(timer); resolve(); };
});

async function work() {
  busy = true;
  const playground = await ready;
  while (pending !== null) {
    const {id, text} = pending;
    pending = null;
    try {
      let start = performance.now();
      const checked = playground.check(text);
      postMessage({kind: "checked", id, result: checked.json, milliseconds: performance.now() - start});
      const model = checked.model;
      if (model !== undefined && model !== null) await pause(PANES_AFTER_MS);
      if (model !== undefined && model !== null && pending === null) {
        start = performance.now();
        const views = playground.views(model);
        postMessage({kind: "views", id, result: views, milliseconds: performance.now() - start});
      }
      if (model && model.destroy) model.destroy();
      checked.destroy();
    } catch (error) {
      postMessage({kind: "failed", id, message: String(error)});
    }
  }
  busy = false;
}

onmessage = (event) => {
  if (event.data.kind === "check") {
    pending = {id: event.data.id, text: event.data.text};
    if (wake) wake();
    if (!busy) work();
  }
};

ready.catch((error) => postMessage({kind: "failed", id: null, message: `Python did not start: ${error}`}));
