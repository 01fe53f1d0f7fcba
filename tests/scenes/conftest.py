"""Shared fixtures of the scene tests: the real frames in ../shared (skipped when absent)."""

from __future__ import annotations

import pytest

pytest.importorskip("cv2", reason="scene adapters need opencv (the [vision] extra)")

from scene_helpers import GIVE_WAY_FRAME, OCCLUDED_FRAME, real


@pytest.fixture(scope="session")
def a2d2_source():
    from pslc.scenes.adapters.a2d2 import A2D2Source

    return A2D2Source(real("a2d2"))


@pytest.fixture(scope="session")
def a2d2_frames(a2d2_source):
    """The two frames the issue names, loaded once."""
    return {fid: a2d2_source.load(fid) for fid in (GIVE_WAY_FRAME, OCCLUDED_FRAME)}


@pytest.fixture(scope="session")
def a2d2_results(a2d2_frames):
    from pslc.scenes.pipeline import process_frame

    return {fid: process_frame(f)[0] for fid, f in a2d2_frames.items()}


@pytest.fixture(scope="session")
def scenes():
    from pslc.scenes.generator.render import generate_scenes

    return generate_scenes(12, seed=3)
