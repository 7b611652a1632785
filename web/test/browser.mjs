// Drives the playground and the interactive report in the system's Chromium (playwright-core, no browser
// download), with every request off 127.0.0.1 refused, as a user would use them; prints what it saw as JSON
// for tests/test_browser.py to judge.
//
//   node web/test/browser.mjs playground URL SCENARIO.json ARTEFACTS/
//   node web/test/browser.mjs report FILE.html ARTEFACTS/
//   node web/test/browser.mjs latency URL MODEL.pog MARKER ROUNDS   (bench/playground_latency.py)
import {readFileSync} from "node:fs";
import {chromium} from "playwright-core";

const CHROMIUM = process.env.CHROMIUM || "/usr/bin/chromium";
const [,, mode, target, ...rest] = process.argv;

async function open() {
  const browser = await chromium.launch({executablePath: CHROMIUM,
                                         args: ["--no-sandbox", "--disable-gpu", "--disable-background-networking"]});
  const context = await browser.newContext({viewport: {width: 1400, height: 1000}});
  const seen = {blocked: [], errors: [], console: []};
  // the network is blocked: only the static server on the loopback (and the page's own blob: URLs) answer
  await context.route("**/*", (route) => {
    const url = new URL(route.request().url());
    if (url.protocol === "file:" || url.hostname === "127.0.0.1") return route.continue();
    seen.blocked.push(url.href);
    return route.abort();
  });
  const page = await context.newPage();
  page.on("pageerror", (error) => seen.errors.push(error.message));
  page.on("console", (message) => { if (message.type() === "error") seen.console.push(message.text()); });
  return {browser, context, page, seen};
}

const wait = (page, predicate, argument, timeout = 180000) => page.waitForFunction(predicate, argument, {timeout});

async function replaceText(page, text) {
  await page.click(".cm-content");
  await page.keyboard.press("Control+A");
  await page.keyboard.insertText(text);
}

// the checks and views of the text now in the editor have arrived: `before` is the last check sent before the
// edit (the page sends one after a pause in the typing)
async function settled(page, before) {
  await wait(page, (earlier) => {
    const s = window.playground;
    return s.checkId > earlier && s.shownId === s.checkId && (s.diagnostics.length > 0 || s.viewsId === s.checkId);
  }, before);
}

const lastCheck = (page) => page.evaluate(() => window.playground.checkId);

async function playground(url, scenario, artefacts) {
  const {browser, context, page, seen} = await open();
  const started = Date.now();
  await page.goto(url);
  await wait(page, () => window.playground.ready !== null && window.playground.model !== null);
  const loaded = {seconds: (Date.now() - started) / 1000, python: await page.evaluate(() => window.playground.ready)};
  await page.screenshot({path: `${artefacts}/1-loaded.png`});

  let before = await lastCheck(page);
  await replaceText(page, scenario.broken);
  await settled(page, before);
  const broken = await page.evaluate(() => {
    const s = window.playground;
    return {diagnostics: s.diagnostics.map((d) => ({...d, text: s.editor.state.sliceDoc(d.from, d.to)})),
            listed: [...document.querySelectorAll("#diagnostics li")].map((li) => li.dataset.code),
            marked: document.querySelectorAll(".cm-lintRange-error").length,
            count: document.querySelector("#diagnostics-count").textContent};
  });
  await page.screenshot({path: `${artefacts}/2-diagnostic.png`});

  // the fix, typed: the cursor after the wrong text, and Backspace as often as it is long
  await page.evaluate((at) => {
    const s = window.playground;
    s.editor.dispatch({selection: {anchor: at}});
    s.editor.focus();
  }, scenario.fix.at);
  before = await lastCheck(page);
  for (let k = 0; k < scenario.fix.backspaces; k++) await page.keyboard.press("Backspace");
  if (scenario.fix.type) await page.keyboard.type(scenario.fix.type);
  await settled(page, before);
  const fixed = await page.evaluate(() => {
    const image = document.querySelector("#scheme img");
    return {diagnostics: window.playground.diagnostics.length, text: window.playground.editor.state.doc.toString(),
            equations: document.querySelectorAll("#equations .katex-display").length,
            katexErrors: document.querySelectorAll("#equations .katex-error, #equations pre").length,
            scheme: {width: image.naturalWidth, height: image.naturalHeight},
            energyRows: document.querySelectorAll("#energy-tables tbody tr").length,
            colouredTokens: document.querySelectorAll(".cm-content [class^='tm-']").length};
  });
  await page.screenshot({path: `${artefacts}/3-fixed.png`, fullPage: true});

  // the run the scenario asks for, with the button, as a user starts it
  await page.fill("#t-end", String(scenario.run.t_end));
  await page.fill("#dt", String(scenario.run.dt));
  await page.selectOption("#method", scenario.run.method);
  await page.evaluate(() => { window.playground.lastRun = null; });
  await page.click("#run");
  await wait(page, () => window.playground.lastRun !== null);
  const run = await page.evaluate(() => {
    const r = window.playground.lastRun;
    return {columns: r.columns, rows: r.rows && r.rows.map((row) => Array.from(row)), every: r.every,
            error: r.error ?? null};
  });

  // a parameter's slider, moved with the keyboard: the run follows
  const slider = page.locator("#params input[type=range]").first();
  await slider.focus();
  await page.evaluate(() => { window.playground.lastRun = null; });
  for (let k = 0; k < 10; k++) await page.keyboard.press("ArrowRight");
  await wait(page, () => window.playground.lastRun !== null);
  await page.waitForTimeout(200); // the last keystroke's run
  const moved = await page.evaluate(() => {
    const r = window.playground.lastRun;
    return {p: r.p, last: Array.from(r.rows[r.rows.length - 1])};
  });
  await page.screenshot({path: `${artefacts}/4-simulated.png`, fullPage: true});

  // the page's address holds the model: a second page opened on it shows the same text
  const link = page.url();
  // (the text is in the editor before Python has started: no need to wait for it)
  const second = await context.newPage();
  await second.goto(link);
  await wait(second, () => window.playground.editor.state.doc.length > 0);
  const reopened = await second.evaluate(() => window.playground.editor.state.doc.toString());

  await browser.close();
  return {loaded, broken, fixed, run, moved, link: link.slice(0, 80), reopened, ...seen};
}

async function report(file, artefacts) {
  const {browser, page, seen} = await open();
  await page.goto(`file://${file}`);
  await wait(page, () => window.pogcRun !== undefined, null, 60000);
  const points = () => page.getAttribute("#try-plot polyline", "points");
  const before = {points: await points(), books: await page.textContent("#try-books")};
  await page.locator("#interactive").scrollIntoViewIfNeeded();
  await page.screenshot({path: `${artefacts}/report-before.png`});
  const slider = page.locator("#try-controls input[type=range]:not([disabled])").first();
  const name = await page.locator("#try-controls input[type=range]:not([disabled]) ~ input").first()
    .getAttribute("data-name");
  await slider.focus();
  for (let k = 0; k < 20; k++) await page.keyboard.press("ArrowRight");
  await page.waitForTimeout(300);
  const after = {points: await points(), books: await page.textContent("#try-books")};
  await page.screenshot({path: `${artefacts}/report-after.png`});
  const rows = await page.evaluate(() => window.pogcRun.rows.length);
  await browser.close();
  return {name, rows, before, after, ...seen};
}

// load to the first diagnostic; then keystrokes to their diagnostics, each a new value of one parameter as
// bench/lsp_latency.py's edits are (a digit typed after `marker`, then removed)
async function latency(url, model, marker, rounds) {
  const {browser, page, seen} = await open();
  const started = Date.now();
  await page.goto(url);
  await wait(page, () => window.playground.firstDiagnostics !== null);
  const firstDiagnostic = (Date.now() - started) / 1000;
  const before = await lastCheck(page);
  await replaceText(page, model);
  await settled(page, before);
  const at = model.indexOf(marker) + marker.length;
  await page.evaluate((offset) => window.playground.editor.dispatch({selection: {anchor: offset}}), at);
  const times = [];
  for (let k = 0; k < rounds; k++) {
    const sent = await lastCheck(page);
    const start = Date.now();
    if (k % 2 === 0) await page.keyboard.type("1");
    else await page.keyboard.press("Backspace");
    await wait(page, (id) => window.playground.shownId > id, sent);
    times.push(Date.now() - start);
  }
  const diagnostics = await page.evaluate(() => window.playground.diagnostics.length);
  const python = await page.evaluate((n) => window.playground.timings.slice(-n).map((t) => t.python), rounds);
  await browser.close();
  return {firstDiagnostic, keystrokes: times, python, diagnostics, ...seen};
}

let result;
if (mode === "playground") {
  result = await playground(target, JSON.parse(readFileSync(rest[0], "utf8")), rest[1]);
} else if (mode === "report") {
  result = await report(target, rest[0]);
} else if (mode === "latency") {
  result = await latency(target, readFileSync(rest[0], "utf8"), rest[1], Number(rest[2] || 10));
} else {
  throw new Error(`unknown mode ${mode}: playground, report or latency`);
}
process.stdout.write(JSON.stringify(result));
