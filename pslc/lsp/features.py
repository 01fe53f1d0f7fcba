"""The protocol's requests and notifications, each a thin handler over the modules
that compute the answers (navigate, hover, edits, outline, complete)."""

from __future__ import annotations

from lsprotocol import types as lsp

from pslc.lsp import complete, edits, hover, navigate, outline
from pslc.lsp.convert import to_range
from pslc.lsp.options import Options
from pslc.lsp.state import Document
from pslc.lsp.text import LineIndex
from pslc.source import Span

_SYMBOL_KIND = {"rule": lsp.SymbolKind.Function, "constraint": lsp.SymbolKind.Constant,
                "predicate": lsp.SymbolKind.Struct}
_ITEM_KIND = {"predicate": lsp.CompletionItemKind.Function, "constant": lsp.CompletionItemKind.EnumMember,
              "variable": lsp.CompletionItemKind.Variable}


class _Ctx:
    """What every handler needs: the server, its state, and position helpers."""

    def __init__(self, server, safe, refused):
        self.server, self.state, self.safe, self.refused = server, server.state, safe, refused

    def doc_of(self, uri: str) -> Document | None:
        doc = self.state.docs.get(uri)
        return doc if doc is not None and doc.kind != "other" else None

    def index(self, doc: Document):
        """What converts the spans of ``doc``'s analysis (a rule document's may be of its
        virtual text: :meth:`State.span_index`) to positions and back."""
        return self.state.span_index(doc.uri) if doc.kind == "rules" else doc.index

    def offset(self, doc: Document, pos: lsp.Position) -> int:
        return self.index(doc).offset(pos.line, pos.character)

    def location(self, where: str, span: Span) -> lsp.Location | None:
        index = _index_for(self.state, where)
        if index is None:
            return None
        return lsp.Location(navigate.uri_for(where), to_range(index, span))


def register(server, safe, refused) -> None:
    """Register every handler on ``server`` (``safe`` wraps them, ``refused`` is the error
    a refused request raises)."""
    ctx = _Ctx(server, safe, refused)
    for group in (_documents, _reading, _renaming, _editing, _structure):
        group(ctx)


def _bind(ctx: _Ctx):
    return ctx.server, ctx.state, ctx.safe, ctx.refused, ctx.doc_of, ctx.offset, ctx.location


def _documents(ctx: _Ctx) -> None:
    server, state, safe, _, doc_of, _, _ = _bind(ctx)

    # -- lifecycle and documents ---------------------------------------------------
    @server.feature(lsp.INITIALIZE)
    @safe(server, "initialize", lock=False)
    def initialize(params: lsp.InitializeParams):
        server.options = Options(params.initialization_options)
        state.incremental_min = server.options.incremental_min

    @server.feature(lsp.INITIALIZED)
    @safe(server, "initialized", lock=False)
    def initialized(params):
        caps = server.server_capabilities
        enc = getattr(caps, "position_encoding", None) if caps is not None else None
        state.encoding = str(enc.value if hasattr(enc, "value") else enc or "utf-16")

    @server.feature(lsp.TEXT_DOCUMENT_DID_OPEN)
    @safe(server, "didOpen", lock=False)
    def did_open(params: lsp.DidOpenTextDocumentParams):
        doc = server.sync(params.text_document.uri, params.text_document.language_id)
        if doc is not None and doc.kind != "other":
            server.schedule(doc.uri, 0)

    @server.feature(lsp.TEXT_DOCUMENT_DID_CHANGE)
    @safe(server, "didChange", lock=False)
    def did_change(params: lsp.DidChangeTextDocumentParams):
        doc = server.sync(params.text_document.uri)
        if doc is not None and doc.kind != "other":
            server.schedule(doc.uri)

    @server.feature(lsp.TEXT_DOCUMENT_DID_SAVE)
    @safe(server, "didSave", lock=False)
    def did_save(params: lsp.DidSaveTextDocumentParams):
        doc = doc_of(params.text_document.uri)
        if doc is not None:
            state.inputs_changed(doc.uri)
            server.schedule(doc.uri, 0)
            if doc.kind == "schema" and doc.path:
                for dep in state.dependents(doc.path):
                    state.inputs_changed(dep.uri)
                    server.schedule(dep.uri, 0)

    @server.feature(lsp.WORKSPACE_DID_CHANGE_WATCHED_FILES)
    @safe(server, "didChangeWatchedFiles", lock=False)
    def did_change_files(params: lsp.DidChangeWatchedFilesParams):
        # a schema or a settings file changed on disk: check every open document again
        if params.changes:
            for doc in list(state.docs.values()):
                if doc.kind != "other":
                    state.inputs_changed(doc.uri)
                    server.schedule(doc.uri)

    @server.feature(lsp.TEXT_DOCUMENT_DID_CLOSE)
    @safe(server, "didClose", lock=False)
    def did_close(params: lsp.DidCloseTextDocumentParams):
        server.forget(params.text_document.uri)


def _reading(ctx: _Ctx) -> None:
    server, state, safe, _, doc_of, offset, location = _bind(ctx)

    @server.feature(lsp.TEXT_DOCUMENT_HOVER)
    @safe(server, "hover")
    def on_hover(params: lsp.HoverParams):
        doc = doc_of(params.text_document.uri)
        if doc is None:
            return None
        found = hover.hover(state, doc, offset(doc, params.position), server.options.codes_url)
        if found is None:
            return None
        text, span = found
        return lsp.Hover(lsp.MarkupContent(lsp.MarkupKind.Markdown, text),
                         range=to_range(ctx.index(doc), span) if span is not None else None)

    @server.feature(lsp.TEXT_DOCUMENT_DEFINITION)
    @safe(server, "definition")
    def on_definition(params: lsp.DefinitionParams):
        doc = doc_of(params.text_document.uri)
        if doc is None:
            return None
        locs = [location(w, s) for w, s in navigate.definition(state, doc, offset(doc, params.position))]
        return [x for x in locs if x is not None] or None

    @server.feature(lsp.TEXT_DOCUMENT_REFERENCES)
    @safe(server, "references")
    def on_references(params: lsp.ReferenceParams):
        doc = doc_of(params.text_document.uri)
        if doc is None:
            return None
        found = navigate.references(state, doc, offset(doc, params.position),
                                    params.context.include_declaration)
        locs = [location(w, s) for w, s in found]
        return [x for x in locs if x is not None] or None

    @server.feature(lsp.TEXT_DOCUMENT_DOCUMENT_HIGHLIGHT)
    @safe(server, "documentHighlight")
    def on_highlight(params: lsp.DocumentHighlightParams):
        doc = doc_of(params.text_document.uri)
        if doc is None:
            return None
        here = doc.path or doc.uri
        found = navigate.references(state, doc, offset(doc, params.position), True)
        index = ctx.index(doc)
        return [lsp.DocumentHighlight(to_range(index, s)) for w, s in found if w == here] or None


def _renaming(ctx: _Ctx) -> None:
    server, state, safe, refused, doc_of, offset, _ = _bind(ctx)

    @server.feature(lsp.TEXT_DOCUMENT_PREPARE_RENAME)
    @safe(server, "prepareRename")
    def on_prepare_rename(params: lsp.PrepareRenameParams):
        doc = doc_of(params.text_document.uri)
        found = navigate.prepare_rename(state, doc, offset(doc, params.position)) if doc else None
        if found is None:
            raise refused("nothing to rename here: place the cursor on a predicate or a variable")
        span, text = found
        return lsp.PrepareRenamePlaceholder(range=to_range(ctx.index(doc), span), placeholder=text)

    @server.feature(lsp.TEXT_DOCUMENT_RENAME, lsp.RenameOptions(prepare_provider=True))
    @safe(server, "rename")
    def on_rename(params: lsp.RenameParams):
        doc = doc_of(params.text_document.uri)
        if doc is None:
            return None
        try:
            changes = navigate.rename(state, doc, offset(doc, params.position), params.new_name)
        except navigate.RenameRefused as e:
            raise refused(str(e)) from None
        return _workspace_edit(state, changes)


def _editing(ctx: _Ctx) -> None:
    server, state, safe, _, doc_of, offset, _ = _bind(ctx)

    @server.feature(lsp.TEXT_DOCUMENT_FORMATTING)
    @safe(server, "formatting")
    def on_formatting(params: lsp.DocumentFormattingParams):
        doc = doc_of(params.text_document.uri)
        if doc is None or doc.kind != "rules":
            return None
        after = edits.format_document(doc.text, doc.name, server.options.width)
        if after is None or after == doc.text:
            return [] if after is not None else None
        return [lsp.TextEdit(to_range(doc.index, Span(0, len(doc.text))), after)]

    @server.feature(lsp.TEXT_DOCUMENT_RANGE_FORMATTING)
    @safe(server, "rangeFormatting")
    def on_range_formatting(params: lsp.DocumentRangeFormattingParams):
        doc = doc_of(params.text_document.uri)
        an = state.analysis(doc.uri) if doc is not None and doc.kind == "rules" else None
        if an is None:
            return None
        r = params.range
        found = edits.format_range(an, offset(doc, r.start), offset(doc, r.end), server.options.width)
        if found is None:
            return []
        span, text = found
        rng = to_range(ctx.index(doc), span)
        a, b = (doc.index.offset(p.line, p.character) for p in (rng.start, rng.end))
        return [lsp.TextEdit(rng, text)] if doc.text[a:b] != text else []

    @server.feature(lsp.TEXT_DOCUMENT_CODE_ACTION, lsp.CodeActionOptions(
        code_action_kinds=[lsp.CodeActionKind.QuickFix, lsp.CodeActionKind.RefactorRewrite]))
    @safe(server, "codeAction")
    def on_code_action(params: lsp.CodeActionParams):
        doc = doc_of(params.text_document.uri)
        if doc is None:
            return None
        if doc.kind == "schema":
            diags = [(str(d.code), d.message) for d in params.context.diagnostics]
            fixes = edits.schema_actions(state, doc, diags)
        else:
            # the range asked about, widened to the diagnostics the client names
            r = params.range
            start, end = offset(doc, r.start), offset(doc, r.end)
            for d in params.context.diagnostics:
                if d.source == "pslc":
                    start = min(start, offset(doc, d.range.start))
                    end = max(end, offset(doc, d.range.end))
            fixes = edits.code_actions(state, doc, start, end)
        only = params.context.only
        out = []
        for fix in fixes:
            if only and not any(fix.kind == k or fix.kind.startswith(f"{k}.") for k in only):
                continue
            action = lsp.CodeAction(title=fix.title, kind=fix.kind, is_preferred=fix.preferred or None,
                                    edit=_workspace_edit(state, fix.edits, fix.create))
            if fix.diagnostic is not None and fix.diagnostic.span is not None:
                match = [d for d in params.context.diagnostics if d.code == fix.diagnostic.code]
                action.diagnostics = match or None
            out.append(action)
        return out

    @server.feature(lsp.TEXT_DOCUMENT_COMPLETION,
                    lsp.CompletionOptions(trigger_characters=["(", ",", "'"]))
    @safe(server, "completion")
    def on_completion(params: lsp.CompletionParams):
        doc = doc_of(params.text_document.uri)
        if doc is None or doc.kind != "rules":
            return None
        at = offset(doc, params.position)
        an = state.analysis(doc.uri)
        items = complete.complete(an, an.text if an is not None else doc.text, at)
        return lsp.CompletionList(is_incomplete=False, items=[
            lsp.CompletionItem(label=i.label, kind=_ITEM_KIND[i.kind], detail=i.detail or None,
                               insert_text=i.insert,
                               insert_text_format=lsp.InsertTextFormat.Snippet
                               if i.insert and "${" in i.insert else None,
                               sort_text=i.sort or None) for i in items])


def _structure(ctx: _Ctx) -> None:
    server, state, safe, _, doc_of, offset, _ = _bind(ctx)

    @server.feature(lsp.TEXT_DOCUMENT_DOCUMENT_SYMBOL)
    @safe(server, "documentSymbol")
    def on_symbols(params: lsp.DocumentSymbolParams):
        doc = doc_of(params.text_document.uri)
        if doc is None:
            return None
        if doc.kind == "schema":
            st = state.schema_text(doc.path) if doc.path else None
            symbols = outline.schema_symbols(st) if st is not None else []
        else:
            symbols = outline.rule_symbols(state.analysis(doc.uri))
        index = ctx.index(doc)
        return [lsp.DocumentSymbol(name=s.name or "rule", kind=_SYMBOL_KIND[s.kind], detail=s.detail or None,
                                   range=to_range(index, s.span),
                                   selection_range=to_range(index, s.selection)) for s in symbols]

    @server.feature(lsp.TEXT_DOCUMENT_FOLDING_RANGE)
    @safe(server, "foldingRange")
    def on_folding(params: lsp.FoldingRangeParams):
        doc = doc_of(params.text_document.uri)
        if doc is None:
            return None
        if doc.kind == "schema":
            st = state.schema_text(doc.path) if doc.path else None
            found = outline.schema_folding(st, doc.index) if st is not None else []
        else:
            found = outline.folding_ranges(state.analysis(doc.uri), ctx.index(doc))
        return [lsp.FoldingRange(start_line=a, end_line=b, kind=k) for a, b, k in found]

    legend = lsp.SemanticTokensLegend(token_types=outline.TOKEN_TYPES,
                                      token_modifiers=outline.TOKEN_MODIFIERS)

    @server.feature(lsp.TEXT_DOCUMENT_SEMANTIC_TOKENS_FULL, legend)
    @safe(server, "semanticTokens")
    def on_tokens(params: lsp.SemanticTokensParams):
        doc = doc_of(params.text_document.uri)
        if doc is None or doc.kind != "rules":
            return lsp.SemanticTokens(data=[])
        return lsp.SemanticTokens(data=outline.semantic_tokens(state.analysis(doc.uri), ctx.index(doc)))

    @server.feature(lsp.TEXT_DOCUMENT_SEMANTIC_TOKENS_RANGE, legend)
    @safe(server, "semanticTokensRange")
    def on_tokens_range(params: lsp.SemanticTokensRangeParams):
        doc = doc_of(params.text_document.uri)
        if doc is None or doc.kind != "rules":
            return lsp.SemanticTokens(data=[])
        r = params.range
        return lsp.SemanticTokens(data=outline.semantic_tokens(
            state.analysis(doc.uri), ctx.index(doc), offset(doc, r.start), offset(doc, r.end)))


def _index_for(state, where: str) -> LineIndex | None:
    """What converts the spans that the state gives of ``where`` (see :meth:`State.span_index`)."""
    return state.span_index(where)


def _workspace_edit(state, changes: dict[str, list[tuple[Span, str]]],
                    create: list[str] = ()) -> lsp.WorkspaceEdit:
    """``{file: [(span, text)]}`` as a ``WorkspaceEdit`` (with ``CreateFile`` first for new files)."""
    if not create:
        out: dict[str, list[lsp.TextEdit]] = {}
        for where, items in changes.items():
            index = _index_for(state, where) or LineIndex("", state.encoding)
            out[navigate.uri_for(where)] = [lsp.TextEdit(to_range(index, s), t) for s, t in items]
        return lsp.WorkspaceEdit(changes=out)
    doc_changes: list = [lsp.CreateFile(uri=navigate.uri_for(p), options=lsp.CreateFileOptions(
        overwrite=False, ignore_if_exists=True)) for p in create]
    for where, items in changes.items():
        index = LineIndex("", state.encoding) if where in create else (
            _index_for(state, where) or LineIndex("", state.encoding))
        doc_changes.append(lsp.TextDocumentEdit(
            text_document=lsp.OptionalVersionedTextDocumentIdentifier(uri=navigate.uri_for(where),
                                                                      version=None),
            edits=[lsp.TextEdit(to_range(index, s), t) for s, t in items]))
    return lsp.WorkspaceEdit(document_changes=doc_changes)
