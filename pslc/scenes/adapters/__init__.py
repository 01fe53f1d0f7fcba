"""Data-set adapters behind one interface (:class:`pslc.scenes.frame.SceneSource`).

:func:`open_source` opens one by name: ``a2d2``, ``cityscapes``, ``camvid``,
``generic`` or ``generated``.
"""

from __future__ import annotations

from pathlib import Path

from pslc.scenes.frame import SceneSource

DATASETS = ("a2d2", "cityscapes", "camvid", "generic", "generated")


def open_source(dataset: str, path: str | Path, **options) -> SceneSource:
    """Open a data set.

    Args:
        dataset: One of :data:`DATASETS`.
        path: Its root directory.
        **options: Adapter options (``classmap`` for generic, ``ids`` for Cityscapes,
            ``split`` for CamVid,
            ``geometry``/``class_list``/``cams_lidars`` for A2D2).

    Raises:
        DataError: PSL606 if nothing is found there; ValueError for an unknown name.
    """
    if dataset == "a2d2":
        from pslc.scenes.adapters.a2d2 import A2D2Source

        return A2D2Source(path, **options)
    if dataset == "cityscapes":
        from pslc.scenes.adapters.cityscapes import CityscapesSource

        return CityscapesSource(path, **options)
    if dataset == "camvid":
        from pslc.scenes.adapters.camvid import CamVidSource

        return CamVidSource(path, **options)
    if dataset == "generic":
        from pslc.scenes.adapters.generic import GenericSource

        return GenericSource(path, **options)
    if dataset == "generated":
        from pslc.scenes.adapters.generated import GeneratedSource

        return GeneratedSource(path, **options)
    raise ValueError(f"unknown data set {dataset!r} (one of {', '.join(DATASETS)})")
