"""The memory budget of grounding (issue 13, item 14): a rule that would not fit is
refused (PSL455) before its arrays are allocated, against ``--max-memory`` or the
memory actually available."""

from __future__ import annotations

import resource
import subprocess
import sys
import tracemalloc
from pathlib import Path

import pytest

from pslc.api import load
from pslc.cli import main
from pslc.data.load import load_database
from pslc.errors import GroundingError
from pslc.ground.grounder import GroundConfig, ground
from pslc.ground.memory import available_bytes, join_bytes, parse_size

RULE = "1: L(X, K) & L(Y, K) >> T(K) ^2\n"


def _write(tmp_path: Path, rows: int) -> tuple[Path, Path]:
    data = tmp_path / "data"
    data.mkdir()
    (data / "l_obs.tsv").write_text("".join(f"x{i}\tk\n" for i in range(rows)))
    (data / "t_targets.tsv").write_text("k\n")
    model = tmp_path / "m.psl"
    model.write_text(RULE)
    return model, data


def test_refused_before_allocating(tmp_path):
    model_path, data = _write(tmp_path, 5000)  # 25 M groundings: under the 50 M count limit
    model = load(str(model_path))
    db = load_database(str(data), model=model).infer
    tracemalloc.start()
    try:
        with pytest.raises(GroundingError) as e:
            ground(model, db, GroundConfig(max_memory=parse_size("4G")))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    d = e.value.diagnostics[0]
    assert d.code == "PSL455" and "line 1" in d.message and "25,000,000 groundings" in d.message
    assert peak < 50 * 2**20  # nothing of the 25 M rows was allocated


def test_a_small_rule_under_the_same_budget_grounds(tmp_path):
    model_path, data = _write(tmp_path, 40)
    model = load(str(model_path))
    prog = ground(model, load_database(str(data), model=model).infer, GroundConfig(max_memory=parse_size("4G")))
    assert int(prog.ground_counts().sum()) == 1600


def test_the_join_is_checked_at_its_exact_size(tmp_path):
    """Skewed data: the uniformity estimate (about 4,000 groundings) passes the budget,
    the join's exact size (1,000,999 rows, counted before any pair is made) does not,
    and is refused before allocation."""
    data = tmp_path / "data"
    data.mkdir()
    rows = [f"x{i}\thot\n" for i in range(1000)] + [f"y{i}\tk{i}\n" for i in range(999)]
    (data / "l_obs.tsv").write_text("".join(rows))
    (data / "t_targets.tsv").write_text("hot\n" + "".join(f"k{i}\n" for i in range(999)))
    (tmp_path / "m.psl").write_text(RULE)
    model = load(str(tmp_path / "m.psl"))
    db = load_database(str(data), model=model).infer
    tracemalloc.start()
    try:
        with pytest.raises(GroundingError) as e:
            ground(model, db, GroundConfig(max_memory=20 * 2**20))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert "(1,000,999 groundings)" in e.value.diagnostics[0].message
    assert peak < join_bytes(1_000_999, 3) / 2  # the atom index (16 MB) and no join


def test_the_available_memory_is_the_default_budget(tmp_path):
    """Under a 3 GB address-space limit, no --max-memory: PSL455, not MemoryError."""
    model, data = _write(tmp_path, 5000)

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (3 * 2**30, 3 * 2**30))

    code = "import importlib.util, sys; from pslc.cli import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.run([sys.executable, "-c", code, "infer", str(model), "--data", str(data),
                           "-o", str(tmp_path / "out"), "-q"], preexec_fn=limit, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert "PSL455" in proc.stderr and "internal error" not in proc.stderr
    assert available_bytes() is not None


def test_sizes_and_the_option(tmp_path, capsys):
    assert parse_size("4G") == 4 * 2**30 and parse_size("512m") == 512 * 2**20 and parse_size("1000") == 1000
    for bad in ("lots", "-1G", "0"):
        with pytest.raises(ValueError):
            parse_size(bad)
    model, data = _write(tmp_path, 100)  # 10,000 groundings: about 12 MB
    assert main(["infer", str(model), "--data", str(data), "-o", str(tmp_path / "o"), "--max-memory", "lots"]) == 2
    assert "--max-memory" in capsys.readouterr().err
    assert main(["infer", str(model), "--data", str(data), "-o", str(tmp_path / "o"), "-q",
                 "--max-memory", "1M"]) == 1
    assert "PSL455" in capsys.readouterr().err
