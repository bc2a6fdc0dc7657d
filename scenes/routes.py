"""Where the target is at simulated time t: static spots, the driving route, waypoint paths."""

from __future__ import annotations

import math

import numpy as np

from .camera import look_at_angles
from .spec import ROUTE_DISTANCES_M, SPEED_LEVELS_MPS, ScenarioSpec

__all__ = ["Route", "route_for", "aim_at_start", "aim_away", "ROAD_HALF_LENGTH_M"]

#: Roads run along y from -ROAD_HALF_LENGTH_M to +ROAD_HALF_LENGTH_M.
ROAD_HALF_LENGTH_M = 200.0


class Route:
    """A polyline followed at constant speed; a single point is a static target.

    :param points: (N, 2) ground points.
    :param speed: metres per second along the path.
    :param ping_pong: turn around at the ends instead of stopping.
    :param start_s: distance along the path at t = 0.
    """

    def __init__(self, points: np.ndarray, speed: float = 0.0, ping_pong: bool = False, start_s: float = 0.0):
        self.start_s = float(start_s)
        self.points = np.asarray(points, float).reshape(-1, 2)
        self.speed = float(speed)
        self.ping_pong = ping_pong
        seg = np.diff(self.points, axis=0)
        self._seg_len = np.linalg.norm(seg, axis=1) if len(seg) else np.zeros(0)
        self._cum = np.concatenate([[0.0], np.cumsum(self._seg_len)])
        self.length = float(self._cum[-1])

    def pose(self, t: float) -> tuple[float, float, float]:
        """(x, y, yaw) at time t; yaw is the heading in radians."""
        if self.length == 0.0:
            return float(self.points[0, 0]), float(self.points[0, 1]), math.pi / 2
        s = self.start_s + self.speed * t
        if self.ping_pong:
            period = 2 * self.length
            s = s % period
            backwards = s > self.length
            if backwards:
                s = period - s
        else:
            backwards = False
            s = min(s, self.length)
        i = int(np.clip(np.searchsorted(self._cum, s, side="right") - 1, 0, len(self._seg_len) - 1))
        frac = (s - self._cum[i]) / max(self._seg_len[i], 1e-9)
        p = self.points[i] + frac * (self.points[i + 1] - self.points[i])
        d = self.points[i + 1] - self.points[i]
        yaw = math.atan2(d[1], d[0]) + (math.pi if backwards else 0.0)
        return float(p[0]), float(p[1]), yaw


def route_for(spec: ScenarioSpec) -> Route:
    """The target's route for a scenario."""
    if spec.route in ROUTE_DISTANCES_M:
        # static target parked in the far lane of its road, side-on to the camera
        return Route([[ROUTE_DISTANCES_M[spec.route] + 1.8, spec.along_m]])
    if spec.route == "drive":
        x = ROUTE_DISTANCES_M["medium"] + 1.8
        speed = SPEED_LEVELS_MPS[spec.speed_level - 1]
        # drive towards +y from along_m, turning round at the road's ends
        end = ROAD_HALF_LENGTH_M - 10
        start = float(np.clip(spec.along_m, -end, end))
        return Route([[x, -end], [x, end]], speed=speed, ping_pong=True, start_s=start + end)
    return Route(np.asarray(spec.waypoints, float), speed=spec.waypoint_speed_mps)


def aim_at_start(spec: ScenarioSpec) -> tuple[float, float]:
    """The pan and tilt (degrees) that aim the scenario's camera at its target where the target starts."""
    cam = spec.camera
    x, y, _ = route_for(spec).pose(0.0)
    return look_at_angles([*cam.mount_xy_m, cam.mount_height_m], [x, y, 0.8])


def aim_away(spec: ScenarioSpec, rng: np.random.Generator) -> ScenarioSpec:
    """The scenario with the camera aimed just past its target: 0.6-0.9 of the field of view to a random side.

    The target starts just outside the view (the ablation's "target lost" scene), and nothing
    in the first frame says which way it is. Draws two numbers from ``rng``: the side, then the distance.
    """
    hfov = spec.camera.hfov_deg(spec.initial_zoom)
    pan, tilt = aim_at_start(spec)
    pan += rng.choice([-1, 1]) * rng.uniform(0.6, 0.9) * hfov
    return spec.model_copy(update={"initial_pan_deg": pan, "initial_tilt_deg": tilt})
