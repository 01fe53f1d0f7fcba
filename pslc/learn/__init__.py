"""Weight learning and evaluation.

* :func:`learn` fits rule weights to the truth with one of five learners, grounding
  the program once (only the weight vector changes between MAP solves):
  ``mle`` (MaxLikelihoodMPE), ``mple`` (MaxPseudoLikelihood), ``perceptron``
  (StructuredPerceptron), ``bilevel-mse`` and ``bilevel-bce`` (implicit gradients).
* :class:`LearnConfig` holds the settings; :class:`LearnResult` the outcome.
* :mod:`pslc.learn.evaluate`: the reference's evaluators (categorical accuracy,
  precision/recall/F1, MSE/MAE, AUROC/AUPRC).
* :mod:`pslc.learn.rewrite`: learned weights written back into the rule file.

Names are imported lazily so that ``import pslc.learn`` stays cheap.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    "learn": "pslc.learn.weights",
    "run": "pslc.learn.weights",
    "report": "pslc.learn.weights",
    "weight_table": "pslc.learn.weights",
    "LearnConfig": "pslc.learn.config",
    "METHODS": "pslc.learn.config",
    "LearnResult": "pslc.learn.result",
    "Iteration": "pslc.learn.result",
    "LearningProblem": "pslc.learn.problem",
    "evaluate_solution": "pslc.learn.evaluate",
    "evaluate_predictions": "pslc.learn.evaluate",
    "evaluate_arrays": "pslc.learn.evaluate",
    "rewrite_text": "pslc.learn.rewrite",
    "rewrite_file_text": "pslc.learn.rewrite",
}

__all__ = [
    "METHODS",
    "Iteration",
    "LearnConfig",
    "LearnResult",
    "LearningProblem",
    "evaluate_arrays",
    "evaluate_predictions",
    "evaluate_solution",
    "learn",
    "report",
    "rewrite_file_text",
    "rewrite_text",
    "run",
    "weight_table",
]


def __getattr__(name: str):
    mod = _EXPORTS.get(name)
    if mod is None:
        raise AttributeError(f"module 'pslc.learn' has no attribute {name!r}")
    return getattr(importlib.import_module(mod), name)
