"""Parameters of the procedural street-scene generator (pydantic v2, validated).

Ranges are ``(low, high)`` of uniform draws. Defaults describe a German urban
street seen from a car's roof camera: two to four lanes, sidewalks, verges of
grass or gravel, building rows with gaps, parked and moving cars, people
mostly on sidewalks and crossings, signs and signals on poles.
"""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field, model_validator

Range = tuple[float, float]


class GeneratorConfig(BaseModel):
    """Everything the generator draws from; every scene is a seeded draw."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    height: int = Field(256, ge=32, le=4096, description="Image height (pixels).")
    width: int = Field(512, ge=32, le=8192, description="Image width (pixels).")
    hfov_deg: Range = Field((55.0, 75.0), description="Horizontal field of view (A2D2 front "
                                                      "centre: about 60 degrees).")
    camera_height_m: Range = Field((1.25, 1.8), description="Camera height over the road.")
    pitch_deg: Range = Field((-1.0, 3.0), description="Downward pitch of the camera.")
    lanes: tuple[int, int] = Field((2, 4), description="Number of lanes (inclusive).")
    lane_width_m: Range = Field((2.9, 3.5), description="German urban lanes are 2.75-3.5 m.")
    sidewalk_m: Range = Field((1.5, 4.0), description="Sidewalk width.")
    sidewalk_prob: float = Field(0.9, ge=0, le=1, description="Chance of a sidewalk per side.")
    verge_m: Range = Field((0.0, 7.0), description="Width of the grass or gravel verge.")
    gravel_prob: float = Field(0.35, ge=0, le=1,
                               description="Chance that a verge is gravel/parking (ground "
                                           "class) rather than grass (nature class).")
    building_prob: float = Field(0.8, ge=0, le=1, description="Chance of a building row per side.")
    building_height_m: Range = Field((5.0, 22.0), description="Building heights.")
    crosswalk_prob: float = Field(0.65, ge=0, le=1, description="Chance of a zebra crossing.")
    crosswalk_z_m: Range = Field((8.0, 30.0), description="Distance of the crossing.")
    pedestrians: tuple[int, int] = Field((1, 8), description="People per scene (inclusive).")
    ped_place: dict[str, float] = Field(
        default_factory=lambda: {"sidewalk": 0.55, "crosswalk": 0.2, "ground": 0.1,
                                 "road": 0.1, "behind_car": 0.05},
        description="Where people stand: mostly sidewalks and crossings (the rules' "
                    "INTERSECTIONUNDER pw/r/gr), some on gravel and on the road, a few "
                    "right behind parked cars (hidden feet).")
    signs: tuple[int, int] = Field((1, 4), description="Traffic signs per scene (inclusive).")
    signals_at_crosswalk_prob: float = Field(0.75, ge=0, le=1,
                                             description="Chance a crossing has signals.")
    extra_signals: tuple[int, int] = Field((0, 1), description="Further signals further away.")
    parked_cars: tuple[int, int] = Field((0, 6), description="Parked cars (inclusive).")
    moving_cars: tuple[int, int] = Field((0, 3), description="Cars in the lanes (inclusive).")
    trees: tuple[int, int] = Field((2, 9), description="Trees on verges and sidewalks.")
    lamps: tuple[int, int] = Field((0, 3), description="Street lamps (pole class).")
    max_z_m: float = Field(90.0, gt=10, description="Farthest placed object.")
    min_z_m: float = Field(4.0, gt=0, description="Nearest placed object.")
    exposure: Range = Field((0.6, 1.25), description="Global brightness gain (dusk to sun).")
    tint: float = Field(0.08, ge=0, le=0.5, description="White-balance jitter per channel.")
    noise_sigma: Range = Field((1.0, 5.0), description="Sensor noise (grey levels).")
    blur_sigma: Range = Field((0.0, 0.8), description="Optical blur (pixels).")
    shadow_prob: float = Field(0.5, ge=0, le=1, description="Chance of a building shadow band.")
    overcast_prob: float = Field(0.4, ge=0, le=1, description="Chance of a grey sky.")

    @model_validator(mode="after")
    def _ranges(self) -> GeneratorConfig:
        for name, value in self:
            if isinstance(value, tuple) and len(value) == 2 and value[0] > value[1]:
                raise ValueError(f"{name}: low {value[0]} > high {value[1]}")
        if abs(sum(self.ped_place.values()) - 1.0) > 1e-6:
            raise ValueError("ped_place probabilities must sum to 1")
        unknown = set(self.ped_place) - {"sidewalk", "crosswalk", "ground", "road", "behind_car"}
        if unknown:
            raise ValueError(f"ped_place: unknown places {sorted(unknown)}")
        return self
