"""Formatting (what ``pslc fmt`` writes) and code actions: the fixes that the
diagnostics' help texts describe, as edits.

An edit set is ``{file: [(span, new text)]}`` keyed by path (or URI for unsaved
buffers), plus files to create; the server turns it into a ``WorkspaceEdit``.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

from pslc.diagnostics import Diagnostic, Severity
from pslc.lsp.analysis import RulesAnalysis, rule_atoms
from pslc.lsp.schema_text import declaration_text
from pslc.lsp.state import Document, State
from pslc.source import Span
from pslc.syntax import ast


# ----------------------------------------------------------- formatting ----
def format_document(text: str, name: str, width: int = 100) -> str | None:
    """The formatted text, or ``None`` when the text has syntax errors."""
    from pslc.errors import ParseError
    from pslc.syntax.unparse import format_text

    try:
        return format_text(text, name, width)
    except ParseError:
        return None


def format_range(an: RulesAnalysis, start: int, end: int, width: int = 100) -> tuple[Span, str] | None:
    """Format the whole rules that ``[start, end]`` touches: the span replaced and its new text."""
    rules = [r for r in an.program.rules if r.span.start <= end and start <= r.span.end]
    if not rules:
        return None
    text = an.text
    a = text.rfind("\n", 0, rules[0].span.start) + 1
    b = text.find("\n", rules[-1].span.end)
    b = len(text) if b == -1 else b
    chunk = text[a:b]
    formatted = format_document(chunk, an.name, width)
    if formatted is None:
        return None
    formatted = formatted.rstrip("\n")
    return (Span(a, b), formatted) if formatted != chunk else None


# --------------------------------------------------------- code actions ----
@dataclass
class Fix:
    title: str
    edits: dict[str, list[tuple[Span, str]]]
    kind: str = "quickfix"          # or "refactor.rewrite"
    diagnostic: Diagnostic | None = None
    preferred: bool = False
    create: list[str] = field(default_factory=list)  # paths of new files (empty first)


def _delete_rule(text: str, rule: ast.Rule) -> Span:
    """The rule's text with its line and one blank line after it, when it has its lines alone."""
    a, b = rule.span.start, rule.span.end
    line_start = text.rfind("\n", 0, a) + 1
    if text[line_start:a].strip() == "":
        a = line_start
    while b < len(text) and text[b] in " \t":
        b += 1
    if b < len(text) and text[b] == "\n" and a == line_start:
        b += 1
        nxt = text.find("\n", b)
        if nxt != -1 and text[b:nxt].strip() == "":
            b = nxt + 1
    return Span(a, b)


def _line_end(text: str, offset: int) -> int:
    end = text.find("\n", offset)
    return len(text) if end == -1 else end


_NOQA = re.compile(r"#\s*noqa:\s*[\w-]+(?:[\s,]+[\w-]+)*", re.IGNORECASE)


def _noqa_fix(an: RulesAnalysis, where: str, d: Diagnostic) -> Fix:
    text = an.text
    rule = an.rule_at(d.span.start)
    end = _line_end(text, rule.span.end if rule is not None else d.span.start)
    line_start = text.rfind("\n", 0, end) + 1
    m = None
    for m in _NOQA.finditer(text, line_start, end):
        pass
    if m is not None and m.end() == end:
        edit = (Span(end, end), f", {d.code}")
    else:
        edit = (Span(end, end), f"  # noqa: {d.code}")
    return Fix(f"Suppress {d.code} ({d.name}) for this rule", {where: [edit]}, diagnostic=d)


def _atom_named(an: RulesAnalysis, span: Span):
    rule = an.rule_at(span.start)
    if rule is None:
        return None
    for atom in rule_atoms(rule):
        if isinstance(atom, ast.Atom) and atom.name_span == span:
            return atom
    return None


def _is_head(an: RulesAnalysis, upper: str) -> bool:
    for rule in an.program.rules:
        if isinstance(rule, ast.LogicalRule):
            if any(isinstance(lit.atom, ast.Atom) and lit.atom.predicate.upper() == upper
                   for lit in rule.head):
                return True
        elif any(s.atom is not None and isinstance(s.atom, ast.Atom)
                 and s.atom.predicate.upper() == upper for s in rule.lhs + rule.rhs):
            return True
    return False


def _declare_fix(state: State, an: RulesAnalysis, d: Diagnostic) -> Fix | None:
    atom = _atom_named(an, d.span)
    if atom is None or not an.schema_path:
        return None
    st = state.schema_text(an.schema_path)
    existing = st.text if st is not None else ""
    at = len(existing)
    sep = "" if existing.endswith("\n") or not existing else "\n"
    decl = sep + declaration_text(atom.predicate, len(atom.args), _is_head(an, atom.predicate.upper()))
    return Fix(f"Declare `{atom.predicate}` in {os.path.basename(an.schema_path)}",
               {an.schema_path: [(Span(at, at), decl)]}, diagnostic=d, preferred=True)


def _schema_fix(an: RulesAnalysis, d: Diagnostic) -> Fix | None:
    """PSL120: write the inferred declarations to ``<stem>.schema.toml`` beside the rules."""
    if not an.path or an.model is None or not an.model.predicates:
        return None
    target = str(Path(an.path).with_name(Path(an.path).stem + ".schema.toml"))
    if os.path.exists(target):
        return None
    body = "# Declarations inferred from the rules by `pslc lsp`; check open/closed.\n"
    for p in an.model.predicates:
        name = next((an.text[s.start:s.end] for s in an.predicates.get(p.name, ())), p.name)
        body += declaration_text(name, p.arity, _is_head(an, p.name))
    return Fix(f"Create {os.path.basename(target)} with the inferred declarations",
               {target: [(Span(0, 0), body)]}, diagnostic=d, create=[target])


def _percent_fix(an: RulesAnalysis, where: str, d: Diagnostic) -> Fix | None:
    seg = an.text[d.span.start:d.span.end]
    m = re.search(r"[%^]", seg)
    if m is None:
        return None
    at = d.span.start + m.start()
    return Fix("Use `!=` (every pair of different constants)", {where: [(Span(at, at + 1), "!=")]},
               diagnostic=d, preferred=True)


def _exponent_removal(text: str, span: Span) -> Span:
    a = span.start
    while a > 0 and text[a - 1] in " \t":
        a -= 1
    return Span(a, span.end)


def _syntax_fix(an: RulesAnalysis, where: str, d: Diagnostic) -> Fix | None:
    text, span = an.text, d.span
    if d.code == "PSL002":
        return Fix("Add ` .` (a hard constraint)", {where: [(Span(span.end, span.end), " .")]},
                   diagnostic=d, preferred=True)
    if d.code == "PSL008" and text[span.start:span.start + 1] == ".":
        return Fix(f"Write `0{text[span.start:span.end]}`", {where: [(Span(span.start, span.start), "0")]},
                   diagnostic=d, preferred=True)
    if d.code == "PSL013":
        at = text.find("^", span.start, max(span.end, span.start + 1))
        if at == -1:
            return None
        end = at + 1
        while end < len(text) and text[end] in " \t":
            end += 1
        while end < len(text) and text[end].isdigit():
            end += 1
        return Fix("Remove `^2` (hard rules are not squared)",
                   {where: [(_exponent_removal(text, Span(at, end)), "")]}, diagnostic=d, preferred=True)
    return None


def _spaced_fix(an: RulesAnalysis, where: str, d: Diagnostic) -> Fix | None:
    """PSL213: ``& &`` -> ``&&`` (what ``pslc fmt`` writes); none when a comment stands
    inside the operator (replacing the text would drop it: the help says to move it)."""
    written = an.text[d.span.start:d.span.end]
    if len(written) < 2 or written[1:-1].strip():
        return None
    usual = written[0] + written[-1]
    return Fix(f"Write `{usual}` for `{' '.join(written.split())}`", {where: [(d.span, usual)]},
               diagnostic=d, preferred=True)


_GREEDY_HELP = re.compile(r"write it after the atom: `([^`]+)`; to keep this reading, write `([^`]+)`$")


def _greedy_fixes(an: RulesAnalysis, where: str, d: Diagnostic) -> list[Fix]:
    """PSL211: the two spellings its help gives, each replacing the summand: the constant
    after the atom (what was probably meant), or the reading made explicit (same model)."""
    m = _GREEDY_HELP.search(d.help or "")
    if m is None:
        return []
    separate, reading = m.groups()
    return [Fix(f"Write `{separate}` (add the constant)", {where: [(d.span, separate)]}, diagnostic=d),
            Fix(f"Write `{reading}` (keep the reading)", {where: [(d.span, reading)]}, diagnostic=d)]


def _rule_refactors(an: RulesAnalysis, where: str, start: int, end: int) -> list[Fix]:
    out = []
    for rule in an.program.rules:
        if not (rule.span.start <= end and start <= rule.span.end) or rule.weight is None:
            continue
        exp = rule.exponent_span
        if rule.squared and exp is not None:
            out.append(Fix("Make the penalty linear (remove `^2`)",
                           {where: [(_exponent_removal(an.text, exp), "")]}, kind="refactor.rewrite"))
        elif not rule.squared:
            if exp is not None:
                edit = (exp, "^2")
            else:
                at = rule.span.end
                if isinstance(rule, ast.ArithmeticRule) and rule.filters:
                    at = rule.filters[0].span.start
                    while at > 0 and an.text[at - 1] in " \t\n":
                        at -= 1
                edit = (Span(at, at), " ^2")
            out.append(Fix("Square the hinge (add `^2`)", {where: [edit]}, kind="refactor.rewrite"))
    return out


def _overlaps(d: Diagnostic, an: RulesAnalysis, start: int, end: int) -> bool:
    return (d.source is not None and d.span is not None and d.source.name == an.name
            and d.span.start <= end and start <= d.span.end)


def _fix_for(state: State, an: RulesAnalysis, where: str, d: Diagnostic) -> Fix | None:
    if d.code == "PSL202":
        rule = an.rule_at(d.span.start)
        if rule is not None:
            return Fix("Delete the duplicate rule (its weight has no effect)",
                       {where: [(_delete_rule(an.text, rule), "")]}, diagnostic=d, preferred=True)
    elif d.code == "PSL203":
        return _percent_fix(an, where, d)
    elif d.code == "PSL101":
        return _declare_fix(state, an, d)
    elif d.code in ("PSL002", "PSL008", "PSL013"):
        return _syntax_fix(an, where, d)
    elif d.code == "PSL213":
        return _spaced_fix(an, where, d)
    elif d.code == "PSL205":
        rule = an.rule_at(d.span.start)
        if rule is not None:
            return Fix("Delete the rule (its weight is negligible)",
                       {where: [(_delete_rule(an.text, rule), "")]}, diagnostic=d)
    return None


def code_actions(state: State, doc: Document, start: int, end: int) -> list[Fix]:
    """Quick fixes for the diagnostics that touch ``[start, end]``, then refactorings."""
    an = state.analysis(doc.uri)
    if an is None:
        return []
    where = doc.path or doc.uri
    out: list[Fix] = []
    for d in an.diagnostics:
        if d.code == "PSL120" and d.source is None and start <= _line_end(an.text, 0):
            fix = _schema_fix(an, d)
            if fix is not None:
                out.append(fix)
            continue
        if not _overlaps(d, an, start, end):
            continue
        fix = _fix_for(state, an, where, d)
        if fix is not None:
            out.append(fix)
        if d.code == "PSL211":
            out.extend(_greedy_fixes(an, where, d))
        if d.severity is not Severity.ERROR:
            out.append(_noqa_fix(an, where, d))
    return out + _rule_refactors(an, where, start, end)


_DECLARED = re.compile(r"predicate `(\w+)` is declared but no rule")


def schema_actions(state: State, doc: Document, diagnostics: list[tuple[str, str]]) -> list[Fix]:
    """Fixes in a schema document, from its diagnostics' ``(code, message)``: PSL207 removes
    the unused declaration."""
    if not doc.path:
        return []
    st = state.schema_text(doc.path)
    out = []
    for code, message in diagnostics:
        m = _DECLARED.search(message)
        if code != "PSL207" or m is None or st is None:
            continue
        body = st.section_body(m.group(1))
        if body is not None:
            out.append(Fix(f"Remove the declaration of `{m.group(1)}`", {doc.path: [(body, "")]}))
    return out
