"""PSL210: an open predicate that no rule can raise: it is inferred as 0."""

from __future__ import annotations

from pslc.lint.checks._roles import predicate_roles
from pslc.lint.context import LintContext
from pslc.lint.registry import check


@check("PSL210", needs_schema=True, whole_model=True)
def target_not_pushed_up(ctx: LintContext):
    """Open predicates that occur only in bodies, negated heads or upper bounds."""
    for pid, roles in predicate_roles(ctx).items():
        pred = ctx.predicate(pid)
        if not pred.open or not roles.inferred or roles.up or roles.first is None:
            continue
        yield ctx.diag(
            "PSL210", f"no rule can raise `{pred.name}`", roles.first,
            label="only in bodies, negated heads or upper bounds",
            help=f"MAP inference will set every `{pred.name}` atom to 0: add a rule with "
                 f"`{pred.name}` in a non-negated head, or a constraint such as "
                 f"`{pred.name}(...) >= ...`")
