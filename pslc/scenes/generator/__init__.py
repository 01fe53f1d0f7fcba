"""The procedural street-scene generator: the embedded default data.

:func:`~pslc.scenes.generator.render.generate_scenes` renders seeded scenes with
RGB, group13 labels, depth and intrinsics; :func:`~pslc.scenes.generator.store.write_scenes`
writes them for the ``generated`` adapter. See ``docs/scenes.md``.
"""
