"""Weight learning for the experiment: :func:`pslc.learn.learn` on the training split.

The rule weights are learned from the training split's ground-truth observations
(features measured on the ground-truth segmentation) with the oracle classes as the
truth of ISTYPE. The learner and its settings are ``learn:`` of the configuration
(:class:`pslc.learn.LearnConfig`; default ``mle``, the reference 2.x default
MaxLikelihoodMPE with its 25 steps).
"""

from __future__ import annotations


import numpy as np

from pslc.model import ir


def learn_weights(model: ir.Model, db, config, quiet: bool = True) -> dict:
    """Learn the weights of ``model`` on ``db``; returns a JSON-able record.

    Keys: ``weights`` / ``initial`` (per rule, None for hard rules), ``backend``,
    ``method``, ``steps``, ``seconds``, ``history`` (per step: loss, movement),
    ``report`` (:func:`pslc.learn.report`), ``learned_text`` (the rule file with the
    learned weights written in).
    """
    from pslc.learn import learn, report, rewrite_text

    bar = None
    cb = None
    if not quiet:
        from pslc.progress import progress

        steps = config.resolved().steps
        bar = progress(total=steps, desc="learn weights", unit="step")

        def cb(it) -> None:
            bar.update(1)
            bar.set_postfix(loss=f"{it.loss:.4g}", refresh=False)

    try:
        res = learn(model, db, config, callback=cb)
    finally:
        if bar is not None:
            bar.close()
    rep = report(model, res)
    return {
        "weights": _nan_list(res.weights),
        "initial": _nan_list(res.initial_weights),
        "backend": f"pslc.learn ({res.method}, solver {res.solver or 'auto'})",
        "method": res.method,
        "steps": len(res.history),
        "stop_reason": res.stop_reason,
        "seconds": round(float(res.seconds), 3),
        "history": [{"step": it.step + 1, "loss": _num(it.loss),
                     "movement": _num(it.movement)} for it in res.history],
        "discarded": [bool(x) for x in res.discarded()],
        "report": _jsonable(rep),
        "learned_text": rewrite_text(model, res.weights),
    }


def _num(v) -> float | None:
    v = float(v)
    return None if not np.isfinite(v) else v


def _nan_list(a) -> list:
    return [None if not np.isfinite(w) else float(w)
            for w in np.asarray(a, dtype=np.float64).tolist()]


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    if isinstance(obj, (str, int, float, bool)) or obj is None:
        return obj
    return str(obj)
