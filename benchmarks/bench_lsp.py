"""Language-server latency (issue 18): from a change to its diagnostics.

    python benchmarks/bench_lsp.py [--edits N] [--rules N] [--json]

Two measurements, for the paper's rule file (rules/street/paper.psl, with its
schema) and for a generated 10,000-rule file (benchmarks/gen_rules.py, with a
schema declaring its predicates):

* in process: what the server's worker does after a change (parse, resolve, lint,
  convert to protocol diagnostics), median and worst of ``--edits`` edits;
* end to end: ``pslc lsp`` started as a subprocess and driven over stdio by
  pygls's client: the time from sending ``textDocument/didChange`` to receiving
  the ``publishDiagnostics`` of that version, with the default debounce (10 ms)
  (and with ``debounceMs = 0``: ``--no-debounce-run``), and the server process's
  CPU time for the change (Linux), which a loaded machine inflates less than wall time.

and for the large file, requests after a change (``--requests``): once the change's
diagnostics have arrived, a hover on the rule just edited (the first request after
the change), then the semantic tokens of the 60 lines around it and a go to
definition; their latencies and the server's CPU time for the three.

Targets: paper.psl <= 50 ms after a change; 10,000 rules <= 1 s. Each edit
changes one weight (so every edit gives new text and the same diagnostics).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from gen_rules import generate, schema_dict


def _schema_toml() -> str:
    out = []
    for name, (arity, is_open) in schema_dict().items():
        out.append(f"[predicates.{name}]\narity = {arity}\nopen = {'true' if is_open else 'false'}\n")
    return "\n".join(out)


def _files(rules: int) -> tuple[Path, dict[str, Path]]:
    folder = Path(tempfile.mkdtemp(prefix="pslc-bench-lsp-"))
    (folder / "paper").mkdir()
    (folder / "big").mkdir()
    for name in ("paper.psl", "paper.schema.toml"):
        shutil.copy(ROOT / "rules" / "street" / name, folder / "paper" / name)
    (folder / "big" / "big.psl").write_text(generate(rules), encoding="utf-8")
    (folder / "big" / "big.schema.toml").write_text(_schema_toml(), encoding="utf-8")
    return folder, {"paper.psl": folder / "paper" / "paper.psl",
                    f"{rules:,} rules": folder / "big" / "big.psl"}


def _edit(text: str, i: int) -> str:
    """Edit number ``i`` of the previous text: a space typed after the colon of a rule at
    a different place each time (so every edit is one local change that gives a new text
    of a new length and the same diagnostics, with every later rule moved)."""
    at = _edit_at(text, i)
    return text[:at] + " " + text[at:]


def _edit_at(text: str, i: int) -> int:
    at = text.find(":", int(len(text) * ((0.37 * (i + 1)) % 1.0)))
    return (text.index(":") if at < 0 else at) + 1


def in_process(path: Path, edits: int) -> dict:
    from pslc.lsp.server import PslServer

    server = PslServer()
    state = server.state
    uri = path.as_uri()
    text = path.read_text(encoding="utf-8")
    doc = state.open(uri, text, 1, "psl-rules")
    server._compute(doc)  # the first analysis of a session builds the parser and caches
    times, cpu = [], []
    n_diags = 0
    for i in range(edits):
        text = _edit(text, i)
        doc = state.open(uri, text, i + 2, "psl-rules")
        c0, t0 = time.process_time(), time.perf_counter()
        result = server._compute(doc)
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
        n_diags = len(result[uri])
    found = state.analyse(doc).diagnostics  # (from scratch: the count of all diagnostics)
    return {"median": statistics.median(times), "max": max(times), "diagnostics": n_diags,
            "cpu_median": statistics.median(cpu), "all": len(found),
            "incremental": uri in state.incremental}


class _Session:
    """A `pslc lsp` server over stdio with ``path`` open: the client, the time each
    version's diagnostics arrived (``got``) and how many there were (``counts``)."""

    def __init__(self, path: Path):
        from pygls.lsp.client import LanguageClient

        self.path, self.uri = path, path.as_uri()
        self.client = LanguageClient("bench", "1")
        self.got: dict[int, float] = {}
        self.counts: dict[int, int] = {}
        self.text = path.read_text(encoding="utf-8")
        self.t_start = 0.0

    async def open(self, options: dict | None = None) -> None:
        from lsprotocol import types as lsp

        @self.client.feature(lsp.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
        def _published(params: lsp.PublishDiagnosticsParams):
            if params.uri == self.uri and params.version is not None:
                self.got.setdefault(params.version, time.perf_counter())
                self.counts[params.version] = len(params.diagnostics)

        env = dict(os.environ)
        env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
        self.t_start = time.perf_counter()
        await self.client.start_io(sys.executable, "-m", "pslc", "lsp", env=env)
        await self.client.initialize_async(lsp.InitializeParams(
            capabilities=lsp.ClientCapabilities(), root_uri=self.path.parent.as_uri(),
            initialization_options=options or {}))
        self.client.initialized(lsp.InitializedParams())
        self.client.text_document_did_open(lsp.DidOpenTextDocumentParams(
            lsp.TextDocumentItem(uri=self.uri, language_id="psl-rules", version=1, text=self.text)))

    async def wait(self, version: int) -> float:
        """When the diagnostics of ``version`` arrived."""
        while version not in self.got:
            await asyncio.sleep(0.0005)
        return self.got[version]

    @property
    def pid(self) -> int | None:
        server = getattr(self.client, "_server", None)
        return server.pid if server is not None else None


async def _end_to_end(path: Path, edits: int, debounce: int | None) -> dict:
    from lsprotocol import types as lsp

    session = _Session(path)
    await session.open(None if debounce is None else {"debounceMs": debounce})
    client, uri, text, wait, counts = session.client, session.uri, session.text, session.wait, session.counts
    first = await wait(1) - session.t_start
    pid = session.pid
    times, cpu = [], []
    for i in range(edits):
        version = i + 2
        await asyncio.sleep(0.05)  # a pause between keystrokes: each edit is measured alone
        c0 = _cpu_of(pid)
        new, at = _edit(text, i), _edit_at(text, i)
        line = text.count("\n", 0, at)
        pos = lsp.Position(line, at - (text.rfind("\n", 0, at) + 1))  # (the texts are ASCII)
        text = new
        sent = time.perf_counter()
        client.text_document_did_change(lsp.DidChangeTextDocumentParams(  # incremental sync
            lsp.VersionedTextDocumentIdentifier(uri=uri, version=version),
            [lsp.TextDocumentContentChangePartial(range=lsp.Range(pos, pos), text=" ")]))
        times.append(await wait(version) - sent)
        c1 = _cpu_of(pid)
        if c0 is not None and c1 is not None:
            cpu.append(c1 - c0)
    await client.shutdown_async(None)
    client.exit(None)
    await client.stop()
    return {"median": statistics.median(times), "max": max(times), "first": first,
            "diagnostics": counts[edits + 1], "cpu_median": statistics.median(cpu) if cpu else None}


async def _requests(path: Path, edits: int) -> dict:
    """Over stdio: per change, once its diagnostics are in, hover / tokens / definition."""
    from lsprotocol import types as lsp

    session = _Session(path)
    await session.open()
    client, uri, text, wait = session.client, session.uri, session.text, session.wait
    doc = lsp.TextDocumentIdentifier(uri=uri)
    await wait(1)
    pid = session.pid
    out: dict[str, list[float]] = {"hover": [], "tokens": [], "definition": [], "cpu": []}
    for i in range(edits):
        version = i + 2
        await asyncio.sleep(0.05)
        new, at = _edit(text, i), _edit_at(text, i)
        line = text.count("\n", 0, at)
        pos = lsp.Position(line, at - (text.rfind("\n", 0, at) + 1))
        text = new
        client.text_document_did_change(lsp.DidChangeTextDocumentParams(
            lsp.VersionedTextDocumentIdentifier(uri=uri, version=version),
            [lsp.TextDocumentContentChangePartial(range=lsp.Range(pos, pos), text=" ")]))
        await wait(version)
        name = lsp.Position(line, pos.character + 2)  # (the rule's first atom, about)
        c0, t0 = _cpu_of(pid), time.perf_counter()
        await client.text_document_hover_async(lsp.HoverParams(doc, name))
        t1 = time.perf_counter()
        await client.text_document_semantic_tokens_range_async(lsp.SemanticTokensRangeParams(
            doc, lsp.Range(lsp.Position(max(0, line - 30), 0), lsp.Position(line + 30, 0))))
        t2 = time.perf_counter()
        await client.text_document_definition_async(lsp.DefinitionParams(doc, name))
        t3 = time.perf_counter()
        c1 = _cpu_of(pid)
        out["hover"].append(t1 - t0)
        out["tokens"].append(t2 - t1)
        out["definition"].append(t3 - t2)
        if c0 is not None and c1 is not None:
            out["cpu"].append(c1 - c0)
    await client.shutdown_async(None)
    client.exit(None)
    await client.stop()
    return {k: (statistics.median(v), max(v)) if v else None for k, v in out.items()}


def _cpu_of(pid: int | None) -> float | None:
    """User + system CPU seconds of a process so far (Linux ``/proc``), else ``None``."""
    if pid is None:
        return None
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--edits", type=int, default=20)
    ap.add_argument("--rules", type=int, default=10_000)
    ap.add_argument("--only", choices=["paper", "big"], help="measure one of the two files")
    ap.add_argument("--no-debounce-run", action="store_true",
                    help="also measure over stdio with debounceMs = 0")
    ap.add_argument("--requests", action="store_true",
                    help="also measure hover, semantic tokens and definition after each change "
                         "(the large file)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    folder, files = _files(args.rules)
    if args.only:
        files = {k: v for k, v in files.items() if ("paper" in k) == (args.only == "paper")}
    out: dict[str, dict] = {}
    try:
        for label, path in files.items():
            edits = args.edits if "paper" in label else max(3, args.edits // 4)
            out[label] = {
                "in_process": in_process(path, edits),
                "stdio_default": asyncio.run(_end_to_end(path, edits, None)),
                "stdio_no_debounce": asyncio.run(_end_to_end(path, edits, 0))
                if args.no_debounce_run else None,
                "requests": asyncio.run(_requests(path, edits))
                if args.requests and "paper" not in label else None,
                "edits": edits,
            }
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"change -> diagnostics, seconds (median / worst of the edits); "
          f"load average {load:.1f} on {os.cpu_count()} cores")
    for label, r in out.items():
        target = 0.05 if "paper" in label else 1.0
        ip, sd, s0 = r["in_process"], r["stdio_default"], r["stdio_no_debounce"]
        print(f"{label}  ({r['edits']} edits, {ip['diagnostics']} diagnostics published; "
              f"target <= {target:g} s)")
        how = "incremental" if ip["incremental"] else "from scratch"
        print(f"  analysis in the server ({how:12s}) {ip['median']:.4f} / {ip['max']:.4f}"
              f"   (cpu {ip['cpu_median']:.4f}; {ip['all']} diagnostics found)")
        server_cpu = f"   (server cpu {sd['cpu_median']:.4f})" if sd["cpu_median"] is not None else ""
        print(f"  over stdio, debounce 10 ms        {sd['median']:.4f} / {sd['max']:.4f}{server_cpu}")
        if s0 is not None:
            print(f"  over stdio, no debounce           {s0['median']:.4f} / {s0['max']:.4f}")
        print(f"  start + open -> first diagnostics {sd['first']:.3f}")
        rq = r["requests"]
        if rq is not None:
            print("  requests after each change (median / worst): "
                  + ", ".join(f"{k} {rq[k][0]:.4f} / {rq[k][1]:.4f}" for k in ("hover", "tokens", "definition"))
                  + (f"; server cpu for the three {rq['cpu'][0]:.4f} / {rq['cpu'][1]:.4f}" if rq["cpu"] else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
