"""Go to definition, find references and rename: predicates across the rule files
that share a schema (and the schema itself), variables within one rule.

Predicate names are case-insensitive (``IsType`` is ``ISTYPE``), as the front end
interns them; variable names are case-sensitive.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

from pslc.lsp.analysis import RulesAnalysis, rule_variables
from pslc.lsp.state import Document, State, path_to_uri
from pslc.source import Span

PREDICATE_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")
VARIABLE_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")


class RenameRefused(Exception):
    """A rename that would change the meaning of the rules; the message says why."""


@dataclass(frozen=True)
class Target:
    """What a position names: a predicate (UPPER name) or a variable of one rule."""

    kind: str                 # "predicate" or "variable"
    name: str
    span: Span                # the occurrence under the cursor
    rule: object | None = None


def target_at(state: State, doc: Document, offset: int) -> Target | None:
    if doc.kind == "schema":
        st = state.schema_text(doc.path) if doc.path else None
        if st is None:
            return None
        for upper, spans in st.sites.items():
            for span in spans:
                if span.start <= offset <= span.end:
                    return Target("predicate", upper, span)
        return None
    an = state.analysis(doc.uri)
    if an is None:
        return None
    found = an.predicate_at(offset)
    if found is not None:
        return Target("predicate", found[0], found[1])
    var = an.variable_at(offset)
    if var is not None:
        rule, occ = var
        return Target("variable", occ.name, occ.span, rule)
    return None


# ------------------------------------------------------------------ files ----
def _schema_path(state: State, doc: Document) -> str | None:
    if doc.kind == "schema":
        return doc.path
    an = state.analysis(doc.uri)
    return an.schema_path if an is not None else None


def predicate_sites(state: State, doc: Document, name: str, declaration: bool = True):
    """Every occurrence of predicate ``name``: ``[(path or uri, [spans])]``, the schema first."""
    schema_path = _schema_path(state, doc)
    out: list[tuple[str, list[Span]]] = []
    if declaration and schema_path:
        st = state.schema_text(schema_path)
        spans = st.name_spans(name) if st is not None else []
        if spans:
            out.append((schema_path, spans))
    own = doc.path if doc.kind == "rules" else None
    files = state.rule_files_sharing(schema_path, own)
    configs = [c for f in files for c in state.configs_for(f)]
    if declaration:
        seen = set()
        for c in configs:
            if c.path not in seen and c.sites.get(name):
                seen.add(c.path)
                out.append((c.path, list(c.sites[name])))
    files = sorted(set(files) | {r for c in configs for r in c.rules if os.path.isfile(r)})
    if doc.kind == "rules" and doc.path is None:  # an unsaved buffer: only itself
        an = state.analysis(doc.uri)
        spans = an.predicates.get(name, []) if an is not None else []
        return out + ([(doc.uri, list(spans))] if spans else [])
    for path in files:
        an = state.rules_at(path)
        spans = an.predicates.get(name) if an is not None else None
        if spans:
            out.append((path, list(spans)))
    return out


def variable_sites(an: RulesAnalysis, rule, name: str) -> list[Span]:
    return [o.span for o in rule_variables(rule, an.text) if o.name == name]


# ------------------------------------------------------------- requests ----
def definition(state: State, doc: Document, offset: int) -> list[tuple[str, Span]]:
    """Where the thing under the cursor is defined: ``[(path or uri, span)]``."""
    t = target_at(state, doc, offset)
    if t is None:
        return []
    if t.kind == "variable":
        an = state.analysis(doc.uri)
        spans = variable_sites(an, t.rule, t.name)
        return [(doc.path or doc.uri, spans[0])] if spans else []
    schema_path = _schema_path(state, doc)
    if schema_path:
        st = state.schema_text(schema_path)
        span = st.section_span(t.name) if st is not None else None
        if span is not None:
            return [(schema_path, span)]
    if doc.kind == "rules":  # declared by a runtime config that names this file
        found = [(c.path, c.sites[t.name][0]) for c in state.configs_for(doc.path) if c.sites.get(t.name)]
        if found:
            return found
    # inferred from use: the first use in this file stands for the declaration
    an = state.analysis(doc.uri) if doc.kind == "rules" else None
    spans = an.predicates.get(t.name) if an is not None else None
    return [(doc.path or doc.uri, spans[0])] if spans else []


def references(state: State, doc: Document, offset: int,
               include_declaration: bool = True) -> list[tuple[str, Span]]:
    t = target_at(state, doc, offset)
    if t is None:
        return []
    if t.kind == "variable":
        an = state.analysis(doc.uri)
        return [(doc.path or doc.uri, s) for s in variable_sites(an, t.rule, t.name)]
    return [(where, s) for where, spans in predicate_sites(state, doc, t.name, include_declaration)
            for s in spans]


def prepare_rename(state: State, doc: Document, offset: int) -> tuple[Span, str] | None:
    t = target_at(state, doc, offset)
    if t is None:
        return None
    text = doc.text if doc.kind == "schema" else state.analysis(doc.uri).text  # (spans' text)
    return t.span, text[t.span.start:t.span.end]


def _existing_predicates(state: State, doc: Document) -> set[str]:
    names: set[str] = set()
    schema_path = _schema_path(state, doc)
    if schema_path:
        st = state.schema_text(schema_path)
        if st is not None:
            names |= set(st.sections)
    own = doc.path if doc.kind == "rules" else None
    if doc.kind == "rules" and doc.path is None:
        an = state.analysis(doc.uri)
        return names | set(an.predicates if an is not None else ())
    files = state.rule_files_sharing(schema_path, own)
    configs = [c for f in files for c in state.configs_for(f)]
    for c in configs:
        names |= set(c.sites)
    for path in sorted(set(files) | {r for c in configs for r in c.rules if os.path.isfile(r)}):
        an = state.rules_at(path)
        if an is not None:
            names |= set(an.predicates)
    return names


def rename(state: State, doc: Document, offset: int, new_name: str) -> dict[str, list[tuple[Span, str]]]:
    """The edits of a rename, by path (or URI): ``{file: [(span, new text)]}``.

    Raises:
        RenameRefused: nothing renameable here, an invalid name, or a clash.
    """
    t = target_at(state, doc, offset)
    if t is None:
        raise RenameRefused("nothing to rename here: place the cursor on a predicate or a variable")
    new_name = new_name.strip()
    if t.kind == "variable":
        if not VARIABLE_NAME.match(new_name):
            raise RenameRefused(f"`{new_name}` is not a variable name: use letters, digits and `_`, "
                                "starting with a letter")
        an = state.analysis(doc.uri)
        if new_name != t.name and new_name in {o.name for o in rule_variables(t.rule, an.text)}:
            raise RenameRefused(f"the rule already has a variable `{new_name}`: renaming `{t.name}` "
                                "would join the two")
        return {doc.path or doc.uri: [(s, new_name) for s in variable_sites(an, t.rule, t.name)]}
    if not PREDICATE_NAME.match(new_name):
        raise RenameRefused(f"`{new_name}` is not a predicate name: use letters, digits and `_`, "
                            "starting with a letter")
    if new_name.upper() != t.name and new_name.upper() in _existing_predicates(state, doc):
        raise RenameRefused(f"a predicate `{new_name.upper()}` already exists (names are "
                            "case-insensitive): the two would become one")
    return {where: [(s, new_name) for s in spans]
            for where, spans in predicate_sites(state, doc, t.name, True)}


def uri_for(where: str) -> str:
    """The URI of a path (paths come back from the functions above; URIs stay)."""
    return where if ":" in where.split("/", 1)[0] else path_to_uri(where)
