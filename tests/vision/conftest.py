"""Shared fixtures of the vision tests."""

from __future__ import annotations

import pytest
from vision_synthetic import make_scenes


@pytest.fixture(scope="session")
def scenes():
    """16 training scenes of 32×64 pixels."""
    return make_scenes(16)
