"""Helpers of the scene tests: where ../shared is, and small label images."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest


def shared_dir() -> Path:
    """``$PSLC_SHARED`` or ``<repo>/../shared``."""
    env = os.environ.get("PSLC_SHARED")
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / ".." / "shared"


def real(*parts: str) -> Path:
    """A path under shared/data/real, or skip the test."""
    p = shared_dir().joinpath("data", "real", *parts)
    if not p.exists():
        pytest.skip(f"real data not available: {p} (set PSLC_SHARED to the shared folder)")
    return p


GIVE_WAY_FRAME = "20180810142822_camera_frontcenter_000006737"
OCCLUDED_FRAME = "20181107132730_camera_frontcenter_000005599"



def blank_labels(h: int = 120, w: int = 160, value: int = 3) -> np.ndarray:
    return np.full((h, w), value, np.uint8)
