"""The experiment's per-condition stages on the executor (``runtime.executor``, docs/scale.md).

For every condition the experiment corrupts each test frame, runs the network on it,
measures the observations on its prediction (the ``predict-<cond>`` stage) and solves
the rules over them (``infer-<cond>``). These are independent across conditions and,
up to the network's batches, across frames. With ``runtime.workers: 1`` and the local
executor they run in this process, one condition after the other, as they always did.
Otherwise:

1. **predict**: every condition whose ``predict`` stage is not cached is cut into chunks
   of whole network batches (a frame's scores never depend on which task ran it, and
   every batch is the one the serial run would feed the network), and the chunks of all
   conditions run as executor tasks. The frames, the network and the settings are the
   shared argument: forked local workers inherit them, on Ray they are put in the
   object store once (numpy arrays read zero-copy by the tasks of a node) and only
   ``(condition, first, last)`` travels per task. The results are put together in frame
   order and written to the cache by the same stage code as before.
2. **infer**: the conditions whose ``infer`` stage is not cached are solved as one task
   each (the rules, the weights: shared; the condition's rows: the item).

Results come back in item order, each piece computed by the same code with the same
settings, so the stage files, and everything written from them (``summary.csv``...), are
byte-identical to the serial run's (tested on a two-node loopback Ray cluster).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np

from pslc.scenes.classes import NAMES, PSL_CLASSES


def executor_of(runtime):
    """The executor the runtime settings ask for, or ``None`` for the serial in-process run."""
    from pslc.executor import Executor

    if runtime.executor == "local" and runtime.workers <= 1:
        return None
    return Executor(runtime.executor, workers=runtime.workers,
                    address=runtime.address if runtime.executor == "ray" else None)


# -- the per-frame work of `predict-<cond>` ------------------------------------------------------
def frame_results(config, cond: str, ofs, predict, corrupted, progress=None, first: int = 0,
                  last: int | None = None) -> list[tuple]:
    """``(features, records, confusion)`` of frames ``first:last`` of ``ofs`` (oracle frames)
    under ``cond``: corrupted, predicted in network batches from ``first``, measured."""
    from pslc.experiment.measure import confusion, features, object_scores, segmentation_from_probs

    last = len(ofs) if last is None else last
    bs = max(1, config.network.batch_size)
    starts = range(first, last, bs)
    if progress is not None:
        starts = progress(starts, f"{cond}: predict", total=len(starts))
    out = []
    for start in starts:
        chunk = ofs[start:min(start + bs, last)]
        fr = [o.frame for o in chunk]
        rgbs = corrupted(SimpleNamespace(config=config), cond, fr)
        probs = predict(cond, fr, rgbs)
        for of, rgb, p in zip(chunk, rgbs, probs):
            seg = segmentation_from_probs(p)
            conf = confusion(of.frame.labels13, seg.labels)
            feats = features(of, rgb, seg, config.scenes)
            records = []
            for obj in of.objects:
                s = object_scores(obj, seg.labels, seg.probs)
                rec = {"image": of.frame.id, "object": obj.id, "true_class": obj.cls,
                       "pixels": int(obj.area)}
                for c in PSL_CLASSES:
                    rec[f"network_{c}"] = round(s["fraction"][c], 6)
                    rec[f"prob_{c}"] = round(s["mean"][c], 6)
                records.append(rec)
            out.append((feats, records, conf))
    return out


def predict_condition(ctx, cond: str, predict, corrupted) -> tuple:
    """``(rows, records, confusion)`` of one condition: from the tasks' results when the
    executor computed them (:func:`run_conditions`), else here."""
    from pslc.experiment.psl import Rows

    ofs = ctx.oracle_test()
    done = ctx.prefetched.pop(("predict", cond), None)
    results = done if done is not None else frame_results(ctx.config, cond, ofs, predict, corrupted,
                                                          ctx.progress)
    rows = Rows.empty()
    records: list[dict] = []
    conf = np.zeros((len(NAMES), len(NAMES)), np.int64)
    for of, (feats, recs, c) in zip(ofs, results):
        conf += c
        records.extend(recs)
        rows.add_frame(of.frame.id, of.objects, feats)
    return rows, records, conf


@dataclass
class _PredictJob:
    config: object
    ofs: list
    predict: Callable
    corrupted: Callable


def _predict_task(job: _PredictJob, item: tuple[str, int, int]) -> list[tuple]:
    _threads(job.config)
    cond, first, last = item
    return frame_results(job.config, cond, job.ofs, job.predict, job.corrupted, None, first, last)


def _threads(config) -> None:
    """A task uses the run's torch thread count (a Ray worker starts with its own)."""
    import sys

    torch = sys.modules.get("torch")
    if torch is not None and config.runtime.num_threads:
        torch.set_num_threads(config.runtime.num_threads)


# -- `infer-<cond>` --------------------------------------------------------------------------------
def map_values(ctx, cond: str, rows, models) -> tuple[dict, dict]:
    """MAP values of ISTYPE, rules alone and with the prior (``rows.prior`` set): from the
    executor's task when it solved this condition, else here."""
    done = ctx.prefetched.pop(("infer", cond), None)
    return done if done is not None else _solve_both(models, rows)


def _solve_both(models, rows, solver=None) -> tuple[dict, dict]:
    from pslc.experiment.psl import solve

    if not rows.targets:
        return {}, {}
    (m_rules, w_rules), (m_prior, w_prior) = models
    return (solve(m_rules, rows.database(), w_rules, solver),
            solve(m_prior, rows.database(prior=True), w_prior, solver))


def _infer_task(models, item) -> tuple[dict, dict]:
    from pslc.backend.clarabel_backend import SolverConfig

    # a task does not start workers of its own (the same blocks, solved one after the other)
    return _solve_both(models, item[1], SolverConfig(threads=1))


# -- the conditions ----------------------------------------------------------------------------------
def run_conditions(ctx, conds: list[str], predict, stages: dict) -> list[tuple]:
    """``(rows, records, confusion, pred_key, map)`` per condition, in order.

    ``stages`` gives the experiment's ``predict(ctx, cond)`` and ``infer(ctx, cond, rows,
    records, pred_key)`` stage calls, their cache keys ``predict_key(ctx, cond)`` and
    ``infer_key(ctx, pred_key)``, and ``corrupted`` (the corruption of frames)."""
    import time

    ex = executor_of(ctx.config.runtime)
    spent = {"predict": 0.0, "infer": 0.0}

    def timed(which: str, fn, *args):
        t = time.perf_counter()
        res = fn(*args)
        spent[which] += time.perf_counter() - t
        return res

    out = []
    if ex is None:  # in this process, one condition after the other (predict, then infer)
        for cond in ctx.progress(conds, "conditions"):
            p = timed("predict", stages["predict"], ctx, cond)
            out.append((*p, timed("infer", stages["infer"], ctx, cond, p[0], p[1], p[3])))
    else:
        timed("predict", _prefetch_predict, ctx, conds, predict, stages, ex)
        preds = [timed("predict", stages["predict"], ctx, cond) for cond in conds]
        timed("infer", _prefetch_infer, ctx, conds, preds, stages, ex)
        out = [(*p, timed("infer", stages["infer"], ctx, cond, p[0], p[1], p[3])) for cond, p in zip(conds, preds)]
    ctx.timings.update(spent)
    return out


def _cached(ctx, stage: str, key: str) -> bool:
    return ctx.cache.reuse and ctx.cache.has(stage, key)


def _prefetch_predict(ctx, conds, predict, stages, ex) -> None:
    from pslc.executor import capacity, run_map

    todo = [c for c in conds if not _cached(ctx, f"predict-{c}", stages["predict_key"](ctx, c))]
    if not todo:
        return
    ofs = ctx.oracle_test()
    bs = max(1, ctx.config.network.batch_size)
    batches = math.ceil(len(ofs) / bs)
    # about four tasks per worker (the chunking never changes a result: whole network batches)
    tasks_per_cond = max(1, min(batches, math.ceil(4 * capacity(ex) / len(todo))))
    per = math.ceil(batches / tasks_per_cond) * bs  # whole network batches, as the serial run's
    items = [(c, a, min(a + per, len(ofs))) for c in todo for a in range(0, len(ofs), per)]
    job = _PredictJob(ctx.config, ofs, predict, stages["corrupted"])
    parts: dict[str, list] = {c: [] for c in todo}
    for item, res in zip(items, ctx.progress(run_map(_predict_task, items, job, ex), "predict tasks",
                                             total=len(items)), strict=True):
        parts[item[0]].extend(res)
    for c in todo:
        ctx.prefetched[("predict", c)] = parts[c]


def _prefetch_infer(ctx, conds, preds, stages, ex) -> None:
    from pslc.executor import run_map

    todo = []
    for cond, (rows, records, _, pred_key) in zip(conds, preds):
        if not _cached(ctx, f"infer-{cond}", stages["infer_key"](ctx, pred_key)):
            rows.prior = stages["prior_rows"](records, ctx.config.rules.prior_method)
            todo.append((cond, rows))
    for (cond, _), res in zip(todo, ctx.progress(run_map(_infer_task, todo, stages["models"], ex),
                                                 "infer tasks", total=len(todo)), strict=True):
        ctx.prefetched[("infer", cond)] = res
