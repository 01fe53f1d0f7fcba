"""The canonical optimum (issue 13, item 10): the MAP state is a function of the program,
not of the order of the data rows or of the block layout.

The paper model's MAP state is not unique; with ``canonical=False`` (today's single
solve) shuffling the rows or splitting the blocks moves values by up to ~0.03 on this
instance. With the canonical optimum (the default) the program is put in a canonical
order before solving (pslc/backend/order.py) and laid out in canonical blocks, so 10 row
orders and both ``blocks`` settings give a bit-identical solver input: the same values,
and byte-identical written files (on the reference generator's 100x30 data too, against
7.1e-2 without it, and 5e-5 with the canonical optimum before the canonical order).
"""

from __future__ import annotations

import random
from pathlib import Path

import numpy as np
import pytest

from pslc.api import load
from pslc.backend.clarabel_backend import SolverConfig
from pslc.data.load import load_database
from pslc.data.synthetic import generate_paper_data
from pslc.pipeline import compile as compile_program

PAPER = Path(__file__).resolve().parents[1] / "rules" / "street" / "paper.psl"


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    base = generate_paper_data(tmp_path_factory.mktemp("d") / "base", 50, 10, seed=0)
    out = [base]
    for seed in range(10):
        dst = tmp_path_factory.mktemp(f"shuffled{seed}")
        rng = random.Random(seed)
        for f in sorted(base.iterdir()):
            lines = f.read_text().splitlines()
            rng.shuffle(lines)
            (dst / f.name).write_text("\n".join(lines) + "\n")
        out.append(dst)
    return out


MODEL = None


def _solve(folder: Path, **solver) -> tuple[dict, float]:
    global MODEL
    MODEL = MODEL or load(str(PAPER))
    db = load_database(str(folder), model=MODEL).infer
    sol = compile_program(MODEL, db, solver=SolverConfig(**solver)).solve()
    assert sol.stats.get("canonical_failed", 0) == 0
    return {(name, args): v for name, args, v in sol.iter_atoms()}, sol.objective


def _max_diff(a: dict, b: dict) -> float:
    assert a.keys() == b.keys()
    return max(abs(a[k] - b[k]) for k in a)


def test_same_answer_under_row_orders_and_block_layouts(folders):
    ref, obj = _solve(folders[0], blocks="whole")
    for folder in folders[1:]:
        for blocks in ("whole", "split", "auto"):
            vals, o = _solve(folder, blocks=blocks)
            assert _max_diff(ref, vals) == 0.0  # bit-identical, not close
            assert o == obj  # summed exactly (math.fsum): the same bits under any row order
    # another block_size groups other components together: the same optimum, not the same bits
    vals, o = _solve(folders[3], blocks="split", block_size=300)
    assert _max_diff(ref, vals) < 1e-5
    assert o == pytest.approx(obj, rel=1e-9)


def _canonical(folder: Path):
    from pslc.backend.conic import Terms
    from pslc.backend.order import atom_ranks, canonical_terms

    global MODEL
    MODEL = MODEL or load(str(PAPER))
    c = compile_program(MODEL, load_database(str(folder), model=MODEL).infer)
    t, _, _ = canonical_terms(Terms.of(c.program, c.weights, c.inverse), atom_ranks(c.program))
    return t


def test_canonical_order_gives_the_solver_the_same_input(folders):
    """Shuffled rows number atoms and rows differently; the canonical order undoes it
    (``hinge_id``, the program's own numbering of the hinges, may differ, and the rows
    no point activates, never solved, come last in any order)."""
    from pslc.backend.conic import NEVER

    a, b = _canonical(folders[0]), _canonical(folders[1])
    assert a.n == b.n
    k = int(np.count_nonzero(a.hinge_id != NEVER))
    assert k == np.count_nonzero(b.hinge_id != NEVER) and (a.hinge_id[k:] == NEVER).all()
    for ma, mb in ((a.pot_matrix[:k], b.pot_matrix[:k]), (a.con_matrix, b.con_matrix)):
        assert np.array_equal(ma.indptr, mb.indptr) and np.array_equal(ma.indices, mb.indices)
        assert np.array_equal(ma.data, mb.data)
    for name in ("pot_constant", "pot_power", "pot_weight"):
        assert np.array_equal(getattr(a, name)[:k], getattr(b, name)[:k]), name
    for name in ("con_rhs", "con_sense"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert np.array_equal(a.hinge_id >= 0, b.hinge_id >= 0)


def test_without_it_the_answer_depends_on_the_layout(folders):
    """The instance does have a non-unique optimum: the single solve moves values."""
    a, oa = _solve(folders[0], blocks="whole", canonical=False)
    b, ob = _solve(folders[0], blocks="split", block_size=300, canonical=False)
    assert _max_diff(a, b) > 1e-3
    assert ob == pytest.approx(oa, rel=1e-7)


def test_canonical_point_is_the_optimum_nearest_one_half(folders):
    """Among optimal points, the canonical one is nearest ½: moving towards ½ from it
    along the difference to another optimum only raises the objective."""
    canon, obj = _solve(folders[0], blocks="whole")
    other, obj2 = _solve(folders[0], blocks="split", block_size=300, canonical=False)
    keys = list(canon)
    x = np.array([canon[k] for k in keys])
    y = np.array([other[k] for k in keys])
    assert np.linalg.norm(x - 0.5) <= np.linalg.norm(y - 0.5) + 1e-9
    assert obj <= obj2 * (1 + 1e-9)


def _infer(folder: Path, out: Path, *options: str) -> dict[str, bytes]:
    from pslc.cli import main

    assert main(["infer", str(PAPER), "--data", str(folder), "-o", str(out), "-q", *options]) == 0
    files = {p.name: p.read_bytes() for p in sorted(out.glob("*.tsv"))}
    assert files
    return files


def test_written_files_are_byte_identical_under_row_orders_and_blocks(folders, tmp_path):
    """The canonical order makes the solver's input, hence the written TSV files, the
    same bytes for 10 row orders x both block layouts (``--canonical off`` may differ)."""
    ref = _infer(folders[0], tmp_path / "ref", "--blocks", "whole")
    for i, folder in enumerate(folders):
        for blocks in ("whole", "split"):
            assert _infer(folder, tmp_path / f"o{i}{blocks}", "--blocks", blocks) == ref, (i, blocks)
    off = _infer(folders[0], tmp_path / "off", "--blocks", "split", "--canonical", "off")
    assert off.keys() == ref.keys()


@pytest.mark.parametrize("name", ["paper", "social"])
def test_fixed_atoms_leave_the_canonical_point_unchanged(name, folders, monkeypatch):
    """The second solve runs over the atoms the optimal face does not fix (bounds and rows
    with a positive multiplier, peeling); with nothing fixed it runs over every atom.
    Both give the same point (to the solves' accuracy), on the paper model (squared
    hinges) and on the social model (linear hinges, the objective's linear part)."""
    import pslc.backend.canonical as canon

    root = Path(__file__).resolve().parents[1]
    if name == "paper":
        model, folder = load(str(PAPER)), folders[0]
    else:
        model, folder = load(str(root / "rules" / "examples" / "social.psl")), root / "tests/fixtures/models/social"
    db = load_database(str(folder), model=model).infer
    counts = []
    real = canon.face_fixed

    def spy(t, res):
        fixed, value = real(t, res)
        counts.append((int(fixed.sum()), t.n))
        return fixed, value

    monkeypatch.setattr(canon, "face_fixed", spy)
    one = SolverConfig(threads=1)  # the spies see the blocks in this process
    reduced = compile_program(model, db, solver=one).solve()
    assert sum(k for k, _ in counts) > 0.3 * sum(n for _, n in counts)  # most of the atoms need no second solve
    monkeypatch.setattr(canon, "face_fixed", lambda t, res: (np.zeros(t.n, dtype=bool), np.clip(res.z[:t.n], 0, 1)))
    whole = compile_program(model, db, solver=one).solve()
    for sol in (reduced, whole):
        assert sol.stats.get("canonical_failed", 0) == 0
    assert np.abs(reduced.values - whole.values).max() < 1e-6
    assert reduced.objective == pytest.approx(whole.objective, rel=1e-9)


def test_a_unique_optimum_needs_no_second_solve(monkeypatch):
    """Every atom with a squared prior: the optimum is unique, every atom is fixed, and the
    second solve is skipped (no solver call after the first solve's rounds)."""
    from helpers_ground import db_from, model

    import pslc.backend.canonical as canon

    m = model("2: A(X) >> T(X) ^2\n1: ~T(X) ^2\n1: T(X) & B(X) >> U(X) ^2\n0.5: ~U(X) ^2\n")
    db = db_from({"A": {"obs": [("a", 0.9), ("b", 0.4)]}, "B": {"obs": [("a", 1.0), ("b", 0.7)]},
                  "T": {"targets": [("a",), ("b",)]}, "U": {"targets": [("a",), ("b",)]}})
    calls = []
    real = canon.canonical_point

    def spy(t, res, config, delta):
        x, iters, spent = real(t, res, config, delta)
        calls.append(iters)
        return x, iters, spent

    monkeypatch.setattr(canon, "canonical_point", spy)
    sol = compile_program(m, db, solver=SolverConfig(threads=1)).solve()
    assert calls and all(i == 0 for i in calls)
    # a: argmin 2 (0.9 - t)^2 + t^2 + (t - u)^2 + 0.5 u^2 (strictly convex): u = 2t/3, t = 0.54
    assert sol.value_of("T", "a") == pytest.approx(0.54, abs=1e-7)
    assert sol.value_of("U", "a") == pytest.approx(0.36, abs=1e-7)


def test_fixed_values_that_break_a_hard_constraint_fall_back_to_the_full_face(folders, monkeypatch):
    """If the atoms the face fixes carry values that leave a hard constraint short (an atom
    snapped to its bound while the first solve had it at 1.2e-6 broke a sum-to-one by 1.2e-6
    at 5,000 x 30), the second solve runs over every atom instead: the answer is feasible
    to 1e-9 and equals the full face solve's."""
    import pslc.backend.canonical as canon

    model = load(str(PAPER))
    db = load_database(str(folders[0]), model=model).infer
    real = canon.face_fixed
    spoiled = []

    def spoil(t, res):
        fixed, value = real(t, res)
        k = np.flatnonzero(fixed & (value > 0.1) & (value < 0.9))
        if len(k):  # one fixed atom of the block moved by 1e-5: its sum-to-one breaks
            value = value.copy()
            value[k[0]] += 1e-5
            spoiled.append(t.n)
        return fixed, value

    one = SolverConfig(threads=1)
    monkeypatch.setattr(canon, "face_fixed", spoil)
    fallen = compile_program(model, db, solver=one).solve()
    assert spoiled
    monkeypatch.setattr(canon, "face_fixed", lambda t, res: (np.zeros(t.n, dtype=bool), np.clip(res.z[:t.n], 0, 1)))
    whole = compile_program(model, db, solver=one).solve()
    prog = fallen.program
    assert float(prog.constraint_violation(fallen.values).max()) < 1e-9
    assert np.abs(fallen.values - whole.values).max() < 1e-6
    assert fallen.objective == pytest.approx(whole.objective, rel=1e-9)
