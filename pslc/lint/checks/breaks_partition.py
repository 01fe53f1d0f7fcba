"""PSL214: a rule that breaks the schema's ``partition_by`` (``pslc infer --stream`` refuses it, PSL462).

The test is :func:`pslc.model.partition.first_break`, the one ``infer --stream`` uses, rule by
rule: the first atom that breaks the partitioning is reported, with the message and at the
position ``infer --stream`` gives (tests/test_lint_partition.py checks the two agree).
"""

from __future__ import annotations

from pslc.lint.context import LintContext
from pslc.lint.registry import check
from pslc.model.partition import first_break


@check("PSL214", needs_schema=True, per_rule=True)
def breaks_partition(ctx: LintContext):
    """Rules that ``partition_by`` in the schema says are partitioned, and are not."""
    arg = ctx.model.partition_by
    if not arg:
        return
    for rule in ctx.rules():
        found = first_break(ctx.model, rule, arg)
        if found is None:
            continue
        node, message, label = found
        yield ctx.diag(
            "PSL214", f"the rule is not partitioned by `{arg}` (the schema's partition_by): {message}",
            node.span, label=label,
            help="`pslc infer --stream` refuses these rules (PSL462); fix the rule or the declaration, "
                 "or drop `partition_by` from the schema")
