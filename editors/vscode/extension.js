// The VS Code client of `pslc lsp`: starts the server for PSL rule files (language
// id `psl-rules`) and their `*.schema.toml` declarations.
"use strict";

const vscode = require("vscode");
const { LanguageClient, TransportKind } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const config = vscode.workspace.getConfiguration("pslc");
  const command = config.get("path", "pslc");
  const serverOptions = {
    run: { command, args: ["lsp"], transport: TransportKind.stdio },
    debug: { command, args: ["lsp"], transport: TransportKind.stdio },
  };
  const clientOptions = {
    documentSelector: [
      { scheme: "file", language: "psl-rules" },
      { scheme: "untitled", language: "psl-rules" },
      { scheme: "file", pattern: "**/*.schema.toml" },
      { scheme: "file", pattern: "**/schema.toml" },
    ],
    initializationOptions: {
      debounceMs: config.get("debounceMs", 10),
      lineWidth: config.get("lineWidth", 100),
      maxDiagnostics: config.get("maxDiagnostics", 1000),
    },
    synchronize: {
      fileEvents: vscode.workspace.createFileSystemWatcher("**/{*.schema.toml,schema.toml,pslc.toml,pyproject.toml}"),
    },
  };
  client = new LanguageClient("pslc", "pslc (PSL rules)", serverOptions, clientOptions);
  context.subscriptions.push(
    vscode.commands.registerCommand("pslc.restartServer", () => client.restart())
  );
  return client.start().catch((err) => {
    vscode.window.showErrorMessage(
      `pslc: could not start \`${command} lsp\` (${err.message}). Install it with ` +
        '`pip install "pslc[lsp]"` or set `pslc.path`.'
    );
  });
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
