"""Text snapshots under tests/snapshots/: compare, or rewrite with PSLC_UPDATE_SNAPSHOTS=1."""

from __future__ import annotations

import os
from pathlib import Path

SNAPSHOTS = Path(__file__).parent / "snapshots"


def assert_snapshot(name: str, text: str) -> None:
    """Compare ``text`` with ``tests/snapshots/<name>``; create or update it on request."""
    path = SNAPSHOTS / name
    text = text.rstrip("\n") + "\n"
    if os.environ.get("PSLC_UPDATE_SNAPSHOTS") == "1" or not path.exists():
        if not path.exists() and os.environ.get("PSLC_UPDATE_SNAPSHOTS") != "1" and os.environ.get("CI"):
            raise AssertionError(f"snapshot {name} is missing; run with PSLC_UPDATE_SNAPSHOTS=1")
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        return
    expected = path.read_text(encoding="utf-8")
    assert text == expected, (f"snapshot {name} differs; if the change is intended, rerun with "
                              f"PSLC_UPDATE_SNAPSHOTS=1 and review the diff")
