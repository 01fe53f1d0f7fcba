"""PSL213: a two-character operator written as two tokens (`& &`, `! =`)."""

from __future__ import annotations

from bisect import bisect_right

from pslc.lint.context import LintContext
from pslc.lint.registry import check


@check("PSL213")
def spaced_operator(ctx: LintContext):
    """The lexer joins `& &`, `| |`, `= =`, `! =`, `~ =` and records where (``Program.spaced``);
    each one inside a valid rule gets a note with the usual spelling."""
    spaced = ctx.model.program.spaced
    if not spaced:
        return
    text = ctx.source.text
    rules = sorted((r.span.start, r.span.end) for r in ctx.model.program.rules)
    starts = [s for s, _ in rules]
    for span in spaced:
        k = bisect_right(starts, span.start) - 1
        if k < 0 or span.end > rules[k][1]:
            continue  # in a rule with an error: the error says what is wrong
        written = text[span.start:span.end]
        usual = written[0] + written[-1]
        if written[1:-1].strip():  # a comment inside: replacing the text would drop it
            shown = f"{written[0]} … {written[-1]}"
            help = f"move the comment out of the operator and write `{usual}`"
        else:
            shown = " ".join(written.split())
            help = f"write `{usual}` (`pslc fmt` writes it)"
        yield ctx.diag("PSL213", f"`{shown}` is `{usual}` written with a space", span,
                       label=f"`{usual}`", help=help)
