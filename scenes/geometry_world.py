"""The world's geometry without its pictures, for fast diagnostics of learning.

:class:`GeometryWorld` lays out a :class:`~scenes.spec.ScenarioSpec` as :class:`~scenes.world.World`
does (the same PTZ camera and its dynamics, routes, vehicle sizes and starting aim) and gives
each frame's ground truth for the target by projecting the vehicle's convex hull; it renders
nothing. With a detector that answers from that ground truth
(:class:`detectors.response.ResponseDetector`) an episode step costs microseconds instead of a
render and a network, so a DQN can be trained at the paper's budget in minutes
(``PTZSurrogate-v0``). What it leaves out (appearance, light, fog, occlusion, decoys) is what
the response table stands in for, or is not modelled at all.
"""
from __future__ import annotations

import functools

import cv2
import numpy as np

from .camera import PTZCamera, PTZCommand, PTZState
from .routes import route_for
from .shadows import hull_vertices, model_to_world
from .spec import ScenarioSpec, car_paint
from .world import Frame, GroundTruth, WorldState, initial_aim, side_fill

__all__ = ["GeometryWorld"]


@functools.cache
def _hull_and_fill(vehicle_type: str) -> tuple[np.ndarray, float]:
    from .vehicles import build_model

    meshes = build_model(vehicle_type).meshes()
    return hull_vertices(np.concatenate([m[0] for m in meshes.values()])), side_fill(meshes)


class GeometryWorld:
    """A :class:`~scenes.world.World` stand-in with the same interface and no renderer.

    Frames carry a blank (black) image of the camera's size and the target's ground truth:
    its box is the bounding box of its projected convex hull cut by the frame edge (the real
    world's comes from segmentation, a few pixels tighter), ``visible_fraction`` the share of
    that outline inside the frame. Each env builds its own; building costs nothing.
    """

    def __init__(self):
        self.spec: ScenarioSpec | None = None
        self.ptz: PTZCamera | None = None
        self.time_s = 0.0
        self.frame_index = 0
        self.layout_id = 0
        self.frame: Frame | None = None
        self._blank = None

    def build(self) -> "GeometryWorld":
        return self

    def initialize(self, spec: ScenarioSpec) -> Frame:
        """Lay out a scenario (target only) and return its first frame."""
        self.spec, self.time_s, self.frame_index = spec, 0.0, 0
        self.layout_id += 1
        cam = spec.camera
        self.ptz = PTZCamera(cam)
        self._route = route_for(spec)
        rng = np.random.default_rng(spec.seed)
        for _ in spec.decoys:  # the real world paints each decoy first: the same draws, the same aim
            car_paint(rng)
        self.ptz.reset(*initial_aim(spec, self._route, self.ptz, rng), spec.initial_zoom)
        if self._blank is None or self._blank.shape[:2] != (cam.height, cam.width):
            self._blank = np.zeros((cam.height, cam.width, 3), np.uint8)
            self._blank.flags.writeable = False
        return self.render()

    def snapshot(self) -> WorldState:
        st = self.ptz.state
        return WorldState(self.layout_id, self.spec, self.time_s, self.frame_index, PTZState(st.pan_deg, st.tilt_deg, st.zoom))

    def restore(self, state: WorldState) -> None:
        """Nothing to do: no other env shares this world."""

    @property
    def hour(self) -> float:
        return (self.spec.hour + self.spec.time_flow * self.time_s / 3600.0) % 24.0

    def target_position(self) -> np.ndarray:
        x, y, _ = self._route.pose(self.time_s)
        return np.array([x, y, self._model_height() / 2])

    def _model_height(self) -> float:
        hull, _ = _hull_and_fill(self.spec.vehicle_type)
        return float(hull[:, 2].max())

    def step(self, command: PTZCommand | int) -> float:
        """Run a PTZ command for ``T_base / Z`` simulated seconds while the target moves; returns the duration."""
        dt = self.ptz.action_duration()
        self.ptz.apply(command, dt)
        self.time_s += dt
        return dt

    def render(self) -> Frame:
        """The current view's ground truth (the target's, when any of it is in the frame)."""
        self.frame_index += 1
        frame = Frame(self._blank, [], self.time_s, self.hour)
        target = self._target_truth()
        if target is not None:
            frame.objects.append(target)
        self.frame = frame
        return frame

    def _target_truth(self) -> GroundTruth | None:
        hull, fill = _hull_and_fill(self.spec.vehicle_type)
        pose = self._route.pose(self.time_s)
        outline = self.ptz.project(model_to_world(hull, pose))
        if np.isnan(outline).any():
            return None
        cam = self.spec.camera
        x0, y0 = outline.min(axis=0)
        x1, y1 = outline.max(axis=0)
        box = (max(x0, 0.0), max(y0, 0.0), min(x1, cam.width), min(y1, cam.height))
        if box[2] <= box[0] or box[3] <= box[1]:
            return None
        hull2d = cv2.convexHull(outline.astype(np.float32))
        full = cv2.contourArea(hull2d)
        frame_rect = np.array([[0, 0], [cam.width, 0], [cam.width, cam.height], [0, cam.height]], np.float32)
        inside, _ = cv2.intersectConvexConvex(hull2d, frame_rect)
        dist = float(np.linalg.norm(np.array([pose[0], pose[1], 0.8]) - self.ptz.position()))
        return GroundTruth(name=self.spec.vehicle_type, cls="vehicle", box=tuple(float(v) for v in box),
                           visible_fraction=float(min(inside / full, 1.0)) if full > 0 else 0.0,
                           pixels=int(inside * fill), distance_m=dist, is_target=True)

    def close(self) -> None:
        pass
