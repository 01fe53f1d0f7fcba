"""Which ground rows of an arithmetic rule pslc keeps, and how many the reference keeps.

Split from :mod:`pslc.ground.grounder`: constant comparisons (every atom coefficient
vanished), single-atom rows no value can violate, and the reference's count (issue 12 §2, §5).
"""

from __future__ import annotations

import numpy as np

from pslc.model import ir

# A coefficient this small after the coefficients of one atom are added up is a cancellation
# (`0.1 + 0.2 - 0.3`), and a ground rule left without atoms is a constant comparison.
ZERO_COEFFICIENT = 1e-12
# A hard constant comparison holds when it is off by at most this (sums of observed values).
CONSTANT_TOLERANCE = 1e-9


def keep_arithmetic(ctx, rule: ir.ArithmeticRule, mat, rhs, constant, n_terms, n_free,
                     unlisted) -> np.ndarray:
    """Which ground rows of an arithmetic rule to keep; counts them as the reference does.

    A row whose atoms all cancelled (or were observed) is a constant comparison ``0 cmp rhs``:
    a hard one is kept (as a row without atoms, which no point satisfies) only when it is
    false; a weighted one is kept for its constant penalty when the reference keeps it too
    (it has a target atom, whatever its coefficient). A single-atom row that no value in
    [0, 1] can violate is dropped.
    """
    n = len(rhs)
    nnz = np.diff(mat.indptr)
    ok = ~unlisted
    has_free = n_free > 0
    cmp = rule.comparator
    empty = ok & (nnz == 0)
    if rule.is_hard:
        if cmp == "=":
            false = np.abs(rhs) > CONSTANT_TOLERANCE
        elif cmp == "<=":
            false = rhs < -CONSTANT_TOLERANCE
        else:
            false = rhs > CONSTANT_TOLERANCE
        keep = ok & ((nnz > 0) | false)
        ctx.count(rule, 0, constants_true=int(np.count_nonzero(empty & ~false)))
    else:
        keep = ok & ((nnz > 0) | has_free)
    a = np.zeros(n)
    one = nnz == 1
    a[one] = mat.data[mat.indptr[:-1][one]]
    # single-atom rules that no value in [0, 1] can violate (the reference counts
    # observed atoms too: a ground rule with more atoms is kept)
    single = keep & one & (n_terms == 1)
    if single.any():
        lo, hi = np.minimum(a, 0.0), np.maximum(a, 0.0)
        if cmp == ">=":
            keep &= ~(single & (rhs <= lo))
        elif cmp == "<=":
            keep &= ~(single & (rhs >= hi))
    ctx.count(rule, _reference_arithmetic_count(rule, a, constant, n_terms, has_free & ok))
    return keep


def _reference_arithmetic_count(rule: ir.ArithmeticRule, coef, constant, n_terms, has_free) -> int:
    """Ground rules the reference keeps: one per grounding with a target atom (two for a
    weighted ``=``, one per side), less single-atom ones it deems trivial. Its test is in
    float32 and assumes a coefficient of ±1 (``x <= c`` is trivial for ``c >= 1``, ``-x >= c``
    for ``c <= -1``), so it also drops some that are not (``-2 x >= -1.5``); pslc keeps those."""
    c32 = np.asarray(constant, dtype=np.float32)
    neg = coef < 0
    single = n_terms == 1
    sides = (">=", "<=") if (rule.comparator == "=" and not rule.is_hard) else (rule.comparator,)
    total = 0
    for side in sides:
        if side == ">=":
            trivial = single & (c32 <= np.where(neg, -1.0, 0.0).astype(np.float32))
        elif side == "<=":
            trivial = single & (c32 >= np.where(neg, 0.0, 1.0).astype(np.float32))
        else:
            trivial = np.zeros(len(coef), dtype=bool)
        total += int(np.count_nonzero(has_free & ~trivial))
    return total
