// The POG extension's client: it starts `pogc lsp` (the command is the setting
// `pogc.command`) for every .pog file; everything else is the server's.
"use strict";
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const [command, ...args] = vscode.workspace.getConfiguration("pogc").get("command", ["pogc", "lsp"]);
  client = new LanguageClient(
    "pogc",
    "pogc language server",
    { command, args },
    { documentSelector: [{ scheme: "file", language: "pog" }] },
  );
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
