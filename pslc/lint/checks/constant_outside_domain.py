"""PSL209: a quoted constant that its argument's declared domain does not list."""

from __future__ import annotations

import difflib

from pslc.lint.context import LintContext, ast_atoms
from pslc.lint.registry import check
from pslc.syntax import ast
from pslc.syntax.unparse import constant_text


@check("PSL209", per_rule=True)
def constant_outside_domain(ctx: LintContext):
    """Constants compared against the schema's ``domains``."""
    if not any(d is not None for p in ctx.model.predicates for d in p.domains):
        return
    for rule in ctx.rules():
        for atom in ast_atoms(rule.node):
            if not isinstance(atom, ast.Atom):
                continue
            pred = ctx.lookup(atom.predicate)
            if pred is None or not any(d is not None for d in pred.domains):
                continue
            for i, term in enumerate(atom.args):
                domain = pred.domains[i] if i < len(pred.domains) else None
                if not isinstance(term, ast.Constant) or domain is None or term.value in domain:
                    continue
                arg = pred.arg_names[i]
                close = difflib.get_close_matches(term.value, sorted(domain), n=1)
                listed = ", ".join(constant_text(v) for v in sorted(domain))
                yield ctx.diag(
                    "PSL209", f"`{constant_text(term.value)}` is not in the domain of `{pred.name}` "
                              f"argument `{arg}`", term.span,
                    label=f"did you mean `{constant_text(close[0])}`?" if close else "unknown constant",
                    help=f"`{arg}` is one of {listed} ({pred.declared_in or 'schema'}); fix the "
                         f"constant or add it to the domain")
