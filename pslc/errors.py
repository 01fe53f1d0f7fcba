"""Exceptions; each carries the diagnostics that explain it."""

from __future__ import annotations

from typing import TYPE_CHECKING, Iterable

if TYPE_CHECKING:
    from pslc.diagnostics import Diagnostic


class PslcError(Exception):
    """Base error: a user-facing problem described by one or more diagnostics."""

    def __init__(self, diagnostics: "Iterable[Diagnostic] | Diagnostic"):
        from pslc.diagnostics import Diagnostic

        if isinstance(diagnostics, Diagnostic):
            diagnostics = (diagnostics,)
        self.diagnostics: tuple[Diagnostic, ...] = tuple(diagnostics)
        first = self.diagnostics[0] if self.diagnostics else None
        super().__init__(first.one_line() if first else "pslc error")


class ParseError(PslcError):
    """Rule text that does not parse or resolve."""


class DataError(PslcError):
    """A data file, image or database that is malformed or inconsistent."""


class ConfigError(PslcError):
    """A configuration file or option that is invalid."""


class SolverError(PslcError):
    """The solver failed, or the program is infeasible."""


class GroundingError(PslcError):
    """Grounding failed or would be too large."""
