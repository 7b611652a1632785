// The playground's page: the editor, the panes, the simulation. pogc itself runs in worker.js.
import {defaultKeymap, history, historyKeymap} from "@codemirror/commands";
import {lintGutter, setDiagnostics} from "@codemirror/lint";
import {EditorState} from "@codemirror/state";
import {EditorView, keymap, lineNumbers} from "@codemirror/view";
import katex from "katex";
import "katex/dist/katex.min.css";
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";

import {textMateHighlighting} from "./highlight.js";
import {decodeModel, encodeModel} from "./link.js";

const $ = (selector) => document.querySelector(selector);
const state = {examples: [], checkId: 0, shownId: 0, viewsId: 0, diagnostics: [], model: null, simulator: null,
               lastRun: null, ready: null, firstDiagnostics: null, timings: []};
window.playground = state; // what the browser test and a curious user read

function element(tag, attributes = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(attributes)) {
    if (key === "class") node.className = value;
    else node.setAttribute(key, value);
  }
  for (const child of children) node.append(child);
  return node;
}

// ---- the worker ---------------------------------------------------------------------------------

const worker = new Worker("worker.js");
const sent = new Map(); // check id -> time sent

worker.onmessage = (event) => {
  const message = event.data;
  if (message.kind === "ready") {
    state.ready = {seconds: message.seconds, python: message.python};
    $("#status").textContent = `pogc ready (Python ${message.python}, ${message.seconds.toFixed(1)} s)`;
  } else if (message.kind === "checked") {
    showDiagnostics(message.id, JSON.parse(message.result), message.milliseconds);
  } else if (message.kind === "views") {
    if (message.id === state.checkId) showViews(message.id, JSON.parse(message.result), message.milliseconds);
  } else if (message.kind === "failed") {
    $("#status").textContent = `internal error: ${message.message}`;
    $("#status").classList.add("failed");
  }
};

function requestCheck(text) {
  state.checkId += 1;
  sent.set(state.checkId, performance.now());
  worker.postMessage({kind: "check", id: state.checkId, text});
}

// ---- the editor ---------------------------------------------------------------------------------

// the pause in the typing after which the text is checked; `?debounce=0` (bench/playground_latency.py) checks
// every keystroke, as `pogc lsp` does
const pause = Number(new URLSearchParams(location.search).get("debounce") ?? 150);
let debounce = null;
const editor = new EditorView({
  parent: $("#editor"),
  state: EditorState.create({
    doc: "",
    extensions: [
      lineNumbers(), history(), keymap.of([...defaultKeymap, ...historyKeymap]), lintGutter(),
      textMateHighlighting("pog.tmLanguage.json", "onig.wasm"),
      EditorView.updateListener.of((update) => {
        if (!update.docChanged) return;
        clearTimeout(debounce);
        debounce = setTimeout(() => edited(update.state.doc.toString()), pause);
      }),
    ],
  }),
});
state.editor = editor;

function edited(text) {
  requestCheck(text);
  encodeModel(text).then((hash) => window.history.replaceState(null, "", `#${hash}`));
}

function setText(text) {
  editor.dispatch({changes: {from: 0, to: editor.state.doc.length, insert: text}});
}

// ---- diagnostics --------------------------------------------------------------------------------

function showDiagnostics(id, result, milliseconds) {
  if (id < state.shownId) return; // an older check arriving late
  state.shownId = id;
  state.diagnostics = result.diagnostics;
  const elapsed = performance.now() - (sent.get(id) ?? performance.now());
  state.timings.push({id, diagnostics: result.diagnostics.length, milliseconds: elapsed, python: milliseconds});
  if (state.firstDiagnostics === null) state.firstDiagnostics = performance.now();
  const length = editor.state.doc.length;
  const marks = result.diagnostics.map((d) => ({
    from: Math.min(d.from, length), to: Math.min(Math.max(d.to, d.from), length), severity: "error",
    source: "pogc", message: [`${d.code}: ${d.message}${d.label ? ` (${d.label})` : ""}`,
                              ...d.hints.map((h) => `help: ${h}`)].join("\n"),
  }));
  editor.dispatch(setDiagnostics(editor.state, marks));
  const list = $("#diagnostics");
  list.replaceChildren(...result.diagnostics.map((d) => element("li", {"data-code": d.code},
    element("a", {href: "#", class: "where"}, `${d.line}:${d.column}`), " ",
    element("strong", {}, d.code), ` ${d.message}`,
    ...d.hints.map((h) => element("div", {class: "hint"}, `help: ${h}`)),
    ...d.notes.map((n) => element("div", {class: "note"}, `${n.line}:${n.column}: ${n.message}`)))));
  list.querySelectorAll("a.where").forEach((link, k) => link.addEventListener("click", (event) => {
    event.preventDefault();
    const d = result.diagnostics[k];
    editor.dispatch({selection: {anchor: Math.min(d.from, length)}, scrollIntoView: true});
    editor.focus();
  }));
  const count = result.diagnostics.length;
  $("#diagnostics-count").textContent = count ? `${count}${result.omitted ? "+" : ""} error${count > 1 ? "s" : ""}`
    : (result.compiled ? "no errors" : "no errors (a library of subsystems)");
  $("#diagnostics-count").className = count ? "bad" : "good";
  $("#status").textContent = `checked in ${elapsed.toFixed(0)} ms`;
  document.body.classList.toggle("stale", count > 0);
}

// ---- the derived panes --------------------------------------------------------------------------

async function showViews(id, views, milliseconds) {
  $("#status").textContent += `; derived in ${milliseconds.toFixed(0)} ms`;
  const equations = $("#equations");
  equations.replaceChildren(...views.equations.map((latex) => {
    const display = element("div", {class: "equation"});
    try {
      katex.render(latex, display, {displayMode: true, throwOnError: true, maxSize: 20, maxExpand: 5000});
    } catch (error) {
      display.append(element("pre", {}, latex), element("div", {class: "note"}, String(error)));
    }
    return display;
  }));
  const blob = new Blob([views.scheme], {type: "image/svg+xml"});
  const image = $("#scheme img");
  if (image.src.startsWith("blob:")) URL.revokeObjectURL(image.src);
  image.src = URL.createObjectURL(blob); // an image: nothing in the SVG can run
  showEnergy(views.energy);
  await loadSimulator(views.simulator);
  state.model = views;
  state.viewsId = id;
}

function table(headings, rows) {
  return element("table", {}, element("thead", {}, element("tr", {}, ...headings.map((h) => element("th", {}, h)))),
    element("tbody", {}, ...rows.map((row) => element("tr", {}, ...row.map((cell) => element("td", {}, cell))))));
}

function showEnergy(energy) {
  $("#energy-tables").replaceChildren(
    element("h3", {}, "Stored: E = ½ xᵀ L x"),
    table(["block", "states", "energy", "unit of the state"],
          energy.stored.map((s) => [s.block, s.states.join(", "), s.energy, s.unit])),
    element("h3", {}, "Dissipated: −xᵀ Aₛ x, term by term"),
    energy.dissipated.length ? table(["power dissipated"], energy.dissipated.map((d) => [d]))
      : element("p", {}, "nothing dissipates"),
    element("h3", {}, "Redistributed: A_w, the skew-symmetric part"),
    energy.redistribution.length ? table(["between", "and", "A_w entry"],
      energy.redistribution.map((r) => [r.from, r.to, r.coefficient])) : element("p", {}, "no pairs"),
    element("h3", {}, "Supplied by the inputs and sources"),
    energy.supplied.length ? table(["power supplied"], energy.supplied.map((s) => [s]))
      : element("p", {}, "no inputs"));
}

// ---- the simulation -----------------------------------------------------------------------------

async function loadSimulator(source) {
  const url = URL.createObjectURL(new Blob([source], {type: "text/javascript"}));
  let loaded;
  try {
    loaded = await import(url);
  } finally {
    URL.revokeObjectURL(url);
  }
  buildControls(loaded);
  state.simulator = loaded;
  simulate();
}

function sliderRange(value, sign) {
  // positive quantities move on a log scale, a decade either way; others linearly, around their value
  if (value > 0 && (sign === "positive" || sign === "nonnegative")) {
    return {log: true, min: Math.log10(value) - 1, max: Math.log10(value) + 1};
  }
  const span = value === 0 ? 1 : 2 * Math.abs(value);
  return {log: false, min: (sign === "nonnegative" ? 0 : value - span), max: value + span};
}

function control(kind, name, value, unit, sign) {
  const range = sliderRange(value, sign);
  const slider = element("input", {type: "range", min: range.min, max: range.max, step: (range.max - range.min) / 200,
                                   "data-name": name, "data-kind": kind});
  const field = element("input", {type: "number", value: String(value), step: "any", "data-name": name,
                                  "data-kind": kind, class: "value"});
  slider.value = String(range.log ? Math.log10(value) : value);
  slider.addEventListener("input", () => {
    field.value = String(Number((range.log ? 10 ** Number(slider.value) : Number(slider.value)).toPrecision(4)));
    scheduleRun();
  });
  field.addEventListener("change", scheduleRun);
  return element("label", {class: "control"}, element("span", {class: "name"}, name), slider, field,
                 element("span", {class: "unit"}, unit || ""));
}

function buildControls(sim) {
  // an example opens with its own run; an edit keeps the run settings and every value still named
  const example = state.examples.find((e) => e.name === sim.MODEL && e.text === editor.state.doc.toString());
  if (example || state.simulator === null) {
    const settings = example ? example.run : {t_end: 1, dt: 1e-3, method: "adaptive"};
    $("#t-end").value = String(settings.t_end);
    $("#dt").value = String(settings.dt);
    $("#method").value = settings.method;
  }
  const kept = example ? {p: {}, u: {}} : {p: values("p"), u: values("u")};
  const start = (kind, name, value) => (name in kept[kind] ? kept[kind][name] : value);
  $("#inputs").replaceChildren(...sim.INPUTS.map((name, k) =>
    control("u", name, start("u", name, sim.INPUT_DEFAULTS[k]), "", "")));
  $("#params").replaceChildren(...sim.PARAMS.map((name, k) =>
    control("p", name, start("p", name, sim.PARAM_DEFAULTS[k]), sim.PARAM_UNITS[k], sim.PARAM_SIGNS[k])));
  if (!$("#plot-group").options.length) {
    $("#plot-group").replaceChildren(...["states", "outputs", "energy"].map((g) => element("option", {value: g}, g)));
  }
}

let runFrame = null;
function scheduleRun() {
  if (runFrame === null) runFrame = requestAnimationFrame(() => { runFrame = null; simulate(); });
}

function values(kind) {
  const found = {};
  document.querySelectorAll(`input.value[data-kind="${kind}"]`).forEach((field) => {
    found[field.dataset.name] = Number(field.value);
  });
  return found;
}

function simulate() {
  const sim = state.simulator;
  if (!sim) return;
  const tEnd = Number($("#t-end").value);
  const dt = Number($("#dt").value);
  const steps = Math.round(tEnd / dt);
  const every = Math.max(1, Math.round(steps / 2000));
  const start = performance.now();
  try {
    const result = sim.simulate({tEnd, dt, method: $("#method").value, p: values("p"), u: values("u"), every});
    state.lastRun = {...result, milliseconds: performance.now() - start, tEnd, dt, every,
                     method: $("#method").value, p: values("p"), u: values("u")};
    $("#run-status").textContent = `${result.rows.length} rows in ${state.lastRun.milliseconds.toFixed(0)} ms`;
    $("#run-status").className = "";
    plot(result);
    books(result);
  } catch (error) {
    state.lastRun = {error: String(error.message ?? error)};
    $("#run-status").textContent = state.lastRun.error;
    $("#run-status").className = "bad";
  }
}

let chart = null;
function plot(result) {
  const sim = state.simulator;
  const group = $("#plot-group").value || "states";
  const names = group === "states" ? sim.Z_NAMES : group === "outputs" ? sim.OUTPUTS : ["E", "W_in", "W_diss"];
  const shown = names.slice(0, 8).map((n) => result.columns.indexOf(n)).filter((k) => k >= 0);
  const data = [result.rows.map((r) => r[0]), ...shown.map((k) => result.rows.map((r) => r[k]))];
  const palette = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf"];
  const options = {
    width: Math.max(320, $("#plot").clientWidth - 8), height: 300,
    scales: {x: {time: false}},
    series: [{label: "t [s]"}, ...shown.map((k, i) => ({label: result.columns[k], stroke: palette[i], width: 1.5}))],
  };
  if (chart) chart.destroy();
  chart = new uPlot(options, data, $("#plot"));
}

function books(result) {
  const column = (name) => result.columns.indexOf(name);
  const first = result.rows[0];
  const last = result.rows[result.rows.length - 1];
  const [E, W_in, W_diss] = ["E", "W_in", "W_diss"].map(column);
  const residual = last[E] - first[E] - last[W_in] + last[W_diss];
  const scale = Math.max(Math.abs(first[E]), Math.abs(last[E]), Math.abs(last[W_in]), Math.abs(last[W_diss]), 1e-300);
  const fmt = (v) => v.toPrecision(6);
  $("#books").replaceChildren(table(["book", "value"], [
    ["stored at the start, E(0)", fmt(first[E])], ["stored at the end, E(T)", fmt(last[E])],
    ["supplied, W_in", fmt(last[W_in])], ["dissipated, W_diss", fmt(last[W_diss])],
    ["balance E(T) − E(0) − W_in + W_diss", `${fmt(residual)} (${(residual / scale).toExponential(1)} of the largest)`],
  ]));
}

// ---- examples, links ----------------------------------------------------------------------------

async function start() {
  state.examples = await (await fetch("examples.json")).json();
  const select = $("#examples");
  select.replaceChildren(element("option", {value: ""}, "examples…"),
                         ...state.examples.map((e) => element("option", {value: e.name}, e.name)));
  select.addEventListener("change", () => {
    const example = state.examples.find((e) => e.name === select.value);
    if (example) setText(example.text);
  });
  $("#run").addEventListener("click", simulate);
  $("#plot-group").addEventListener("change", () => state.lastRun && !state.lastRun.error && plot(state.lastRun));
  $("#copy-link").addEventListener("click", () => navigator.clipboard?.writeText(location.href));
  const fromLink = location.hash.length > 1 ? await decodeModel(location.hash.slice(1)).catch(() => null) : null;
  const rlc = state.examples.find((e) => e.name === "rlc") ?? state.examples[0];
  setText(fromLink ?? rlc.text);
}

start();
