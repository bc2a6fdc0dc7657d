"""Env and training throughput, and where an env step's time goes.

:func:`profile_env_step` splits one step into its stages and measures, in
the same run, the floors it is judged against: a plain SAPIEN scene's frame
at the same resolution (each shader in a fresh process, since SAPIEN's
shader choice is process-wide) and the detector alone on one of the env's
frames. Machines here differ by 1.5x from one to the next, so only ratios
within one run are compared.
"""

from __future__ import annotations

import multiprocessing as mp
import time
from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "env_steps_per_second",
    "vec_env_steps_per_second",
    "train_steps_per_second",
    "plain_scene_frame_ms",
    "StepProfile",
    "profile_env_step",
]


def env_steps_per_second(detector: str = "yolov8n-onnx", steps: int = 200, seed: int = 0) -> float:
    from .env import PTZEnv

    env = PTZEnv(detector=detector)
    env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    for _ in range(5):
        env.step(int(rng.integers(7)))
    t = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(int(rng.integers(7)))
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t)


def vec_env_steps_per_second(n_envs: int, detector: str = "yolov8n-onnx", steps: int = 200) -> float:
    from .train import DQNConfig, make_vec_env

    venv = make_vec_env(DQNConfig(n_envs=n_envs, detector=detector))
    venv.reset()
    rng = np.random.default_rng(0)
    for _ in range(5):
        venv.step(rng.integers(7, size=n_envs))
    t = time.perf_counter()
    for _ in range(steps // n_envs):
        venv.step(rng.integers(7, size=n_envs))
    rate = (steps // n_envs) * n_envs / (time.perf_counter() - t)
    venv.close()
    return rate


def train_steps_per_second(steps: int = 1500, detector: str = "yolov8n-onnx") -> float:
    import tempfile

    from .train import DQNConfig, train

    with tempfile.TemporaryDirectory() as d:
        cfg = DQNConfig(total_timesteps=steps, learning_starts=200, detector=detector, eval_every=0, checkpoint_every=10**9, out=d)
        t = time.perf_counter()
        train(cfg, progress=False)
        return steps / (time.perf_counter() - t)


# --- the floors ----------------------------------------------------------------------
def _plain_scene_worker(shader: str, frames: int, width: int, height: int, queue) -> None:
    import os

    os.environ.setdefault("XDG_RUNTIME_DIR", "/tmp/xdg-runtime")
    os.makedirs(os.environ["XDG_RUNTIME_DIR"], exist_ok=True)
    import sapien

    if shader != "default":
        sapien.render.set_camera_shader_dir(shader)
    scene = sapien.Scene()
    scene.set_ambient_light([0.4, 0.4, 0.4])
    scene.add_directional_light([0.3, 0.3, -1.0], [1.0, 1.0, 1.0], shadow=False)
    rng = np.random.default_rng(0)
    b = scene.create_actor_builder()
    b.add_box_visual(sapien.Pose([60, 0, -0.05]), [200, 200, 0.05], sapien.render.RenderMaterial(base_color=[0.3, 0.3, 0.3, 1]))
    for _ in range(40):
        mat = sapien.render.RenderMaterial(base_color=[*rng.uniform(0.2, 0.9, 3), 1.0])
        b.add_box_visual(sapien.Pose([rng.uniform(20, 150), rng.uniform(-40, 40), 1.0]), list(rng.uniform(0.5, 3, 3)), mat)
    b.build_static(name="boxes")
    cam = scene.add_camera("cam", width, height, 1.0, 0.3, 3000.0)
    cam.entity.set_pose(sapien.Pose([0, 0, 8], [0.9962, 0, 0.0872, 0]))  # 10 degrees down
    cam.set_fovy(np.deg2rad(11.3), compute_x=True)

    def frame():
        scene.update_render()
        cam.take_picture()
        return cam.get_picture("Color")

    for _ in range(5):
        frame()
    t = time.perf_counter()
    for _ in range(frames):
        frame()
    queue.put((time.perf_counter() - t) / frames * 1000)


def plain_scene_frame_ms(shader: str = "default", frames: int = 100, width: int = 320, height: int = 240) -> float:
    """ms per frame of a plain SAPIEN scene (40 boxes, one sun, colour read back), in a fresh process.

    :param shader: SAPIEN camera shader: ``default`` (deferred) or ``minimal`` (forward, what the world uses).
    """
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_plain_scene_worker, args=(shader, frames, width, height, q))
    p.start()
    try:
        return float(q.get(timeout=600))
    finally:
        p.join()


# --- one env step, stage by stage ------------------------------------------------------
def _timed(fn):
    """``fn`` wrapped to add its wall time to a one-element list, and that list."""
    spent = [0.0]

    def wrapper(*args):
        t = time.perf_counter()
        out = fn(*args)
        spent[0] += time.perf_counter() - t
        return out

    return wrapper, spent


@dataclass
class StepProfile:
    """Milliseconds per env step by stage, and the floors measured in the same run."""

    stages_ms: dict[str, float] = field(default_factory=dict)
    step_ms: float = 0.0
    detector_alone_ms: float = 0.0
    plain_frame_ms: dict[str, float] = field(default_factory=dict)  # shader -> ms
    frame_ms: dict[str, float] = field(default_factory=dict)  # condition -> ms of World.render
    steps: int = 0

    def floor_ms(self, shader: str = "default") -> float:
        return self.plain_frame_ms[shader] + self.detector_alone_ms

    def ratio(self, shader: str = "default") -> float:
        """One env step over (plain frame + detector): the target is at most 1.3."""
        return self.step_ms / self.floor_ms(shader)


def profile_env_step(detector: str = "yolov8n-onnx", steps: int = 300, seed: int = 0, floors: bool = True) -> StepProfile:
    """Time ``steps`` random-action env steps stage by stage, the world's frames per condition, and the floors.

    :param detector: registry name of the detector in the loop.
    :param floors: also measure the plain-scene frames (two extra processes, ~20 s).
    """
    from scenes.spec import ScenarioSpec, WeatherSpec

    from .env import PTZEnv

    env = PTZEnv(detector=detector)
    world = env.world
    det = env.detector
    detect, world_step = det.detect, world.step
    det.detect, det_time = _timed(detect)
    world.step, step_time = _timed(world_step)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    for _ in range(10):
        env.step(int(rng.integers(7)))
    world.reset_timings()
    det_time[0] = step_time[0] = 0.0
    t0 = time.perf_counter()
    n = 0
    while n < steps:
        _, _, term, trunc, _ = env.step(int(rng.integers(7)))
        n += 1
        if term or trunc:
            # resets are rare in training (256 steps an episode); keep them out of the step figure
            pause = time.perf_counter()
            env.reset()
            t0 += time.perf_counter() - pause
            world.timings["frames"] -= 1
    total = time.perf_counter() - t0
    det.detect, world.step = detect, world_step
    tm = world.timings
    prof = StepProfile(steps=n, step_ms=total / n * 1000)
    prof.stages_ms["PTZ + vehicles (world.step)"] = step_time[0] / n * 1000
    for stage in ("scene_setup", "render", "readback", "composite", "ground_truth"):
        prof.stages_ms[stage] = tm[stage] / n * 1000
    prof.stages_ms["detector"] = det_time[0] / n * 1000
    prof.stages_ms["env Python (state, reward, info)"] = prof.step_ms - sum(prof.stages_ms.values())
    frame = env.frame.rgb
    for _ in range(5):
        detect(frame)
    t = time.perf_counter()
    for _ in range(50):
        detect(frame)
    prof.detector_alone_ms = (time.perf_counter() - t) / 50 * 1000
    cases = {
        "day": ScenarioSpec(hour=12.0, route="medium"),
        "night": ScenarioSpec(hour=22.0, route="medium"),
        "fog": ScenarioSpec.with_weather("fog", hour=12.0, route="medium"),
        "snow": ScenarioSpec(hour=12.0, route="medium", weather=WeatherSpec.preset("snow"), weather_name="snow"),
    }
    for name, spec in cases.items():
        world.initialize(spec)
        for _ in range(3):
            world.render()
        t = time.perf_counter()
        for _ in range(40):
            world.render()
        prof.frame_ms[name] = (time.perf_counter() - t) / 40 * 1000
    if floors:
        for shader in ("default", "minimal"):
            prof.plain_frame_ms[shader] = plain_scene_frame_ms(shader)
    return prof
