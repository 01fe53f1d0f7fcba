"""``pslc eval``: the reference's evaluators on predictions against the truth."""

from __future__ import annotations

import json
from pathlib import Path

import click

from pslc.cli._inputs import write_json
from pslc.cli._params import Finite, not_empty

_ORDER = ["atoms", "categorical_accuracy", "categorical_groups", "accuracy", "f1", "precision", "recall",
          "negative_precision", "negative_recall", "mae", "mse", "rmse", "auroc", "auprc", "negative_auprc"]


def format_metrics(doc: dict) -> str:
    lines = []

    def block(title, m):
        lines.append(title)
        for k in _ORDER + sorted(k for k in m if k not in _ORDER):
            v = m.get(k)
            if isinstance(v, bool) or v is None or isinstance(v, (dict, list, str)):
                continue
            lines.append(f"  {k:<22} {v:.6f}" if isinstance(v, float) else f"  {k:<22} {v}")

    block("all predicates", doc)
    for name, m in doc.get("per_predicate", {}).items():
        block(name, m)
    return "\n".join(lines)


@click.command("eval")
@click.argument("predictions", metavar="PREDICTIONS")
@click.option("--truth", "truth", required=True,
              help="the data holding the truth: a PSL 2.4 config, a .data file or a folder of TSV files")
@click.option("--category", "category", multiple=True,
              help="categorical accuracy over PRED:ARG (ARG 0-based, e.g. ISTYPE:1); repeatable")
@click.option("--threshold", type=Finite(min=0, max=1), default=0.5, show_default=True,
              help="discrete and ranking metrics: an atom is true when its value is >= this")
@click.option("--json", "as_json", is_flag=True, help="print the metrics as JSON")
@click.option("-o", "--output", default=None, callback=not_empty,
              help="also write the metrics as JSON to this file")
def command(predictions, truth, category, threshold, as_json, output):
    """Evaluate PREDICTIONS (a `pslc infer` output folder, a reference output folder,
    or an inferred.tsv) against the truth in DATA: categorical accuracy,
    accuracy/F1/precision/recall, MAE/MSE/RMSE, AUROC/AUPRC."""
    from pslc.learn.evaluate import evaluate_predictions

    if output:
        from pslc.cli._inputs import refuse_overwriting_inputs
        from pslc.outputs import check_creatable

        check_creatable(output, "metrics")  # before any work: under a file, or read-only: PSL460
        refuse_overwriting_inputs(output, [predictions, truth], "the metrics")
    doc = evaluate_predictions(predictions, truth, category=list(category) or None, threshold=threshold)
    doc["predictions"] = str(predictions)
    doc["truth"] = str(truth)
    doc["threshold"] = threshold
    if output:
        write_json(Path(output), doc)
    if as_json:
        click.echo(json.dumps(doc, indent=2, default=float))
    else:
        click.echo(format_metrics(doc))
