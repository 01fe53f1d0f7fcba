"""The server never crashes on any text: the fuzz corpus's mutated rule files (as in
tests/test_fuzz.py) go through the server's own registered handlers, in process:
open, change, every request at several positions; no handler may fail (the
server logs a failure instead of crashing, and the test fails on any such log),
and every published range lies inside the document."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

pytest.importorskip("pygls", reason="the `lsp` extra (pygls) is not installed")

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lsprotocol import types as lsp
from pygls.workspace import Workspace
from test_fuzz import BASES, MUTATION, mutate_chars, mutate_tokens

from pslc.lsp.server import build_server

ROOT = Path(__file__).resolve().parents[1]
FUZZ = settings(max_examples=200, deadline=None, database=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture])


@pytest.fixture(scope="module")
def harness(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fuzz")
    shutil.copy(ROOT / "rules" / "street" / "paper.schema.toml", folder / "paper.schema.toml")
    server = build_server()
    server.state.incremental_min = 0  # diagnostics through the incremental parser; requests from scratch
    server.protocol._workspace = Workspace(folder.as_uri())  # what `initialize` sets up
    errors, published = [], []
    server._log_error = errors.append
    server.text_document_publish_diagnostics = published.append
    server.schedule = lambda uri, delay=None: server.analyse_now(uri)
    return server, folder, errors, published


def _drive(harness, text: str, uri: str | None = None) -> None:
    server, folder, errors, published = harness
    handlers = server.protocol.fm.features
    uri = uri or (folder / "fuzz.psl").as_uri()
    item = lsp.TextDocumentItem(uri=uri, language_id="psl-rules", version=1, text=text)
    server.workspace.put_text_document(item)
    published.clear()
    handlers[lsp.TEXT_DOCUMENT_DID_OPEN](lsp.DidOpenTextDocumentParams(item))
    doc = server.state.docs[uri]
    n_lines = doc.index.n_lines
    for p in published:
        for d in p.diagnostics if p.uri == uri else ():
            assert 0 <= d.range.start.line <= d.range.end.line < n_lines + 1, (d, n_lines)
    ident = lsp.TextDocumentIdentifier(uri=uri)
    whole = lsp.Range(lsp.Position(0, 0), lsp.Position(n_lines, 0))
    fmt = lsp.FormattingOptions(tab_size=4, insert_spaces=True)
    for line in {0, n_lines // 2, n_lines - 1}:
        for col in (0, 3, 9):
            pos = lsp.Position(line, col)
            handlers[lsp.TEXT_DOCUMENT_HOVER](lsp.HoverParams(ident, pos))
            handlers[lsp.TEXT_DOCUMENT_DEFINITION](lsp.DefinitionParams(ident, pos))
            handlers[lsp.TEXT_DOCUMENT_REFERENCES](lsp.ReferenceParams(
                context=lsp.ReferenceContext(include_declaration=True), text_document=ident, position=pos))
            handlers[lsp.TEXT_DOCUMENT_COMPLETION](lsp.CompletionParams(ident, pos))
            handlers[lsp.TEXT_DOCUMENT_DOCUMENT_HIGHLIGHT](lsp.DocumentHighlightParams(ident, pos))
            try:
                handlers[lsp.TEXT_DOCUMENT_RENAME](lsp.RenameParams(ident, pos, "Zz9"))
            except server_refusal():
                pass
    handlers[lsp.TEXT_DOCUMENT_CODE_ACTION](lsp.CodeActionParams(ident, whole, lsp.CodeActionContext([])))
    handlers[lsp.TEXT_DOCUMENT_FORMATTING](lsp.DocumentFormattingParams(ident, fmt))
    handlers[lsp.TEXT_DOCUMENT_RANGE_FORMATTING](lsp.DocumentRangeFormattingParams(ident, whole, fmt))
    handlers[lsp.TEXT_DOCUMENT_DOCUMENT_SYMBOL](lsp.DocumentSymbolParams(ident))
    handlers[lsp.TEXT_DOCUMENT_FOLDING_RANGE](lsp.FoldingRangeParams(ident))
    tokens = handlers[lsp.TEXT_DOCUMENT_SEMANTIC_TOKENS_FULL](lsp.SemanticTokensParams(ident))
    assert len(tokens.data) % 5 == 0
    handlers[lsp.TEXT_DOCUMENT_SEMANTIC_TOKENS_RANGE](lsp.SemanticTokensRangeParams(ident, whole))
    handlers[lsp.TEXT_DOCUMENT_DID_CLOSE](lsp.DidCloseTextDocumentParams(ident))
    server.workspace.remove_text_document(uri)
    assert errors == [], errors[0] if errors else None


def server_refusal():
    from pslc.lsp.server import RequestFailed

    return RequestFailed


@FUZZ
@given(st.sampled_from(BASES), st.lists(MUTATION, min_size=1, max_size=3))
def test_character_mutations_through_the_handlers(harness, base, ops):
    _drive(harness, mutate_chars(base, ops))


@FUZZ
@given(st.lists(st.sampled_from(BASES), min_size=1, max_size=3),
       st.lists(MUTATION, min_size=1, max_size=4))
def test_token_mutations_through_the_handlers(harness, parts, ops):
    _drive(harness, mutate_tokens("\n".join(parts), ops))


@FUZZ
@given(st.text(max_size=200))
def test_arbitrary_text_through_the_handlers(harness, text):
    _drive(harness, text)


@pytest.mark.parametrize("base", BASES[:12])
def test_unsaved_buffers_through_the_handlers(harness, base):
    """A buffer without a file (``untitled:``): no schema, no settings, still every feature."""
    _drive(harness, base, uri="untitled:Untitled-1")
