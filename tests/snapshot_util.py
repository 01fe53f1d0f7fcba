"""Text snapshots under tests/snapshots/: compare, or rewrite with PSLC_UPDATE_SNAPSHOTS=1.

A missing snapshot is written (and the test passes) on a developer's machine, and is a
failure in CI (the environment variable ``CI`` set, as CI services set it: ``CI=true``),
so that a snapshot nobody committed cannot pass unseen.
"""

from __future__ import annotations

import os
from pathlib import Path

SNAPSHOTS = Path(__file__).parent / "snapshots"


def in_ci() -> bool:
    return os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")


def assert_snapshot(name: str, text: str) -> None:
    """Compare ``text`` with ``tests/snapshots/<name>``; create or update it on request."""
    path = SNAPSHOTS / name
    text = text.rstrip("\n") + "\n"
    update = os.environ.get("PSLC_UPDATE_SNAPSHOTS") == "1"
    if not update and not path.exists() and in_ci():
        raise AssertionError(f"snapshot {name} is missing; run with PSLC_UPDATE_SNAPSHOTS=1 "
                             "and commit tests/snapshots/" + name)
    if update or not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
        return
    expected = path.read_text(encoding="utf-8")
    assert text == expected, (f"snapshot {name} differs; if the change is intended, rerun with "
                              f"PSLC_UPDATE_SNAPSHOTS=1 and review the diff")
