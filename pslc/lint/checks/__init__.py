"""One module per check; importing this package registers them all.

The predicates' roles (``_roles``) are given here to the lint cache of the language
server's large-file path (``pslc.lint.incremental``), which keeps them per rule.
"""

from pslc.lint.checks import (  # noqa: F401
    asymmetric_percent,
    breaks_partition,
    constant_outside_domain,
    duplicate_rule,
    greedy_coefficient,
    negligible_weight,
    never_observed_predicate,
    non_positive_weight,
    possibly_same_object,
    singleton_variable,
    spaced_operator,
    target_not_pushed_up,
    unused_predicate,
)
from pslc.lint.checks._roles import Roles, rule_roles, use_roles  # noqa: F401
