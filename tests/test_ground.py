"""Grounding semantics (psl-reference.md §2.2-2.4), checked on tiny databases."""

import numpy as np
import pytest

from pslc.errors import DataError, GroundingError
from pslc.ground.grounder import GroundConfig, ground
from helpers_ground import db_from, model


def rows(prog, rule=0):
    """Dense (a, c) of the potentials of one rule, sorted, with atoms named."""
    sel = np.flatnonzero(prog.pot_rule == rule)
    A = prog.pot_matrix[sel].toarray()
    return A, prog.pot_constant[sel]


def test_implication_hinge_and_observed_folding():
    m = model("2: Friend(A, B) & Lives(A, L) >> Knows(A, B) ^2")
    db = db_from({"Friend": {"obs": [("a", "b", 0.9), ("a", "c", 0.5)]},
                  "Lives": {"obs": [("a", "x", 0.8)]},
                  "Knows": {"targets": [("a", "b"), ("a", "c")]}})
    prog = ground(m, db)
    assert prog.ground_counts().tolist() == [2]
    A, c = rows(prog)
    # l = 1 - |P| + sum(P) - sum(N) = 0.9 + 0.8 - 1 - Knows(a,b)
    k_ab = prog.atoms.block("KNOWS").start
    order = np.argsort(-c)
    assert np.allclose(c[order], [0.7, 0.3])
    assert A[order[0], k_ab] == -1.0
    assert prog.pot_hinge.all() and (prog.pot_power == 2).all()


def test_closed_world_and_trivial_groundings_are_dropped():
    m = model("1: Friend(A, B) & ~Enemy(A, B) >> Knows(A, B)")
    db = db_from({"Friend": {"obs": [("a", "b", 1.0), ("a", "c", 0.0), ("a", "d", 1.0)]},
                  "Enemy": {"obs": [("a", "d", 1.0)]},  # negated body atom observed at 1: satisfied
                  "Knows": {"targets": [("a", "b"), ("a", "c"), ("a", "d")]}})
    prog = ground(m, db)
    # (a,c): positive body observed at 0 -> dropped; (a,d): ~Enemy true... Enemy=1 -> dropped
    # (a,b): Enemy missing -> closed-world 0 -> kept
    assert prog.ground_counts().tolist() == [1]
    assert prog.binding_constants(0, int(prog.pot_binding[0])) == {"A": "a", "B": "b"}


def test_fully_observed_ground_rules_are_dropped():
    m = model("1: Friend(A, B) >> Knows(A, B)")
    db = db_from({"Friend": {"obs": [("a", "b", 1.0)]}, "Knows": {"obs": [("a", "b", 0.2)],
                                                                   "targets": [("x", "y")]}})
    assert ground(m, db).ground_counts().tolist() == [0]


def test_nonsymmetric_uses_string_order_and_not_equal_filters():
    text = "1: (A % B) & Near(A, B) >> Same(A, B)\n1: (A != B) & Near(A, B) >> Same(A, B) ^2"
    m = model(text)
    pairs = [("o1", "o10"), ("o10", "o1"), ("o2", "o10"), ("o1", "o1")]
    db = db_from({"Near": {"obs": [(a, b, 1.0) for a, b in pairs]}, "Same": {"targets": pairs}})
    prog = ground(m, db)
    got0 = sorted(tuple(prog.binding_constants(0, i).values()) for i in range(len(prog.bindings[0])))
    # string order: "o1" < "o10" < "o2"
    assert got0 == [("o1", "o10")]
    got1 = sorted(tuple(prog.binding_constants(1, i).values()) for i in range(len(prog.bindings[1])))
    assert got1 == [("o1", "o10"), ("o10", "o1"), ("o2", "o10")]


def test_tautology_dropped_and_single_literal_is_linear():
    m = model("1: A(X) & B(X) >> A(X)\n0.5: ~A(X) ^2")
    db = db_from({"B": {"obs": [("x", 1.0)]}, "A": {"targets": [("x",)]}})
    prog = ground(m, db)
    # pslc drops the tautology; the reference keeps it, and the count is the reference's
    assert prog.row_counts().tolist() == [0, 1]
    assert prog.ground_counts().tolist() == [1, 1]
    assert prog.dropped["tautologies"].tolist() == [1, 0]
    assert not prog.pot_hinge[0] and prog.pot_power[0] == 2


def test_negated_head_grounds_through_the_head():
    # the paper's rule shape: only negated body atoms and a negated head
    m = model("1: ~Behind(O, 'bg', I) & ~Under(O, 'r', I) >> ~IsType(O, 'ped', I) ^2")
    db = db_from({"Behind": {"obs": [("o1", "bg", "i", 0.3)]},
                  "IsType": {"targets": [("o1", "ped", "i"), ("o2", "ped", "i"), ("o1", "sign", "i")]}})
    prog = ground(m, db)
    assert prog.ground_counts().tolist() == [2]
    A, c = rows(prog)
    # l = 1 - 1 + x - Behind - Under = x - 0.3 (o1) and x (o2)
    assert sorted(np.round(c, 6).tolist()) == [-0.3, 0.0]


def test_summation_filter_cardinality_and_weighted_equality():
    text = ("Type(O, +C) = 1 .\n"
            "1: |C| Type(O, +C) >= 1 {C: Major(C)}\n"
            "2: Type(O, 'a') = Prior(O) ^2")
    m = model(text)
    db = db_from({"Type": {"targets": [("o", "a"), ("o", "b"), ("o", "c"), ("p", "a"), ("p", "b")]},
                  "Major": {"obs": [("a", 1.0), ("b", 1.0), ("c", 0.0)]},
                  "Prior": {"obs": [("o", 0.7)]}})
    prog = ground(m, db)
    counts = prog.ground_counts().tolist()
    assert counts[0] == 2  # one constraint per object
    assert counts[1] == 2
    assert counts[2] == 2  # weighted `=`: two hinges (only `o` has a prior)
    eq = prog.con_matrix.toarray()
    assert sorted(eq.sum(axis=1).tolist()) == [2.0, 3.0]
    # |C| counts the candidates that pass the filter (c is not major): 2 * (a + b) >= 1
    sel = np.flatnonzero(prog.pot_rule == 1)
    A = prog.pot_matrix[sel].toarray()
    assert set(np.unique(A[A != 0]).tolist()) == {-2.0}


def test_unlisted_target_is_an_error_naming_the_atom():
    m = model("1: Friend(A, B) >> Knows(A, B)")
    db = db_from({"Friend": {"obs": [("a", "b", 1.0), ("a", "c", 1.0)]}, "Knows": {"targets": [("a", "b")]}})
    with pytest.raises(DataError) as err:
        ground(m, db)
    d = err.value.diagnostics[0]
    assert d.code == "PSL416" and "KNOWS('a', 'c')" in d.message
    prog = ground(m, db, GroundConfig(missing_targets="drop"))
    assert prog.ground_counts().tolist() == [1]


def test_ground_limit_names_the_rule_and_estimate():
    m = model("1: P(A) & Q(B) & R(C) >> T(A, B) ^2")
    vals = [(f"c{i}", 1.0) for i in range(60)]
    db = db_from({"P": {"obs": vals}, "Q": {"obs": vals}, "R": {"obs": vals}, "T": {"targets": [("c0", "c1")]}})
    with pytest.raises(GroundingError) as err:
        ground(m, db, GroundConfig(max_ground_rules=10_000))
    d = err.value.diagnostics[0]
    assert d.code == "PSL450" and "216,000" in d.message and "line 1" in d.message


def test_repeated_variable_in_atom_and_constants():
    m = model("1: Link(A, A, 'k') >> Loop(A)")
    db = db_from({"Link": {"obs": [("a", "a", "k", 1.0), ("a", "b", "k", 1.0), ("b", "b", "z", 1.0)]},
                  "Loop": {"targets": [("a",), ("b",)]}})
    prog = ground(m, db)
    assert [prog.binding_constants(0, i) for i in range(len(prog.bindings[0]))] == [{"A": "a"}]


def test_join_with_an_empty_relation_grounds_nothing():
    # the join order is chosen by estimated size; an empty relation (no Near rows) ends it
    m = model("1: Friend(A, B) & Near(B, C) & Likes(C) >> Knows(A, C)\n1: Friend(A, B) >> Knows(A, B)")
    db = db_from({"Friend": {"obs": [("a", "b", 1.0)]}, "Likes": {"obs": [("b", 1.0)]},
                  "Near": {"obs": []}, "Knows": {"targets": [("a", "b")]}})
    prog = ground(m, db)
    assert prog.ground_counts().tolist() == [0, 1]


def test_join_order_does_not_change_the_groundings():
    # a chain whose cheapest order differs from the written one: same ground rules either way
    m = model("1: Type(Y, 'p') & Type(Z, 's') & Near(X, Y) & Near(Y, Z) >> Knows(X, Z)")
    people = [f"o{i}" for i in range(12)]
    near = [(a, b, 0.5) for a in people for b in people if a != b and (int(a[1:]) + int(b[1:])) % 5 == 0]
    db = db_from({"Type": {"obs": [(o, "p", 0.9) for o in people] + [(o, "s", 0.8) for o in people]},
                  "Near": {"obs": near},
                  "Knows": {"targets": [(a, b) for a in people for b in people]}})
    prog = ground(m, db)
    expected = {(x, z) for (x, y, _) in near for (y2, z, _) in near if y2 == y}
    got = {(b["X"], b["Z"]) for b in (prog.binding_constants(0, int(r)) for r in prog.pot_binding)}
    assert prog.ground_counts()[0] == len([1 for (x, y, _) in near for (y2, z, _) in near if y2 == y])
    assert got == expected
