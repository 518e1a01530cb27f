// Starts `shoal lsp` for .shoal files (diagnostics, hover, go to
// definition, completion). Highlighting comes from the TextMate grammar
// alone and works without the server.
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const command = vscode.workspace.getConfiguration("shoal").get("path") || "shoal";
  const server = { command, args: ["lsp"] };
  client = new LanguageClient(
    "shoal",
    "Shoal",
    { run: server, debug: server },
    { documentSelector: [{ scheme: "file", language: "shoal" }, { scheme: "untitled", language: "shoal" }] }
  );
  context.subscriptions.push({ dispose: () => client && client.stop() });
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
