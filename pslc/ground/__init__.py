"""Grounding: a model over a database -> a ground program (sparse arrays, no object per rule)."""

#: the default of ``GroundConfig.max_ground_rules`` and of ``--max-ground-rules``
DEFAULT_MAX_GROUND_RULES = 50_000_000
