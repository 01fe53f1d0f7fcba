"""Document symbols (an outline of the rules), folding ranges and semantic tokens."""

from __future__ import annotations

import re
from dataclasses import dataclass

from pslc.lsp.analysis import RulesAnalysis, rule_atoms, rule_variables
from pslc.lsp.schema_text import SchemaText
from pslc.lsp.text import LineIndex
from pslc.source import Span
from pslc.syntax import ast

# the semantic token legend (indices are what the encoding refers to)
TOKEN_TYPES = ["function", "variable", "parameter", "string", "number", "comment", "operator"]
TOKEN_MODIFIERS = ["declaration", "readonly"]
_T = {name: i for i, name in enumerate(TOKEN_TYPES)}
_READONLY = 1 << TOKEN_MODIFIERS.index("readonly")


# -------------------------------------------------------------- symbols ----
@dataclass(frozen=True)
class Symbol:
    name: str
    detail: str
    kind: str          # "rule", "constraint", "predicate"
    span: Span
    selection: Span


def rule_detail(rule: ast.Rule) -> str:
    if isinstance(rule, ast.LogicalRule):
        shape = "logical"
    else:
        shape = f"arithmetic {rule.relation}"
    if rule.weight is None:
        return f"hard {shape} constraint"
    return f"{shape}, weight {rule.weight.text}, " + ("squared hinge" if rule.squared else "linear hinge")


def _rule_name(text: str, rule: ast.Rule, limit: int = 72) -> str:
    name = " ".join(text[rule.span.start:rule.span.end].split())
    return name if len(name) <= limit else name[:limit - 1] + "…"


def rule_symbols(an: RulesAnalysis) -> list[Symbol]:
    out = []
    for rule in an.program.rules:
        sel = rule.weight.span if rule.weight is not None else Span(
            rule.span.start, min(rule.span.end, _eol(an.text, rule.span.start)))
        out.append(Symbol(_rule_name(an.text, rule), rule_detail(rule),
                          "rule" if rule.weight is not None else "constraint", rule.span, sel))
    return out


def schema_symbols(st: SchemaText) -> list[Symbol]:
    out = []
    schema = st.schema
    for upper, (name, span) in st.sections.items():
        body = st.section_body(upper) or span
        decl = schema.get(upper) if schema is not None else None
        detail = ""
        if decl is not None:
            state = "open" if decl.open else "closed" if decl.open is False else "undeclared"
            detail = f"{upper}({', '.join(decl.args)}), {state}"
        out.append(Symbol(name, detail, "predicate", Span(body.start, body.end), span))
    return out


def _eol(text: str, offset: int) -> int:
    end = text.find("\n", offset)
    return len(text) if end == -1 else end


# -------------------------------------------------------------- folding ----
def folding_ranges(an: RulesAnalysis, index: LineIndex) -> list[tuple[int, int, str | None]]:
    """``(start line, end line, kind)`` (0-based): rules over several lines, long comments and
    runs of line comments."""
    out: list[tuple[int, int, str | None]] = []
    for rule in an.program.rules:
        a = index.position(rule.span.start)[0]
        b = index.position(max(rule.span.start, rule.span.end - 1))[0]
        if b > a:
            out.append((a, b, None))
    run: list[int] = []
    for c in an.program.comments:
        a = index.position(c.span.start)[0]
        b = index.position(max(c.span.start, c.span.end - 1))[0]
        if b > a:
            out.append((a, b, "comment"))
            continue
        if run and a == run[-1] + 1 and index.line_text(a).lstrip().startswith(("#", "//")):
            run.append(a)
            continue
        if len(run) > 1:
            out.append((run[0], run[-1], "comment"))
        line_only = index.line_text(a).lstrip().startswith(("#", "//"))
        run = [a] if line_only else []
    if len(run) > 1:
        out.append((run[0], run[-1], "comment"))
    return sorted(out)


def schema_folding(st: SchemaText, index: LineIndex) -> list[tuple[int, int, str | None]]:
    out = []
    for upper in st.sections:
        body = st.section_body(upper)
        if body is None:
            continue
        a = index.position(body.start)[0]
        end = body.end
        while end > body.start and st.text[end - 1] in " \t\r\n":
            end -= 1
        b = index.position(end)[0]
        if b > a:
            out.append((a, b, "region"))
    return out


# ------------------------------------------------------- semantic tokens ----
_NUMBER = re.compile(r"[0-9.][0-9.eE+-]*")


def _coefficient_numbers(c, out: list[Span]) -> None:
    if isinstance(c, ast.Number):
        out.append(c.span)
    elif isinstance(c, (ast.MinMax, ast.BinaryCoefficient)):
        _coefficient_numbers(c.left, out)
        _coefficient_numbers(c.right, out)


def _rule_tokens(an: RulesAnalysis, rule: ast.Rule, closed: set[str], out: list) -> None:
    text = an.text
    if rule.weight is not None:
        out.append((rule.weight.span, _T["number"], 0))
    for atom in rule_atoms(rule):
        if isinstance(atom, ast.Atom):
            mods = _READONLY if atom.predicate.upper() in closed else 0
            out.append((atom.name_span, _T["function"], mods))
            args = atom.args
        else:
            args = (atom.left, atom.right)
        for t in args:
            if isinstance(t, ast.Constant):
                out.append((t.span, _T["string"], 0))
    for occ in rule_variables(rule, text):
        out.append((occ.span, _T["parameter"] if occ.kind == "sum" else _T["variable"], 0))
    if isinstance(rule, ast.ArithmeticRule):
        nums: list[Span] = []
        for s in rule.lhs + rule.rhs:
            _coefficient_numbers(s.coefficient, nums)
        for span in nums:
            # a folded constant (a negation, a moved term) has a span over its source text
            seg = text[span.start:span.end]
            if span.end > span.start and _NUMBER.fullmatch(seg):
                out.append((span, _T["number"], 0))
    if rule.exponent_span is not None:
        out.append((rule.exponent_span, _T["operator"], 0))


def semantic_tokens(an: RulesAnalysis, index: LineIndex, start: int = 0,
                    end: int | None = None) -> list[int]:
    """The protocol's relative encoding of every token in ``[start, end)``."""
    end = len(an.text) if end is None else end
    closed = set()
    if an.model is not None:
        closed = {p.name for p in an.model.predicates if p.closed}
    found: list[tuple[Span, int, int]] = []
    for rule in an.program.rules:
        if rule.span.end >= start and rule.span.start <= end:
            _rule_tokens(an, rule, closed, found)
    for c in an.program.comments:
        if c.span.end >= start and c.span.start <= end:
            found.append((c.span, _T["comment"], 0))
    found.sort(key=lambda x: (x[0].start, -x[0].end))
    data: list[int] = []
    prev_line = prev_col = 0
    last_end = -1
    for span, typ, mods in found:
        if span.start < last_end or span.end <= span.start:
            continue  # overlapping or empty: the protocol wants disjoint tokens
        last_end = span.end
        for a, b in _line_pieces(an.text, span):
            line, col = index.position(a)
            _, col_end = index.position(b)
            length = col_end - col
            if length <= 0:
                continue
            data += [line - prev_line, col - prev_col if line == prev_line else col, length, typ, mods]
            prev_line, prev_col = line, col
    return data


def _line_pieces(text: str, span: Span):
    """A span cut at line breaks (a block comment over three lines is three tokens)."""
    a = span.start
    while True:
        nl = text.find("\n", a, span.end)
        if nl == -1:
            yield a, span.end
            return
        b = nl - 1 if nl > a and text[nl - 1] == "\r" else nl
        yield a, b
        a = nl + 1
