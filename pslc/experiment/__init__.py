"""The paper's experiment: network, rules and rules + prior, clean and under corruptions.

``pslc experiment [CONFIG.yaml] [--quick] [-o OUTDIR] [--resume]`` runs it; from
Python::

    from pslc.experiment import load_config, run_experiment
    result = run_experiment(load_config(quick=True), "out/quick")

Modules: :mod:`~pslc.experiment.config` (the validated configuration),
:mod:`~pslc.experiment.run` (the stages), :mod:`~pslc.experiment.cache` (content-hash
cache), :mod:`~pslc.experiment.data` (splits), :mod:`~pslc.experiment.measure`
(objects, features, network scores), :mod:`~pslc.experiment.psl` (models, databases,
MAP), :mod:`~pslc.experiment.learning` (weights), :mod:`~pslc.experiment.outputs`,
:mod:`~pslc.experiment.figures`, :mod:`~pslc.experiment.report`. Importing this
package is cheap; torch and matplotlib are imported by the stages that need them.
"""

from __future__ import annotations

from pslc._lazy import lazy_getattr

_EXPORTS = {
    "ExperimentConfig": "pslc.experiment.config:ExperimentConfig",
    "load_config": "pslc.experiment.config:load_config",
    "run_experiment": "pslc.experiment.run:run_experiment",
    "ExperimentResult": "pslc.experiment.run:ExperimentResult",
}

__all__ = ["ExperimentConfig", "ExperimentResult", "load_config", "run_experiment"]


__getattr__ = lazy_getattr('pslc.experiment', _EXPORTS, globals())
