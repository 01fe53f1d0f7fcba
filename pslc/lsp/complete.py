"""Completion: predicate names with their arguments, constants of the declared
domain of the argument under the cursor, and the variables of the rule being
written.

The text around the cursor is usually not a valid rule while it is being typed,
so the context is read lexically: the unclosed ``(`` before the cursor and the
name in front of it give the predicate and the argument position.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from pslc.lsp.analysis import RulesAnalysis, rule_variables

_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_STRING = re.compile(r"'(?:\\.|[^\\'\n])*'?|\"(?:\\.|[^\\\"\n])*\"?")
_COMMENT = re.compile(r"#[^\n]*|//[^\n]*|/\*.*?(?:\*/|\Z)", re.DOTALL)


@dataclass(frozen=True)
class Item:
    label: str
    kind: str            # "predicate", "constant", "variable"
    detail: str = ""
    insert: str | None = None   # a snippet, when it differs from the label
    sort: str = ""


_END = re.compile(r"(?:\.|\^[12])[ \t]*(?:#[^\n]*|//[^\n]*)?\n")


def _statement_start(text: str, offset: int) -> int:
    """Where the rule being typed starts: after the last blank line, or after a line that
    ends a rule (``.`` or ``^2``) before the cursor (a rough cut, enough to scope names)."""
    blank = text.rfind("\n\n", 0, offset)
    start = blank + 2 if blank != -1 else 0
    for m in _END.finditer(text, start, offset):
        start = m.end()
    return start


def _masked(segment: str) -> str:
    """``segment`` with strings and comments blanked out (same length)."""
    def blank(m):
        return re.sub(r"[^\n]", " ", m.group(0))
    return _STRING.sub(blank, _COMMENT.sub(blank, segment))


def argument_context(text: str, offset: int) -> tuple[str, int] | None:
    """The predicate and 0-based argument index when the cursor is inside ``NAME(...``."""
    start = _statement_start(text, offset)
    seg = _masked(text[start:offset])
    depth, commas = 0, 0
    for i in range(len(seg) - 1, -1, -1):
        ch = seg[i]
        if ch == ")":
            depth += 1
        elif ch == "(":
            if depth == 0:
                m = re.search(r"([A-Za-z_][A-Za-z0-9_]*)\s*$", seg[:i])
                return (m.group(1), commas) if m else None
            depth -= 1
        elif ch == "," and depth == 0:
            commas += 1
    return None


def _scope_variables(an: RulesAnalysis | None, text: str, offset: int) -> list[str]:
    names: list[str] = []
    rule = an.rule_at(offset) if an is not None else None
    if rule is not None:
        names = [o.name for o in rule_variables(rule, an.text)]
    start = _statement_start(text, offset)
    end = text.find("\n\n", offset)
    end = len(text) if end == -1 else end
    seg = _masked(text[start:end])
    for m in _IDENT.finditer(seg):
        after = seg[m.end():m.end() + 40].lstrip()
        before = seg[:m.start()].rstrip()[-1:]
        if after.startswith("(") or before == "@" or (before.isdigit() if before else False):
            continue
        if start + m.start() <= offset <= start + m.end():
            continue  # the word being typed
        if m.group(0)[0].isdigit() or m.group(0) in ("e", "E"):
            continue
        names.append(m.group(0))
    seen, out = set(), []
    for n in names:
        if n not in seen:
            seen.add(n)
            out.append(n)
    return out


def _predicates(an: RulesAnalysis | None) -> dict[str, tuple[str, tuple[str, ...], str]]:
    """UPPER name -> (name as written, argument names, open/closed)."""
    out: dict[str, tuple[str, tuple[str, ...], str]] = {}
    if an is None:
        return out
    if an.schema is not None:
        for upper, decl in an.schema.predicates.items():
            state = "open" if decl.open else "closed" if decl.open is False else ""
            out[upper] = (decl.name, tuple(decl.args), state)
    if an.model is not None:
        for p in an.model.predicates:
            if p.name not in out:
                spans = an.predicates.get(p.name, ())
                name = an.text[spans[0].start:spans[0].end] if spans else p.name
                out[p.name] = (name, p.arg_names, "inferred")
    return out


def _quote(value: str) -> str:
    return "'" + value.replace("\\", "\\\\").replace("'", "\\'") + "'"


def complete(an: RulesAnalysis | None, text: str, offset: int) -> list[Item]:
    """The items for the cursor at ``offset`` in ``text`` (the document's current text)."""
    items: list[Item] = []
    preds = _predicates(an)
    ctx = argument_context(text, offset)
    in_quote = offset > 0 and text[offset - 1] in "'\"" and ctx is not None
    if ctx is not None:
        name, arg = ctx
        decl = an.schema.get(name) if an is not None and an.schema is not None else None
        pred = an.predicate_info(name) if an is not None else None
        domains = decl.domain_list() if decl is not None else (pred.domains if pred else ())
        if arg < len(domains) and domains[arg] is not None:
            args = tuple(decl.args) if decl is not None else pred.arg_names
            for value in sorted(domains[arg]):
                items.append(Item(_quote(value), "constant", f"{name.upper()}.{args[arg]}",
                                  insert=value if in_quote else _quote(value), sort=f"0{value}"))
        if in_quote:
            return items
        for v in _scope_variables(an, text, offset):
            items.append(Item(v, "variable", "variable of this rule", sort=f"1{v}"))
        return items
    for upper, (name, args, state) in sorted(preds.items()):
        snippet = f"{name}(" + ", ".join(f"${{{i + 1}:{a}}}" for i, a in enumerate(args)) + ")"
        detail = f"{upper}({', '.join(args)})" + (f" — {state}" if state else "")
        items.append(Item(name, "predicate", detail, insert=snippet, sort=f"0{upper}"))
    for v in _scope_variables(an, text, offset):
        items.append(Item(v, "variable", "variable of this rule", sort=f"1{v}"))
    return items
