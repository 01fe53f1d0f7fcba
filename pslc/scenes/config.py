"""Validated configuration of objects, features and depth (pydantic v2).

Every default is justified in its description and in ``docs/scenes.md``. A
configuration file (YAML or JSON) holds any subset of :class:`SceneConfig`;
unknown keys are errors (PSL607).
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class ObjectConfig(_Strict):
    """Oracle objects: connected components of the ground-truth masks."""

    closing_frac: float = Field(
        0.004, ge=0, le=0.05,
        description="Side of the square closing kernel as a fraction of the image height, "
                    "rounded up to odd "
                    "(5 px at 1208 rows, 1 px at 256): bridges the 1-4 px gaps that a pole, "
                    "a lamp post or a thin occluder cuts through an object, without joining "
                    "two signs that hang a hand's width apart.")
    closing_min_px: int = Field(
        1, ge=1, le=31, description="Smallest closing kernel side (1 = no closing).")
    min_area_frac: float = Field(
        2.5e-5, ge=0, le=0.01,
        description="Minimum object area as a fraction of the image area: 58 px at "
                    "1920x1208. Smaller blobs are label noise or objects too far away to "
                    "show colour or ground.")
    min_area_px: int = Field(
        12, ge=1, description="Absolute floor of the minimum area (pixels); it applies at "
                              "256x512, where the fraction gives 3 px.")
    connectivity: Literal[4, 8] = Field(
        8, description="Pixel connectivity of the components (8 keeps thin diagonal parts).")
    classes: tuple[Literal["ped", "tr_sign", "tr_signal"], ...] = Field(
        ("ped", "tr_sign", "tr_signal"), description="Object types to extract.")


class ColourConfig(_Strict):
    """HSV colour classes of HASCOLOR, in OpenCV's 8-bit HSV (H 0..179, S and V 0..255)."""

    red_hue: tuple[tuple[int, int], ...] = Field(
        ((0, 10), (160, 179)), description="Hue ranges of red (wraps around 0).")
    yellow_hue: tuple[tuple[int, int], ...] = Field(
        ((15, 35),), description="Hue ranges of yellow (German priority and direction signs).")
    blue_hue: tuple[tuple[int, int], ...] = Field(
        ((95, 130),), description="Hue ranges of blue (mandatory and information signs).")
    chroma_min_s: int = Field(
        70, ge=0, le=255, description="Minimum saturation of a chromatic pixel.")
    chroma_min_v: int = Field(
        40, ge=0, le=255, description="Minimum value of a chromatic pixel (darker is black).")
    white_max_s: int = Field(
        50, ge=0, le=255, description="Maximum saturation of a white pixel.")
    white_min_v_rel: float = Field(
        0.55, ge=0, le=1,
        description="A white pixel's value must reach this fraction of the frame's white "
                    "level (the 99th percentile of V). Sign white is grey on an overcast "
                    "day (V 134-152 of a white level of 224 in frame 20180810142822); "
                    "an absolute threshold would call it grey.")
    white_min_v: int = Field(
        90, ge=0, le=255, description="Absolute floor of white's value.")
    saturation_fraction: float = Field(
        0.25, gt=0, le=1,
        description="Fraction of an object's pixels at which HASCOLOR reaches 1: "
                    "HASCOLOR = min(1, fraction / this). The red border of a give-way "
                    "sign covers about 40 % of its face and its white about 35 %; blur at "
                    "30 m and a coarse mask halve that.")


class FeatureConfig(_Strict):
    """Observed atoms and their soft truth values."""

    under_band_frac: float = Field(
        0.15, gt=0, le=1,
        description="Height of the band below the object, as a fraction of its height: "
                    "0.15 of a 1.7 m pedestrian is 25 cm of ground in front of the feet.")
    under_band_min_px: int = Field(3, ge=1, description="Smallest band height (pixels).")
    under_foot_frac: float = Field(
        0.12, ge=0, le=1,
        description="The band lies under the foot columns: those whose lowest object pixel "
                    "is within this fraction of the object's height from its bottom (a "
                    "person's legs, not the hands beside them, whose band would read the "
                    "background).")
    under_band_max_px: int | None = Field(
        None, ge=1, description="Largest band height (pixels); None: no cap.")
    ring_frac: float = Field(
        0.25, gt=0, le=2,
        description="Width of the ring around the object as a fraction of its equivalent "
                    "diameter sqrt(area): wide enough to reach past a sign's rim and pole.")
    ring_min_px: int = Field(3, ge=1, description="Smallest ring width (pixels).")
    ring_exclude_below: bool = Field(
        True, description="Leave the ring's part below the object's bottom row out of "
                          "INTERSECTIONBEHIND: that is the ground it stands on, which "
                          "INTERSECTIONUNDER measures.")
    distance_kernel: Literal["exp", "gauss"] = Field(
        "exp", description="Closeness kernel: exp(-d/scale) (as the reference's generator) "
                           "or exp(-d^2/(2 scale^2)).")
    distance_scale_m: float = Field(
        5.0, gt=0,
        description="Kernel scale in metres: people waiting at a crossing stand within "
                    "a few metres of its signal; at 5 m closeness is 0.37, at 15 m 0.05.")
    distance_min: float = Field(
        0.01, ge=0, le=1,
        description="DISTANCE atoms below this closeness are not written (closed world: "
                    "missing = 0), which keeps the database sparse.")
    background: tuple[str, ...] = Field(
        ("building", "nature"),
        description="group13 classes that INTERSECTIONBEHIND(O, 'bckgr') counts as "
                    "background (the paper: buildings and nature; the CamVid experiment "
                    "adds sky, see rules/street/camvid.psl).")
    colours: ColourConfig = Field(default_factory=ColourConfig)

    @field_validator("background")
    @classmethod
    def _background(cls, value: tuple[str, ...]) -> tuple[str, ...]:
        from pslc.scenes.classes import NAMES

        bad = [c for c in value if c not in NAMES]
        if bad or not value:
            raise ValueError(f"background must be group13 class names ({', '.join(NAMES)}), "
                             f"got {list(value)}")
        return value

    write_zeros: bool = Field(
        True, description="Write INTERSECTION*/HASCOLOR atoms whose value is 0 (explicit "
                          "observations); False leaves them to the closed world.")


class DepthConfig(_Strict):
    """How objects are placed in 3-D for DISTANCE."""

    method: Literal["auto", "flat", "map", "lidar"] = Field(
        "auto", description="auto: the frame's depth map if it has one, else LiDAR if "
                            "attached, else flat ground.")
    camera_height_m: float = Field(
        1.5, gt=0, le=10,
        description="Camera height when the data set gives none (a car roof camera: "
                    "1.2-1.8 m). A2D2 frames use 1.736 m, Cityscapes 1.22 m.")
    max_depth_m: float = Field(
        80.0, gt=0, description="Depth clamp for foot points at or above the horizon.")
    min_depth_m: float = Field(1.0, gt=0, description="Smallest depth a foot point may get.")
    horizon_margin_px: float = Field(
        2.0, ge=0, description="Foot rows within this of the horizon count as 'at infinity'.")
    pole_walk_factor: float = Field(
        8.0, gt=0,
        description="How far (in object heights) to walk down a pole to find the ground "
                    "under a sign or signal: a 0.6 m sign 2.5 m up needs about 4.")
    size_prior_m: dict[str, float] = Field(
        default_factory=lambda: {"ped": 1.7, "tr_sign": 0.65, "tr_signal": 0.95,
                                 "other": 1.0},
        description="Real height by segmented class for objects whose foot is hidden: "
                    "Z = fy * H / h_px (adult height; German sign 600-900 mm; signal "
                    "housing about 0.95 m).")
    lidar_dilate_px: int = Field(
        2, ge=0, description="Grow object masks by this before picking their LiDAR points.")


class SceneConfig(_Strict):
    """All parameters of ``pslc extract``."""

    objects: ObjectConfig = Field(default_factory=ObjectConfig)
    features: FeatureConfig = Field(default_factory=FeatureConfig)
    depth: DepthConfig = Field(default_factory=DepthConfig)


def load_config(path: str | Path | None, model: type[BaseModel] = SceneConfig) -> BaseModel:
    """Load a YAML or JSON configuration file into ``model`` (defaults when None).

    Raises:
        ConfigError: PSL607 naming the file and the offending key.
    """
    from pslc.diagnostics import Diagnostic
    from pslc.errors import ConfigError

    if path is None:
        return model()
    p = Path(path)
    from pslc.textio import not_a_regular_file

    kind = not_a_regular_file(p)
    if kind not in (None, "missing"):  # a FIFO would block, /dev/zero never end
        raise ConfigError(Diagnostic("PSL607", f"cannot read configuration: `{p}` is {kind}, not a file",
                                     path=str(p)))
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise ConfigError(Diagnostic("PSL607", f"cannot read configuration: {e.strerror or e}",
                                     path=str(p))) from None
    except UnicodeDecodeError as e:
        raise ConfigError(Diagnostic("PSL607", f"cannot read configuration: not UTF-8 text (byte {e.start})",
                                     path=str(p), help="save it as UTF-8")) from None
    from pslc.textio import load_yaml, loads_json

    try:  # strict: duplicate keys, deep nesting and unreadable numbers are errors too
        if p.suffix.lower() == ".json":
            data = loads_json(text) if text.strip() else {}
        else:
            data = load_yaml(text) or {}
    except Exception as e:  # noqa: BLE001 - yaml.YAMLError, StructuredError
        raise ConfigError(Diagnostic("PSL607", f"configuration does not parse: {e}",
                                     path=str(p))) from None
    if not isinstance(data, dict):
        raise ConfigError(Diagnostic("PSL607", "configuration must be a mapping of keys",
                                     path=str(p)))
    try:
        return model.model_validate(data)
    except ValidationError as e:
        notes = tuple(f"{'.'.join(str(x) for x in err['loc'])}: {err['msg']}"
                      for err in e.errors())
        raise ConfigError(Diagnostic("PSL607", f"invalid configuration ({len(notes)} "
                                               f"problem(s)): {notes[0]}", path=str(p),
                                     notes=notes[1:])) from None
