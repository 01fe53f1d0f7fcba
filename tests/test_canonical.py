"""The canonical optimum (issue 13, item 10): the MAP state is a function of the program,
not of the order of the data rows or of the block layout.

The paper model's MAP state is not unique; with ``canonical=False`` (today's single
solve) shuffling the rows or splitting the blocks moves values by up to ~0.03 on this
instance. With the canonical optimum (the default) 10 row orders and both block
layouts give the same values to 1e-5, at the same objective (measured: the written
six-decimal values are identical here; on the reference generator's 100x30 data the
largest difference left is 3.3e-5, against 7.1e-2 without it).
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
        vals, o = _solve(folder, blocks="whole")
        assert _max_diff(ref, vals) < 1e-5
        assert o == pytest.approx(obj, rel=1e-9)
    for blocks, size in (("split", 6000), ("split", 300)):
        vals, o = _solve(folders[3], blocks=blocks, block_size=size)
        assert _max_diff(ref, vals) < 1e-5
        assert o == pytest.approx(obj, rel=1e-9)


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
