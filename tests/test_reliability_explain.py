"""`pslc explain` among exact duplicate ground rules: the split of their multipliers is canonical
(each row its weight's share of the group's total), whatever the order of the data rows."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pslc.cli import main

# R(a, y1), R(a, y2) and S(a, y1) are observed 1: three ground rules with the same linear form
# 0.6 - B(a) (weights 1, 1, 3); the squared prior holds B(a) at the kink 0.6, where any split
# of the hinges' total pull 2 * 0.6 = 1.2 within [0, w] is optimal.
RULES = """\
1: A(X) & R(X, Y) >> B(X)
3: A(X) & S(X, Y) >> B(X)
1: ~B(X) ^2
"""
SCHEMA = """\
[predicates.A]
args = ["x"]
open = false

[predicates.R]
args = ["x", "y"]
open = false

[predicates.S]
args = ["x", "y"]
open = false

[predicates.B]
args = ["x"]
open = true
"""
ROWS = {"a_obs.tsv": ["a\t0.6", "b\t0.2"], "r_obs.tsv": ["a\ty1\t1", "a\ty2\t1", "b\ty1\t1"],
        "s_obs.tsv": ["a\ty1\t1", "b\ty2\t1"], "b_targets.tsv": ["a", "b"]}


def _explain(tmp_path: Path, capsys, order: int) -> dict:
    folder = tmp_path / f"d{order}"
    folder.mkdir()
    (folder / "m.psl").write_text(RULES)
    (folder / "m.schema.toml").write_text(SCHEMA)
    data = folder / "data"
    data.mkdir()
    for name, rows in ROWS.items():
        rows = rows[::-1] if order % 2 else rows
        rows = rows[order % len(rows):] + rows[:order % len(rows)]
        (data / name).write_text("\n".join(rows) + "\n")
    assert main(["explain", str(folder / "m.psl"), "--data", str(data), "--atom", "B('a')", "--format", "json"]) == 0
    return json.loads(capsys.readouterr().out)


def _rules(doc: dict) -> list[tuple]:
    return sorted((c["rule_line"], tuple(sorted(c["binding"].items())), c["pull"], c["multiplier"])
                  for c in doc["contributions"] if c["source"] == "rule")


def test_duplicates_share_the_pull_by_weight(tmp_path, capsys):
    doc = _explain(tmp_path, capsys, 0)
    assert doc["value"] == pytest.approx(0.6, abs=1e-6)
    hinges = {(line, dict(b)["Y"]): pull for line, b, pull, _ in _rules(doc) if line in (1, 2)}
    total = sum(hinges.values())
    assert total == pytest.approx(1.2, abs=1e-6)  # the prior's pull, 2 * 0.6, balanced
    # weights 1, 1 and 3 of 5: shares 0.2, 0.2 and 0.6 of the total
    assert hinges[(1, "y1")] == hinges[(1, "y2")] == pytest.approx(0.2 * total, rel=1e-12)
    assert hinges[(2, "y1")] == pytest.approx(0.6 * total, rel=1e-12)
    assert abs(doc["stationarity_residual"]) < 1e-6


def test_the_attribution_does_not_depend_on_the_row_order(tmp_path, capsys):
    first = _rules(_explain(tmp_path, capsys, 0))
    for order in range(1, 6):
        assert _rules(_explain(tmp_path, capsys, order)) == first  # bit for bit
