"""What keeps an experiment's folder truthful: a user's checkpoint that cannot be read is
a diagnostic, and a run that fails or is interrupted says so in its marker
(``experiment.json``), never "running" next to an earlier run's report. The cache's
own checks are in :mod:`pslc.experiment.cache`."""

from __future__ import annotations

import json
from pathlib import Path


def user_checkpoint(path: Path, load_checkpoint):
    """``network.checkpoint``: loaded, or a PSL750 diagnostic naming the file and why not."""
    from pslc.diagnostics import Diagnostic
    from pslc.errors import ConfigError
    from pslc.vision.checkpoint import CheckpointError

    try:
        return load_checkpoint(path, device="cpu")
    except (CheckpointError, OSError) as e:
        raise ConfigError(Diagnostic("PSL750", f"invalid experiment configuration: network.checkpoint: {e}",
                                     path=str(path), help="give a checkpoint written by pslc (an `erfnet.pt` "
                                     "of an earlier experiment's cache), or `network.source: train`")) from None


def mark_failed(marker: Path, error: BaseException) -> None:
    """After a failed or interrupted run: the marker says so (never "running" next to an
    earlier run's report)."""
    try:
        data = json.loads(marker.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return
    if data.get("status") != "running":
        return
    interrupted = isinstance(error, KeyboardInterrupt)
    data["status"] = "interrupted" if interrupted else "failed"
    data["error"] = "interrupted (Ctrl-C)" if interrupted else f"{type(error).__name__}: {str(error)[:300]}"
    data["outputs"] = "the report and tables in this folder, if any, are from an earlier run"
    from pslc.outputs import write_atomic

    write_atomic(marker, json.dumps(data, indent=1) + "\n", what="experiment marker")
