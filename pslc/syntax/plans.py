"""Skeleton queries and logical plans: a logical rule's skeleton walked once per shape."""

from __future__ import annotations

from typing import NamedTuple

from pslc.syntax.lexer import CODE_CHARS
from pslc.syntax.shapes import ATOM_KIND


class LiteralPlan(NamedTuple):
    """One literal of a logical plan (built once per shape, unpacked per rule)."""

    is_atom: bool      # a plain atom (then ``node`` is its shape position), else a special atom
    node: object       # the atom's shape position, or the special atom's skeleton
    negations: int
    first: int         # shape position where the literal starts (its first `~` or `(`)


class LogicalPlan(NamedTuple):
    """A logical rule's skeleton as a flat plan (see :func:`logical_plan`)."""

    weight: tuple | None            # (first, last, number positions) of the weight
    body: tuple[LiteralPlan, ...]
    head: tuple[LiteralPlan, ...]
    head_first: bool                # written `head << body`
    arrow: int | None               # shape position of `>>`/`<<`
    exponent: int | None            # shape position of `^2`/`^1`
    first: int
    last: int


def node_kind(node) -> str | None:
    return node[0] if type(node) is tuple else None


def has_kind(node, kinds) -> bool:
    """Whether a node of one of ``kinds`` is in the skeleton ``node`` (iterative: a
    skeleton may nest as deep as a rule is long)."""
    stack = [node]
    while stack:
        n = stack.pop()
        if type(n) is not tuple:
            continue
        if n[0] in kinds:
            return True
        stack.extend(n[3:])
    return False


ATOMIC = ("atom", "special_atom")
COMPOUND = ("and_", "or_", "implies", "implied_by")


def is_compound(node) -> bool:
    k = node_kind(node)
    while k == "paren":
        node = node[3]
        k = node_kind(node)
    return k in COMPOUND


def has_atom(node) -> bool:
    return has_kind(node, ATOMIC)


# ----------------------------------------------------------- logical plans ----
# A logical rule's skeleton, walked once per shape into a flat plan: the rule is then
# built by a loop instead of a recursive walk. A plan exists only where the walk
# cannot fail (the shape is a well-formed logical rule); a failure that depends on
# the tokens (`+X` in a logical atom) is raised by the same atom, in the same order.
class _NoPlan(Exception):
    pass


def logical_plan(node, shape: str):
    """``(weight, body, head, head_first, arrow, exponent, first, last)`` or ``None``."""
    try:
        return _plan_rule(node, shape)
    except _NoPlan:
        return None


def _plan_rule(node, shape: str):
    kind = node[0]
    kids = node[3:]
    if kind == "weighted_rule":
        sn = kids[0][3]
        weight = (sn[1], sn[2], tuple(sn[3:]))
        expr, rest = kids[1], kids[2:]
    elif kind == "hard_rule":
        weight, expr, rest = None, kids[0], kids[2:]
    else:
        raise _NoPlan()
    exponent = None
    for k in rest:
        if type(k) is not int:
            raise _NoPlan()  # a filter: the generic builder reports it
        if shape[k] == CODE_CHARS["EXPONENT"]:
            exponent = k
    ek = node_kind(expr)
    head_first = False
    arrow = None
    if ek == "implies":
        body, head, arrow = _plan_conj(expr[3]), _plan_disj(expr[5]), expr[4]
    elif ek == "implied_by":
        head, body, arrow = _plan_disj(expr[3]), _plan_conj(expr[5]), expr[4]
        head_first = True
    elif ek == "relation" or (ek == "and_" and not has_kind(expr, ("or_",))):
        raise _NoPlan()
    else:
        body, head = (), _plan_disj(expr)
    return LogicalPlan(weight, body, head, head_first, arrow, exponent, node[1], node[2])


def _plan_chain(node, op: str, others: tuple[str, ...]) -> tuple:
    """The literal plans of a chain of ``op`` (``and_`` or ``or_``), left to right."""
    out = []
    stack = [node]
    while stack:
        node = stack.pop()
        kind = node_kind(node)
        if kind == op:
            stack.append(node[5])
            stack.append(node[3])
        elif kind == "paren" and is_compound(node[3]):
            stack.append(node[3])
        elif kind in others:
            raise _NoPlan()
        else:
            out.append(_plan_literal(node))
    return tuple(out)


def _plan_conj(node) -> tuple:
    return _plan_chain(node, "and_", ("or_", "implies", "implied_by"))


def _plan_disj(node) -> tuple:
    return _plan_chain(node, "or_", ("and_", "implies", "implied_by"))


def _plan_literal(node) -> tuple:
    lo = node[1]
    negations = 0
    while True:
        kind = node_kind(node)
        if kind == "negation":
            negations += 1
            node = node[4]
        elif kind == "paren":
            if negations and is_compound(node[3]):
                raise _NoPlan()
            node = node[3]
        else:
            break
    if kind == ATOM_KIND:
        return LiteralPlan(True, node[1], negations, lo)
    if kind == "special_atom":
        return LiteralPlan(False, node, negations, lo)
    raise _NoPlan()
