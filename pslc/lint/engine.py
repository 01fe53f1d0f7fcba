"""Running the checks over one resolved model: selection, ``# noqa``, sorting."""

from __future__ import annotations

from collections.abc import Iterable

from pslc._gc import gc_paused
from pslc.config import LintConfig, PslcConfig
from pslc.diagnostics import Diagnostic, Severity, sort_key
from pslc.lint.context import LintContext
from pslc.lint.registry import Selection, all_checks, filter_diagnostics, noqa_diagnostics, parse_noqa
from pslc.model import ir
from pslc.model.schema import Schema


def _configs(config: PslcConfig | LintConfig | None) -> tuple[PslcConfig, LintConfig]:
    if config is None:
        config = PslcConfig()
    if isinstance(config, LintConfig):
        return PslcConfig(lint=config), config
    return config, config.lint


def lint_model(model: ir.Model, diagnostics: Iterable[Diagnostic] = (),
               config: PslcConfig | LintConfig | None = None, *,
               schema: Schema | None = None, cache=None) -> list[Diagnostic]:
    """Run every selected check on a model and merge the parse/resolve diagnostics.

    Args:
        model: the resolved model of one file.
        diagnostics: what parsing and resolving reported for the same file.
        config: the settings (``select``, ``ignore``, ``per-file-ignores``,
            ``duplicates``, ``weight-ratio``); defaults when ``None``.
        schema: the declarations used to resolve the model, or ``None`` when
            they were inferred (checks that need a schema are then skipped).
        cache: a :class:`pslc.lint.incremental.LintCache` kept between lints of the
            same document (the language server's): the per-rule checks then run on
            the rules that changed only. The result is the one without it.

    Returns:
        The diagnostics that survive selection and ``# noqa``, sorted by position.
    """
    with gc_paused():
        return _lint_model(model, list(diagnostics), config, schema, cache)


def _lint_model(model, diagnostics, config, schema, cache=None) -> list[Diagnostic]:
    full, lint = _configs(config)
    has_errors = any(d.severity is Severity.ERROR for d in diagnostics)
    selection = Selection.for_file(full, model.source.name)
    checks = [chk for chk in all_checks() if selection.enabled(chk.code) and not (
        (chk.needs_schema and schema is None) or (chk.whole_model and has_errors))]
    per_rule = [chk for chk in checks if chk.per_rule] if cache is not None else []
    memo = None
    if cache is not None:
        # (which per-rule checks run is not part of it: a check the cache has no
        # diagnostics of, one skipped while the text has errors, say, runs on every rule)
        memo = cache.memo((model.predicates, id(schema), schema, lint, model.source.name))
    ctx = LintContext(model, lint, schema, has_errors, memo)
    if cache is not None:
        cache.prepare(ctx, checks)  # what it keeps between lints (the predicates' roles)
    found = diagnostics
    for chk in checks:
        if not (cache is not None and chk.per_rule):
            found.extend(chk.func(ctx))
    if per_rule:
        found.extend(cache.run(ctx, per_rule))
    noqas = parse_noqa(model.program)
    found.extend(noqa_diagnostics(model.program, noqas))
    return sorted(filter_diagnostics(found, selection, noqas), key=sort_key)
