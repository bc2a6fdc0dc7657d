"""The PTZ camera model: pan, tilt and zoom state with limits and speeds.

Pure Python (no SAPIEN): :class:`PTZCamera` integrates commands over
simulated time; :mod:`scenes.world` turns its state into a camera pose and
field of view.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from scipy.spatial.transform import Rotation

from .spec import CameraSpec

__all__ = ["PTZCommand", "PTZState", "PTZCamera", "look_at_angles"]


class PTZCommand(IntEnum):
    """The paper's action order (section 3.3.1)."""

    RIGHT = 0
    LEFT = 1
    UP = 2
    DOWN = 3
    ZOOM_IN = 4
    ZOOM_OUT = 5
    STAY = 6


@dataclass
class PTZState:
    pan_deg: float = 0.0
    tilt_deg: float = 0.0
    zoom: float = 1.0


def look_at_angles(eye: np.ndarray, target: np.ndarray) -> tuple[float, float]:
    """Pan and tilt (degrees) that point a camera at ``eye`` towards ``target``."""
    d = np.asarray(target, float) - np.asarray(eye, float)
    pan = math.degrees(math.atan2(d[1], d[0]))
    tilt = math.degrees(math.atan2(d[2], math.hypot(d[0], d[1])))
    return pan, tilt


class PTZCamera:
    """Pan-tilt-zoom state that moves at the camera's speeds within its limits.

    Conventions: pan 0 looks along +x, positive pan turns left (towards +y,
    counter-clockwise seen from above); "right" therefore lowers pan. Tilt
    is elevation: negative looks down.

    :param spec: optics, limits and speeds.
    """

    def __init__(self, spec: CameraSpec):
        self.spec = spec
        self.state = PTZState(zoom=spec.zoom_min)

    def reset(self, pan_deg: float, tilt_deg: float, zoom: float) -> None:
        s = self.spec
        self.state = PTZState(
            pan_deg=float(np.clip(pan_deg, *s.pan_limits_deg)),
            tilt_deg=float(np.clip(tilt_deg, *s.tilt_limits_deg)),
            zoom=float(np.clip(zoom, s.zoom_min, s.zoom_max)),
        )

    def action_duration(self) -> float:
        """``T_action = T_base / Z`` seconds for the current zoom."""
        return self.spec.t_base_s / self.state.zoom

    def apply(self, command: PTZCommand | int, dt: float) -> None:
        """Run ``command`` for ``dt`` simulated seconds."""
        s, st = self.spec, self.state
        command = PTZCommand(int(command))
        if command is PTZCommand.RIGHT:
            st.pan_deg -= s.pan_speed_dps * dt
        elif command is PTZCommand.LEFT:
            st.pan_deg += s.pan_speed_dps * dt
        elif command is PTZCommand.UP:
            st.tilt_deg += s.tilt_speed_dps * dt
        elif command is PTZCommand.DOWN:
            st.tilt_deg -= s.tilt_speed_dps * dt
        elif command is PTZCommand.ZOOM_IN:
            st.zoom += s.zoom_speed * dt
        elif command is PTZCommand.ZOOM_OUT:
            st.zoom -= s.zoom_speed * dt
        st.pan_deg = float(np.clip(st.pan_deg, *s.pan_limits_deg))
        st.tilt_deg = float(np.clip(st.tilt_deg, *s.tilt_limits_deg))
        st.zoom = float(np.clip(st.zoom, s.zoom_min, s.zoom_max))

    # --- optics -------------------------------------------------------------
    def hfov_rad(self) -> float:
        return math.radians(self.spec.hfov_deg(self.state.zoom))

    def vfov_rad(self) -> float:
        half = math.tan(self.hfov_rad() / 2) * self.spec.height / self.spec.width
        return 2 * math.atan(half)

    def position(self) -> np.ndarray:
        x, y = self.spec.mount_xy_m
        return np.array([x, y, self.spec.mount_height_m])

    def quaternion_wxyz(self) -> np.ndarray:
        """Orientation of a SAPIEN camera (looks along its +x, z up)."""
        r = Rotation.from_euler("ZY", [self.state.pan_deg, -self.state.tilt_deg], degrees=True)
        x, y, z, w = r.as_quat()
        return np.array([w, x, y, z])

    def project(self, points: np.ndarray) -> np.ndarray:
        """Project world points (N, 3) to pixel coordinates (N, 2); NaN behind the camera."""
        r = Rotation.from_euler("ZY", [self.state.pan_deg, -self.state.tilt_deg], degrees=True)
        local = r.inv().apply(np.asarray(points, float) - self.position())
        fx = (self.spec.width / 2) / math.tan(self.hfov_rad() / 2)
        fy = (self.spec.height / 2) / math.tan(self.vfov_rad() / 2)
        with np.errstate(divide="ignore", invalid="ignore"):
            u = self.spec.width / 2 - fx * local[:, 1] / local[:, 0]
            v = self.spec.height / 2 - fy * local[:, 2] / local[:, 0]
        out = np.stack([u, v], axis=1)
        out[local[:, 0] <= 0] = np.nan
        return out
