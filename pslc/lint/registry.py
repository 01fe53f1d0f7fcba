"""The lint check registry, code selection and ``# noqa`` suppression.

A check is a function ``(LintContext) -> Iterable[Diagnostic]`` registered with
``@check("PSL2xx")``. Selection (``select``/``ignore``/``per-file-ignores``) and
``# noqa`` apply to warnings and notes of every band; errors (the reference
rejects the rule) are always reported.
"""

from __future__ import annotations

import bisect
import fnmatch
import itertools
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path, PurePath
from typing import TYPE_CHECKING

from pslc.diagnostics import Diagnostic, Severity
from pslc.source import Span

if TYPE_CHECKING:
    from pslc.config import LintConfig, PslcConfig
    from pslc.lint.context import LintContext
    from pslc.syntax import ast

CheckFn = Callable[["LintContext"], Iterable[Diagnostic]]


@dataclass(frozen=True)
class Check:
    """A registered check: its code, function and what it needs to run."""

    code: str
    func: CheckFn
    needs_schema: bool = False
    whole_model: bool = False  # looks at all rules together: skipped when rules failed
    #: what it says of a rule depends on that rule, the predicates, the schema and the
    #: settings only (each diagnostic inside the rule's text): it may run on some rules
    per_rule: bool = False
    #: for a per-rule check that also reads a whole-model analysis: ``ctx -> key`` of
    #: that analysis (a rule's diagnostics are kept while the key is equal)
    rule_key: Callable[[LintContext], object] | None = None


CHECKS: dict[str, Check] = {}


def check(code: str, *, needs_schema: bool = False, whole_model: bool = False,
          per_rule: bool = False, rule_key: Callable[[LintContext], object] | None = None):
    """Register a check function under a PSL2xx code.

    Example:
        >>> @check("PSL299")
        ... def never(ctx):
        ...     return ()
        >>> CHECKS.pop("PSL299").code
        'PSL299'
    """
    def deco(func: CheckFn) -> CheckFn:
        if code in CHECKS and CHECKS[code].func is not func:
            raise RuntimeError(f"check {code} registered twice")
        CHECKS[code] = Check(code, func, needs_schema, whole_model, per_rule, rule_key)
        return func
    return deco


def all_checks() -> list[Check]:
    """Every check, in code order (importing the check modules on first use)."""
    import pslc.lint.checks  # noqa: F401  (registers the checks)

    return [CHECKS[c] for c in sorted(CHECKS)]


# ------------------------------------------------------------ selection ----
def _matches(code: str, pattern: str) -> bool:
    from pslc.codes import lookup

    if pattern.upper() == "ALL":
        return True
    found = lookup(pattern)
    if found is not None:
        return found.code == code
    return code.startswith(pattern.upper())


def _specificity(pattern: str) -> int:
    from pslc.codes import lookup

    if pattern.upper() == "ALL":
        return 0
    return 10 if lookup(pattern) is not None else len(pattern)


@dataclass(frozen=True)
class Selection:
    """Which codes are reported: the most specific matching pattern wins (select beats ignore on ties)."""

    select: tuple[str, ...] = ("ALL",)
    ignore: tuple[str, ...] = ()

    def enabled(self, code: str) -> bool:
        best_sel = max((_specificity(p) for p in self.select if _matches(code, p)), default=-1)
        best_ign = max((_specificity(p) for p in self.ignore if _matches(code, p)), default=-1)
        return best_sel >= 0 and best_sel >= best_ign

    @classmethod
    def for_file(cls, config: PslcConfig, path: str | None) -> Selection:
        lint: LintConfig = config.lint
        ignore = list(lint.ignore)
        if path and lint.per_file_ignores:
            ignore += _per_file(lint.per_file_ignores, path, config.root)
        return cls(tuple(lint.select), tuple(ignore))


def _per_file(table: dict[str, list[str]], path: str, root: Path | None) -> list[str]:
    p = Path(path)
    names = {p.as_posix(), p.name}
    if root is not None:
        try:
            names.add(p.resolve().relative_to(root.resolve()).as_posix())
        except (ValueError, OSError):
            pass
    out: list[str] = []
    for pattern, codes in table.items():
        if any(fnmatch.fnmatch(n, pattern) or PurePath(n).match(pattern) for n in names):
            out += codes
    return out


# ----------------------------------------------------------------- noqa ----
_NOQA = re.compile(r"(?:#|//)\s*noqa(?::\s*(?P<codes>[\w-]+(?:[\s,]+[\w-]+)*))?", re.IGNORECASE)
_CODE_SEP = re.compile(r"[\s,]+")


@dataclass(frozen=True)
class Noqa:
    """A ``# noqa`` comment: the lines it covers, the codes it names (``None`` = all), its span.

    A ``noqa`` comment on a line of a rule (trailing it, or inside a multi-line
    rule) covers every line of that rule; otherwise it covers its own line.
    """

    first: int
    last: int
    codes: frozenset[str] | None
    span: Span
    unknown: tuple[str, ...] = ()


def _rule_lines(program: ast.Program) -> list[tuple[int, int]]:
    src = program.source
    return [(src.line_col(r.span.start)[0], src.line_col(max(r.span.start, r.span.end - 1))[0])
            for r in program.rules]


def _rule_range(ranges: list[tuple[int, int]], lasts: list[int] | None, line: int) -> tuple[int, int]:
    """The first rule line range holding ``line``, else ``(line, line)``. ``lasts`` (the
    ranges' last lines, when both ends never decrease) allows a binary search."""
    if lasts is None:
        return next(((a, b) for a, b in ranges if a <= line <= b), (line, line))
    # the ranges holding `line` are consecutive: the first is the first ending at or after it
    i = bisect.bisect_left(lasts, line)
    if i < len(ranges) and ranges[i][0] <= line:
        return ranges[i]
    return (line, line)


def _sorted_lasts(ranges: list[tuple[int, int]]) -> list[int] | None:
    for (a0, b0), (a1, b1) in itertools.pairwise(ranges):
        if a1 < a0 or b1 < b0:
            return None
    return [b for _, b in ranges]


def parse_noqa(program: ast.Program) -> list[Noqa]:
    """Find ``# noqa`` / ``// noqa`` / ``# noqa: PSL201, singleton-variable`` comments."""
    from pslc.codes import lookup

    out = []
    src = program.source
    ranges = lasts = None
    for c in program.comments:
        # every `noqa` of the comment: `pslc fmt` joins the comments of a rule's lines
        # into one (`# noqa: PSL201  # noqa: PSL999`), which must mean what the lines meant
        for m in _NOQA.finditer(c.text):
            if ranges is None:
                ranges = _rule_lines(program)
                lasts = _sorted_lasts(ranges)
            line = src.line_col(c.span.start)[0]
            first, last = _rule_range(ranges, lasts, line)
            if not m.group("codes"):
                out.append(Noqa(first, last, None, c.span))
                continue
            known, unknown = set(), []
            for tok in _CODE_SEP.split(m.group("codes").strip()):
                code = lookup(tok)
                if code is None:
                    unknown.append(tok)
                else:
                    known.add(code.code)
            out.append(Noqa(first, last, frozenset(known), c.span, tuple(unknown)))
    return out


def noqa_diagnostics(program: ast.Program, noqas: list[Noqa]) -> list[Diagnostic]:
    """PSL291 for every unknown code named in a ``# noqa:`` comment."""
    out = []
    for n in noqas:
        for tok in n.unknown:
            out.append(Diagnostic("PSL291", f"unknown code `{tok}` in `noqa` comment",
                                  source=program.source, span=n.span,
                                  help="name codes such as `PSL201` or names such as "
                                       "`singleton-variable`; `pslc rule --all` lists them"))
    return out


def suppressed(d: Diagnostic, noqas: list[Noqa]) -> bool:
    """Whether a ``# noqa`` on one of the diagnostic's lines covers its code (never for errors)."""
    if d.severity is Severity.ERROR or not noqas or d.source is None or d.span is None:
        return False
    line0, _, line1, _ = d.location()
    for n in noqas:
        if line0 <= n.last and n.first <= line1 and (n.codes is None or d.code in n.codes):
            return True
    return False


class _NoqaIndex:
    """:func:`suppressed` for many diagnostics: the ``noqa`` comments by line."""

    _SPAN_LINES = 64  # a diagnostic over more lines than this checks every comment

    def __init__(self, noqas: list[Noqa]):
        self.noqas = noqas
        self.by_line: dict[int, list[Noqa]] = {}
        for n in noqas:
            if n.last - n.first > 10_000:  # pragma: no cover - a comment covers rule lines
                self.by_line = None
                return
            for line in range(n.first, n.last + 1):
                self.by_line.setdefault(line, []).append(n)

    def suppressed(self, d: Diagnostic) -> bool:
        if d.severity is Severity.ERROR or d.source is None or d.span is None:
            return False
        by_line = self.by_line
        source, span = d.source, d.span
        line0 = source.line_col(span.start)[0]
        line1 = source.line_col(span.end)[0]
        if by_line is None or line1 - line0 > self._SPAN_LINES:
            return suppressed(d, self.noqas)
        code = d.code
        for line in range(line0, line1 + 1):
            for n in by_line.get(line, ()):
                if n.codes is None or code in n.codes:
                    return True
        return False


def filter_diagnostics(diags: Iterable[Diagnostic], selection: Selection,
                       noqas: list[Noqa]) -> list[Diagnostic]:
    """Drop the warnings and notes that the selection or a ``# noqa`` turns off."""
    out = []
    enabled: dict[str, bool] = {}  # selection.enabled by code
    index = _NoqaIndex(noqas) if noqas else None
    error = Severity.ERROR
    for d in diags:
        if d.severity is not error:
            on = enabled.get(d.code)
            if on is None:
                on = enabled[d.code] = selection.enabled(d.code)
            if not on:
                continue
            if index is not None and index.suppressed(d):
                continue
        out.append(d)
    return out
