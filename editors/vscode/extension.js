// The rlang extension's client: starts `rlang lsp` (the setting rlang.server.command) for .rl files.
"use strict";
const vscode = require("vscode");
const { LanguageClient, TransportKind } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const [command, ...args] = vscode.workspace.getConfiguration("rlang").get("server.command", ["rlang", "lsp"]);
  const server = { command, args, transport: TransportKind.stdio };
  client = new LanguageClient("rlang", "rlang language server", { run: server, debug: server },
                              { documentSelector: [{ scheme: "file", language: "rlang" },
                                                   { scheme: "untitled", language: "rlang" }] });
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
