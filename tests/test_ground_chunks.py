"""Chunked grounding (issue 13, item 14): a rule's join runs in chunks bounded in bytes,
and the ground program is the same — the same ground rules in the same order, the same
bindings and counts — whatever the chunk size."""

from __future__ import annotations

import random
import zlib

import numpy as np
import pytest

from helpers_ground import db_from, model
from pslc.errors import GroundingError
from pslc.ground import chunks
from pslc.ground.grounder import GroundConfig, ground
from pslc.ground.relations import Relation

ONE_PIECE = 1 << 50  # a chunk larger than any join here: the rule in one piece


def assert_same_program(a, b):
    for name in ("pot_constant", "pot_rule", "pot_power", "pot_hinge", "pot_binding",
                 "con_rhs", "con_sense", "con_rule", "con_binding", "reference_counts"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and np.array_equal(x, y), name
    for name in ("pot_matrix", "con_matrix"):
        x, y = getattr(a, name), getattr(b, name)
        assert x.shape == y.shape, name
        for part in ("data", "indices", "indptr"):
            assert np.array_equal(getattr(x, part), getattr(y, part)), (name, part)
    assert len(a.bindings) == len(b.bindings)
    for x, y in zip(a.bindings, b.bindings):
        assert x.shape == y.shape and np.array_equal(x, y)
    assert a.dropped.keys() == b.dropped.keys()
    for k in a.dropped:
        assert np.array_equal(a.dropped[k], b.dropped[k]), k


def _count_chunks(monkeypatch) -> list[int]:
    """Record the size of every chunk the grounder's joins yield."""
    sizes: list[int] = []
    real = chunks.chunked_join

    def spy(*args, **kwargs):
        for c in real(*args, **kwargs):
            sizes.append(len(c))
            yield c

    monkeypatch.setattr("pslc.ground.grounder.chunked_join", spy)
    return sizes


def test_the_issues_rule_in_chunks_is_the_same_program(monkeypatch):
    """``1: L(X, K) & L(Y, K) >> T(K)`` with 2,000 rows sharing one K: 4 M groundings,
    in chunks of 16,384 bindings (1 MiB) and in one piece — identical arrays."""
    n = 2000
    m = model("1: L(X, K) & L(Y, K) >> T(K) ^2")
    db = db_from({"L": {"obs": [(f"x{i}", "k", 1.0 if i % 7 else 0.5) for i in range(n)]},
                  "T": {"targets": [("k",)]}})
    whole = ground(m, db, GroundConfig(chunk_bytes=ONE_PIECE, max_memory=1 << 40))
    sizes = _count_chunks(monkeypatch)
    parts = ground(m, db, GroundConfig(chunk_bytes=1 << 20, max_memory=1 << 40))
    assert sum(sizes) == n * n and len(sizes) >= 200 and max(sizes) <= (1 << 20) // 64
    assert int(parts.ground_counts().sum()) == n * n
    assert_same_program(whole, parts)


RULES = [
    "1: L(X, K) & L(Y, K) >> T(K) ^2",
    "1: L(X, K) & L(Y, K) & (X != Y) >> T(K)",
    "2: L(X, K) & L(Y, K) & (X % Y) & ~M(X, Y) >> S(X, Y) ^2",
    "1: L(X, K) & M(X, Y) & L(Y, J) >> S(X, Y) | T(J)",
    "1: L(X, K) & T(J) >> S(X, X)",  # a cross product: no shared variable
    "L(X, K) & L(Y, K) & (X != Y) >> S(X, Y) .",
    "1: S(X, Y) + S(Y, X) <= 1 ^2",
    "1: L(X, K) + L(Y, K) >= T(K)",
    "S(X, +Y) <= 1 .",
    "1: S(X, +Y) >= T(K) + L(X, K) ^2",
    "T(+K) = 1 .",
    "1: 2 S(X, Y) - L(X, K) = T(K)",
]


def _random_db(rng: random.Random):
    xs = [f"x{i}" for i in range(rng.randint(3, 9))]
    ks = [f"k{i}" for i in range(rng.randint(1, 3))]
    lrows = [(x, rng.choice(ks), rng.choice([0.0, 0.3, 1.0])) for x in xs for _ in range(rng.randint(0, 2))]
    lrows = list({r[:2]: r for r in lrows}.values())
    rng.shuffle(lrows)
    mrows = [(a, b, rng.random()) for a in xs for b in xs if rng.random() < 0.3]
    pairs = [(a, b) for a in xs for b in xs if rng.random() < 0.7]
    return db_from({"L": {"obs": lrows}, "M": {"obs": mrows}, "S": {"targets": pairs},
                    "T": {"targets": [(k,) for k in ks]}})


@pytest.mark.parametrize("rule", RULES)
def test_any_chunk_size_gives_the_same_program(rule):
    """Generated data, every rule shape (specials applied mid-join, negations, cross
    products, summations, hard rules, `=`): chunks of one binding (the smallest there is),
    of a few, and one piece give identical programs."""
    rng = random.Random(zlib.crc32(rule.encode()))
    m = model(rule)
    for _ in range(12):
        db = _random_db(rng)
        cfg = dict(missing_targets="drop", max_memory=1 << 40)
        whole = ground(m, db, GroundConfig(chunk_bytes=ONE_PIECE, **cfg))
        for chunk_bytes in (1, 200, 1000):
            assert_same_program(whole, ground(m, db, GroundConfig(chunk_bytes=chunk_bytes, **cfg)))


def test_refusals_see_the_totals_not_a_chunk():
    """The ground-count limit and the memory budget count the whole rule, chunks or not:
    the same refusal, naming the exact total, before the rows exist."""
    n = 600
    m = model("1: L(X, K) & L(Y, K) >> T(K)")
    db = db_from({"L": {"obs": [(f"x{i}", "k", 1.0) for i in range(n)]}, "T": {"targets": [("k",)]}})
    msgs = []
    for chunk_bytes in (ONE_PIECE, 4096):
        with pytest.raises(GroundingError) as e:
            ground(m, db, GroundConfig(chunk_bytes=chunk_bytes, max_ground_rules=n * n - 1, max_memory=1 << 40))
        msgs.append(e.value.diagnostics[0].code + e.value.diagnostics[0].message)
    assert msgs[0] == msgs[1] and msgs[0].startswith("PSL450") and "360,000" in msgs[0]
    with pytest.raises(GroundingError) as e:
        ground(m, db, GroundConfig(chunk_bytes=4096, max_memory=100 << 20))
    assert e.value.diagnostics[0].code == "PSL455" and "360,000 groundings" in e.value.diagnostics[0].message


def test_a_later_step_is_refused_by_its_running_total():
    """Only the first join's total is known up front; a later step's total adds up over
    its chunks and is refused when it passes the limit — at the same limit as in one piece."""
    n = 40
    m = model("1: L(X, K) & L(Y, K) & L(Z, K) >> T(K)")
    db = db_from({"L": {"obs": [(f"x{i}", "k", 1.0) for i in range(n)]}, "T": {"targets": [("k",)]}})
    for chunk_bytes in (ONE_PIECE, 512):
        assert ground(m, db, GroundConfig(chunk_bytes=chunk_bytes, max_ground_rules=n ** 3)).ground_counts()[0] == n ** 3
        with pytest.raises(GroundingError) as e:
            ground(m, db, GroundConfig(chunk_bytes=chunk_bytes, max_ground_rules=n ** 3 - 1))
        assert e.value.diagnostics[0].code == "PSL450"


def test_cuts_and_rebatch():
    counts = np.array([3, 0, 5, 1, 9, 2, 2])
    cuts = chunks._cuts(counts, 5)
    assert cuts[0][0] == 0 and cuts[-1][1] == len(counts)
    assert all(a < b for a, b in cuts) and all(cuts[i][1] == cuts[i + 1][0] for i in range(len(cuts) - 1))
    for a, b in cuts:  # within the bound, or a single row over it
        assert counts[a:b].sum() <= 5 or b - a == 1
    assert chunks._cuts(np.zeros(0, np.int64), 5) == [] and chunks._cuts(counts, 100) == [(0, 7)]
    data = np.arange(26, dtype=np.int32).reshape(13, 2)
    pieces = [Relation((0, 1), data[a:b]) for a, b in ((0, 1), (1, 6), (6, 6), (6, 13))]
    out = list(chunks.rebatch(iter(pieces), 4))
    assert [len(r) for r in out] == [4, 4, 4, 1] and np.array_equal(np.concatenate([r.data for r in out]), data)
