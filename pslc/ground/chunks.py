"""Chunked joins: a rule's groundings produced in slices whose size is bounded in bytes.

A rule's grounding query joins the relations of its atoms. Done in one piece, the
peak memory is the whole intermediate join (``L(X, K) & L(Y, K)`` over 5,000 rows
sharing one ``K``: 25 M bindings and their index arrays at once). Here the join runs
over slices of its current left relation instead: before each join step the exact
number of matches of every left row is counted (no pairs are allocated), and the left
relation is cut where the running count passes the chunk's row bound
(``GroundConfig.chunk_bytes`` over the bytes a joined row needs, :func:`join_bytes`).
Each slice goes through the remaining steps on its own, so at most one chunk of every
step is held at a time.

The result is the same sequence of bindings as the one-piece join: the join plan (the
order of the atoms and where comparisons apply) depends on the variables and the base
relations only, never on a chunk's size, and a join lists its pairs grouped by left row
in order (within a row, in the right relation's sorted order), so the slices' results
concatenated are the whole join's rows in the whole join's order. The checks see the
totals: the first step's total is counted exactly before anything is joined, later
steps' totals add up chunk by chunk and are checked before each chunk is allocated —
a rule is refused (PSL450/PSL455) for the same totals as in one piece, before its
arrays exist.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from pslc.ground.memory import join_bytes
from pslc.ground.relations import Matches, Relation, join_matches, matches

DEFAULT_CHUNK_BYTES = 64 << 20  # a join step holds at most about this much per chunk


@dataclass(frozen=True)
class Step:
    """One join of the plan: the relation joined in, and the comparisons that can be
    applied once its variables are bound (in the rule's order)."""

    relation: int
    specials: tuple[int, ...]


def join_plan(rels: list[Relation], n_specials: int, special_vars: list[set[int]],
              radix: int) -> tuple[int, tuple[int, ...], list[Step]]:
    """The first relation, the comparisons applied to it, and the join steps.

    The smallest relation first; then, among the relations sharing a variable with
    those joined so far, the one with the fewest rows per distinct value of the shared
    variables (the uniformity estimate's growth factor, exact as a fraction); an empty
    relation first of all. Only the variables and the base relations decide it.
    """
    pending = sorted(range(len(rels)), key=lambda i: len(rels[i]))
    first = pending.pop(0)
    bound = set(rels[first].vars)
    todo = list(range(n_specials))

    def ready() -> tuple[int, ...]:
        now = tuple(s for s in todo if special_vars[s] <= bound)
        for s in now:
            todo.remove(s)
        return now

    first_specials = ready()
    distinct: dict[tuple, int] = {}

    def growth(i: int) -> Fraction:
        if not len(rels[i]):
            return Fraction(0)  # the join is empty: do it first
        keys = tuple(v for v in rels[i].vars if v in bound)
        if (i, keys) not in distinct:
            distinct[i, keys] = max(rels[i].n_distinct(keys), 1) if keys else 1
        return Fraction(len(rels[i]), distinct[i, keys])

    steps: list[Step] = []
    while pending:
        shared = [i for i in pending if set(rels[i].vars) & bound]
        pick = min(shared or pending, key=growth)
        pending.remove(pick)
        bound |= set(rels[pick].vars)
        steps.append(Step(pick, ready()))
    return first, first_specials, steps


def _cuts(counts: np.ndarray, limit: int) -> list[tuple[int, int]]:
    """Slices ``[a, b)`` of the left rows whose matches add up to at most ``limit``
    (a single row with more matches is a slice of its own)."""
    n = len(counts)
    if n == 0:
        return []
    if int(counts.sum()) <= limit:
        return [(0, n)]
    ends = np.cumsum(counts)
    out, start, base = [], 0, 0
    while start < n:
        # the last row whose running count stays within the limit (at least one row)
        stop = int(np.searchsorted(ends, base + limit, side="right"))
        stop = max(stop, start + 1)
        out.append((start, stop))
        base = int(ends[stop - 1])
        start = stop
    return out


def chunked_join(rels: list[Relation], specials: list, special_vars: list[set[int]], radix: int,
                 chunk_bytes: int, apply_special: Callable[[Relation, object], Relation],
                 check: Callable[[float, str], None]) -> Iterator[Relation]:
    """The join of ``rels`` with the comparisons ``specials`` applied as soon as their
    variables are bound, as a sequence of chunks (in the one-piece join's order).

    ``check(total, what)`` may refuse (raise) a step whose total rows so far would be
    too many; it is called before each chunk's rows are allocated."""
    first, first_specials, steps = join_plan(rels, len(specials), special_vars, radix)
    cur = rels[first]
    for s in first_specials:
        cur = apply_special(cur, specials[s])
    totals = [0] * len(steps)
    stack: list[tuple[Relation, int, Matches | None]] = [(cur, 0, None)]
    while stack:
        cur, k, known = stack.pop()
        if len(cur) == 0:
            continue
        if k == len(steps):
            yield cur
            continue
        step = steps[k]
        nxt = rels[step.relation]
        found = matches(cur, nxt, radix) if known is None else known
        counts = found.counts
        n_vars = len(set(cur.vars) | set(nxt.vars))
        limit = max(int(chunk_bytes) // join_bytes(1, n_vars), 1)
        pieces = _cuts(counts, limit)
        if len(pieces) > 1:
            if k == 0:
                check(float(counts.sum()), "groundings")  # the first step's exact total, up front
            stack.extend((Relation(cur.vars, cur.data[a:b]), k, found.slice(a, b)) for a, b in reversed(pieces))
            continue
        totals[k] += int(counts.sum())
        check(float(totals[k]), "groundings")
        out = join_matches(cur, nxt, found)
        for s in step.specials:
            out = apply_special(out, specials[s])
        stack.append((out, k + 1, None))


def rebatch(chunks: Iterator[Relation], size: int) -> Iterator[Relation]:
    """The rows of ``chunks`` again, in slices of exactly ``size`` rows (the last one
    shorter): what a consumer does per slice does not depend on where chunks end."""
    held: list[np.ndarray] = []
    n_held = 0
    vars_: tuple[int, ...] | None = None
    for c in chunks:
        vars_ = c.vars
        data = c.data
        while len(data):
            take = min(size - n_held, len(data))
            held.append(data[:take])
            n_held += take
            data = data[take:]
            if n_held == size:
                yield Relation(vars_, np.concatenate(held) if len(held) > 1 else held[0])
                held, n_held = [], 0
    if n_held:
        yield Relation(vars_, np.concatenate(held) if len(held) > 1 else held[0])
