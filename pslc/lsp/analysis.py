"""One rule document, analysed: syntax tree, resolved model, diagnostics and a name index.

This is the only module of the server that calls the front end (parse, resolve,
lint, the configuration and schema look-up); the feature modules read the
:class:`RulesAnalysis` it builds. Nothing here knows about the protocol.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from pslc._gc import gc_paused
from pslc.diagnostics import Diagnostic
from pslc.source import SourceFile, Span
from pslc.syntax import ast


@dataclass(frozen=True, slots=True)
class VarOcc:
    """One occurrence of a variable name in a rule: ``kind`` is ``var`` or ``sum`` (``+X``,
    ``|X|`` and a filter's key)."""

    name: str
    span: Span  # the identifier only
    kind: str


@dataclass
class RulesAnalysis:
    """What the server knows about one rule document after a change."""

    name: str                     # the path, or the URI for a document without one
    path: str | None              # a file-system path, when the document has one
    #: the analysed text (``\r\n`` as ``\n``): every span of the analysis is an offset in
    #: it; of a large document, the incremental parser's virtual text (the document's
    #: lines, with runs of spaces after some: :meth:`position_index` maps its offsets)
    text: str
    program: ast.Program
    model: object | None          # pslc.model.ir.Model
    schema: object | None         # pslc.model.schema.Schema
    schema_path: str | None
    diagnostics: list[Diagnostic]
    #: the document's text, where :attr:`text` is a virtual text (else ``None``: the same)
    doc_text: str | None = None
    #: the virtual text's layout (:meth:`pslc.lsp.incremental.IncrementalParser.layout`)
    layout: tuple | None = None
    _predicates: dict[str, list[Span]] | None = field(default=None, repr=False)
    _rule_starts: list[int] | None = field(default=None, repr=False)

    @property
    def source(self) -> SourceFile:
        return self.program.source

    @property
    def document_text(self) -> str:
        """The text of the document this is the analysis of."""
        return self.text if self.doc_text is None else self.doc_text

    @property
    def predicates(self) -> dict[str, list[Span]]:
        """UPPER name -> the spans of its names, in order (made on first use)."""
        if self._predicates is None:
            self._predicates = _index(self.program)
        return self._predicates

    def position_index(self, doc_index):
        """What turns this analysis's offsets into the document's positions and back
        (``doc_index``, the document's :class:`~pslc.lsp.text.LineIndex`, or a
        :class:`~pslc.lsp.incremental.VirtualIndex` over it)."""
        if self.layout is None:
            return doc_index
        from pslc.lsp.incremental import VirtualIndex

        return VirtualIndex(doc_index, *self.layout)

    def rule_at(self, offset: int) -> ast.Rule | None:
        """The rule whose text holds ``offset`` (its end included)."""
        import bisect

        rules = self.program.rules
        if self._rule_starts is None:
            self._rule_starts = [r.span.start for r in rules]
        i = bisect.bisect_right(self._rule_starts, offset) - 1
        if 0 <= i < len(rules) and rules[i].span.start <= offset <= rules[i].span.end:
            return rules[i]
        return None

    def predicate_at(self, offset: int) -> tuple[str, Span] | None:
        """The predicate name under ``offset``: (UPPER name, its span)."""
        rule = self.rule_at(offset)
        if rule is None:
            return None
        for atom in rule_atoms(rule):
            if isinstance(atom, ast.Atom) and atom.name_span.start <= offset <= atom.name_span.end:
                return atom.predicate.upper(), atom.name_span
        return None

    def variable_at(self, offset: int) -> tuple[ast.Rule, VarOcc] | None:
        rule = self.rule_at(offset)
        if rule is None:
            return None
        for occ in rule_variables(rule, self.text):
            if occ.span.start <= offset <= occ.span.end:
                return rule, occ
        return None

    def predicate_info(self, name: str):
        """The resolved :class:`~pslc.model.ir.Predicate` of ``name``, if any."""
        model = self.model
        return model.predicate(name) if model is not None else None


# ------------------------------------------------------------- walking ----
def rule_atoms(rule: ast.Rule) -> list[ast.AnyAtom]:
    """Every atom of a rule in source order: literals, summands and filter atoms."""
    if isinstance(rule, ast.LogicalRule):
        return [lit.atom for lit in rule.body + rule.head]
    atoms = [s.atom for s in rule.lhs + rule.rhs if s.atom is not None]
    for f in rule.filters:
        atoms += list(_formula_atoms(f.formula))
    return atoms


def _formula_atoms(f):
    if isinstance(f, ast.FilterNot):
        yield from _formula_atoms(f.operand)
    elif isinstance(f, (ast.FilterAnd, ast.FilterOr)):
        for o in f.operands:
            yield from _formula_atoms(o)
    else:
        yield f


def _terms(atom: ast.AnyAtom) -> tuple:
    if isinstance(atom, ast.SpecialAtom):
        return (atom.left, atom.right)
    return atom.args


def _name_span(text: str, name: str, span: Span) -> Span:
    """The span of ``name`` inside ``span`` (which may hold ``+``, ``|`` around it)."""
    at = text.find(name, span.start, span.end)
    return Span(at, at + len(name)) if at >= 0 else span


def _coefficient_vars(c, text: str, out: list[VarOcc]) -> None:
    if isinstance(c, ast.Cardinality):
        out.append(VarOcc(c.variable, _name_span(text, c.variable, c.span), "sum"))
    elif isinstance(c, (ast.MinMax, ast.BinaryCoefficient)):
        _coefficient_vars(c.left, text, out)
        _coefficient_vars(c.right, text, out)


def rule_variables(rule: ast.Rule, text: str) -> list[VarOcc]:
    """Every variable occurrence of a rule, in source order."""
    out: list[VarOcc] = []
    for atom in rule_atoms(rule):
        for t in _terms(atom):
            if isinstance(t, ast.Variable):
                out.append(VarOcc(t.name, t.span, "var"))
            elif isinstance(t, ast.SumVariable):
                out.append(VarOcc(t.name, _name_span(text, t.name, t.span), "sum"))
    if isinstance(rule, ast.ArithmeticRule):
        for s in rule.lhs + rule.rhs:
            _coefficient_vars(s.coefficient, text, out)
        for f in rule.filters:
            out.append(VarOcc(f.variable, f.variable_span, "sum"))
    out.sort(key=lambda o: o.span.start)
    return out


def _index(program: ast.Program) -> dict[str, list[Span]]:
    out: dict[str, list[Span]] = {}
    for rule in program.rules:
        for atom in rule_atoms(rule):
            if isinstance(atom, ast.Atom):
                out.setdefault(atom.predicate.upper(), []).append(atom.name_span)
    return out


# ------------------------------------------------------------ analysing ----
def _inferred_note(name: str) -> Diagnostic:
    stem = Path(name).stem if name and not name.startswith(("<", "untitled:")) else "rules"
    return Diagnostic("PSL120", "no schema found: predicates are inferred from their use", path=name,
                      line=1, column=1,
                      help=f"declare them in `{stem}.schema.toml` beside the rules; checks that "
                           "need declarations were skipped")


def find_schema_path(path: str | None) -> str | None:
    """The schema file the front end would use for the rule file at ``path``."""
    if not path:
        return None
    from pslc.model.schema import find_schema

    found = find_schema(Path(path))
    return os.fspath(found) if found is not None else None


def _config(path: str | None, diags: list[Diagnostic]):
    from pslc.config import PslcConfig, load_config
    from pslc.errors import ConfigError

    if not path:
        return PslcConfig()
    try:
        return load_config(start=Path(path).parent)
    except ConfigError as e:
        diags.extend(e.diagnostics)
        return PslcConfig()


def parse_text(name: str, text: str) -> tuple[ast.Program, list[Diagnostic]]:
    """Parse rule text (already normalised): the tree and the syntax diagnostics."""
    from pslc.syntax.parse import parse_source

    return parse_source(SourceFile(name, text))


def analyse_rules(name: str, path: str | None, text: str, schema_source=None,
                  lint: bool = True, incremental=None) -> RulesAnalysis:
    """Parse, resolve and lint a rule document (see :func:`_analyse`)."""
    with gc_paused():  # the front end builds acyclic trees; a collection would rescan them
        return _analyse(name, path, text, schema_source, lint, incremental)


def _analyse(name: str, path: str | None, text: str, schema_source, lint: bool,
             incremental) -> RulesAnalysis:
    """Parse, resolve and lint a rule document with :func:`pslc.front.front_end`.

    Args:
        name: how diagnostics name the document (its path when it has one).
        path: its file-system path, which locates the schema and the settings.
        text: the normalised text.
        schema_source: ``(schema_path, SchemaText or None)``: the schema to use (an
            editor's unsaved text wins over the disk), or ``None`` for none.
        lint: run the linter (the server does; references and rename only parse).
        incremental: an :class:`~pslc.lsp.incremental.IncrementalParser` for the
            document, or ``None``. With one, the analysis is of its virtual text
            (offsets are virtual: :meth:`RulesAnalysis.position_index` maps them); the
            diagnostics are those of a from-scratch analysis.
    """
    from pslc.front import front_end

    schema, schema_path, schema_diags = None, None, []
    if schema_source is not None:
        schema_path, schema_text = schema_source
        if schema_text is not None:
            schema = schema_text.schema
            if schema is None:  # the schema has errors: they are reported on the schema
                schema_diags.append(Diagnostic(
                    "PSL401", f"the schema `{schema_path}` has errors; predicates are inferred",
                    path=name, line=1, column=1, help="fix the schema file"))
    if incremental is not None:
        source, _, _ = incremental.update(text)
        fe = front_end(source, schema=schema, find=False, parse=incremental.parse,
                       resolve_cache=incremental.resolve_cache)
        program = incremental.program
    else:
        fe = front_end(SourceFile(name, text), schema=schema, find=False)
        program = fe.model.program
    # the front end's note on inferred declarations, as the editor words it (or the
    # schema's errors, when there is a schema that does not load)
    notes = schema_diags if schema_source is not None else [_inferred_note(name)]
    all_diags = _with_notes(fe.diagnostics, notes)
    model = fe.model
    if lint:
        from pslc.lint import lint_model

        cfg_diags: list[Diagnostic] = []
        cfg = _config(path, cfg_diags)
        all_diags = lint_model(model, all_diags, cfg, schema=schema,
                               cache=incremental.lint_cache if incremental is not None else None
                               ) + cfg_diags
    if incremental is not None:
        return RulesAnalysis(name, path, program.source.text, program, model, schema, schema_path,
                             all_diags, doc_text=text, layout=incremental.layout())
    return RulesAnalysis(name, path, text, program, model, schema, schema_path, all_diags)


def _with_notes(diags: list[Diagnostic], notes: list[Diagnostic]) -> list[Diagnostic]:
    """The front end's diagnostics with its PSL120 note replaced by ``notes`` (in its place:
    after the syntax diagnostics, before resolution's)."""
    out: list[Diagnostic] = []
    for d in diags:
        out.extend(notes if d.code == "PSL120" else (d,))
    return out
