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
import time
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from .atmosphere import Lighting, composite_weather, fog_coefficient, lighting_for
from .static_world import LAMP_POSITIONS as _LAMPS, build_static_world
from .camera import PTZCamera, PTZCommand, PTZState, look_at_angles
from .routes import ROAD_HALF_LENGTH_M, Route, route_for
from .sensor import apply_sensor
from .shadows import contact_shadow_mask, ground_shade, ground_shadow_mask, hull_vertices, model_to_world
from .sky import sky_faces
from .spec import DECOY_TYPES, ROUTE_DISTANCES_M, VEHICLE_TYPES, CameraSpec, ScenarioSpec, car_paint
from .vehicles import Model, build_model
from .errors import UserError

__all__ = ["World", "WorldState", "Frame", "GroundTruth", "initial_aim", "side_fill", "RenderDeviceError", "render_device_summary"]

#: where World.render's time goes (see World.timings): scene set-up and lights in Python,
#: SAPIEN's render, reading the pictures back, the sky/weather/sensor composite, ground truth
_RENDER_STAGES = ("scene_setup", "render", "readback", "composite", "ground_truth")
_AMBIENT_WITH_SKY = 0.55  # share of the flat ambient light kept beside the sky's image-based light
_LAMP_LIGHT_POOL = 3  # point lights that follow the view at night (see World._lamps_in_view)
_HIDDEN = np.array([0.0, 0.0, -500.0])  # where unused models wait, far below the ground
_DECOY_POOL = 2  # instances of each decoy kind


class RenderDeviceError(UserError, RuntimeError):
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
    visible_fraction: float
    """share of the object the camera sees: visible pixels over its projected convex outline's area times
    the share of that outline its silhouette fills (:func:`side_fill`); lower when occluded or cut by the
    frame edge, and about 1 (0.95-1) in full view"""
    pixels: int
    distance_m: float
    is_target: bool
    transmittance: float = 1.0  # share of the object's light that gets through the fog


def initial_aim(spec: ScenarioSpec, route: Route, ptz: PTZCamera, rng: np.random.Generator) -> tuple[float, float]:
    """Where the camera starts: pan and tilt as the scenario gives them, or at the target with a seeded offset.

    :param rng: the episode's layout generator (``default_rng(spec.seed)`` after the decoys' paint).
    """
    cam = spec.camera
    tx, ty, _ = route.pose(0.0)
    pan0, tilt0 = look_at_angles(ptz.position(), [tx, ty, 0.8])
    hfov = cam.hfov_deg(spec.initial_zoom)
    vfov = hfov * cam.height / cam.width
    off = spec.aim_offset_frac
    pan = spec.initial_pan_deg if spec.initial_pan_deg is not None else pan0 + rng.uniform(-off, off) * hfov / 2
    tilt = spec.initial_tilt_deg if spec.initial_tilt_deg is not None else tilt0 + rng.uniform(-off, off) * vfov / 2
    return pan, tilt


@dataclass
class Frame:
    rgb: np.ndarray  # (H, W, 3) uint8
    objects: list[GroundTruth] = field(default_factory=list)
    time_s: float = 0.0
    hour: float = 12.0

    @property
    def target(self) -> GroundTruth | None:
        return next((o for o in self.objects if o.is_target), None)



def side_fill(meshes: dict, px_per_m: float = 100.0) -> float:
    """The share of a model's convex outline that its silhouette fills, seen from the side.

    A car seen from the mast is seen from about the side, and its silhouette fills 0.7-0.9 of
    its convex outline (a pickup's open bed least); :class:`GroundTruth` divides by this so that a
    vehicle in full view counts as fully visible. Rasterised once per model, orthographically.

    :param meshes: the model's ``{role: (vertices, normals, uvs, triangles)}`` (:meth:`Model.meshes`).
    :param px_per_m: raster resolution.
    """
    verts, tris, offset = [], [], 0
    for v, _, _, t in meshes.values():
        verts.append(np.asarray(v, float)[:, [0, 2]])  # along the length and up: the side view
        tris.append(np.asarray(t) + offset)
        offset += len(v)
    pts = np.concatenate(verts)
    pts = (pts - pts.min(axis=0)) * px_per_m
    w, h = (pts.max(axis=0) + 2).astype(int)
    mask = np.zeros((h, w), np.uint8)
    for tri in np.round(pts[np.concatenate(tris)] * 16).astype(np.int32):  # 4 bits of sub-pixel precision
        cv2.fillConvexPoly(mask, tri, 1, cv2.LINE_8, 4)
    return float(np.count_nonzero(mask) / cv2.contourArea(cv2.convexHull(pts.astype(np.float32))))

@dataclass
class _Instance:
    model: Model
    entity: object
    body_materials: list
    light_materials: list  # (material, role)
    seg_id: int
    render_body: object = None  # disabled while the model is not in the scenario: not drawn at all
    hull: np.ndarray | None = None  # model-frame convex-hull vertices: its sun shadow and its outline in view
    hull_fill: float = 1.0  # share of its convex outline its silhouette fills, seen from the side

    def show(self, visible: bool) -> None:
        if visible != self.render_body.is_enabled:
            self.render_body.enable() if visible else self.render_body.disable()


@dataclass
class WorldState:
    """One moment of an episode (see :meth:`World.snapshot`)."""

    layout_id: int
    spec: ScenarioSpec
    time_s: float
    frame_index: int
    ptz: PTZState


class World:
    """One SAPIEN scene reconfigured per scenario.

    :param camera: initial camera spec (resolution may change in ``initialize``).
    :param layout_seed: seed for the static clutter (buildings, trees), fixed per world.
    :param quality: ``fast``: sun shadows drawn in image space on the flat ground (cheap on a
        CPU renderer); ``high``: a real shadow map for the sun, following the view (what a GPU
        affords); ``auto``: ``high`` where SAPIEN renders on a GPU, else ``fast``.
    """

    def __init__(self, camera: CameraSpec | None = None, layout_seed: int = 0, quality: str = "auto"):
        if quality not in ("auto", "fast", "high"):
            raise ValueError(f"quality: {quality!r} is not one of 'auto', 'fast', 'high'")
        self._camera_spec = camera or CameraSpec()
        self._layout_seed = layout_seed
        self._quality = quality
        self.scene = None
        self.spec: ScenarioSpec | None = None
        self.time_s = 0.0
        self.frame_index = 0
        self.layout_id = 0  # changes whenever a scenario is laid out
        self.reset_timings()

    _layouts = 0  # layout ids are unique across every world of the process

    # --- build once --------------------------------------------------------
    def build(self) -> "World":
        os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp/xdg-runtime")
        os.makedirs(os.environ["XDG_RUNTIME_DIR"], exist_ok=True)
        import sapien

        self._sapien = sapien
        # SAPIEN's forward "minimal" shader: one colour pass and one position+segmentation
        # target, 2-3x cheaper on lavapipe than the deferred default with its eight G-buffers.
        # It must be chosen before the first camera exists and applies process-wide.
        sapien.render.set_camera_shader_dir("minimal")
        try:
            self.scene = sapien.Scene()
        except RuntimeError as e:  # "failed to find a rendering device"
            raise RenderDeviceError(
                f"SAPIEN could not start a renderer: {e}. Without a GPU SAPIEN needs Mesa's lavapipe 24.3 or "
                "newer (run the README's set-up, which installs mesa-vulkan-drivers from bookworm-backports); "
                "`harness doctor` prints the details."
            ) from e
        rng = np.random.default_rng(self._layout_seed)
        self._build_static(rng)
        self._instances: dict[str, list[_Instance]] = {}
        for name in VEHICLE_TYPES:
            self._instances[name] = [self._build_instance(name)]
        for name in DECOY_TYPES:
            self._instances[name] = [self._build_instance(name) for _ in range(_DECOY_POOL)]
        if self._quality == "auto":
            self._quality = "fast" if "llvmpipe" in render_device_summary().lower() else "high"
        # "high": the sun's shadow map is re-centred on the view every frame (see _apply_lighting)
        self._sun = self.scene.add_directional_light(
            [0.3, 0.3, -1.0], [1.0, 1.0, 1.0], shadow=self.quality == "high", shadow_near=-400.0, shadow_far=400.0,
            shadow_map_size=4096,
        )
        # street lamps and headlights exist only while they shine (see _set_night_lights):
        # a light costs every pixel its loop iteration even at zero colour
        self._lamp_lights: list = []
        self._head_lights: list = []
        self._sky_maps: dict = {}  # lighting key -> RenderCubemap, built on first use
        self._sky_key = None
        self._make_camera(self._camera_spec)
        self.ptz = PTZCamera(self._camera_spec)
        return self

    def _material(self, color, roughness=0.8, metallic=0.0):
        return self._sapien.render.RenderMaterial(base_color=[*color, 1.0], roughness=roughness, metallic=metallic)

    def _make_camera(self, spec: CameraSpec) -> None:
        if getattr(self, "_cam", None) is not None:
            self.scene.remove_camera(self._cam)
        self._cam = self.scene.add_camera("ptz", spec.width, spec.height, 1.0, 1.0, 3000.0)  # near 1 m: depth precision at 140 m
        self._cam_size = (spec.width, spec.height)

    def _build_static(self, rng: np.random.Generator) -> None:
        """The ground, roads, buildings, trees, poles, lamps and the mast (see :mod:`scenes.static_world`)."""
        static = build_static_world(self.scene, rng, self._camera_spec)
        self._lamp_material = static.materials["lamp"]
        self._static = static

    @property
    def trees(self) -> np.ndarray:
        """(K, 2) ground positions (x, y) of the trees' trunks; builds the world if it is not built yet."""
        if self.scene is None:
            self.build()
        return self._static.trees

    def _build_instance(self, name: str) -> _Instance:
        sapien = self._sapien
        model = build_model(name)
        decoy = model.is_decoy
        # (colour, roughness, metallic); "body" and the lamps get their own materials below
        fixed = {
            "glass": ([0.02, 0.025, 0.03], 0.08, 0.0),
            "tire": ([0.025, 0.025, 0.025], 0.85, 0.0),
            "rim": ([0.62, 0.63, 0.65], 0.3, 0.75),
            "trim": ([0.78, 0.78, 0.78], 0.45, 0.2),
            "board": ([0.88, 0.86, 0.8], 0.9, 0.0),
            "stake": ([0.4, 0.3, 0.2], 0.9, 0.0),
            "print_dark": ([0.05, 0.05, 0.055], 0.75, 0.0),
        }
        body_materials, light_materials = [], []
        # one triangle mesh (one draw call) per role; SAPIEN culls back faces, the meshes wind outwards
        render_body = sapien.render.RenderBodyComponent()
        meshes = model.meshes()
        for role, (v, n, uv, t) in meshes.items():
            if role == "body":
                # car paint: a clear-coated, slightly metallic finish; the decoys are matte paint on wood
                mat = self._material([0.5, 0.5, 0.5], roughness=0.9 if decoy else 0.28, metallic=0.0 if decoy else 0.3)
                body_materials.append(mat)
            elif role in ("head", "tail"):
                base = [0.9, 0.9, 0.85] if role == "head" else [0.6, 0.05, 0.05]
                mat = self._material(base, roughness=0.15)
                light_materials.append((mat, role))
            else:
                color, rough, metal = fixed[role]
                mat = self._material(color, roughness=rough, metallic=metal)
            render_body.attach(sapien.render.RenderShapeTriangleMesh(v, t, n, uv, mat))
        entity = sapien.Entity()
        entity.set_name(name)
        entity.add_component(render_body)
        self.scene.add_entity(entity)
        entity.set_pose(sapien.Pose(_HIDDEN))
        hull = hull_vertices(np.concatenate([m[0] for m in meshes.values()]))
        inst = _Instance(model, entity, body_materials, light_materials, entity.per_scene_id, render_body, hull,
                         side_fill(meshes))
        inst.show(False)
        return inst

    # --- per episode ---------------------------------------------------------
    def initialize(self, spec: ScenarioSpec) -> Frame:
        """Lay out a scenario and return its first frame."""
        self._lay_out(spec)
        return self.render()

    def snapshot(self) -> "WorldState":
        """Everything :meth:`restore` needs to put this moment of the episode back."""
        st = self.ptz.state
        return WorldState(self.layout_id, self.spec, self.time_s, self.frame_index, PTZState(st.pan_deg, st.tilt_deg, st.zoom))

    def restore(self, state: "WorldState") -> None:
        """Put an episode back as :meth:`snapshot` saw it, if another user re-laid the world out since.

        Several envs in one process share one world (building it costs seconds); an env
        restores its episode before it steps, so that, say, an evaluation env's episode
        does not run on under a training episode in progress.
        """
        if state.layout_id == self.layout_id:
            return
        self._lay_out(state.spec)
        self.time_s, self.frame_index = state.time_s, state.frame_index
        p = state.ptz
        self.ptz.state = PTZState(p.pan_deg, p.tilt_deg, p.zoom)
        self._place_objects()
        self.layout_id = state.layout_id = self._next_layout_id()

    def _next_layout_id(self) -> int:
        World._layouts += 1
        return World._layouts

    def _lay_out(self, spec: ScenarioSpec) -> None:
        if self.scene is None:
            self.build()
        self.layout_id = self._next_layout_id()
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
                inst.show(False)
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
            paint = car_paint(rng)
            for m in inst.body_materials:
                m.set_base_color([*paint, 1.0])
            self._active.append((inst, Route([[ROUTE_DISTANCES_M[d.route] + 1.8, d.along_m]]), False))
        snow = spec.weather.precipitation_kind == "snow" and spec.weather.precipitation > 0
        self._static.set_surface(spec.weather.wetness / 100.0, snow=snow)
        self._place_objects()
        self.ptz.reset(*initial_aim(spec, self._route, self.ptz, rng), spec.initial_zoom)

    @property
    def hour(self) -> float:
        assert self.spec is not None
        return (self.spec.hour + self.spec.time_flow * self.time_s / 3600.0) % 24.0

    def _place_objects(self) -> None:
        sapien = self._sapien
        for inst, route, _ in self._active:
            inst.show(True)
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
        self._set_sky(light)
        # the sky map's image-based light now brings part of what the flat ambient term did
        self.scene.set_ambient_light((light.ambient * _AMBIENT_WITH_SKY).tolist())
        self._sun.set_color(light.sun_color.tolist())
        d = light.sun_dir if light.sun_altitude_deg > 0 else np.array([0.0, 0.0, -1.0])
        centre = [0.0, 0.0, 0.0]
        if self.quality == "high":  # the shadow map covers the view's footprint, not the whole town
            aim, reach = self._view_ground_point()
            self._sun.shadow_half_size = float(np.clip(1.5 * reach * math.tan(self.ptz.hfov_rad() / 2) + 15.0, 20.0, 300.0))
            centre = [float(aim[0]), float(aim[1]), 0.0]
        self._sun.entity.set_pose(self._sapien.Pose(centre, _quat_from_dir(d)))
        n = light.night
        self._static.set_night(n)
        self._set_night_lights(n > 0.0)
        if self._lamp_lights:
            for lamp, (x, y) in zip(self._lamp_lights, self._lamps_in_view()):
                lamp.entity.set_pose(self._sapien.Pose([x, y, 7.5]))
                lamp.set_color([60.0 * n, 52.0 * n, 38.0 * n])
        self._lamp_material.set_emission(_glow([1.0, 0.9, 0.7], 3.0 * n))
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
                mat.set_emission(_glow([1.0, 0.95, 0.85], 6.0 * glow) if role == "head" else _glow([1.0, 0.05, 0.02], 4.0 * glow))
        return light

    def _set_sky(self, light: Lighting) -> None:
        """Use the sky cubemap of this lighting for image-based light (cached: a few per episode)."""
        key = tuple(np.round(np.concatenate([light.sky_zenith, light.sky_horizon]), 2))
        if key == self._sky_key:
            return
        cubemap = self._sky_maps.get(key)
        if cubemap is None:
            import tempfile

            import cv2

            folder = getattr(self, "_sky_dir", None) or tempfile.mkdtemp(prefix="ptz-sky-")
            self._sky_dir = folder
            # SAPIEN caches textures by file name: every map gets its own files
            paths = []
            for face, img in sky_faces(light).items():
                path = os.path.join(folder, f"{len(self._sky_maps)}_{face}.png")
                cv2.imwrite(path, img[..., ::-1])
                paths.append(path)
            cubemap = self._sky_maps[key] = self._sapien.render.RenderCubemap(*paths)
        self.scene.set_environment_map(cubemap)
        self._sky_key = key

    def _set_night_lights(self, on: bool) -> None:
        """Add the lamp-light pool and the target's headlights at dusk, remove them at dawn."""
        if on == bool(self._lamp_lights):
            return
        scene = self.scene
        if on:
            self._lamp_lights = [scene.add_point_light([0, 0, -400], [0, 0, 0]) for _ in range(_LAMP_LIGHT_POOL)]
            self._head_lights = [
                scene.add_spot_light([0, 0, -400], [1, 0, 0], math.radians(20), math.radians(35), [0, 0, 0])
                for _ in range(2)
            ]
        else:
            for light in self._lamp_lights + self._head_lights:
                scene.remove_light(light)
            self._lamp_lights, self._head_lights = [], []

    @property
    def quality(self) -> str:
        """``fast`` or ``high`` (see the class docstring); ``auto`` is resolved by :meth:`build`."""
        return self._quality

    def _view_ground_point(self) -> tuple[np.ndarray, float]:
        """Where the view's axis meets the ground (x, y), at most 300 m out, and its distance."""
        st = self.ptz.state
        eye = self.ptz.position()
        down = math.tan(math.radians(-st.tilt_deg)) if st.tilt_deg < -0.5 else 0.0
        reach = min(eye[2] / down, 300.0) if down > 0 else 300.0
        pan = math.radians(st.pan_deg)
        return eye[:2] + reach * np.array([math.cos(pan), math.sin(pan)]), reach

    def _lamps_in_view(self) -> np.ndarray:
        """The street lamps nearest the point where the view's axis meets the ground, nearest first.

        Every light costs every pixel its loop iteration in the shader, so only the few
        lamps whose light can reach the (narrow) view are lit; every lamp head still glows.
        """
        aim, _ = self._view_ground_point()
        lamps = np.asarray(_LAMPS)
        order = np.argsort(np.linalg.norm(lamps - aim, axis=1), kind="stable")
        return lamps[order[: len(self._lamp_lights)]]

    def render(self) -> Frame:
        """Render the current view with ground truth for every vehicle and decoy in it."""
        assert self.spec is not None, "call initialize() first"
        clock = time.perf_counter
        t0 = clock()
        cam, ptz = self._cam, self.ptz
        cam.entity.set_pose(self._sapien.Pose(ptz.position(), ptz.quaternion_wxyz()))
        cam.set_fovy(ptz.vfov_rad(), compute_x=True)
        light = self._apply_lighting()
        t1 = clock()
        self.scene.update_render()
        cam.take_picture()
        t2 = clock()
        rgb = cam.get_picture("Color")  # float RGBA
        # one int32 target: camera-space position in millimetres (xyz) and the entity id (w)
        pos_seg = cam.get_picture("PositionSegmentation")
        seg = pos_seg[..., 3]
        weather = self.spec.weather
        depth = pos_seg[..., 2] * -1e-3 if weather.fog_density > 0 else None
        t3 = clock()
        h, w = seg.shape
        fy = (h / 2) / math.tan(ptz.vfov_rad() / 2)
        elev = math.radians(ptz.state.tilt_deg) + np.arctan((h / 2 - np.arange(h) - 0.5) / fy)
        prng = np.random.default_rng([self.spec.seed, self.frame_index])
        # shadows go before the weather, so that fog covers them
        out = composite_weather(rgb, seg == 0, depth, elev, light, weather, prng, shade=self._ground_shade(seg, light))
        sensor = self.spec.camera.sensor
        if sensor.enabled:
            out = apply_sensor(out, sensor, (self.spec.seed, self.frame_index))
        self.frame_index += 1
        frame = Frame(out, [], self.time_s, self.hour)
        t4 = clock()
        frame.objects = self._ground_truth(seg)
        t5 = clock()
        for stage, dt in zip(_RENDER_STAGES, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4)):
            self.timings[stage] += dt
        self.timings["frames"] += 1
        return frame

    def _ground_shade(self, seg: np.ndarray, light: Lighting) -> np.ndarray | None:
        """Sun and contact shadows on the flat ground, as a per-channel factor (see :mod:`scenes.shadows`).

        Exact for flat ground and box- or hull-shaped occluders, at a fraction of a
        shadow map's cost on lavapipe; only ground pixels darken.
        """
        static, ptz = self._static, self.ptz
        sun = None  # quality "high": the renderer's shadow map has it
        if self.quality == "fast":
            hulls = [model_to_world(inst.hull, inst.pose_xyyaw) for inst, _, _ in self._active]
            sun = ground_shadow_mask(static.occluders, light.sun_dir, ptz, seg.shape, spheres=static.canopies, hulls=hulls)
        feet = np.array([[*inst.pose_xyyaw, inst.model.length, inst.model.width] for inst, _, _ in self._active])
        contact = contact_shadow_mask(feet, ptz, seg.shape)
        ground = seg == static.ground_ids[0] if len(static.ground_ids) == 1 else np.isin(seg, static.ground_ids)
        return ground_shade(ground, sun, contact, light, tint=True)

    def reset_timings(self) -> None:
        """Zero :attr:`timings`: seconds spent per render stage since the last reset, and a frame count."""
        self.timings = dict.fromkeys((*_RENDER_STAGES, "frames"), 0.0)

    def _ground_truth(self, seg: np.ndarray) -> list[GroundTruth]:
        k = fog_coefficient(self.spec.weather)
        found = []
        for inst, _, is_target in self._active:
            x, y, _ = inst.pose_xyyaw
            outline = self.ptz.project(model_to_world(inst.hull, inst.pose_xyyaw))
            if np.isnan(outline).any():
                continue
            ys, xs = np.nonzero(seg == inst.seg_id)
            if len(xs) == 0:
                continue
            # What the camera would see of it with nothing in the way and an unbounded frame: its convex
            # outline, as much of it as its silhouette fills; the visible pixels are counted against that
            # (occluders and the frame edge alike).
            full = cv2.contourArea(cv2.convexHull(outline.astype(np.float32))) * inst.hull_fill
            box = (float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1))
            dist = float(np.linalg.norm(np.array([x, y, 0.8]) - self.ptz.position()))
            found.append(
                GroundTruth(
                    name=inst.model.name,
                    cls="decoy" if inst.model.is_decoy else "vehicle",
                    box=box,
                    visible_fraction=min(1.0, len(xs) / full) if full > 0 else 0.0,
                    pixels=int(len(xs)),
                    distance_m=dist,
                    is_target=is_target,
                    transmittance=float(np.exp(-k * max(dist - self.spec.weather.fog_distance_m, 0.0))),
                )
            )
        return found

    def close(self) -> None:
        import shutil

        self.scene = None
        if getattr(self, "_sky_dir", None):
            shutil.rmtree(self._sky_dir, ignore_errors=True)
            self._sky_dir = None


def _glow(rgb, strength: float) -> list[float]:
    """An emission colour for the minimal shader, which adds emission rgb as-is (alpha unused)."""
    return [c * strength for c in rgb] + [1.0]


def _quat_yaw(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def _quat_from_dir(d: np.ndarray) -> list[float]:
    """Quaternion (wxyz) turning +x onto direction d."""
    d = np.asarray(d, float) / np.linalg.norm(d)
    yaw = math.atan2(d[1], d[0])
    pitch = -math.asin(np.clip(d[2], -1, 1))
    x, y, z, w = Rotation.from_euler("ZY", [yaw, pitch]).as_quat()
    return [w, x, y, z]
