"""One module per check; importing this package registers them all."""

from pslc.lint.checks import (  # noqa: F401
    singleton_variable,
    duplicate_rule,
    asymmetric_percent,
    possibly_same_object,
    negligible_weight,
    non_positive_weight,
    unused_predicate,
    never_observed_predicate,
    constant_outside_domain,
    target_not_pushed_up,
    greedy_coefficient,
)
