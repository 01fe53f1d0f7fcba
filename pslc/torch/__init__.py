"""pslc's exact MAP inference as a differentiable PyTorch layer (``pslc.torch.MAPLayer``).

Needs PyTorch (the ``vision`` extra); ``import pslc`` never imports this package.
See docs/torch.md.
"""

from __future__ import annotations

try:
    import torch as _torch  # noqa: F401
except ImportError as exc:  # pragma: no cover - exercised in a subprocess by the tests
    raise ImportError(
        "pslc.torch needs PyTorch, which is not installed: install the CPU build first, "
        "`pip install torch==2.13.0`, then `pip install -e \".[vision]\"` (see `pslc docs torch`)") from exc

from pslc.torch.layer import MAPLayer
from pslc.torch.program import ParametricProgram

__all__ = ["MAPLayer", "ParametricProgram"]
