"""File layout for ``pslc fmt``: rules one after another, comments kept in place.

Each comment is attached by its span:

* a comment after a rule, on the line where the rule ends, *trails* it and stays
  at the end of the rule's last line (two spaces before it);
* a comment inside a rule (between its tokens) moves to its own line just
  before the rule; a ``noqa`` comment inside a rule trails it instead, so it
  still covers the rule's lines;
* a block comment spanning lines never trails (the lines after its first would
  start a new line of the rule's text): it moves before the rule; block comments
  trail before line comments, which end the line;
* any other comment *leads* the next rule (or ends the file).

One blank line is kept wherever the source had one or more between two rules
or comments; none is added.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from pslc.syntax import ast

_NOQA_HINT = "noqa"


@dataclass
class _Slot:
    rule: ast.Rule
    first: int
    last: int
    leading: list[ast.Comment] = field(default_factory=list)
    inside: list[ast.Comment] = field(default_factory=list)
    trailing: list[ast.Comment] = field(default_factory=list)


def _line(source, offset: int) -> int:
    return source.line_col(offset)[0]


def _last_line(source, span) -> int:
    return _line(source, max(span.start, span.end - 1))


def _attach(program: ast.Program) -> tuple[list[_Slot], list[ast.Comment]]:
    src = program.source
    rules = sorted(program.rules, key=lambda r: r.span.start)
    slots = [_Slot(r, _line(src, r.span.start), _last_line(src, r.span)) for r in rules]
    tail: list[ast.Comment] = []
    k = 0  # index of the first rule that ends after the comment starts
    for c in sorted(program.comments, key=lambda c: c.span.start):
        while k < len(slots) and slots[k].rule.span.end <= c.span.start:
            k += 1
        cline = _line(src, c.span.start)
        if k < len(slots) and slots[k].rule.span.start < c.span.start:
            slot = slots[k]
            if _NOQA_HINT in c.text.lower():
                slot.trailing.append(c)
            else:
                slot.inside.append(c)
            continue
        prev = slots[k - 1] if k > 0 else None
        if prev is not None and cline == _last_line(src, prev.rule.span) and (
                k == len(slots) or slots[k].rule.span.start > c.span.start):
            prev.trailing.append(c)
            prev.last = max(prev.last, _last_line(src, c.span))
        elif k < len(slots):
            slots[k].leading.append(c)
        else:
            tail.append(c)
    return slots, tail


def _comment_text(c: ast.Comment) -> str:
    return c.text.rstrip()


def _settle(slot: _Slot) -> None:
    """Multi-line block comments lead; the other trailing comments put line comments last."""
    moved = [c for c in slot.trailing if "\n" in c.text]
    slot.inside += moved
    rest = [c for c in slot.trailing if "\n" not in c.text]
    slot.trailing = [c for c in rest if c.text.startswith("/*")] + \
        [c for c in rest if not c.text.startswith("/*")]


def layout(program: ast.Program, render: Callable[[ast.Rule, ast.Rule | None], list[str]]) -> str:
    """The whole file: ``render(rule, next_rule)`` gives the lines of one rule."""
    src = program.source
    slots, tail = _attach(program)
    for slot in slots:
        _settle(slot)
    out: list[str] = []
    prev_last: int | None = None

    def gap(first: int) -> None:
        if prev_last is not None and first > prev_last + 1 and out and out[-1] != "":
            out.append("")

    for k, slot in enumerate(slots):
        for c in slot.leading:
            gap(_line(src, c.span.start))
            out.extend(_comment_text(c).split("\n"))
            prev_last = _last_line(src, c.span)
        gap(slot.first)
        for c in slot.inside:
            out.extend(_comment_text(c).split("\n"))
        lines = render(slot.rule, slots[k + 1].rule if k + 1 < len(slots) else None)
        if slot.trailing:
            lines[-1] += "  " + "  ".join(_comment_text(c) for c in slot.trailing)
        out.extend("\n".join(lines).split("\n"))
        prev_last = slot.last
    for c in tail:
        gap(_line(src, c.span.start))
        out.extend(_comment_text(c).split("\n"))
        prev_last = _last_line(src, c.span)
    return "\n".join(out).rstrip("\n") + "\n"
