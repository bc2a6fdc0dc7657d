"""The simulated world a PTZ camera looks at (SAPIEN): scenario specs, the world, vehicles, weather."""

from .camera import PTZCamera, PTZCommand, PTZState
from .spec import (
    DECOY_TYPES,
    ROUTE_KINDS,
    SPEED_LEVELS_MPS,
    VEHICLE_TYPES,
    CameraSpec,
    DecoySpec,
    ScenarioSpec,
    WeatherSpec,
    random_scenario,
)

__all__ = [
    "CameraSpec",
    "DecoySpec",
    "ScenarioSpec",
    "WeatherSpec",
    "random_scenario",
    "PTZCamera",
    "PTZCommand",
    "PTZState",
    "World",
    "Frame",
    "GroundTruth",
    "VEHICLE_TYPES",
    "DECOY_TYPES",
    "ROUTE_KINDS",
    "SPEED_LEVELS_MPS",
]


def __getattr__(name):  # SAPIEN is imported only when the world is used
    if name in ("World", "Frame", "GroundTruth"):
        from . import world

        return getattr(world, name)
    raise AttributeError(name)
