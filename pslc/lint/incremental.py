"""The per-rule checks' diagnostics of unchanged rules, kept from one lint of a document
to the next (the language server's large-file path).

A check registered with ``per_rule=True`` says of each rule what follows from that
rule, the predicates, the schema and the settings alone (and, with a ``rule_key``,
from one whole-model analysis, such as the argument types of PSL204). :class:`LintCache`
runs such checks only on the rules whose source node is new (an incremental parser
keeps the nodes of the text that did not change) and reuses, for the others, what
they said last time, moved onto the new source text. Another set of predicates (ids,
arities, declarations), another schema or other settings empty the cache; another
``rule_key`` runs that check on every rule again.
"""

from __future__ import annotations

import bisect

from pslc.diagnostics import Diagnostic, with_source
from pslc.lint.context import LintContext


class LintCache:
    """Per rule node: the diagnostics of each per-rule check (see the module)."""

    def __init__(self):
        self.fingerprint = None
        self.entries: dict[int, tuple] = {}   # id(node) -> (node, {code: [Diagnostic]})
        self.keys: dict[str, object] = {}     # code -> its rule_key when the entries were made
        self.index: dict = {}                 # LintContext.memo's, for these predicates
        self.checked_rules = 0                # rules the last lint checked afresh

    def memo(self, fingerprint) -> tuple[dict, dict]:
        """The per-rule analyses memo for a context (see :attr:`LintContext.memo`)."""
        if fingerprint != self.fingerprint:
            self.fingerprint, self.entries, self.keys, self.index = fingerprint, {}, {}, {}
        old, self.index = self.index, {}
        return old, self.index

    def run(self, ctx: LintContext, checks: list) -> list[Diagnostic]:
        """The diagnostics of ``checks`` (per-rule checks) over every rule of ``ctx``
        (after :meth:`memo` with this lint's fingerprint)."""
        keys = {c.code: c.rule_key(ctx) if c.rule_key is not None else None for c in checks}
        stale = [c for c in checks if c.code not in self.keys or self.keys[c.code] != keys[c.code]]
        kept = [c.code for c in checks if c not in stale]
        old, new = self.entries, {}
        source = ctx.source
        out: list[Diagnostic] = []
        fresh_nodes, all_nodes = [], []
        for rule in ctx.rules():
            node = rule.node
            all_nodes.append(node)
            hit = old.get(id(node))
            if hit is not None and hit[0] is node:
                found = new[id(node)] = (node, {c: hit[1][c] for c in kept if c in hit[1]})
                for diags in found[1].values():
                    out.extend(with_source(d, source) for d in diags)
            else:
                fresh_nodes.append(node)
                new[id(node)] = (node, {})
        self.checked_rules = len(fresh_nodes)
        if fresh_nodes and len(stale) < len(checks):
            fresh = {id(n) for n in fresh_nodes}
            sub = ctx.restricted(r for r in ctx.model.rules if id(r.node) in fresh)
            _assign(sub, [c for c in checks if c not in stale], fresh_nodes, new, out)
        if stale:
            _assign(ctx, stale, all_nodes, new, out)
        self.entries, self.keys = new, keys
        return out


def _assign(ctx: LintContext, checks: list, nodes: list, entries: dict, out: list) -> None:
    """Run ``checks`` on ``ctx`` and file each diagnostic under the rule node it lies in."""
    starts = [n.span.start for n in nodes]
    for chk in checks:
        for d in chk.func(ctx):
            out.append(d)
            at = d.span.start if d.span is not None else 0
            node = nodes[max(0, bisect.bisect_right(starts, at) - 1)]
            entries[id(node)][1].setdefault(chk.code, []).append(d)
