"""docs/scenes.md documents every parameter, code and command of the scene adapters."""

from __future__ import annotations

from pathlib import Path

import pytest

from pslc.scenes.config import ColourConfig, DepthConfig, FeatureConfig, ObjectConfig
from pslc.scenes.generator.config import GeneratorConfig

DOC = Path(__file__).resolve().parents[2] / "docs" / "scenes.md"


@pytest.mark.parametrize("model,prefix", [(ObjectConfig, "objects."), (FeatureConfig, "features."),
                                          (ColourConfig, "features.colours."),
                                          (DepthConfig, "depth."), (GeneratorConfig, "")])
def test_every_parameter_is_documented(model, prefix):
    text = DOC.read_text(encoding="utf-8")
    for name, field in model.model_fields.items():
        if name == "colours":
            continue
        assert f"`{prefix}{name}`" in text, name
        assert field.description, f"{model.__name__}.{name} has no description"


def test_commands_and_images_are_documented():
    text = DOC.read_text(encoding="utf-8")
    for needle in ("pslc generate", "pslc extract", "pslc corrupt", "--keep-going", "--overlay",
                   "--segmentation", "--corruption", "--frost-dir", "istype_truth.tsv",
                   "objects.json"):
        assert needle in text
    for img in ("img/generated_scenes.jpg", "img/generated_overlay.jpg", "img/corruptions.jpg"):
        assert img in text and (DOC.parent / img).is_file()
