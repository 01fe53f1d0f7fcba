"""PSL208: an open (target) predicate that no rule infers: it is only read in bodies."""

from __future__ import annotations

from pslc.lint.checks._roles import predicate_roles
from pslc.lint.context import LintContext
from pslc.lint.registry import check


@check("PSL208", needs_schema=True, whole_model=True)
def never_observed_predicate(ctx: LintContext):
    """Open predicates with no head or arithmetic use."""
    for pid, roles in predicate_roles(ctx).items():
        pred = ctx.predicate(pid)
        if not pred.open or not pred.declared or roles.inferred or roles.first is None:
            continue
        yield ctx.diag(
            "PSL208", f"`{pred.name}` is open (a target) but no rule infers it", roles.first,
            label="only read in rule bodies",
            help=f"if `{pred.name}` is observed data, declare it closed (`open = false`) in "
                 f"{pred.declared_in or 'the schema'}; otherwise add a rule with `{pred.name}` in its head")
