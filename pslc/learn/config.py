"""Weight-learning settings: one validated object for every learner.

Defaults follow the reference where it has one (psl-reference.md §4):

* ``mle`` (``MaxLikelihoodMPE``, the 2.x default) and ``mple`` (``MaxPseudoLikelihood``)
  use the 2.2.2 ``VotedPerceptron`` settings: 25 steps, step size 0.2 divided by
  ``step + 1``, each rule's gradient divided by its number of groundings, weights
  clipped at 0, no averaging, no regularisation.
* ``perceptron`` (``StructuredPerceptron``, the 3.x default) uses the 2.4/3.x
  ``GradientDescent`` settings: mirror descent on the unit simplex, up to 500 steps,
  step size 0.1 divided by ``step + 1``, negative-log regularisation 1, negative-entropy
  regularisation 10, gradient clipped to norm 25, stop when the weights move less
  than 1e-3.
* ``bilevel-mse`` / ``bilevel-bce`` (no reference equivalent: the reference's
  ``SquaredError``/``BinaryCrossEntropy`` use a penalty approximation) take exact
  implicit gradients and a backtracking mirror-descent step, so their loss never
  increases; up to 100 steps, stop when the loss improves by less than ``tolerance``
  (relative) over ``patience`` steps.

Unset fields (``None``) take the method's default; :meth:`LearnConfig.resolved` fills
them in.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

Method = Literal["mle", "mple", "perceptron", "bilevel-mse", "bilevel-bce"]
METHODS: tuple[str, ...] = ("mle", "mple", "perceptron", "bilevel-mse", "bilevel-bce")

# per-method defaults for the fields left unset
_DEFAULTS: dict[str, dict] = {
    m: {"steps": steps, "step_size": eta, "scale_step": sched, "scale_gradient": per_rule,
        "tolerance": tol, "patience": pat}
    for m, steps, eta, sched, per_rule, tol, pat in (
        ("mle", 25, 0.2, True, True, 1e-4, 1),
        ("mple", 25, 0.2, True, True, 1e-4, 1),
        ("perceptron", 500, 0.1, True, False, 1e-3, 1),
        ("bilevel-mse", 100, 2.0, False, False, 5e-3, 2),
        ("bilevel-bce", 100, 2.0, False, False, 5e-3, 2),
    )
}


class LearnConfig(BaseModel):
    """Settings for :func:`pslc.learn.learn`.

    Attributes:
        method: ``mle`` (the default here, the reference 2.x default), ``mple``,
            ``perceptron``, ``bilevel-mse`` (the default of ``pslc learn``) or ``bilevel-bce``.
        steps: the most learning steps (method default when unset).
        step_size: the base step size ``η`` (method default when unset).
        scale_step: divide the step by ``step + 1`` (the reference's ``scalestepsize``).
        scale_gradient: divide each rule's gradient by its number of groundings
            (``votedperceptron.scalegradient``).
        l1, l2: regularisation ``l1·|w| + l2/2·w²`` (``mle``, ``mple``, ``bilevel``);
            ``perceptron`` uses ``l2·w²`` as the reference's ``l2regularization``.
        log_regularization, entropy_regularization: the perceptron's
            ``-λ·log w`` and ``λ·w·log w`` terms.
        max_gradient: clip the perceptron's gradient to this L2 norm.
        average: return the average of the weights over the steps (``averagesteps``).
        clip_negative: keep weights ≥ 0 (non-negative weights keep MAP convex; always on).
        tolerance: convergence: ``mle``/``mple``/``perceptron`` stop when no weight moves
            by more than ``tolerance`` (relative to the largest weight); ``bilevel`` when the
            loss improves by less than ``tolerance`` (relative) over ``patience`` steps.
        patience: steps of little improvement before a bilevel learner stops.
        backtracks: the most halvings of a bilevel step before it stops ("no-descent").
        seed: seeds everything random (only ``mple_blocks="sampled"`` draws numbers);
            learning is deterministic for a seed.
        solver: ``auto`` (the warm-started projected Newton solver where the program has
            box and sum-constraint structure, else Clarabel), ``fast`` (require it) or
            ``clarabel``.
        map_tolerance: projected-gradient tolerance of the learning-time MAP solves.
        mple_blocks: pseudo-likelihood over a sum-constraint block: ``edges`` (exact 1-D
            integration along every edge ``e_j - e_k`` of the block's simplex) or
            ``sampled`` (the reference's uniform Monte-Carlo samples over the block).
        mple_samples: samples per atom of a block with ``mple_blocks="sampled"``
            (``maxspeudolikelihood.numsamples``; at least 150 per block, as the reference).
        bce_epsilon: predictions are clipped to ``[ε, 1-ε]`` inside the cross-entropy.
        discard_ratio: rules whose learned weight is below this fraction of the largest
            are reported as "discarded by the data" (the paper's reading of ~1e-5 weights).
    """

    model_config = ConfigDict(extra="forbid")

    method: Method = "mle"
    steps: int | None = Field(None, ge=1, le=100_000)
    step_size: float | None = Field(None, gt=0)
    scale_step: bool | None = None
    scale_gradient: bool | None = None
    l1: float = Field(0.0, ge=0)
    l2: float = Field(0.0, ge=0)
    log_regularization: float = Field(1.0, ge=0)
    entropy_regularization: float = Field(10.0, ge=0)
    max_gradient: float = Field(25.0, gt=0)
    average: bool = False
    clip_negative: bool = True
    tolerance: float | None = Field(None, ge=0)
    patience: int | None = Field(None, ge=1)
    backtracks: int = Field(5, ge=1, le=60)
    seed: int = 0
    solver: Literal["auto", "fast", "clarabel"] = "auto"
    map_tolerance: float = Field(1e-8, gt=0)
    mple_blocks: Literal["edges", "sampled"] = "edges"
    mple_samples: int = Field(10, ge=1)
    bce_epsilon: float = Field(1e-4, gt=0, lt=0.5)
    discard_ratio: float = Field(1e-3, ge=0, lt=1)

    @model_validator(mode="after")
    def _check(self) -> LearnConfig:
        if not self.clip_negative:
            raise ValueError("clip_negative=False would allow negative weights, which make MAP "
                             "inference non-convex; PSL weights must stay >= 0")
        return self

    def resolved(self) -> LearnConfig:
        """A copy with every unset field set to the method's default."""
        d = _DEFAULTS[self.method]
        upd = {k: v for k, v in d.items() if getattr(self, k) is None}
        return self.model_copy(update=upd)
