"""One module per check; importing this package registers them all."""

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
