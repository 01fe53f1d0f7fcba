"""The Ray executor on a real local cluster (a head and a second node on 127.0.0.1,
one CPU each): the same results as the local executor. Skipped without Ray
(`pip install "pslc[ray]"`)."""

import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

from pslc.cli import main
from pslc.data.synthetic import generate_paper_data
from pslc.errors import ConfigError
from pslc.executor import Executor, ray_module, run_map

ROOT = Path(__file__).resolve().parents[1]
PAPER = str(ROOT / "rules" / "street" / "paper.psl")


def test_without_ray_the_executor_says_how_to_install_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ConfigError) as e:
        ray_module()
    assert e.value.diagnostics[0].code == "PSL470" and "pslc[ray]" in e.value.diagnostics[0].help


def _square_sum(shared, k):
    return k, float(shared[k] ** 2), os.getpid()


def test_the_local_executor_keeps_item_order():
    data = np.arange(20.0)
    out = list(run_map(_square_sum, range(20), data, Executor(workers=2)))
    assert [k for k, _, _ in out] == list(range(20)) and [v for _, v, _ in out] == (data ** 2).tolist()
    assert os.getpid() not in {p for _, _, p in out}  # forked workers did the work


@pytest.fixture(scope="module")
def cluster():
    pytest.importorskip("ray", reason='Ray is not installed (pip install "pslc[ray]")')
    sys.path.insert(0, str(Path(__file__).parent))
    import ray
    from helpers_ray import LocalCluster

    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import this file
    c = LocalCluster(nodes=2, cpus_per_node=1).start()
    yield c
    c.stop()


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return generate_paper_data(tmp_path_factory.mktemp("d") / "16x8", 16, 8, seed=5)


def _node_of(shared, k):
    import time

    import ray

    time.sleep(0.3)
    return k, float(shared.sum()), ray.get_runtime_context().get_node_id()


def test_tasks_run_on_both_nodes_and_read_the_shared_array(cluster):
    big = np.arange(1_000_000, dtype=np.float64)  # through the object store, once
    out = list(run_map(_node_of, range(6), big, Executor("ray")))
    assert [k for k, _, _ in out] == list(range(6))
    assert all(s == float(big.sum()) for _, s, _ in out)
    assert len({n for _, _, n in out}) == 2


def _first_quick(shared, k):
    import time

    time.sleep(0.05 if k == 0 else 3.0)
    return k


def test_a_map_stopped_after_its_last_result_cancels_nothing(cluster, monkeypatch):
    """``zip(items, run_map(...))`` stops after the last result without asking the generator
    for more; closing it then must not cancel that finished task (Ray 2.60's core worker can
    abort the driver when a just-finished task is cancelled). A map stopped early cancels
    only what has not finished."""
    import gc

    import ray

    cancelled = []
    monkeypatch.setattr(ray, "cancel", lambda f, **kw: cancelled.append(f))
    items = list(range(4))
    gen = run_map(_node_of, items, np.ones(3), Executor("ray"))
    assert [k for _, (k, _, _) in zip(items, gen)] == items
    gen.close()
    del gen
    gc.collect()
    assert cancelled == []
    gen = run_map(_first_quick, range(4), np.ones(3), Executor("ray"))
    assert next(gen) == 0
    gen.close()  # tasks 1-3 take 3 s: still running or queued, so cancelled; never task 0
    assert 1 <= len(cancelled) <= 3


def test_infer_on_ray_equals_local(cluster, data, tmp_path):
    def run(out, *extra):
        assert main(["infer", PAPER, "--data", str(data), "-o", str(out), "-q", "--tolerance", "1e-10", *extra]) == 0
        return json.loads((out / "summary.json").read_text())

    local = run(tmp_path / "local", "--blocks", "split")
    on_ray = run(tmp_path / "ray", "--blocks", "split", "--executor", "ray", "--address", cluster.address)
    assert local["blocks"] == on_ray["blocks"] > 1
    assert on_ray["objective"] == pytest.approx(local["objective"], rel=1e-9)
    streamed = run(tmp_path / "stream", "--stream", "--batch-mb", "0.01", "--executor", "ray",
                   "--address", cluster.address)
    assert streamed["stream"]["executor"] == "ray" and streamed["stream"]["batches"] > 2
    assert streamed["objective"] == pytest.approx(local["objective"], rel=1e-9)
    assert streamed["ground_rules"] == local["ground_rules"]
    a = (tmp_path / "local" / "ISTYPE.tsv").read_text().splitlines()
    b = (tmp_path / "stream" / "ISTYPE.tsv").read_text().splitlines()
    assert sorted(x.rsplit("\t", 1)[0] for x in a) == sorted(x.rsplit("\t", 1)[0] for x in b)
