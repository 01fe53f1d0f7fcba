"""What to do with duplicate rules: keep the first (the reference) or sum their weights."""

from __future__ import annotations

import dataclasses
from typing import Literal

from pslc.model import ir

Policy = Literal["first", "sum"]


def merged_weight(model: ir.Model, kept: int) -> float | None:
    """The weight of rule ``kept`` plus the weights of the duplicates dropped for it."""
    base = model.rules[kept].weight
    if base is None:
        return None
    return base + sum(d.weight for d in model.duplicates if d.kept == kept and d.weight is not None)


def apply_duplicate_policy(model: ir.Model, policy: Policy = "first") -> ir.Model:
    """The model with duplicates handled by ``policy``.

    ``"first"`` is the reference's behaviour (the resolver already dropped the
    duplicates, so the model is returned as it is). ``"sum"`` adds each dropped
    duplicate's weight to the rule it duplicates (every part of a split
    arithmetic rule gets the sum); ``model.duplicates`` is kept for reporting.

    Example:
        >>> from pslc.syntax.parse import parse
        >>> from pslc.model.resolve import resolve
        >>> model, _ = resolve(parse("1: A(X) >> B(X)\\n2: ~B(X) >> ~A(X)"))
        >>> apply_duplicate_policy(model, "sum").weights
        (3.0,)
    """
    if policy == "first" or not model.duplicates:
        return model
    if policy != "sum":
        raise ValueError(f"unknown duplicate policy `{policy}` (use `first` or `sum`)")
    extra: dict[int, float] = {}
    for d in model.duplicates:
        if d.weight is not None and model.rules[d.kept].weight is not None:
            extra[d.kept] = extra.get(d.kept, 0.0) + d.weight
    if not extra:
        return model
    rules = []
    for r in model.rules:
        key = r.split_of if getattr(r, "split_of", None) is not None else r.index
        add = extra.get(key)
        rules.append(dataclasses.replace(r, weight=r.weight + add) if add is not None else r)
    return dataclasses.replace(model, rules=tuple(rules))
