"""The reference's evaluators (psl-reference.md §5.4), on predictions and truth.

Every metric compares target atoms that have a truth value (the reference's
``TrainingMap``; unlabelled targets are skipped, as with ``eval.closetruth=false``).

* **continuous**: ``mae``, ``mse``, ``rmse`` (``ContinuousEvaluator``).
* **discrete** at ``threshold`` (0.5), ``value >= threshold`` for both prediction and
  truth (``DiscreteEvaluator``): ``accuracy``, ``f1``, ``precision``/``recall`` of the
  positive class, ``negative_precision``/``negative_recall``.
* **ranking** (``AUCEvaluator``): ``auroc``, ``auprc`` (positive class),
  ``negative_auprc``; positives are truth ``>= threshold``. Curves are built over the
  predictions sorted by descending value with tied predictions taken as one step, and
  areas are trapezoids (the reference steps through tied atoms one at a time, so its
  value depends on their order; without ties the two agree).
* **categorical** over one argument (``CategoricalEvaluator``; ``PRED:ARG`` with ARG
  0-based, negative from the end): atoms are grouped by their other arguments; a group
  counts when one of its atoms has a truth value; it is a hit when the category of its
  largest predicted value is the category of its largest truth value. Ties are broken
  deterministically towards the larger category constant (string order), as the
  reference harness ``refpsl.py`` does (the reference itself breaks them at random).

When a denominator is 0 the metric is 0.0, as in the reference.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pslc.diagnostics import Diagnostic
from pslc.errors import ConfigError, DataError


# -- array metrics --------------------------------------------------------------------------
def _div(a: float, b: float) -> float:
    return float(a) / float(b) if b else 0.0


def continuous(pred: np.ndarray, truth: np.ndarray) -> dict:
    pred, truth = np.asarray(pred, float), np.asarray(truth, float)
    if not len(pred):
        return {"mae": 0.0, "mse": 0.0, "rmse": 0.0}
    r = pred - truth
    mse = float(np.mean(r * r))
    return {"mae": float(np.mean(np.abs(r))), "mse": mse, "rmse": math.sqrt(mse)}


def discrete(pred: np.ndarray, truth: np.ndarray, threshold: float = 0.5) -> dict:
    p = np.asarray(pred, float) >= threshold
    t = np.asarray(truth, float) >= threshold
    tp = int(np.sum(p & t))
    fp = int(np.sum(p & ~t))
    fn = int(np.sum(~p & t))
    tn = int(np.sum(~p & ~t))
    prec = _div(tp, tp + fp)
    rec = _div(tp, tp + fn)
    return {"accuracy": _div(tp + tn, tp + tn + fp + fn), "f1": _div(2 * prec * rec, prec + rec),
            "precision": prec, "recall": rec,
            "negative_precision": _div(tn, tn + fn), "negative_recall": _div(tn, tn + fp),
            "tp": tp, "fp": fp, "tn": tn, "fn": fn}


def _curve_groups(pred: np.ndarray, label: np.ndarray):
    """Cumulative (tp, fp) after each group of tied predictions, highest first."""
    order = np.argsort(-pred, kind="stable")
    p, y = pred[order], label[order]
    last = np.flatnonzero(np.diff(p) != 0)
    ends = np.concatenate([last, [len(p) - 1]]) if len(p) else np.zeros(0, np.int64)
    tp = np.cumsum(y)[ends]
    fp = np.cumsum(~y)[ends]
    return tp.astype(float), fp.astype(float)


def auroc(pred: np.ndarray, truth: np.ndarray, threshold: float = 0.5) -> float:
    pred = np.asarray(pred, float)
    y = np.asarray(truth, float) >= threshold
    pos, neg = int(y.sum()), int((~y).sum())
    if pos == 0:
        return 0.0
    if neg == 0:
        return 1.0
    tp, fp = _curve_groups(pred, y)
    tpr = np.concatenate([[0.0], tp / pos])
    fpr = np.concatenate([[0.0], fp / neg])
    return float(np.sum(np.diff(fpr) * (tpr[1:] + tpr[:-1]) / 2.0))


def auprc(pred: np.ndarray, truth: np.ndarray, threshold: float = 0.5, positive: bool = True) -> float:
    """Area under the precision-recall curve of the positive (or negative) class,
    starting at (recall 0, precision 1), trapezoids between tie groups."""
    pred = np.asarray(pred, float)
    y = np.asarray(truth, float) >= threshold
    if not positive:
        y, pred = ~y, -pred
    total = int(y.sum())
    if total == 0:
        return 0.0
    tp, fp = _curve_groups(pred, y)
    prec = np.concatenate([[1.0], tp / np.maximum(tp + fp, 1)])
    rec = np.concatenate([[0.0], tp / total])
    return float(np.sum(np.diff(rec) * (prec[1:] + prec[:-1]) / 2.0))


def ranking(pred: np.ndarray, truth: np.ndarray, threshold: float = 0.5) -> dict:
    return {"auroc": auroc(pred, truth, threshold), "auprc": auprc(pred, truth, threshold),
            "negative_auprc": auprc(pred, truth, threshold, positive=False)}


def categorical(groups: np.ndarray, categories: Sequence[str], pred: np.ndarray,
                truth: np.ndarray) -> dict:
    """Categorical accuracy. ``groups`` [n] group id of each atom (its other
    arguments), ``categories`` [n] its category constant, ``pred`` [n] value,
    ``truth`` [n] value or NaN (unlabelled)."""
    groups = np.asarray(groups)
    pred = np.asarray(pred, float)
    truth = np.asarray(truth, float)
    n = len(groups)
    if n == 0:
        return {"categorical_accuracy": 0.0, "categorical_groups": 0, "categorical_hits": 0}
    cats = np.asarray(categories, dtype=object)
    _, cat_rank = np.unique(cats.astype(str), return_inverse=True)
    gid = np.unique(groups, return_inverse=True)[1].reshape(-1)
    ng = int(gid.max()) + 1

    def argmax(values):
        # largest value per group; ties -> the larger category constant
        order = np.lexsort((cat_rank, values, gid))  # sorted by gid, then value, then category
        last = np.flatnonzero(np.r_[gid[order][1:] != gid[order][:-1], True])
        best = np.full(ng, -1, dtype=np.int64)
        best[gid[order][last]] = order[last]
        return best

    labelled = np.isfinite(truth)
    has = np.bincount(gid, weights=labelled.astype(float), minlength=ng) > 0
    bp = argmax(pred)
    bt = argmax(np.where(labelled, truth, 0.0))
    hit = has & (cat_rank[bp] == cat_rank[bt])
    total = int(has.sum())
    hits = int(hit.sum())
    return {"categorical_accuracy": _div(hits, total), "categorical_groups": total, "categorical_hits": hits}


def evaluate_arrays(pred: np.ndarray, truth: np.ndarray, threshold: float = 0.5) -> dict:
    """Continuous, discrete and ranking metrics over the labelled atoms
    (``truth`` NaN = unlabelled)."""
    pred = np.asarray(pred, float)
    truth = np.asarray(truth, float)
    m = np.isfinite(truth)
    p, t = pred[m], truth[m]
    out = {"atoms": int(m.sum())}
    out.update(continuous(p, t))
    d = discrete(p, t, threshold)
    out.update({k: v for k, v in d.items() if k not in ("tp", "fp", "tn", "fn")})
    out.update(ranking(p, t, threshold))
    return out


# -- categories --------------------------------------------------------------------------
@dataclass(frozen=True)
class Category:
    predicate: str
    index: int

    @classmethod
    def parse(cls, spec: str) -> Category:
        """``PRED:ARG`` (ARG 0-based; negative counts from the end)."""
        name, sep, idx = str(spec).rpartition(":")
        try:
            i = int(idx)
        except ValueError:
            i = None
        if not sep or not name or i is None:
            raise ConfigError(Diagnostic(
                "PSL720", f"bad category `{spec}`: expected PRED:ARG", help="for example `ISTYPE:1` (the "
                "second argument of ISTYPE is the class; arguments count from 0)"))
        return cls(name.strip().upper(), i)

    def column(self, arity: int) -> int:
        i = self.index + arity if self.index < 0 else self.index
        if not 0 <= i < arity:
            raise ConfigError(Diagnostic(
                "PSL720", f"category argument {self.index} is out of range for {self.predicate}/{arity}",
                help=f"use 0..{arity - 1} (or a negative index from the end)"))
        return i


def categorical_rows(args: np.ndarray, pred: np.ndarray, truth: np.ndarray, column: int,
                     constants: Sequence[str] | None = None) -> dict:
    """Categorical accuracy for rows of argument ids (or strings) ``args`` [n, arity]."""
    args = np.asarray(args)
    n, arity = args.shape
    other = [j for j in range(arity) if j != column]
    if not other or n == 0:
        groups = np.zeros(n, dtype=np.int64)
    elif args.dtype.kind in "iu":
        _, groups = np.unique(args[:, other], axis=0, return_inverse=True)
        groups = groups.reshape(-1)
    else:
        keys = np.asarray(["\x1f".join(str(v) for v in row) for row in args[:, other].tolist()])
        _, groups = np.unique(keys, return_inverse=True)
    cats = args[:, column]
    if constants is not None:
        cats = np.asarray(constants, dtype=object)[cats.astype(np.int64)]
    return categorical(groups, cats, pred, truth)


# -- solutions and files ------------------------------------------------------------------
def evaluate_solution(sol, category: str | Iterable[str] | None = None, threshold: float = 0.5) -> dict:
    """Metrics of a MAP :class:`~pslc.backend.solution.Solution` against the truth the
    data gave for its targets: all target predicates together, ``per_predicate``, and
    ``categorical_accuracy`` when ``category`` (``"ISTYPE:1"``, or several) is given.

    Raises:
        DataError: no target has a truth value (PSL721).
    """
    prog = sol.program
    atoms = prog.atoms
    truth = atoms.truth if atoms.truth is not None else np.full(prog.n_atoms, np.nan)
    if not np.isfinite(truth).any():
        raise DataError(Diagnostic(
            "PSL721", "nothing to evaluate: no target has a truth value",
            help="give the truth of the targets (`<pred>_truth.tsv`, or `truth` in the config)"))
    out = evaluate_arrays(sol.values, truth, threshold)
    per = {}
    for k, name in enumerate(atoms.names):
        sl = slice(int(atoms.offsets[k]), int(atoms.offsets[k + 1]))
        if sl.stop > sl.start and np.isfinite(truth[sl]).any():
            per[name] = evaluate_arrays(sol.values[sl], truth[sl], threshold)
    out["per_predicate"] = per
    cats = [category] if isinstance(category, str) else list(category or [])
    for spec in cats:
        c = Category.parse(spec)
        if c.predicate not in atoms.names:
            raise ConfigError(Diagnostic(
                "PSL720", f"category predicate {c.predicate} has no targets",
                help=f"choose one of: {', '.join(n for n in atoms.names) or '(none)'}"))
        k = atoms.names.index(c.predicate)
        sl = slice(int(atoms.offsets[k]), int(atoms.offsets[k + 1]))
        args = atoms.args[k]
        col = c.column(args.shape[1])
        res = categorical_rows(args, sol.values[sl], truth[sl], col, prog.database.constants)
        per.setdefault(c.predicate, {}).update(res)
        if len(cats) == 1:
            out.update(res)
            out["category"] = f"{c.predicate}:{c.index}"
        else:
            out[f"categorical_accuracy_{c.predicate}_{c.index}"] = res["categorical_accuracy"]
    return out


def _prediction_text(f: Path) -> str:
    """A predictions file's text, or the PSL403/PSL404 saying why it cannot be read (a
    folder, FIFO or device, binary, not UTF-8)."""
    from pslc.data.tsv import read_text_bytes

    data, diag = read_text_bytes(f, "predictions file")
    if diag is not None:
        raise DataError(diag)
    return data.decode("utf-8")


def read_predictions(path: str | Path) -> dict[str, tuple[list[tuple[str, ...]], np.ndarray]]:
    """Predictions from a folder of ``<PRED>.tsv``/``.txt`` files (``pslc infer`` and
    the reference's ``--output`` folders: arguments then the value), or one file whose
    first column is the predicate (``refpsl``'s ``inferred.tsv``)."""
    p = Path(path)
    if not p.exists():
        raise DataError(Diagnostic("PSL722", f"predictions `{path}` do not exist", path=str(path),
                                   help="give the output folder of `pslc infer` (or a reference run)"))
    files = sorted(f for f in p.iterdir() if f.suffix.lower() in (".tsv", ".txt")) if p.is_dir() else [p]
    out: dict[str, tuple[list, list]] = {}
    for f in files:
        multi = f.stem.lower() in ("inferred", "predictions") or not p.is_dir()
        for ln, line in enumerate(_prediction_text(f).splitlines(), 1):
            line = line.strip()
            if not line:
                continue
            cols = line.split("\t")
            if multi:
                name, cols = cols[0].upper(), cols[1:]
            else:
                name = f.stem.upper()
            try:
                v = float(cols[-1])
            except (ValueError, IndexError):
                raise DataError(Diagnostic(
                    "PSL722", f"`{f}` line {ln}: the last column is not a number", path=str(f), line=ln,
                    help="prediction files hold the arguments and then the value, tab-separated")) from None
            rows, vals = out.setdefault(name, ([], []))
            rows.append(tuple(cols[:-1]))
            vals.append(v)
    if not out:
        raise DataError(Diagnostic("PSL722", f"no predictions found in `{path}`", path=str(path),
                                   help="expected `<PRED>.tsv` files (arguments, then the value)"))
    return {k: (r, np.asarray(v, float)) for k, (r, v) in out.items()}


def evaluate_predictions(predictions, truth, category: str | Iterable[str] | None = None,
                         threshold: float = 0.5) -> dict:
    """Metrics of predictions (a folder or file, see :func:`read_predictions`, or a
    dict ``{PRED: (rows, values)}``) against the truth of a data source (anything
    :func:`~pslc.data.load.load_database` reads, or an ``ObjectDatabase``)."""
    from pslc.data.database import ObjectDatabase
    from pslc.data.load import load_database

    preds = read_predictions(predictions) if not isinstance(predictions, dict) else predictions
    db = truth if isinstance(truth, ObjectDatabase) else load_database(truth).infer
    consts = db.constants
    all_p, all_t = [], []
    per = {}
    cats = [category] if isinstance(category, str) else list(category or [])
    cat_specs = {}
    for spec in cats:
        c = Category.parse(spec)
        cat_specs.setdefault(c.predicate, []).append(c)
    out: dict = {}
    for name, (rows, vals) in sorted(preds.items()):
        pd = db.predicates.get(name)
        if pd is None or not len(pd.truth):
            continue
        tmap = {tuple(consts[i] for i in r): float(v) for r, v in zip(pd.truth.args.tolist(), pd.truth.values)}
        t = np.array([tmap.get(tuple(r), np.nan) for r in rows], dtype=float)
        if not np.isfinite(t).any():
            continue
        per[name] = evaluate_arrays(vals, t, threshold)
        all_p.append(vals)
        all_t.append(t)
        for c in cat_specs.get(name, []):
            arity = len(rows[0]) if rows else 0
            col = c.column(arity)
            res = categorical_rows(np.asarray(rows, dtype=object), vals, t, col)
            per[name].update(res)
            if len(cats) == 1:
                out.update(res)
                out["category"] = f"{c.predicate}:{c.index}"
            else:
                out[f"categorical_accuracy_{c.predicate}_{c.index}"] = res["categorical_accuracy"]
    if not per:
        raise DataError(Diagnostic(
            "PSL721", "nothing to evaluate: no predicted atom has a truth value",
            help="check that the predictions and the truth name the same predicates and constants"))
    for name in cat_specs:
        if name not in per:
            raise ConfigError(Diagnostic("PSL720", f"category predicate {name} has no predictions with truth",
                                         help=f"predicates with truth: {', '.join(per)}"))
    res = evaluate_arrays(np.concatenate(all_p), np.concatenate(all_t), threshold)
    res.update(out)
    res["per_predicate"] = per
    return res
