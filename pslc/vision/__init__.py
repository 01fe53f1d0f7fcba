"""Segmentation network (ERFNet), its training, and adapters for network outputs.

This package is the ``[vision]`` extra. Importing ``pslc.vision`` itself is cheap:
nothing here imports torch. Import the submodules you need explicitly:

* :mod:`pslc.vision.erfnet`: the ERFNet architecture (torch).
* :mod:`pslc.vision.train`: training, prediction and checkpoints (torch).
* :mod:`pslc.vision.predictions`: probabilities or label maps of any network,
  read from disk (numpy + Pillow/OpenCV, no torch).
* :mod:`pslc.vision.scores`: network scores and PSL priors of objects (numpy only).
"""

from __future__ import annotations

__all__: list[str] = []
