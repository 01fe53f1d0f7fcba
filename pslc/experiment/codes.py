"""Diagnostic codes of ``pslc experiment`` (band PSL7xx: learning and experiments).

Defined in :mod:`pslc.codes.learn` (the registry keeps one module per band), so that
``docs/codes.md`` lists them. The experiment also reports PSL608 (output folder not
empty), PSL605/PSL606/PSL611 (missing labels, frames, predictions) from the scene
band.
"""

from __future__ import annotations

from pslc.codes.learn import EXPERIMENT_CODES

__all__ = ["EXPERIMENT_CODES"]
