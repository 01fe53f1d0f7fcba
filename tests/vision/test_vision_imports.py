"""Import hygiene: torch stays out of ``import pslc`` and the numpy-only modules."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_importing_pslc_and_torch_free_modules_does_not_import_torch():
    code = (
        "import sys, pslc, pslc.vision, pslc.vision.scores, pslc.vision.predictions;"
        "assert 'torch' not in sys.modules, 'torch was imported'"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO)
