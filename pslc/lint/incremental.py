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

The cross-rule checks that read how each predicate is used (PSL208, PSL210:
:func:`pslc.lint.checks._roles.predicate_roles`) get those roles from
:class:`RolesCache`: each rule's own roles (:func:`~pslc.lint.checks._roles.rule_roles`)
are kept by rule node (and predicate name: they outlive a change of the predicates'
ids), and per predicate the number of rules that raise, lower or infer it and where
it is first named, so that a lint after a change costs the changed rules and one
step per predicate, not a walk of every rule's atoms. (PSL207 reads the model's
predicates and the schema only; PSL202 the duplicates the resolver found.)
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
        self.roles = RolesCache()

    def prepare(self, ctx: LintContext, checks: list) -> None:
        """Before the checks run on ``ctx``: give it the predicates' roles from
        :attr:`roles` when a check that reads them runs."""
        if any(c.code in ROLE_CHECKS for c in checks):
            from pslc.lint.checks import use_roles

            use_roles(ctx, self.roles.update(ctx))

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


#: the checks that read :func:`pslc.lint.checks._roles.predicate_roles`
ROLE_CHECKS = frozenset({"PSL208", "PSL210"})


class RolesCache:
    """The predicates' roles over the rules, kept up to date rule by rule (see the module).

    Per predicate (by name: a rule's roles do not depend on the ids, which change when
    a predicate is first used elsewhere): how many rules raise, lower and infer it, and
    the rules that name it (by the rule's start; the smallest is its ``first``).
    """

    def __init__(self):
        self.entries: dict[int, tuple] = {}  # id(node) -> (node, {NAME: Roles})
        self.counts: dict[str, list[int]] = {}  # NAME -> [rules up, down, inferred]
        self.firsts: dict[str, dict[int, tuple]] = {}  # NAME -> {id(node): (start, span)}
        self.first: dict[str, tuple | None] = {}  # NAME -> min(firsts[NAME].values())
        self.changed_rules = 0  # rules added or dropped by the last update

    def update(self, ctx: LintContext) -> dict:
        """The roles of ``ctx``'s predicates, by id (equal to ``_predicate_roles(ctx)``)."""
        from pslc.lint.checks import Roles, rule_roles

        # (an entry keeps its node alive, so no new node has the id of an entry's)
        entries, rules = self.entries, ctx.rules()
        ids = {id(r.node) for r in rules}
        gone_ids = entries.keys() - ids
        added = [r for r in rules if id(r.node) not in entries]
        if len(gone_ids) == len(entries):  # nothing kept: start again
            self.__init__()
            entries, gone = self.entries, []
        else:
            gone = [entries.pop(k) for k in gone_ids]
        counts, firsts, first = self.counts, self.firsts, self.first
        moved: set[str] = set()  # predicates whose first use went
        for node, roles in gone:
            key = id(node)
            for name, r in roles.items():
                c = counts[name]
                c[0] -= r.up
                c[1] -= r.down
                c[2] -= r.inferred
                if r.first is not None:
                    del firsts[name][key]
                    if first[name][0] == node.span.start:
                        moved.add(name)
        predicate = ctx.predicate
        for rule in added:
            node = rule.node
            roles = {predicate(pid).name: r for pid, r in rule_roles(ctx, rule).items()}
            entries[id(node)] = (node, roles)
            start = node.span.start
            for name, r in roles.items():
                c = counts.get(name)
                if c is None:
                    c = counts[name] = [0, 0, 0]
                c[0] += r.up
                c[1] += r.down
                c[2] += r.inferred
                if r.first is not None:
                    entry = firsts.setdefault(name, {})[id(node)] = (start, r.first)
                    cur = first.get(name)
                    if name not in moved and (cur is None or start < cur[0]):
                        first[name] = entry
        for name in moved:
            mine = firsts[name]
            first[name] = min(mine.values(), key=_start) if mine else None
        self.changed_rules = len(added) + len(gone)
        out = {}
        for p in ctx.model.predicates:
            c = counts.get(p.name)
            f = first.get(p.name)
            out[p.id] = Roles(c[0] > 0, c[1] > 0, c[2] > 0, f[1] if f else None) if c else Roles()
        return out


def _start(entry: tuple) -> int:
    return entry[0]
