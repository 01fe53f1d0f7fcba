"""Where independent pieces of work run: a local pool of forked processes (the default)
or a Ray cluster (``pip install "pslc[ray]"``, imported only when chosen).

One call, :func:`run_map`, maps a module-level function over items with one large
shared argument: ``fn(shared, item)``. Locally, forked workers inherit ``shared`` (only
the items and the results travel); on Ray, ``shared`` is put in the object store once
(numpy arrays in it are read zero-copy by every task on a node) and each task receives
a reference. Results come back in the order of the items, so a result never depends on
which worker finished first.

``--executor ray`` connects to the cluster at ``address``, else at ``RAY_ADDRESS``, else
starts a local one (``ray.init()``).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from pslc.diagnostics import Diagnostic
from pslc.errors import ConfigError

KINDS = ("local", "ray")


@dataclass(frozen=True)
class Executor:
    """``kind``: ``local`` or ``ray``; ``workers``: local processes (Ray: tasks in flight are
    bounded by the cluster's CPUs); ``address``: the Ray cluster (``None``: ``RAY_ADDRESS`` or a
    new local cluster)."""

    kind: str = "local"
    workers: int = 1
    address: str | None = None
    tasks_per_worker: int | None = None  # local: a fresh forked worker after this many tasks

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"executor must be one of {KINDS}, not {self.kind!r}")

    @property
    def parallel(self) -> bool:
        return self.kind == "ray" or self.workers > 1


def capacity(executor: Executor) -> int:
    """How many tasks can run at once: the local workers, or the Ray cluster's CPUs."""
    if executor.kind != "ray":
        return max(1, executor.workers)
    ray = ray_connect(executor.address)
    return max(1, int(ray.cluster_resources().get("CPU", 1)))


def run_map(fn: Callable[[Any, Any], Any], items: Iterable, shared: Any = None,
            executor: Executor | None = None) -> Iterator:
    """``fn(shared, item)`` for every item, in item order (lazily: results are yielded as
    the earliest unfinished item completes)."""
    ex = executor or Executor()
    items = list(items)
    if ex.kind == "ray":
        yield from _ray_map(fn, items, shared, ex)
        return
    workers = min(ex.workers, len(items))
    if workers > 1:
        import multiprocessing as mp

        if "fork" not in mp.get_all_start_methods():  # Windows: one process
            workers = 1
    if workers <= 1:
        for it in items:
            yield fn(shared, it)
        return
    key = object()
    _SHARED[id(key)] = (fn, shared)
    try:
        with mp.get_context("fork").Pool(workers, maxtasksperchild=ex.tasks_per_worker) as pool:
            yield from pool.imap(_call_local, [(id(key), it) for it in items], chunksize=1)
    finally:
        _SHARED.pop(id(key), None)


_SHARED: dict[int, tuple] = {}


def _call_local(arg):
    key, item = arg
    fn, shared = _SHARED[key]
    return fn(shared, item)


# -- Ray ----------------------------------------------------------------------------------------
def ray_module():
    """``ray``, or a PSL470 error saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ConfigError(Diagnostic(
            "PSL470", "the Ray executor needs Ray, which is not installed",
            help='install it with `pip install "pslc[ray]"`, or use `--executor local`')) from None
    return ray


def ray_connect(address: str | None = None):
    """Connect to (or start) a Ray cluster once per process; returns the ``ray`` module."""
    ray = ray_module()
    if ray.is_initialized():
        return ray
    addr = address or os.environ.get("RAY_ADDRESS") or None
    kw: dict = {"log_to_driver": False, "configure_logging": False}
    host = (addr or "").split("://")[-1].rsplit(":", 1)[0]
    if addr is None:  # a new local cluster, on the loopback address
        kw.update(include_dashboard=False, _node_ip_address="127.0.0.1")
    elif host in ("127.0.0.1", "localhost"):
        kw["_node_ip_address"] = "127.0.0.1"
    try:
        ray.init(address=addr, **kw)
    except (ConnectionError, RuntimeError, ValueError) as e:
        raise ConfigError(Diagnostic(
            "PSL471", f"cannot connect to the Ray cluster at {addr or 'a new local cluster'}: {e}",
            help="start it with `ray start --head` (then pass `--address HOST:6379` or set "
                 "RAY_ADDRESS), or use `--executor local`")) from None
    return ray


_REMOTE: dict = {}


def _ray_call(fn, shared, item):
    return fn(shared, item)


def _ray_map(fn, items: list, shared, ex: Executor) -> Iterator:
    ray = ray_connect(ex.address)
    remote = _REMOTE.get("call")
    if remote is None:
        remote = _REMOTE["call"] = ray.remote(num_cpus=1, max_retries=0, scheduling_strategy="SPREAD")(_ray_call)
    ref = ray.put(shared)  # once: every task reads it from the object store
    futures = [remote.remote(fn, ref, it) for it in items]
    done = 0
    try:
        for f in futures:
            result = ray.get(f)
            done += 1  # counted before the yield: a caller that stops after the last result
            yield result  # (``zip`` does) leaves nothing to cancel
    finally:
        _cancel_unfinished(ray, futures[done:])


def _cancel_unfinished(ray, futures: list) -> None:
    """Cancel the tasks of a map its caller stopped early (an error, Ctrl-C). Only those not
    yet finished: Ray 2.60's core worker can abort the whole driver process when a task that
    has just completed is cancelled (``task_manager.cc``: ``Check failed: it !=
    submissible_tasks_.end()``)."""
    if not futures:
        return
    _, pending = ray.wait(futures, num_returns=len(futures), timeout=0)
    for f in pending:
        ray.cancel(f)
