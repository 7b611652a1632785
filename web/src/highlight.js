// Colours from the project's own TextMate grammar (editors/vscode/syntaxes/pog.tmLanguage.json, the one the
// VS Code extension uses), run by vscode-textmate on the Oniguruma regular expressions it is written in.
import {Decoration, ViewPlugin} from "@codemirror/view";
import {RangeSetBuilder, StateEffect} from "@codemirror/state";
import {loadWASM, OnigScanner, OnigString} from "vscode-oniguruma";
import {INITIAL, Registry, parseRawGrammar} from "vscode-textmate";

const refresh = StateEffect.define();
const marks = new Map(); // class name -> decoration

// The class of a token is its innermost scope's first two parts: `keyword.operator.arrow.pog` -> tm-keyword-operator.
function tokenClass(scopes) {
  const scope = scopes[scopes.length - 1];
  if (scope === "source.pog") return null;
  const name = `tm-${scope.split(".").slice(0, 2).join("-")}`;
  if (!marks.has(name)) marks.set(name, Decoration.mark({class: name}));
  return marks.get(name);
}

async function loadGrammar(grammarUrl, wasmUrl) {
  await loadWASM(await (await fetch(wasmUrl)).arrayBuffer());
  const text = await (await fetch(grammarUrl)).text();
  const registry = new Registry({
    onigLib: Promise.resolve({createOnigScanner: (p) => new OnigScanner(p), createOnigString: (s) => new OnigString(s)}),
    loadGrammar: async () => parseRawGrammar(text, "pog.tmLanguage.json"),
  });
  return registry.loadGrammar("source.pog");
}

function decorate(view, grammar) {
  const builder = new RangeSetBuilder();
  let stack = INITIAL;
  const doc = view.state.doc;
  for (let number = 1; number <= doc.lines; number++) {
    const line = doc.line(number);
    const result = grammar.tokenizeLine(line.text, stack, 50);
    for (const token of result.tokens) {
      const mark = tokenClass(token.scopes);
      const end = Math.min(token.endIndex, line.length);
      if (mark && end > token.startIndex) builder.add(line.from + token.startIndex, line.from + end, mark);
    }
    stack = result.ruleStack;
  }
  return builder.finish();
}

export function textMateHighlighting(grammarUrl, wasmUrl) {
  let grammar = null;
  const loading = loadGrammar(grammarUrl, wasmUrl);
  return ViewPlugin.fromClass(class {
    constructor(view) {
      this.decorations = Decoration.none;
      loading.then((loaded) => {
        grammar = loaded;
        view.dispatch({effects: refresh.of(null)});
      });
    }

    update(update) {
      const refreshed = update.transactions.some((t) => t.effects.some((e) => e.is(refresh)));
      if (grammar && (update.docChanged || refreshed)) this.decorations = decorate(update.view, grammar);
    }
  }, {decorations: (plugin) => plugin.decorations});
}
