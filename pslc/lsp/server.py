"""The language server: pygls wiring, the diagnostics worker and publishing.

Diagnostics are computed on one worker thread. A change schedules an analysis
after ``debounceMs`` (default 10); while one runs, further changes only mark the
document dirty, and when it ends the newest text is analysed next, so a burst
of keystrokes costs at most two analyses and results are never stale.

Every handler is wrapped: an unexpected exception is logged to the client and
the request answers ``null`` (or, for rename, with the reason), so no text can
crash the server.
"""

from __future__ import annotations

import asyncio
import functools
import gc
import logging
import re
import sys
import threading
import traceback
from concurrent.futures import ThreadPoolExecutor

from lsprotocol import types as lsp
from pygls.exceptions import JsonRpcException
from pygls.lsp.server import LanguageServer

from pslc.lsp import features
from pslc.lsp.analysis import RulesAnalysis
from pslc.lsp.convert import diagnostic_file, line_range, same_file, to_lsp, to_range
from pslc.lsp.options import Options
from pslc.lsp.state import Document, State, path_to_uri

log = logging.getLogger("pslc.lsp")

_DECLARED = re.compile(r"predicate `(\w+)` is declared but no rule")


class RequestFailed(JsonRpcException):
    """The protocol's ``RequestFailed`` (-32803): a request that was understood and refused."""

    CODE = -32803


class PslServer(LanguageServer):
    def __init__(self):
        from pslc import __version__

        super().__init__("pslc", __version__, text_document_sync_kind=lsp.TextDocumentSyncKind.Incremental)
        self.state = State()
        self.options = Options()
        self.lock = threading.RLock()
        self.worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="pslc-lsp")
        self._timers: dict[str, asyncio.TimerHandle] = {}
        self._busy: set[str] = set()
        self._dirty: set[str] = set()
        # published diagnostics: target URI -> source URI -> diagnostics
        self._contrib: dict[str, dict[str, list[lsp.Diagnostic]]] = {}
        self.analysis_seconds: dict[str, float] = {}  # the last analysis of each document
        self._collect: asyncio.TimerHandle | None = None  # the idle collection (see main)

    # -- documents -----------------------------------------------------------
    def sync(self, uri: str, language_id: str = "") -> Document | None:
        """Take the client's current text of ``uri`` into the state."""
        text_doc = self.workspace.get_text_document(uri)
        old = self.state.docs.get(uri)
        if not language_id and old is not None:
            language_id = {"rules": "psl-rules", "schema": "toml"}.get(old.kind, "other")
        return self.state.open(uri, text_doc.source, text_doc.version, language_id)

    def schedule(self, uri: str, delay: float | None = None) -> None:
        loop = asyncio.get_event_loop()
        old = self._timers.pop(uri, None)
        if old is not None:
            old.cancel()
        delay = self.options.debounce if delay is None else delay
        self._timers[uri] = loop.call_later(delay, self._start, uri)

    def _start(self, uri: str) -> None:
        self._timers.pop(uri, None)
        doc = self.state.docs.get(uri)
        if doc is None or doc.kind == "other":
            return
        if uri in self._busy:
            self._dirty.add(uri)
            return
        self._busy.add(uri)
        loop = asyncio.get_event_loop()
        fut = self.worker.submit(self._compute, doc)
        fut.add_done_callback(lambda f: loop.call_soon_threadsafe(self._finish, doc, f))

    def _compute(self, doc: Document):
        """On the worker: the analysis of one document, as diagnostics by target URI."""
        import time

        t0 = time.perf_counter()
        try:
            with self.lock:
                if doc.kind == "schema":
                    result = self._schema_diagnostics(doc)
                else:
                    an = self.state.take_requested(doc) or self.state.diagnose(doc)
                    result = self._rules_diagnostics(doc, an)
        finally:
            self.analysis_seconds[doc.uri] = time.perf_counter() - t0
        return result

    def _finish(self, doc: Document, fut) -> None:
        uri = doc.uri
        self._busy.discard(uri)
        try:
            by_target = fut.result()
        except Exception:  # noqa: BLE001 - reported, the server goes on
            self._log_error(f"analysis of {uri} failed")
            by_target = None
        current = self.state.docs.get(uri)
        if by_target is not None and current is not None and current.text == doc.text:
            self._publish_from(uri, by_target)
            if doc.kind == "schema" and doc.path:
                for dep in self.state.dependents(doc.path):
                    self.state.inputs_changed(dep.uri)
                    self.schedule(dep.uri, 0)
        if uri in self._dirty or (current is not None and current.text != doc.text):
            self._dirty.discard(uri)
            self.schedule(uri, 0)
        self._collect_when_idle()

    def _collect_when_idle(self) -> None:
        """With the cyclic collector off (``pslc lsp`` turns it off), collect once the
        client has been quiet for a second, so that a full collection never falls between a
        change and its diagnostics (it cost up to 0.7 s on a 10,000-rule file)."""
        if gc.isenabled():
            return
        if self._collect is not None:
            self._collect.cancel()
        self._collect = asyncio.get_event_loop().call_later(1.0, self._idle_collect)

    def _idle_collect(self) -> None:
        self._collect = None
        if self._busy or self._timers:  # more work queued: the next publish asks again
            return
        gc.collect()

    def analyse_now(self, uri: str) -> None:
        """Analyse and publish on this thread (tests, and clients that want no worker)."""
        doc = self.state.docs.get(uri)
        if doc is None or doc.kind == "other":
            return
        self._publish_from(uri, self._compute(doc))

    def _rules_diagnostics(self, doc: Document, an: RulesAnalysis) -> dict[str, list[lsp.Diagnostic]]:
        base = self.options.codes_url
        out: dict[str, list[lsp.Diagnostic]] = {doc.uri: []}
        uri_of = lambda name: doc.uri if name == doc.name else path_to_uri(name)
        diags, dropped = _capped(an.diagnostics, self.options.max_diagnostics)
        if dropped:
            out[doc.uri].append(lsp.Diagnostic(
                range=lsp.Range(lsp.Position(0, 0), lsp.Position(0, 0)), source="pslc",
                severity=lsp.DiagnosticSeverity.Information,
                message=f"{dropped:,} more diagnostics are not shown (of {len(an.diagnostics):,}; errors "
                        f"first): `pslc lint {doc.name}` lists them all, or raise the server's "
                        "`maxDiagnostics` option"))
        spans = an.position_index(doc.index)  # the analysis's offsets -> the document's positions
        for d in diags:
            file = diagnostic_file(d)
            if file is None or file == doc.name or same_file(file, doc.path):
                index = spans if d.source is not None and d.span is not None else doc.index
                out[doc.uri].append(to_lsp(d, index, base, uri_of, self.state.index_for_path))
                continue
            out.setdefault(path_to_uri(file), []).append(self._foreign(d, file, base))
        return out

    def _foreign(self, d, file: str, base: str) -> lsp.Diagnostic:
        """A diagnostic in another file (the schema, a settings file), placed in its text."""
        index = self.state.index_for_path(file)
        item = to_lsp(d, index, base) if index is not None else to_lsp(d, _EmptyIndex(), base)
        m = _DECLARED.search(d.message)
        st = self.state.schema_text(file) if m is not None else None
        span = st.section_span(m.group(1)) if st is not None else None
        if span is not None and index is not None:
            item.range = to_range(index, span)
        return item

    def _schema_diagnostics(self, doc: Document) -> dict[str, list[lsp.Diagnostic]]:
        st = self.state.schema_text(doc.path) if doc.path else None
        if st is None:
            return {doc.uri: []}
        base = self.options.codes_url
        return {doc.uri: [to_lsp(d, doc.index, base) if d.line is None else
                          _with_range(to_lsp(d, doc.index, base), line_range(doc.index, d.line, d.column))
                          for d in st.diagnostics]}

    def _publish_from(self, source: str, by_target: dict[str, list[lsp.Diagnostic]]) -> None:
        targets = set(by_target)
        for target, contrib in self._contrib.items():
            if source in contrib and target not in by_target:
                targets.add(target)
                by_target.setdefault(target, [])
        for target in targets:
            contrib = self._contrib.setdefault(target, {})
            if by_target[target]:
                contrib[source] = by_target[target]
            else:
                contrib.pop(source, None)
            self._publish(target)

    def _publish(self, target: str) -> None:
        contrib = self._contrib.get(target, {})
        items = [d for src in sorted(contrib) for d in contrib[src]]
        doc = self.state.docs.get(target)
        self.text_document_publish_diagnostics(lsp.PublishDiagnosticsParams(
            uri=target, diagnostics=items, version=doc.version if doc is not None else None))

    def forget(self, uri: str) -> None:
        """A closed document: its diagnostics (and what it put on other files) are withdrawn."""
        timer = self._timers.pop(uri, None)
        if timer is not None:
            timer.cancel()
        with self.lock:
            self.state.close(uri)
        self._publish_from(uri, {})
        self._contrib.pop(uri, None)
        self.text_document_publish_diagnostics(lsp.PublishDiagnosticsParams(uri=uri, diagnostics=[]))

    # -- errors ----------------------------------------------------------------
    def _log_error(self, what: str) -> None:
        text = f"pslc lsp: {what}\n{traceback.format_exc()}"
        log.error(text)
        try:
            self.window_log_message(lsp.LogMessageParams(type=lsp.MessageType.Error, message=text))
        except Exception:  # noqa: BLE001 - the client is gone: the log above has it
            log.debug("could not send the error to the client")


def _capped(diags: list, limit: int) -> tuple[list, int]:
    """At most ``limit`` diagnostics, the most severe first (then in file order)."""
    if len(diags) <= limit:
        return diags, 0
    rank = {sev: sev.rank for sev in {d.severity for d in diags}}
    ranked = sorted(range(len(diags)), key=lambda i: (-rank[diags[i].severity], i))[:limit]
    return [diags[i] for i in sorted(ranked)], len(diags) - limit


class _EmptyIndex:
    n_lines = 1
    starts = (0,)

    def position(self, offset):
        return 0, 0

    def line_text(self, line):
        return ""


def _with_range(item: lsp.Diagnostic, rng: lsp.Range) -> lsp.Diagnostic:
    item.range = rng
    return item


def safe(server: PslServer, name: str, lock: bool = True):
    """Run a handler; an unexpected exception is logged and answered with ``None``.

    Requests hold the server's lock (so they see a finished analysis); notifications
    do not, so that typing never waits for the worker.
    """
    def deco(fn):
        @functools.wraps(fn)
        def wrapper(*args, **kwargs):
            try:
                if not lock:
                    return fn(*args, **kwargs)
                with server.lock:
                    return fn(*args, **kwargs)
            except JsonRpcException:
                raise
            except Exception:  # noqa: BLE001 - the server must not crash on any text
                server._log_error(f"{name} failed")
                return None
        return wrapper
    return deco


def build_server() -> PslServer:
    server = PslServer()
    features.register(server, safe, RequestFailed)
    return server


MAX_MESSAGE = 256 << 20  # bytes a message may announce (a document of the largest files we test is ~5 MiB)
_LENGTH = re.compile(rb"^Content-Length:\s*(\S*)\s*$", re.IGNORECASE)


class GuardedInput:
    """Standard input as pygls reads it (``readline``, ``read``), with the framing checked
    first: a ``Content-Length`` that is not a number of bytes up to :data:`MAX_MESSAGE`
    ends the stream (with one line saying why) instead of an internal error or a read of
    a huge buffer."""

    def __init__(self, raw):
        self.raw = raw
        self.broken = False

    def readline(self) -> bytes:
        line = self.raw.readline()
        m = _LENGTH.match(line)
        if m:
            value = m.group(1)
            if not value.isdigit():  # bytes: ASCII digits only
                return self._stop(f"the client sent `Content-Length: {value.decode('latin-1')[:40]}`, not a length")
            if int(value) > MAX_MESSAGE:
                return self._stop(f"the client announced a message of {int(value):,} bytes, more than the "
                                  f"{MAX_MESSAGE >> 20} MiB pslc accepts")
        return line

    def read(self, n: int) -> bytes:
        return self.raw.read(n)

    def _stop(self, why: str) -> bytes:
        self.broken = True
        log.error("%s: the input is not a Language Server Protocol stream; stopping", why)
        return b""


_ERROR_LINE = re.compile(r"^[\s|+-]*((?:\w+\.)*\w*(?:Error|Exception)\w*: .*)$")


class _OneLine(logging.Filter):
    """pygls logs a message it cannot read (not JSON, not JSON-RPC, parameters of the wrong
    shape) with a traceback: one line instead, naming the reason; the server goes on with
    the next message."""

    def filter(self, record: logging.LogRecord) -> bool:
        if not record.name.startswith("pygls"):
            return True
        text = record.getMessage()
        head, _, rest = text.partition("\n")
        if record.exc_info:
            err = record.exc_info[1]
            why = f"{type(err).__name__}: {err}".splitlines()[0]
        elif rest:
            found = [m.group(1) for m in map(_ERROR_LINE.match, rest.splitlines()) if m]
            why = found[-1] if found else rest.strip().splitlines()[-1]
        else:
            return True
        record.msg, record.args = "%s (ignored): %s", (head, why[:300])
        record.exc_info = record.exc_text = None
        return True


def main() -> int:
    """``pslc lsp``: serve on standard input and output until the client says exit (1 when
    the input stopped being an LSP stream)."""
    logging.basicConfig(level=logging.WARNING, format="%(name)s: %(message)s")
    for handler in logging.getLogger().handlers:
        handler.addFilter(_OneLine())
    # The server's own process: cyclic collections run when the client is idle
    # (PslServer._collect_when_idle), not whenever the allocation count says so.
    gc.disable()
    stdin = GuardedInput(sys.stdin.buffer)
    build_server().start_io(stdin=stdin)
    return 1 if stdin.broken else 0
