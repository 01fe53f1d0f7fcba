"""Readable text for ground atoms, ground rules and linear constraints (audit and explain)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from pslc.ground.program import EQ, GroundProgram
from pslc.model import ir
from pslc.syntax import ast
from pslc.syntax.unparse import constant_text


def num(v: float) -> str:
    """A number in short form: ``1``, ``0.25``, ``3.2e-05``."""
    if v == 0:
        return "0"
    return f"{v:.6g}"


def atom_str(name: str, args: Iterable[str]) -> str:
    return f"{name}({', '.join(constant_text(a) for a in args)})"


def var_atom(prog: GroundProgram, var: int) -> str:
    """The ground atom of free variable ``var``."""
    name, ids = prog.atoms.locate(int(var))
    consts = prog.database.constants
    return atom_str(name, (consts[int(i)] for i in ids))


def binding_text(binding: Mapping[str, str]) -> str:
    return ", ".join(f"{k}={constant_text(v)}" for k, v in binding.items() if v is not None)


def rule_binding(prog: GroundProgram, rule: int, row: int) -> dict[str, str]:
    """Constants of a ground rule's variables (summation variables are left out)."""
    names = prog.model.rules[rule].variables
    ids = prog.bindings[rule][row]
    consts = prog.database.constants
    return {n: consts[int(i)] for n, i in zip(names, ids) if int(i) >= 0}


def one_line(text: str) -> str:
    return " ".join(text.split())


def rule_source(model: ir.Model, rule: ir.Rule) -> str:
    return one_line(model.rule_text(rule))


def _term(t: ast.Term, binding: Mapping[str, str]) -> str:
    if isinstance(t, ast.Constant):
        return constant_text(t.value)
    if isinstance(t, ast.SumVariable):
        return "+" + t.name
    if t.name in binding:
        return constant_text(binding[t.name])
    return t.name


def ground_atom_text(atom: ast.AnyAtom, binding: Mapping[str, str]) -> str:
    if isinstance(atom, ast.SpecialAtom):
        return f"({_term(atom.left, binding)} {atom.op} {_term(atom.right, binding)})"
    return f"{atom.predicate.upper()}({', '.join(_term(t, binding) for t in atom.args)})"


def ground_rule_text(rule: ir.Rule, binding: Mapping[str, str]) -> str:
    """The rule with its variables replaced by the binding's constants (summations kept)."""
    node = rule.node
    if isinstance(node, ast.LogicalRule):
        body = " & ".join("~" * (lit.negations % 2) + ground_atom_text(lit.atom, binding) for lit in node.body)
        head = " | ".join("~" * (lit.negations % 2) + ground_atom_text(lit.atom, binding) for lit in node.head)
        return f"{body} >> {head}" if body else head
    parts = []
    for side in (node.lhs, node.rhs):
        pieces = []
        for s in side:
            c = s.coefficient
            coef = "" if isinstance(c, ast.Number) and c.value == 1.0 and s.atom is not None else \
                (c.text if isinstance(c, ast.Number) else _coefficient(c))
            if s.atom is None:
                pieces.append(coef or "1")
            else:
                pieces.append((f"{coef} * " if coef else "") + ground_atom_text(s.atom, binding))
        parts.append(" + ".join(pieces) if pieces else "0")
    return f"{parts[0]} {node.relation} {parts[1]}"


def _coefficient(c) -> str:
    """A coefficient expression as written (``@Min[1, 0]``, ``(1.0 + 2.0 - 3.0)``)."""
    from pslc.syntax.unparse import coefficient_text

    text = coefficient_text(c)
    return text if isinstance(c, (ast.MinMax, ast.Cardinality)) or text.startswith("(") else f"({text})"


def linear_text(prog: GroundProgram, coefs, vars_, sense: str, rhs: float, raw: bool = False) -> str:
    """``a1 X1 + a2 X2 <= b`` with atom names; a ``<=`` with only negative coefficients
    is shown as ``>=`` unless ``raw``."""
    coefs = np.asarray(coefs, dtype=float)
    if not raw and sense == "<=" and len(coefs) and (coefs < 0).all():
        coefs, rhs, sense = -coefs, -rhs, ">="
    pieces = []
    for k, (a, v) in enumerate(zip(coefs, vars_)):
        name = var_atom(prog, int(v))
        mag = abs(a)
        term = name if mag == 1.0 else f"{num(mag)} {name}"
        if k == 0:
            pieces.append(("-" if a < 0 else "") + term)
        else:
            pieces.append(("- " if a < 0 else "+ ") + term)
    lhs = " ".join(pieces) if pieces else "0"
    return f"{lhs} {sense} {num(rhs + 0.0)}"


def constraint_text(prog: GroundProgram, row: int, raw: bool = False) -> str:
    m = prog.con_matrix
    lo, hi = m.indptr[row], m.indptr[row + 1]
    sense = "=" if prog.con_sense[row] == EQ else "<="
    return linear_text(prog, m.data[lo:hi], m.indices[lo:hi], sense, float(prog.con_rhs[row]), raw)
