"""Scene adapters: labelled street images -> PSL object databases.

Importing this package is cheap (numpy only); OpenCV is imported inside the
functions that need it. The pieces:

* :mod:`pslc.scenes.frame`: :class:`Frame`, :class:`Intrinsics`, the :class:`SceneSource` protocol.
* :mod:`pslc.scenes.adapters`: A2D2, Cityscapes, CamVid, generic and generated data sets.
* :mod:`pslc.scenes.generator`: the procedural street-scene generator (the default data).
* :mod:`pslc.scenes.objects`: oracle objects from ground-truth masks.
* :mod:`pslc.scenes.features`: INTERSECTIONUNDER/BEHIND, HASCOLOR, DISTANCE as soft atoms.
* :mod:`pslc.scenes.depth`: flat-ground, depth-map and LiDAR positions.
* :mod:`pslc.scenes.corruptions`: brightness, fog, frost, snow (Michaelis et al.).
* :mod:`pslc.scenes.writer`: the PSL data directory.
* :mod:`pslc.scenes.pipeline`: everything above for a whole data set (``pslc extract``).
"""

from __future__ import annotations

from pslc._lazy import lazy_getattr

_EXPORTS = {
    "Frame": "pslc.scenes.frame:Frame",
    "Intrinsics": "pslc.scenes.frame:Intrinsics",
    "SceneSource": "pslc.scenes.frame:SceneSource",
    "SceneConfig": "pslc.scenes.config:SceneConfig",
    "FeatureConfig": "pslc.scenes.config:FeatureConfig",
    "ObjectConfig": "pslc.scenes.config:ObjectConfig",
    "DepthConfig": "pslc.scenes.config:DepthConfig",
    "GeneratorConfig": "pslc.scenes.generator.config:GeneratorConfig",
    "open_source": "pslc.scenes.adapters:open_source",
    "find_objects": "pslc.scenes.objects:find_objects",
    "extract_features": "pslc.scenes.features:extract_features",
    "generate_scene": "pslc.scenes.generator.render:generate_scene",
    "generate_scenes": "pslc.scenes.generator.render:generate_scenes",
    "write_scenes": "pslc.scenes.generator.store:write_scenes",
    "corrupt": "pslc.scenes.corruptions:corrupt",
    "write_psl_data": "pslc.scenes.writer:write_psl_data",
    "extract": "pslc.scenes.pipeline:extract",
    "process_frame": "pslc.scenes.pipeline:process_frame",
}

__all__ = sorted(_EXPORTS)  # noqa: PLE0605


__getattr__ = lazy_getattr('pslc.scenes', _EXPORTS, globals())
