"""The server's view of the workspace: open documents, their analyses, schemas and
the rule files that share a schema (for references and rename across files).

Open documents win over the disk; files that are not open are read (and parsed
without linting) only when a request needs them, and cached by modification time.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import unquote, urlparse

from pslc.lsp.analysis import RulesAnalysis, analyse_rules, find_schema_path
from pslc.lsp.schema_text import SchemaText, read_schema_text
from pslc.lsp.text import LineIndex, normalise


def uri_to_path(uri: str) -> str | None:
    """The file-system path of a ``file:`` URI, else ``None``."""
    parsed = urlparse(uri)
    if parsed.scheme != "file":
        return None
    path = unquote(parsed.path)
    if os.name == "nt" and path.startswith("/") and len(path) > 2 and path[2] == ":":
        path = path[1:]  # pragma: no cover - Windows drive letters
    return os.path.normpath(path)


def path_to_uri(path: str) -> str:
    return Path(os.path.abspath(path)).as_uri()


def is_schema_name(name: str) -> bool:
    base = os.path.basename(name).lower()
    return base.endswith(".schema.toml") or base == "schema.toml"


@dataclass
class _Config:
    """A cached read of a config file (``value`` is ``None`` when it declares nothing)."""

    value: object


@dataclass
class Document:
    uri: str
    text: str           # normalised
    version: int | None
    kind: str           # "rules" or "schema"
    path: str | None
    _index: LineIndex | None = None
    encoding: str = "utf-16"

    @property
    def index(self) -> LineIndex:
        if self._index is None:
            self._index = LineIndex(self.text, self.encoding)
        return self._index

    @property
    def name(self) -> str:
        return self.path or self.uri


class State:
    """Open documents and what is derived from them."""

    def __init__(self, encoding: str = "utf-16"):
        self.encoding = encoding
        self.docs: dict[str, Document] = {}
        self.analyses: dict[str, RulesAnalysis] = {}
        self.schemas: dict[str, SchemaText] = {}       # by URI, open schema documents
        self._disk: dict[str, tuple[float, object]] = {}  # path -> (mtime, SchemaText|RulesAnalysis)
        self.incremental: dict[str, object] = {}       # by URI: IncrementalParser of large documents
        #: rule documents at least this long are parsed incrementally for their diagnostics
        self.incremental_min = 50_000
        #: URIs whose current analysis a request made (after a change, before the worker
        #: came to it): the worker publishes it rather than analysing the text again
        self.requested: set[str] = set()

    # -- documents ---------------------------------------------------------------
    def open(self, uri: str, text: str, version: int | None, language_id: str = "") -> Document:
        path = uri_to_path(uri)
        name = path or uri
        if is_schema_name(name):
            kind = "schema"
        elif language_id == "psl-rules" or name.lower().endswith(".psl") or not language_id:
            kind = "rules"
        else:
            kind = "other"  # another language the client sent by mistake: ignored
        doc = Document(uri, normalise(text), version, kind, path, encoding=self.encoding)
        self.docs[uri] = doc
        return doc

    def close(self, uri: str) -> None:
        self.requested.discard(uri)
        self.docs.pop(uri, None)
        self.analyses.pop(uri, None)
        self.schemas.pop(uri, None)
        self.incremental.pop(uri, None)

    def doc_by_path(self, path: str) -> Document | None:
        path = os.path.normpath(path)
        for d in self.docs.values():
            if d.path == path:
                return d
        return None

    # -- schemas -----------------------------------------------------------------
    def schema_text(self, path: str) -> SchemaText | None:
        """A schema file's declarations: the open document's text, else the disk's."""
        doc = self.doc_by_path(path)
        if doc is not None:
            found = self.schemas.get(doc.uri)
            if found is None or found.text != doc.text:
                found = self.schemas[doc.uri] = read_schema_text(path, doc.text)
            return found
        return self._from_disk(path, lambda text: read_schema_text(path, normalise(text)))

    def _from_disk(self, path: str, build):
        try:
            mtime = os.stat(path).st_mtime_ns
        except OSError:
            return None
        cached = self._disk.get(path)
        if cached is not None and cached[0] == mtime:
            return cached[1]
        try:
            text = Path(path).read_text(encoding="utf-8-sig")
        except (OSError, UnicodeDecodeError):
            return None
        value = build(text)
        self._disk[path] = (mtime, value)
        return value

    def schema_source(self, path: str | None):
        """``(schema path, SchemaText)`` for a rule file, or ``None`` when it has none."""
        schema_path = find_schema_path(path)
        if schema_path is None:
            return None
        return schema_path, self.schema_text(schema_path)

    # -- runtime configs -----------------------------------------------------------
    def configs_for(self, rules_path: str | None) -> list:
        """The runtime configs (:class:`~pslc.lsp.configs.ConfigDecls`) that name the rule
        file at ``rules_path`` (open documents as the editor has them)."""
        if not rules_path:
            return []
        from pslc.lsp.configs import candidates, read_config

        target = os.path.normpath(os.path.abspath(rules_path))
        out = []
        for path in candidates(rules_path):
            doc = self.doc_by_path(path)
            found = read_config(path, doc.text) if doc is not None else self._from_disk(
                path, lambda text, path=path: _Config(read_config(path, normalise(text))))
            found = found.value if isinstance(found, _Config) else found
            if found is not None and target in found.rules:
                out.append(found)
        return out

    # -- rules -------------------------------------------------------------------
    def analyse(self, doc: Document) -> RulesAnalysis:
        """A from-scratch analysis of an open rule document (kept for the requests)."""
        result = analyse_rules(doc.name, doc.path, doc.text, self.schema_source(doc.path))
        self.analyses[doc.uri] = result
        return result

    def diagnose(self, doc: Document) -> RulesAnalysis:
        """The analysis of an open rule document after a change (the diagnostics', and
        the requests' until the next change): of a large document, incremental (of its
        virtual text, see :mod:`pslc.lsp.incremental`), else :meth:`analyse`."""
        if len(doc.text) < self.incremental_min:
            self.incremental.pop(doc.uri, None)
            return self.analyse(doc)
        from pslc.lsp.incremental import IncrementalParser

        inc = self.incremental.get(doc.uri)
        if inc is None or inc.name != doc.name:
            inc = self.incremental[doc.uri] = IncrementalParser(doc.name)
        result = analyse_rules(doc.name, doc.path, doc.text, self.schema_source(doc.path),
                               incremental=inc)
        self.analyses[doc.uri] = result
        return result

    def analysis(self, uri: str) -> RulesAnalysis | None:
        """The latest analysis of an open rule document (made now, as :meth:`diagnose`
        does, if there is none of its text). Its spans are offsets in its own text:
        :meth:`span_index` converts them."""
        found = self.analyses.get(uri)
        doc = self.docs.get(uri)
        if doc is None or doc.kind != "rules":
            return found
        if found is None or found.document_text != doc.text:
            found = self.diagnose(doc)
            self.requested.add(uri)
        return found

    def take_requested(self, doc: Document) -> RulesAnalysis | None:
        """The analysis of ``doc``'s text that a request made since the last change, if
        any (the worker's, then: the same inputs give the same analysis)."""
        if doc.uri not in self.requested:
            return None
        self.requested.discard(doc.uri)
        found = self.analyses.get(doc.uri)
        return found if found is not None and found.document_text == doc.text else None

    def inputs_changed(self, uri: str) -> None:
        """Something besides the text changed (a schema, the settings on disk): the next
        analysis of ``uri`` is made afresh."""
        self.requested.discard(uri)

    def span_index(self, where: str):
        """What converts the spans the state gives of ``where`` (a URI or a path) to
        positions and back: an open rule document's analysis's index (virtual offsets
        for a large one), else the document's or the file's line index."""
        doc = self.docs.get(where) or self.doc_by_path(where)
        if doc is None:
            return self.index_for_path(where)
        if doc.kind == "rules":
            an = self.analysis(doc.uri)
            if an is not None:
                return an.position_index(doc.index)
        return doc.index

    def rules_at(self, path: str) -> RulesAnalysis | None:
        """An open rule file's analysis, or the file on disk parsed and resolved (not linted)."""
        doc = self.doc_by_path(path)
        if doc is not None and doc.kind == "rules":
            return self.analysis(doc.uri)
        return self._from_disk(path, lambda text: analyse_rules(
            path, path, normalise(text), self.schema_source(path), lint=False))

    def rule_files_sharing(self, schema_path: str | None, own: str | None) -> list[str]:
        """Rule files that use the schema at ``schema_path`` (their paths), ``own`` included."""
        paths: set[str] = set()
        if own:
            paths.add(os.path.normpath(own))
        if schema_path is None:
            return sorted(paths)
        folder = Path(schema_path).parent
        try:
            candidates = sorted(str(p) for p in folder.glob("*.psl") if p.is_file())
        except OSError:
            candidates = []
        candidates += [d.path for d in self.docs.values() if d.kind == "rules" and d.path]
        target = os.path.normpath(schema_path)
        for c in candidates:
            found = find_schema_path(c)
            if found is not None and os.path.normpath(found) == target:
                paths.add(os.path.normpath(c))
        return sorted(paths)

    def dependents(self, schema_path: str) -> list[Document]:
        """Open rule documents whose schema is ``schema_path``."""
        target = os.path.normpath(schema_path)
        out = []
        for d in self.docs.values():
            if d.kind == "rules" and d.path:
                found = find_schema_path(d.path)
                if found is not None and os.path.normpath(found) == target:
                    out.append(d)
        return out

    def index_for_path(self, path: str) -> LineIndex | None:
        doc = self.doc_by_path(path)
        if doc is not None:
            return doc.index
        try:
            return LineIndex(normalise(Path(path).read_text(encoding="utf-8-sig")), self.encoding)
        except (OSError, UnicodeDecodeError):
            return None
