"""The linter: PSL2xx checks over a resolved model, plus selection and ``# noqa``.

Example:
    >>> from pslc.syntax.parse import parse
    >>> from pslc.model.resolve import resolve
    >>> model, diags = resolve(parse("1: Lived(P, L) & Likes(P, M) >> Home(P)"))
    >>> [d.code for d in lint_model(model, diags)]
    ['PSL201', 'PSL201']
"""

from __future__ import annotations

import sys
import types

from pslc.lint.context import LintContext
from pslc.lint.engine import lint_model
from pslc.lint.registry import check
from pslc.model.policy import apply_duplicate_policy, merged_weight

__all__ = ["LintContext", "apply_duplicate_policy", "check", "lint_model", "merged_weight"]


class _CallableModule(types.ModuleType):
    """``pslc.lint`` is both this package and the facade function :func:`pslc.lint.files.lint`.

    Importing the package makes Python set the attribute ``pslc.lint`` to the
    module, which would hide the facade; calling the module forwards to it.
    """

    def __call__(self, *args, **kwargs):
        from pslc.lint.files import lint

        return lint(*args, **kwargs)


sys.modules[__name__].__class__ = _CallableModule
