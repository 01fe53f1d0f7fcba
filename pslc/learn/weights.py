"""``learn``: fit a model's rule weights to the truth, grounding once.

Example:
    >>> import pslc
    >>> from pslc.data.database import ObjectDatabase
    >>> from pslc.learn import learn, LearnConfig
    >>> model = pslc.load_model_text("1.0: Friend(A, B) >> Knows(A, B) ^2\\n1.0: ~Knows(A, B) ^2")
    >>> db = ObjectDatabase()
    >>> db.add_observations("Friend", [("a", "b"), ("b", "c")], [1.0, 1.0])
    >>> db.add_targets("Knows", [("a", "b"), ("b", "c")])
    >>> db.add_truth("Knows", [("a", "b"), ("b", "c")], [1.0, 1.0])
    >>> res = learn(model, db, LearnConfig(method="mle"))
    >>> bool(res.weights[0] > res.weights[1])  # the data supports rule 1, not rule 2
    True
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from pslc.learn.config import LearnConfig
from pslc.learn.problem import LearningProblem
from pslc.learn.result import Callback, LearnResult


def learning_database(data: Any, model=None):
    """The database to learn on: an :class:`ObjectDatabase` as it is; a
    :class:`~pslc.data.load.DataSet` or any data source: its ``learn`` split when it
    has one, else the whole data (targets with truth)."""
    from pslc.data.database import ObjectDatabase
    from pslc.data.load import DataSet, load_database

    if isinstance(data, ObjectDatabase):
        return data
    if not isinstance(data, DataSet):
        data = load_database(data, model=model, partition="learn")
    return data.learn if data.learn is not None else data.infer


def learn(model, data=None, config: LearnConfig | None = None, *, callback: Callback | None = None,
          ground_config=None, solver=None, **settings) -> LearnResult:
    """Learn the weights of ``model`` from the truth in ``data``.

    Args:
        model: an ``ir.Model`` (then ``data`` is grounded once), or an already
            :class:`~pslc.pipeline.Compiled` program (``data`` is ignored).
        data: an ``ObjectDatabase``, a ``DataSet``, or any source
            :func:`~pslc.data.load.load_database` reads (its ``learn`` split if any).
        config: a :class:`LearnConfig`; or pass its fields as keyword ``settings``.
        callback: called after every step with an :class:`~pslc.learn.result.Iteration`;
            return ``False`` to stop.
        ground_config, solver: passed to :func:`pslc.pipeline.compile`.

    Returns:
        a :class:`LearnResult`; ``result.weights`` is aligned with ``model.rules``.

    Raises:
        DataError: no targets, no truth, or nothing to learn (PSL701-PSL705).
    """
    from pslc.pipeline import Compiled
    from pslc.pipeline import compile as compile_program

    cfg = (config or LearnConfig(**settings)) if not (config and settings) else \
        config.model_copy(update=settings)
    cfg = LearnConfig.model_validate(cfg.model_dump()).resolved()
    t0 = time.perf_counter()
    if isinstance(model, Compiled):
        compiled = model
    else:
        compiled = compile_program(model, learning_database(data, model), ground_config=ground_config,
                                   solver=solver)
    t1 = time.perf_counter()
    problem = LearningProblem(compiled, cfg)
    result = run(problem, cfg, callback)
    result.stats["ground_and_compile_s"] = t1 - t0 if not isinstance(model, Compiled) else 0.0
    return result


def run(problem: LearningProblem, config: LearnConfig, callback: Callback | None = None) -> LearnResult:
    """Run the configured learner on a prepared problem.

    Raises:
        ConfigError: a step size the method cannot take meaningfully (PSL723, before any
            step), or learned weights that are not a usable result (PSL719: NaN, infinite,
            above 1e12, all at the floor)."""
    from pslc.errors import ConfigError
    from pslc.learn.sanity import diverged_weights, step_size_refusal

    cfg = config.resolved()
    model = problem.program.model
    bad = step_size_refusal(model, cfg)
    if bad is not None:
        raise ConfigError(bad)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # a NaN is diagnosed below
        result = _dispatch(problem, cfg, callback)
    bad = diverged_weights(model, result.weights, cfg.step_size)
    if bad is not None:
        raise ConfigError(bad)
    return result


def _dispatch(problem: LearningProblem, cfg: LearnConfig, callback: Callback | None) -> LearnResult:
    m = cfg.method
    if m == "mle":
        from pslc.learn.mle import learn_mle

        return learn_mle(problem, cfg, callback)
    if m == "mple":
        from pslc.learn.mple import learn_mple

        return learn_mple(problem, cfg, callback)
    if m == "perceptron":
        from pslc.learn.perceptron import learn_perceptron

        return learn_perceptron(problem, cfg, callback)
    from pslc.learn.bilevel import learn_bilevel

    return learn_bilevel(problem, cfg, callback, kind="mse" if m == "bilevel-mse" else "bce")


# -- reporting ------------------------------------------------------------------------------
def weight_table(model, result: LearnResult) -> list[dict]:
    """One row per rule: line, rule text, written and learned weight, and whether the
    data discarded it (learned weight below ``discard_ratio`` × the largest)."""
    disc = result.discarded()
    rows = []
    for i, r in enumerate(model.rules):
        old = result.initial_weights[i]
        new = result.weights[i]
        rows.append({
            "rule": i, "line": model.rule_line(r),
            "text": " ".join(model.rule_text(r).split()),
            "hard": bool(np.isnan(old)),
            "weight": None if np.isnan(old) else float(old),
            "learned": None if np.isnan(new) else float(new),
            "discarded": bool(disc[i]),
        })
    return rows


def report(model, result: LearnResult, /, **extra) -> dict:
    """A JSON-able summary: settings, weights table, per-step losses, timings."""
    doc = {
        "method": result.method,
        "converged": result.converged,
        "stop_reason": result.stop_reason,
        "steps": len(result.history),
        "loss": result.loss,
        "losses": result.losses,
        "seconds": result.seconds,
        "solver": result.solver,
        "stats": result.stats,
        "discard_ratio": result.discard_ratio,
        "rules": weight_table(model, result),
        "duplicates_dropped": [{"line": model.source.line_col(d.node.span.start)[0], "weight": d.weight,
                                "same_as_line": model.rule_line(model.rules[d.kept])}
                               for d in model.duplicates],
        "notes": [d.one_line() for d in result.notes],
    }
    doc.update(extra)
    return doc


def format_table(model, result: LearnResult) -> str:
    """The weights table as text, for the terminal."""
    rows = weight_table(model, result)
    cells = []
    for r in rows:
        if r["hard"]:
            w, l = "hard", "hard"
        else:
            w, l = f"{r['weight']:.6g}", f"{r['learned']:.6g}"
        mark = "  [discarded by the data]" if r["discarded"] else ""
        text = r["text"] if len(r["text"]) <= 70 else r["text"][:67] + "..."
        cells.append((str(r["line"]), w, l, text + mark))
    ww = max([len("weight")] + [len(c[1]) for c in cells])
    wl = max([len("learned")] + [len(c[2]) for c in cells])
    wn = max([len("line")] + [len(c[0]) for c in cells])
    out = [f"{'line':>{wn}}  {'weight':>{ww}}  {'learned':>{wl}}  rule"]
    out += [f"{a:>{wn}}  {b:>{ww}}  {c:>{wl}}  {d}" for a, b, c, d in cells]
    return "\n".join(out)
