"""The SAPIEN world a PTZ camera looks at.

:class:`World` follows ManiSkill's split: :meth:`World.build` creates the
SAPIEN scene and every object once per process (the first frame costs a few
seconds of shader compilation); :meth:`World.initialize` lays out one
scenario (poses, colours, lights, weather) and is cheap, so one scene stays
alive across episodes.

World frame: z up, the camera mast at the origin, roads run along y at
x = 40 (near), 80 (medium) and 140 m (far).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial.transform import Rotation

from .atmosphere import Lighting, composite_weather, fog_coefficient, lighting_for
from .meshes import MeshBatch
from .camera import PTZCamera, PTZCommand, look_at_angles
from .routes import ROAD_HALF_LENGTH_M, Route, route_for
from .spec import DECOY_TYPES, ROUTE_DISTANCES_M, VEHICLE_TYPES, CameraSpec, ScenarioSpec
from .vehicles import Model, build_model

__all__ = ["World", "Frame", "GroundTruth", "RenderDeviceError", "render_device_summary"]

_HIDDEN = np.array([0.0, 0.0, -500.0])  # where unused models wait, far below the ground
_DECOY_POOL = 2  # instances of each decoy kind
_LAMPS = [(ROUTE_DISTANCES_M["near"] - 6.0, y) for y in (-45.0, -15.0, 15.0, 45.0)] + [
    (ROUTE_DISTANCES_M["medium"] - 6.0, y) for y in (-45.0, -15.0, 15.0, 45.0)
]


class RenderDeviceError(RuntimeError):
    """SAPIEN found no Vulkan device to render with."""


def render_device_summary() -> str:
    import sapien

    return sapien.render.get_device_summary()


@dataclass
class GroundTruth:
    """One vehicle or decoy in the frame."""

    name: str  # model name, e.g. "sedan" or "cutout"
    cls: str  # "vehicle" or "decoy"
    box: tuple[float, float, float, float]  # tight xyxy pixel box from segmentation
    visible_fraction: float  # share of the projected extent inside the frame and not occluded
    pixels: int
    distance_m: float
    is_target: bool
    transmittance: float = 1.0  # share of the object's light that gets through the fog


@dataclass
class Frame:
    rgb: np.ndarray  # (H, W, 3) uint8
    objects: list[GroundTruth] = field(default_factory=list)
    time_s: float = 0.0
    hour: float = 12.0

    @property
    def target(self) -> GroundTruth | None:
        return next((o for o in self.objects if o.is_target), None)


@dataclass
class _Instance:
    model: Model
    entity: object
    body_materials: list
    light_materials: list  # (material, role)
    seg_id: int
    corners: np.ndarray  # (8, 3) model-frame bounding box corners


class World:
    """One SAPIEN scene reconfigured per scenario.

    :param camera: initial camera spec (resolution may change in ``initialize``).
    :param layout_seed: seed for the static clutter (buildings, trees), fixed per world.
    """

    def __init__(self, camera: CameraSpec | None = None, layout_seed: int = 0):
        self._camera_spec = camera or CameraSpec()
        self._layout_seed = layout_seed
        self.scene = None
        self.spec: ScenarioSpec | None = None
        self.time_s = 0.0
        self.frame_index = 0

    # --- build once --------------------------------------------------------
    def build(self) -> "World":
        os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp/xdg-runtime")
        os.makedirs(os.environ["XDG_RUNTIME_DIR"], exist_ok=True)
        import sapien

        self._sapien = sapien
        try:
            self.scene = sapien.Scene()
        except RuntimeError as e:  # "failed to find a rendering device"
            raise RenderDeviceError(
                f"SAPIEN could not start a renderer: {e}. Without a GPU SAPIEN needs Mesa's lavapipe 24.3 or "
                "newer (run the README's set-up, which installs mesa-vulkan-drivers from bookworm-backports); "
                "`harness doctor` prints the details."
            ) from e
        rng = np.random.default_rng(self._layout_seed)
        self._materials: dict[str, object] = {}
        self._build_static(rng)
        self._instances: dict[str, list[_Instance]] = {}
        for name in VEHICLE_TYPES:
            self._instances[name] = [self._build_instance(name)]
        for name in DECOY_TYPES:
            self._instances[name] = [self._build_instance(name) for _ in range(_DECOY_POOL)]
        self._sun = self.scene.add_directional_light([0.3, 0.3, -1.0], [1.0, 1.0, 1.0], shadow=False)
        self._lamp_lights = [self.scene.add_point_light([x, y, 7.5], [0, 0, 0]) for x, y in _LAMPS]
        self._head_lights = [
            self.scene.add_spot_light([0, 0, -400], [1, 0, 0], math.radians(20), math.radians(35), [0, 0, 0])
            for _ in range(2)
        ]
        self._make_camera(self._camera_spec)
        self.ptz = PTZCamera(self._camera_spec)
        return self

    def _material(self, key: str, color, roughness=0.8, metallic=0.0, emission=None):
        m = self._sapien.render.RenderMaterial(
            base_color=[*color, 1.0], roughness=roughness, metallic=metallic, emission=emission or [0, 0, 0, 0]
        )
        if key:
            self._materials[key] = m
        return m

    def _make_camera(self, spec: CameraSpec) -> None:
        if getattr(self, "_cam", None) is not None:
            self.scene.remove_camera(self._cam)
        self._cam = self.scene.add_camera("ptz", spec.width, spec.height, 1.0, 0.3, 3000.0)
        self._cam_size = (spec.width, spec.height)

    def _build_static(self, rng: np.random.Generator) -> None:
        """Ground, roads, lane markings, buildings, trees, poles, lamps, cones and the mast, as one mesh."""
        mb = MeshBatch()
        self._material("ground", [0.2, 0.28, 0.13], roughness=0.95)
        self._material("road", [0.11, 0.11, 0.12], roughness=0.7)
        self._material("paint", [0.85, 0.85, 0.8], roughness=0.6)
        self._material("bark", [0.25, 0.17, 0.1])
        self._material("pole", [0.45, 0.42, 0.38])
        self._material("cone", [0.9, 0.35, 0.05])
        self._lamp_material = self._material("lamp", [0.9, 0.9, 0.8], emission=[0, 0, 0, 0])
        # buildings and leaves draw their colours from small palettes: one mesh per colour
        for i, tone in enumerate(np.linspace(0.35, 0.8, 6)):
            self._material(f"building{i}", [tone, tone * 0.95, tone * 0.88])
        for i in range(4):
            self._material(f"leaf{i}", [0.08 + 0.04 * i, 0.3 + 0.05 * i, 0.08 + 0.02 * i])
        mb.box("ground", [100, 0, -0.05], [700, 700, 0.05])
        L = ROAD_HALF_LENGTH_M + 60
        for x in ROUTE_DISTANCES_M.values():
            mb.box("road", [x, 0, 0.01], [4.0, L, 0.01])
            for y in np.arange(-L, L, 9.0):  # dashed centre line
                mb.box("paint", [x, y, 0.025], [0.08, 1.5, 0.005])
            for side in (-3.8, 3.8):  # edge lines
                mb.box("paint", [x + side, 0, 0.025], [0.06, L, 0.005])
        mb.box("road", [70, -70, 0.012], [70, 3.0, 0.01])  # access road from the mast
        for _ in range(26):  # a skyline beyond the far road
            hz = rng.uniform(5, 30)
            center = [rng.uniform(165, 260), rng.uniform(-260, 260), hz]
            mb.box(f"building{rng.integers(6)}", center, [rng.uniform(6, 16), rng.uniform(6, 16), hz])
        for _ in range(10):  # low blocks between the medium and far roads
            hz = rng.uniform(3, 9)
            center = [rng.uniform(95, 125), rng.choice([-1, 1]) * rng.uniform(60, 200), hz]
            mb.box(f"building{rng.integers(6)}", center, [rng.uniform(5, 9), rng.uniform(5, 12), hz])
        for _ in range(40):  # trees between the roads
            x = rng.choice([rng.uniform(50, 72), rng.uniform(90, 130), rng.uniform(15, 33)])
            y, h = rng.uniform(-180, 180), rng.uniform(3, 7)
            mb.cylinder("bark", [x, y, h / 2], 0.2, h / 2)
            mb.sphere(f"leaf{rng.integers(4)}", [x, y, h + 1.2], rng.uniform(1.6, 2.8))
        for x in (ROUTE_DISTANCES_M["medium"] + 6, ROUTE_DISTANCES_M["far"] + 6):  # utility poles
            for y in np.arange(-165, 166, 30.0):  # offset so none stands right in front of the mast
                mb.cylinder("pole", [x, y, 4.5], 0.12, 4.5)
        for x, y in _LAMPS:  # street lamps along the near and medium roads
            mb.cylinder("pole", [x, y, 3.9], 0.1, 3.9)
            mb.box("pole", [x + 0.8, y, 7.8], [0.9, 0.08, 0.06])
            mb.box("lamp", [x + 1.4, y, 7.7], [0.35, 0.18, 0.05])
        for _ in range(14):  # traffic cones by the roads
            x = rng.choice(list(ROUTE_DISTANCES_M.values())) - 5.5
            mb.box("cone", [x, rng.uniform(-120, 120), 0.35], [0.2, 0.2, 0.35])
        mh = self._camera_spec.mount_height_m
        mx, my = self._camera_spec.mount_xy_m
        mb.cylinder("pole", [mx - 0.6, my, mh / 2], 0.18, mh / 2)  # the mast, just behind the camera
        mb.box("pole", [mx - 0.3, my, mh - 0.2], [0.35, 0.15, 0.1])
        mb.build(self.scene, self._materials)

    def _build_instance(self, name: str) -> _Instance:
        sapien = self._sapien
        model = build_model(name)
        b = self.scene.create_actor_builder()
        body_materials, light_materials = [], []
        fixed = {
            "glass": ([0.05, 0.07, 0.09], 0.1, 0.3),
            "tire": ([0.03, 0.03, 0.03], 0.9, 0.0),
            "rim": ([0.6, 0.6, 0.62], 0.3, 0.8),
            "trim": ([0.78, 0.78, 0.78], 0.5, 0.2),
            "board": ([0.88, 0.86, 0.8], 0.9, 0.0),
            "stake": ([0.4, 0.3, 0.2], 0.9, 0.0),
            "print_dark": ([0.06, 0.06, 0.07], 0.9, 0.0),
        }
        cyl_rot = _quat_x_to_y()
        for part in model.parts:
            if part.role == "body":
                mat = self._material("", [0.5, 0.5, 0.5], roughness=0.35 if not model.is_decoy else 0.9, metallic=0.3 if not model.is_decoy else 0.0)
                body_materials.append(mat)
            elif part.role in ("head", "tail"):
                base = [0.9, 0.9, 0.85] if part.role == "head" else [0.6, 0.05, 0.05]
                mat = self._material("", base, roughness=0.2)
                light_materials.append((mat, part.role))
            else:
                color, rough, metal = fixed[part.role]
                mat = self._material("", color, roughness=rough, metallic=metal)
            if part.shape == "box":
                b.add_box_visual(sapien.Pose(part.pos), part.size, mat)
            else:
                r, half = part.size
                b.add_cylinder_visual(sapien.Pose(part.pos, cyl_rot), r, half, mat)
        entity = b.build_kinematic(name=name)
        entity.set_pose(sapien.Pose(_HIDDEN))
        hx, hy = model.length / 2, model.width / 2
        corners = np.array([[sx * hx, sy * hy, z] for sx in (-1, 1) for sy in (-1, 1) for z in (0.0, model.height)])
        return _Instance(model, entity, body_materials, light_materials, entity.per_scene_id, corners)

    # --- per episode ---------------------------------------------------------
    def initialize(self, spec: ScenarioSpec) -> Frame:
        """Lay out a scenario and return its first frame."""
        if self.scene is None:
            self.build()
        self.spec = spec
        rng = np.random.default_rng(spec.seed)
        self._rng = rng
        self.time_s = 0.0
        self.frame_index = 0
        cam = spec.camera
        if (cam.width, cam.height) != self._cam_size:
            self._make_camera(cam)
        self.ptz = PTZCamera(cam)
        for insts in self._instances.values():
            for inst in insts:
                inst.entity.set_pose(self._sapien.Pose(_HIDDEN))
        self._active: list[tuple[_Instance, Route, bool]] = []
        target = self._instances[spec.vehicle_type][0]
        for m in target.body_materials:
            m.set_base_color([*spec.vehicle_color, 1.0])
        self._route = route_for(spec)
        self._active.append((target, self._route, True))
        used: dict[str, int] = {}
        for d in spec.decoys:
            k = used.get(d.kind, 0)
            if k >= _DECOY_POOL:
                raise ValueError(f"decoys: at most {_DECOY_POOL} decoys of kind {d.kind!r} per scenario")
            used[d.kind] = k + 1
            inst = self._instances[d.kind][k]
            col = np.clip(np.array([0.7, 0.12, 0.1]) + rng.normal(0, 0.08, 3), 0, 1)
            for m in inst.body_materials:
                m.set_base_color([*col, 1.0])
            self._active.append((inst, Route([[ROUTE_DISTANCES_M[d.route] + 1.8, d.along_m]]), False))
        wet = spec.weather.wetness / 100.0
        self._materials["road"].set_base_color([0.11 * (1 - 0.4 * wet), 0.11 * (1 - 0.4 * wet), 0.12 * (1 - 0.35 * wet), 1])
        self._materials["road"].set_roughness(0.7 - 0.55 * wet)
        self._materials["ground"].set_base_color([0.24 * (1 - 0.3 * wet), 0.33 * (1 - 0.3 * wet), 0.16, 1])
        if spec.weather.precipitation_kind == "snow" and spec.weather.precipitation > 0:
            self._materials["ground"].set_base_color([0.8, 0.82, 0.85, 1])
        self._place_objects()
        # aim: either as given or at the target with a seeded offset
        tx, ty, _ = self._route.pose(0.0)
        pan0, tilt0 = look_at_angles(self.ptz.position(), [tx, ty, 0.8])
        hfov = math.degrees(2 * math.atan(math.tan(math.radians(cam.base_hfov_deg) / 2) / spec.initial_zoom))
        vfov = hfov * cam.height / cam.width
        off = spec.aim_offset_frac
        pan = spec.initial_pan_deg if spec.initial_pan_deg is not None else pan0 + rng.uniform(-off, off) * hfov / 2
        tilt = spec.initial_tilt_deg if spec.initial_tilt_deg is not None else tilt0 + rng.uniform(-off, off) * vfov / 2
        self.ptz.reset(pan, tilt, spec.initial_zoom)
        return self.render()

    @property
    def hour(self) -> float:
        assert self.spec is not None
        return (self.spec.hour + self.spec.time_flow * self.time_s / 3600.0) % 24.0

    def _place_objects(self) -> None:
        sapien = self._sapien
        for inst, route, _ in self._active:
            x, y, yaw = route.pose(self.time_s)
            q = _quat_yaw(yaw)
            inst.entity.set_pose(sapien.Pose([x, y, 0.0], q))
            inst.pose_xyyaw = (x, y, yaw)

    def target_position(self) -> np.ndarray:
        """World position (x, y, z) of the target vehicle's centre."""
        inst, _, _ = self._active[0]
        x, y, _ = inst.pose_xyyaw
        return np.array([x, y, inst.model.height / 2])

    def step(self, command: PTZCommand | int) -> float:
        """Run a PTZ command for ``T_base / Z`` simulated seconds while vehicles move; returns the duration."""
        dt = self.ptz.action_duration()
        self.ptz.apply(command, dt)
        self.time_s += dt
        self._place_objects()
        return dt

    # --- rendering -----------------------------------------------------------
    def _apply_lighting(self) -> Lighting:
        assert self.spec is not None
        light = lighting_for(self.hour, self.spec.weather)
        self.scene.set_ambient_light(light.ambient.tolist())
        self._sun.set_color(light.sun_color.tolist())
        d = light.sun_dir if light.sun_altitude_deg > 0 else np.array([0.0, 0.0, -1.0])
        self._sun.entity.set_pose(self._sapien.Pose([0, 0, 0], _quat_from_dir(d)))
        n = light.night
        # lights stay enabled at zero colour by day: toggling enable()/disable() between
        # frames crashes SAPIEN 3.0.3's renderer after a few dozen switches
        for lamp in self._lamp_lights:
            lamp.set_color([60.0 * n, 52.0 * n, 38.0 * n])
        self._lamp_material.set_emission([1.0, 0.9, 0.7, 3.0 * n])
        target, _, _ = self._active[0]
        x, y, yaw = target.pose_xyyaw
        heads = target.model.headlights
        for spot, local in zip(self._head_lights, heads[:2]):
            c, s = math.cos(yaw), math.sin(yaw)
            p = np.array([x + c * local[0] - s * local[1], y + s * local[0] + c * local[1], local[2]])
            spot.entity.set_pose(self._sapien.Pose(p, _quat_from_dir(np.array([c, s, -0.08]))))
            spot.set_color([40.0 * n, 38.0 * n, 32.0 * n])
        for inst, _, is_target in self._active:
            for mat, role in inst.light_materials:
                glow = n if is_target else 0.0
                mat.set_emission([1.0, 0.95, 0.85, 6.0 * glow] if role == "head" else [1.0, 0.05, 0.02, 4.0 * glow])
        return light

    def render(self) -> Frame:
        """Render the current view with ground truth for every vehicle and decoy in it."""
        assert self.spec is not None, "call initialize() first"
        cam, ptz = self._cam, self.ptz
        cam.entity.set_pose(self._sapien.Pose(ptz.position(), ptz.quaternion_wxyz()))
        cam.set_fovy(ptz.vfov_rad(), compute_x=True)
        light = self._apply_lighting()
        self.scene.update_render()
        cam.take_picture()
        rgb = cam.get_picture("Color")[..., :3]
        seg = cam.get_picture("Segmentation")[..., 1]
        weather = self.spec.weather
        depth = -cam.get_picture("Position")[..., 2] if weather.fog_density > 0 else None
        h, w = seg.shape
        fy = (h / 2) / math.tan(ptz.vfov_rad() / 2)
        elev = math.radians(ptz.state.tilt_deg) + np.arctan((h / 2 - np.arange(h) - 0.5) / fy)
        prng = np.random.default_rng([self.spec.seed, self.frame_index])
        out = composite_weather(rgb, seg == 0, depth, elev, light, weather, prng)
        self.frame_index += 1
        frame = Frame((out * 255 + 0.5).astype(np.uint8), [], self.time_s, self.hour)
        frame.objects = self._ground_truth(seg)
        return frame

    def _ground_truth(self, seg: np.ndarray) -> list[GroundTruth]:
        h, w = seg.shape
        k = fog_coefficient(self.spec.weather)
        found = []
        for inst, _, is_target in self._active:
            x, y, yaw = inst.pose_xyyaw
            c, s = math.cos(yaw), math.sin(yaw)
            rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
            world_corners = inst.corners @ rot.T + np.array([x, y, 0.0])
            uv = self.ptz.project(world_corners)
            if np.isnan(uv).any():
                continue
            full = (uv[:, 0].max() - uv[:, 0].min()) * (uv[:, 1].max() - uv[:, 1].min())
            cu = np.clip(uv[:, 0], 0, w)
            cv = np.clip(uv[:, 1], 0, h)
            inside = (cu.max() - cu.min()) * (cv.max() - cv.min())
            ys, xs = np.nonzero(seg == inst.seg_id)
            if len(xs) == 0:
                continue
            box = (float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1))
            dist = float(np.linalg.norm(np.array([x, y, 0.8]) - self.ptz.position()))
            found.append(
                GroundTruth(
                    name=inst.model.name,
                    cls="decoy" if inst.model.is_decoy else "vehicle",
                    box=box,
                    visible_fraction=float(inside / full) if full > 0 else 0.0,
                    pixels=int(len(xs)),
                    distance_m=dist,
                    is_target=is_target,
                    transmittance=float(np.exp(-k * max(dist - self.spec.weather.fog_distance_m, 0.0))),
                )
            )
        return found

    def close(self) -> None:
        self.scene = None


def _quat_yaw(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def _quat_x_to_y() -> list[float]:
    return [math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]


def _quat_from_dir(d: np.ndarray) -> list[float]:
    """Quaternion (wxyz) turning +x onto direction d."""
    d = np.asarray(d, float) / np.linalg.norm(d)
    yaw = math.atan2(d[1], d[0])
    pitch = -math.asin(np.clip(d[2], -1, 1))
    x, y, z, w = Rotation.from_euler("ZY", [yaw, pitch]).as_quat()
    return [w, x, y, z]
