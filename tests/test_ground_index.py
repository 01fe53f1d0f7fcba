"""The grounder's lookups (pslc.ground.relations): an atom index and a join probe give
what a dictionary of the rows gives, on every path (a dense table, sorted keys, keys too
wide for int64), and the ground program does not depend on which path ran."""

from __future__ import annotations

import random
import zlib

import numpy as np
import pytest
from helpers_ground import db_from, model
from test_ground_chunks import RULES, _random_db, assert_same_program

from pslc.ground import relations
from pslc.ground.grounder import GroundConfig, ground
from pslc.ground.relations import AtomIndex, Probe, Relation, join_matches, matches

PATHS = ["dense", "sparse", "wide"]


def _force(monkeypatch, path: str) -> None:
    if path == "sparse":
        monkeypatch.setattr(AtomIndex, "DENSE_LIMIT", 0)
        monkeypatch.setattr(Probe, "DENSE_FACTOR", 0)
        monkeypatch.setattr(Probe, "DENSE_MIN", 0)
    elif path == "wide":  # every key space "overflows": joint encodings instead
        monkeypatch.setattr(relations, "_INT64_LIMIT", 2)


def _rows(rng: np.random.Generator, n: int, arity: int, radix: int) -> np.ndarray:
    return rng.integers(0, radix, (n, arity)).astype(np.int32)


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("arity", [1, 2, 3])
def test_atom_index_is_a_dictionary_of_its_rows(monkeypatch, path, arity):
    """Targets win over observations of the same atom, later observations over earlier
    ones; an atom in neither is missing (also for ids out of range)."""
    _force(monkeypatch, path)
    rng = np.random.default_rng(arity)
    radix = 12
    obs = _rows(rng, 40, arity, radix)
    vals = rng.random(len(obs))
    tgt = np.unique(_rows(rng, 15, arity, radix), axis=0)
    var = np.arange(100, 100 + len(tgt))
    index = AtomIndex(arity, radix, tgt, var, obs, vals)
    truth: dict[tuple, tuple] = {}
    for r, v in zip(obs.tolist(), vals):
        truth[tuple(r)] = (AtomIndex.OBSERVED, -1, v)
    for r, v in zip(tgt.tolist(), var):
        truth[tuple(r)] = (AtomIndex.FREE, int(v), 0.0)
    queries = np.concatenate([obs, tgt, _rows(rng, 60, arity, radix + 3) - 1])
    kind, got_var, value = index.lookup(queries)
    for q, k, v, x in zip(queries.tolist(), kind, got_var, value):
        want = truth.get(tuple(q), (AtomIndex.MISSING, -1, 0.0))
        assert (int(k), int(v), float(x)) == want, q
    assert index.unique == (len(truth) == len(obs) + len(tgt))


@pytest.mark.parametrize("path", PATHS)
def test_probe_matches_are_the_equi_join(monkeypatch, path):
    """Every pair of rows that agree on the shared variables, grouped by left row, within
    a row in the right rows' value order then row order."""
    _force(monkeypatch, path)
    rng = np.random.default_rng(7)
    left = Relation((0, 1), _rows(rng, 50, 2, 6))
    right = Relation((1, 0, 2), _rows(rng, 80, 3, 6), memo={})
    out = join_matches(left, right, matches(left, right, 6))
    want = []
    for a, b in left.data.tolist():
        hits = [(r[1], r[0], i, r[2]) for i, r in enumerate(right.data.tolist()) if r[1] == a and r[0] == b]
        want += [(a, b, r2) for *_, r2 in sorted(hits)]
    assert out.vars == (0, 1, 2) and out.data.tolist() == [list(w) for w in want]


@pytest.mark.parametrize("path", ["sparse", "wide"])
@pytest.mark.parametrize("rule", RULES)
def test_every_path_gives_the_same_program(monkeypatch, path, rule):
    rng = random.Random(zlib.crc32(rule.encode()))
    m = model(rule)
    dbs = [_random_db(rng) for _ in range(6)]
    cfg = GroundConfig(missing_targets="drop", max_memory=1 << 40, chunk_bytes=300)
    wholes = [ground(m, db, cfg) for db in dbs]
    _force(monkeypatch, path)
    for db, whole in zip(dbs, wholes):
        assert_same_program(whole, ground(m, db, cfg))


def test_repeated_rows_ground_once():
    """Rows given twice through the API (no loader to drop them) bind once."""
    db = db_from({"L": {"obs": [("a", "b", 0.5), ("a", "b", 0.5), ("b", "c", 0.7)]},
                  "T": {"targets": [("a", "b"), ("b", "c"), ("a", "b")]}})
    prog = ground(model("1: L(X, Y) >> T(X, Y) ^2"), db)
    assert prog.pot_matrix.shape[0] == 2 and int(prog.ground_counts().sum()) == 2
