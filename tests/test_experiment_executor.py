"""The experiment's per-condition stages (corrupt -> predict -> features -> infer) on the
executor (`runtime.executor`, `runtime.workers`): local forked workers and a real two-node
loopback Ray cluster give the same stage results, and so byte-identical outputs, as the
serial run. The network, training observations and weights are computed once (serial) and
shared through a copy of the cache; each executor run recomputes every predict and infer stage."""

import json
import shutil
import sys
from pathlib import Path

import pytest

from pslc.cli import main

TINY = """\
data:
  train: {count: 4}
  test: {count: 5}
network:
  train: {max_steps: 6, epochs: 1}
  batch_size: 2
  quality: {min_miou: 0.0}
learn: {steps: 2}
conditions:
  corruptions: [fog, snow]
  severities: [1, 4]
figures:
  histograms: [clean]
"""
OUTPUTS = ("summary.csv", "scores.csv", "objects.csv", "segmentation.csv", "weights.csv")
N_CONDITIONS = 5


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    root = tmp_path_factory.mktemp("exec")
    (root / "tiny.yaml").write_text(TINY)
    out = root / "serial"
    assert main(["experiment", str(root / "tiny.yaml"), "--quick", "-q", "-o", str(out)]) == 0
    return root, out


def _rerun(serial, name: str, runtime: str) -> Path:
    root, out = serial
    cache = root / f"cache-{name}"
    shutil.copytree(out / "cache", cache)
    for d in list(cache.glob("predict-*")) + list(cache.glob("infer-*")):
        shutil.rmtree(d)
    cfg = root / f"{name}.yaml"
    cfg.write_text(TINY + f"runtime:\n  cache_dir: {cache}\n" + runtime)
    again = root / name
    assert main(["experiment", str(cfg), "--quick", "-q", "-o", str(again), "--resume"]) == 0
    marker = json.loads((again / "experiment.json").read_text())
    computed = sorted(s["stage"] for s in marker["stages"] if not s["cached"])
    assert computed == sorted(f"{st}-{c}" for st in ("predict", "infer")
                              for c in ("clean", "fog-1", "fog-4", "snow-1", "snow-4"))
    return again


def _same(a: Path, b: Path) -> None:
    for name in OUTPUTS:
        assert (a / name).read_bytes() == (b / name).read_bytes(), name
    for stage in ("predict-fog-4", "infer-snow-1"):
        fa = next((a / "cache").glob(f"{stage}-*"))
        fb = next(p for p in (b.parent / f"cache-{b.name}").glob(f"{stage}-*"))
        assert fa.name == fb.name  # the same key: the executor is not part of it
        for f in sorted(p.relative_to(fa) for p in fa.rglob("*") if p.is_file() and p.name != "done.json"):
            assert (fa / f).read_bytes() == (fb / f).read_bytes(), (stage, f)


def test_local_workers_give_the_serial_runs_outputs(serial):
    again = _rerun(serial, "local2", "  workers: 2\n")
    _same(serial[1], again)


def test_a_bad_executor_is_a_config_error(tmp_path, capsys):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("runtime:\n  executor: spark\n")
    assert main(["experiment", str(cfg), "--quick", "-q", "-o", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert "runtime.executor" in err and "local" in err and "ray" in err


@pytest.fixture(scope="module")
def cluster():
    pytest.importorskip("ray", reason='Ray is not installed (pip install "pslc[ray]")')
    sys.path.insert(0, str(Path(__file__).parent))
    from helpers_ray import LocalCluster

    c = LocalCluster(nodes=2, cpus_per_node=1).start()
    yield c
    c.stop()


def test_ray_gives_the_serial_runs_outputs(serial, cluster):
    import ray

    again = _rerun(serial, "ray", f"  executor: ray\n  address: {cluster.address}\n")
    _same(serial[1], again)
    assert len({n["NodeID"] for n in ray.nodes() if n["Alive"]}) == 2
