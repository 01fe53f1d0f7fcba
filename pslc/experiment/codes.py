"""Diagnostic codes of ``pslc experiment`` (band PSL7xx: learning and experiments).

Registered in :mod:`pslc.codes.learn` (``CODES += EXPERIMENT_CODES``), so that
``docs/codes.md`` lists them. The experiment also reports PSL608 (output folder not
empty), PSL605/PSL606/PSL611 (missing labels, frames, predictions) from the scene
band.
"""

from __future__ import annotations

from pslc.codes import Code
from pslc.diagnostics import Severity

E = Severity.ERROR

EXPERIMENT_CODES = (
    Code("PSL750", "invalid-experiment-config", E,
         "an experiment configuration file is unreadable, not YAML, or has a bad key or value",
         what="`pslc experiment CONFIG.yaml` validates the file against the experiment's "
              "configuration (docs/experiment.md); the message names the first offending "
              "key, the notes the others.",
         example="error[PSL750]: invalid experiment configuration: network.train.widht: "
                 "unknown key\n  --> configs/mine.yaml",
         instead="network:\n  train:\n    width: 0.5"),
    Code("PSL751", "network-classes-mismatch", E,
         "the network's classes are not the 13 grouped classes the experiment reads",
         what="A checkpoint given as `network.checkpoint` must predict the 13 group13 classes "
              "(pslc.scenes.classes.NAMES) in that order: the network scores and features "
              "read pedestrian, traffic sign, traffic signal, road, sidewalk, ground, "
              "building and nature from its output.",
         example="error[PSL751]: the network's classes ['road', 'car'] are not the 13 "
                 "group13 classes"),
)
