"""Typed, serialisable, seeded scenario descriptions.

A :class:`ScenarioSpec` says everything the world needs to lay out one
episode: time of day, weather, the target vehicle and its route, decoys and
the PTZ camera. Specs are pydantic models, so they round-trip through JSON
and YAML and reject bad values with a message that names the field.
"""

from __future__ import annotations

import math
from typing import Literal, Optional

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from .sensor import SensorSpec

__all__ = [
    "VEHICLE_TYPES",
    "CAR_PAINTS",
    "DECOY_TYPES",
    "ROUTE_KINDS",
    "SPEED_LEVELS_MPS",
    "ROUTE_DISTANCES_M",
    "CameraSpec",
    "WeatherSpec",
    "DecoySpec",
    "car_paint",
    "ScenarioSpec",
    "random_scenario",
]

#: Vehicle types built in code (see :mod:`scenes.vehicles`).
VEHICLE_TYPES = ("sedan", "suv", "pickup", "van", "bus", "truck", "sports")
#: False targets: a flat printed cut-out, and a car-sized block with no wheels or windows.
DECOY_TYPES = ("cutout", "block")
#: ``near``/``medium``/``far``: a static target beside that road; ``drive``: it drives
#: along the medium road at ``speed_level``; ``waypoints``: a custom path.
ROUTE_KINDS = ("near", "medium", "far", "drive", "waypoints")
#: Distance in metres from the camera mast to each road's centre line.
ROUTE_DISTANCES_M = {"near": 40.0, "medium": 80.0, "far": 140.0}
#: The 7 speed levels of the driving route, metres per second (level 1 is index 0).
SPEED_LEVELS_MPS = (1.5, 3.0, 4.5, 6.0, 8.0, 10.0, 12.5)

WEATHER_PRESETS = ("clear", "overcast", "fog", "rain", "snow")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class CameraSpec(_Strict):
    """The PTZ camera: optics, limits, speeds and where it is mounted.

    The defaults describe a 1080p, 30x-optical PTZ dome whose detector works on a
    320x240 sub-stream, parked at its ~4x "home" zoom (15 degrees across) and
    driven at a tracking speed: one pan or tilt action moves the view by a fifth
    of the frame at every zoom (see :meth:`step_fractions` and the README's camera
    table), so a controller can centre a target, and one zoom action near the
    expected box size changes its area by about a third.
    """

    width: int = Field(320, ge=32, le=4096, description="image width in pixels (what the detector sees)")
    height: int = Field(240, ge=32, le=4096, description="image height in pixels")
    base_hfov_deg: float = Field(15.0, gt=1.0, lt=170.0, description="horizontal field of view at zoom 1")
    zoom_min: float = Field(1.0, gt=0.0, description="smallest zoom factor")
    zoom_max: float = Field(10.0, gt=0.0, description="largest zoom factor")
    zoom_speed: float = Field(2.0, gt=0.0, description="zoom change, factor units per second")
    pan_speed_dps: float = Field(12.0, gt=0.0, description="pan speed in degrees per second")
    tilt_speed_dps: float = Field(9.0, gt=0.0, description="tilt speed in degrees per second")
    pan_limits_deg: tuple[float, float] = Field((-170.0, 170.0), description="pan range, degrees (0 looks along +x)")
    tilt_limits_deg: tuple[float, float] = Field((-60.0, 20.0), description="tilt range, degrees (negative looks down)")
    t_base_s: float = Field(0.25, gt=0.0, description="T_base: an action lasts T_base / zoom seconds")
    mount_height_m: float = Field(8.0, gt=0.5, le=100.0, description="height of the camera above the ground")
    mount_xy_m: tuple[float, float] = Field((0.0, 0.0), description="mast position on the ground")
    sensor: SensorSpec = Field(default_factory=SensorSpec, description="lens blur, sensor noise and JPEG of the stream")

    def hfov_deg(self, zoom: float = 1.0) -> float:
        """Horizontal field of view at ``zoom`` (the focal length scales with the zoom factor)."""
        return math.degrees(2 * math.atan(math.tan(math.radians(self.base_hfov_deg) / 2) / zoom))

    def base_vfov_deg(self) -> float:
        """Vertical field of view at zoom 1 (square pixels)."""
        half = math.tan(math.radians(self.base_hfov_deg) / 2) * self.height / self.width
        return math.degrees(2 * math.atan(half))

    def step_fractions(self) -> tuple[float, float]:
        """How far one pan and one tilt action move the view, as fractions of the frame's width and height.

        With ``T_action = T_base / Z`` the fraction is the same at every zoom (small-angle):
        ``pan_speed * T_base / hfov(1)``. In the state's units (``s_x``, ``s_y`` span 2 across
        the frame) a step is twice this.
        """
        return (
            self.pan_speed_dps * self.t_base_s / self.base_hfov_deg,
            self.tilt_speed_dps * self.t_base_s / self.base_vfov_deg(),
        )

    def zoom_area_factor(self, zoom: float) -> float:
        """How much one zoom-in action at ``zoom`` multiplies a target's box area (> 1)."""
        z = min(zoom, self.zoom_max)
        z_next = min(z + self.zoom_speed * self.t_base_s / z, self.zoom_max)
        return (z_next / z) ** 2

    @model_validator(mode="after")
    def _check_ranges(self) -> "CameraSpec":
        if self.zoom_max <= self.zoom_min:
            raise ValueError(f"zoom range: zoom_max ({self.zoom_max}) must be greater than zoom_min ({self.zoom_min})")
        for name in ("pan_limits_deg", "tilt_limits_deg"):
            lo, hi = getattr(self, name)
            if hi <= lo:
                raise ValueError(f"{name}: upper limit {hi} must be greater than lower limit {lo}")
        return self


class WeatherSpec(_Strict):
    """Weather in the spirit of CARLA's ``WeatherParameters`` (0-100 scales)."""

    cloudiness: float = Field(10.0, ge=0, le=100)
    precipitation: float = Field(0.0, ge=0, le=100, description="rain or snow intensity")
    precipitation_kind: Literal["rain", "snow"] = "rain"
    fog_density: float = Field(0.0, ge=0, le=100, description="0 no fog, 100 very dense")
    fog_distance_m: float = Field(0.0, ge=0, description="fog starts this far from the camera")
    wetness: float = Field(0.0, ge=0, le=100, description="darkens and glosses the ground")
    sun_altitude_deg: Optional[float] = Field(None, ge=-90, le=90, description="overrides the hour if set")
    sun_azimuth_deg: Optional[float] = Field(None, ge=0, le=360, description="overrides the hour if set")

    @classmethod
    def preset(cls, name: str) -> "WeatherSpec":
        """Named weather presets: ``clear``, ``overcast``, ``fog``, ``rain``, ``snow``."""
        presets = {
            "clear": cls(),
            "overcast": cls(cloudiness=90.0),
            "fog": cls(cloudiness=60.0, fog_density=65.0, fog_distance_m=5.0),
            "rain": cls(cloudiness=85.0, precipitation=70.0, wetness=80.0, fog_density=15.0, fog_distance_m=20.0),
            "snow": cls(cloudiness=80.0, precipitation=60.0, precipitation_kind="snow", fog_density=20.0, fog_distance_m=10.0),
        }
        if name not in presets:
            import difflib

            close = difflib.get_close_matches(name, presets, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise ValueError(f"unknown weather preset {name!r}{hint}; known: {', '.join(presets)}")
        return presets[name]


class DecoySpec(_Strict):
    """A false target placed in the scene."""

    kind: Literal["cutout", "block"]
    route: Literal["near", "medium", "far"] = "far"
    along_m: float = Field(0.0, description="position along the road (metres, 0 is in front of the mast)")


class ScenarioSpec(_Strict):
    """Everything that defines one episode's world.

    ``seed`` drives every random choice the world makes while laying out
    the scenario (clutter jitter, colour noise, precipitation particles).
    """

    seed: int = Field(0, ge=0)
    hour: float = Field(12.0, ge=0.0, lt=24.0, description="time of day, 0-24")
    time_flow: float = Field(0.0, ge=0.0, le=3600.0, description="simulated hours pass this many times faster than episode time")
    weather: WeatherSpec = Field(default_factory=WeatherSpec)
    weather_name: str = Field("clear", description="name of the preset the weather came from, for labels")
    vehicle_type: Literal["sedan", "suv", "pickup", "van", "bus", "truck", "sports"] = "sedan"
    vehicle_color: tuple[float, float, float] = Field((0.7, 0.1, 0.1), description="body colour, linear RGB 0-1")
    route: Literal["near", "medium", "far", "drive", "waypoints"] = "medium"
    along_m: float = Field(0.0, description="where along the road a static target stands (metres)")
    speed_level: int = Field(1, ge=1, le=7, description="speed level of the driving route (1-7)")
    waypoints: Optional[list[tuple[float, float]]] = Field(None, description="ground points (x, y) for route 'waypoints'")
    waypoint_speed_mps: float = Field(5.0, gt=0.0, le=60.0)
    decoys: list[DecoySpec] = Field(default_factory=list)
    camera: CameraSpec = Field(default_factory=CameraSpec)
    initial_pan_deg: Optional[float] = Field(None, description="None: aim at the target with a random offset")
    initial_tilt_deg: Optional[float] = None
    initial_zoom: float = Field(1.0, gt=0.0)
    aim_offset_frac: float = Field(0.5, ge=0.0, le=3.0, description="random aim offset as a fraction of half the field of view")

    @field_validator("vehicle_color")
    @classmethod
    def _color_range(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if any(not 0.0 <= c <= 1.0 for c in v):
            raise ValueError("colour components must lie in [0, 1]")
        return v

    @model_validator(mode="after")
    def _check(self) -> "ScenarioSpec":
        if self.route == "waypoints" and (not self.waypoints or len(self.waypoints) < 2):
            raise ValueError("waypoints: route 'waypoints' needs at least two (x, y) points")
        if not self.camera.zoom_min <= self.initial_zoom <= self.camera.zoom_max:
            raise ValueError(
                f"initial_zoom: {self.initial_zoom} is outside the camera's zoom range "
                f"[{self.camera.zoom_min}, {self.camera.zoom_max}]"
            )
        return self

    @classmethod
    def with_weather(cls, weather: str, **kwargs) -> "ScenarioSpec":
        """Build a spec from a weather preset name."""
        return cls(weather=WeatherSpec.preset(weather), weather_name=weather, **kwargs)


#: car paint colours (linear RGB): red, blue, white, black, grey, green, yellow, light blue
CAR_PAINTS = (
    (0.75, 0.08, 0.06), (0.05, 0.15, 0.6), (0.85, 0.85, 0.85), (0.08, 0.08, 0.08),
    (0.5, 0.5, 0.52), (0.1, 0.4, 0.12), (0.9, 0.6, 0.05), (0.3, 0.55, 0.8),
)


def car_paint(rng: np.random.Generator) -> tuple[float, float, float]:
    """One of :data:`CAR_PAINTS`, with a little noise: the target's colour, and the decoys' (a decoy
    in a colour no car has would be told apart by its colour alone)."""
    base = np.array(CAR_PAINTS[int(rng.integers(0, len(CAR_PAINTS)))])
    return tuple(float(c) for c in np.clip(base + rng.normal(0, 0.04, 3), 0.0, 1.0))


def random_scenario(
    rng: np.random.Generator,
    *,
    hours: tuple[float, float] = (0.0, 24.0),
    weathers: tuple[str, ...] = WEATHER_PRESETS,
    routes: tuple[str, ...] = ("near", "medium", "far", "drive"),
    speed_levels: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 7),
    decoy_prob: float = 0.0,
    camera: Optional[CameraSpec] = None,
    **overrides,
) -> ScenarioSpec:
    """Draw a scenario from a seeded distribution (the env's default).

    :param rng: the only source of randomness.
    :param hours: range the time of day is drawn from (uniform).
    :param weathers: presets to choose from (uniform).
    :param routes: routes to choose from (uniform).
    :param speed_levels: speed levels for the ``drive`` route.
    :param decoy_prob: chance of adding one decoy on a road the target is not on.
    :param overrides: fields that are fixed instead of drawn.
    """
    weather = str(rng.choice(list(weathers)))
    route = str(rng.choice(list(routes)))
    lo, hi = hours
    hour = float(rng.uniform(lo, hi)) % 24.0
    color = car_paint(rng)
    decoys: list[DecoySpec] = []
    if rng.random() < decoy_prob:
        other = [r for r in ("near", "medium", "far") if r != route] or ["far"]
        decoys.append(
            DecoySpec(kind=str(rng.choice(list(DECOY_TYPES))), route=str(rng.choice(other)), along_m=float(rng.uniform(-25, 25)))
        )
    fields = dict(
        seed=int(rng.integers(0, 2**31 - 1)),
        hour=hour,
        weather=WeatherSpec.preset(weather),
        weather_name=weather,
        vehicle_type=str(rng.choice(list(VEHICLE_TYPES))),
        vehicle_color=color,
        route=route,
        along_m=float(rng.uniform(-30, 30)),
        speed_level=int(rng.choice(list(speed_levels))),
        decoys=decoys,
        camera=camera or CameraSpec(),
    )
    fields.update(overrides)
    return ScenarioSpec(**fields)
