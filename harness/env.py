"""The PTZ camera control env (gymnasium).

One SAPIEN world per process is shared by every env instance in it
(:func:`shared_world`): the first frame costs seconds, later resets
milliseconds.
"""

from __future__ import annotations

from typing import Any, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from pydantic import ConfigDict, Field
from pydantic.dataclasses import dataclass as validated_dataclass

from detectors.base import VEHICLE, Detections, Detector
from scenes.camera import PTZCommand
from scenes.routes import aim_away
from scenes.spec import CameraSpec, ScenarioSpec, random_scenario

from .reward import RewardConfig, comprf, completion_bonus

__all__ = ["ScenarioDistribution", "PTZEnv", "PTZExtendedEnv", "extended_observation", "EXTENDED_OBS_DIM", "PTZSearchEnv",
           "PTZTurnedEnv", "turned_observation", "TURNED_OBS_DIM", "PTZSeekEnv", "seek_observation", "SEEK_OBS_DIM",
           "search_observation", "SEARCH_OBS_DIM", "observation_builder", "shared_world",
           "state_from_detections", "ACTION_NAMES"]

ACTION_NAMES = tuple(c.name.lower() for c in PTZCommand)

_WORLD = None


def shared_world():
    """The process's SAPIEN world, built on first use."""
    global _WORLD
    if _WORLD is None:
        from scenes.world import World

        _WORLD = World().build()
    return _WORLD


@validated_dataclass(config=ConfigDict(extra="forbid"))
class ScenarioDistribution:
    """What ``reset`` draws scenarios from when it is not given one.

    Validated when built: an unknown key or a value of the wrong type fails with the key named.
    """

    hours: tuple[float, float] = (0.0, 24.0)
    weathers: tuple[str, ...] = ("clear", "overcast", "fog", "rain", "snow")
    routes: tuple[str, ...] = ("near", "medium", "far", "drive")
    speed_levels: tuple[int, ...] = (1, 2, 3, 4, 5, 6, 7)
    decoy_prob: float = 0.0
    initial_zoom: float = 1.0
    aim_offset_frac: float = 0.5
    """random aim offset as a fraction of half the field of view (0 centres the target)"""
    away_prob: float = Field(0.0, ge=0.0, le=1.0)
    """chance that the camera starts aimed just past the target instead (:func:`scenes.routes.aim_away`:
    the ablation's "target lost" start); 0 draws nothing more, so a distribution without it samples as before"""
    mix: tuple[dict[str, Any], ...] = ()
    """other distributions drawn from instead, each with its probability ``prob`` and any of these fields
    (``[{prob: 0.5, routes: [far], hours: [7, 18]}]``; what a component leaves out is this distribution's);
    the probability left over draws from this one. Empty draws nothing more, so it samples as before"""

    def __post_init__(self) -> None:
        self._components: list[tuple[float, ScenarioDistribution]] = []
        for i, component in enumerate(self.mix):
            if "prob" not in component:
                raise ValueError(f"mix[{i}]: needs a prob (the chance a scene is drawn from it)")
            prob, fields = float(component["prob"]), {k: v for k, v in component.items() if k != "prob"}
            if not 0.0 <= prob <= 1.0:
                raise ValueError(f"mix[{i}].prob: must be in [0, 1], got {prob}")
            if "mix" in fields:
                raise ValueError(f"mix[{i}]: a component cannot have a mix of its own")
            own = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "mix"}
            try:
                self._components.append((prob, ScenarioDistribution(**{**own, **fields})))
            except Exception as e:  # noqa: BLE001 - pydantic's message names the key
                raise ValueError(f"mix[{i}]: {e}") from None
        if sum(p for p, _ in self._components) > 1.0 + 1e-9:
            raise ValueError(f"mix: the probs add up to {sum(p for p, _ in self._components):g}, more than 1")

    def sample(self, rng: np.random.Generator, camera: CameraSpec) -> ScenarioSpec:
        if self._components:
            u, edge = rng.random(), 0.0
            for prob, component in self._components:
                edge += prob
                if u < edge:
                    return component.sample(rng, camera)
        spec = random_scenario(
            rng, hours=self.hours, weathers=self.weathers, routes=self.routes, speed_levels=self.speed_levels,
            decoy_prob=self.decoy_prob, camera=camera, initial_zoom=self.initial_zoom, aim_offset_frac=self.aim_offset_frac,
        )
        if self.away_prob > 0 and rng.random() < self.away_prob:
            spec = aim_away(spec, rng)
        return spec


def state_from_detections(dets: Detections, width: int, height: int, G: float) -> tuple[np.ndarray, float, bool, np.ndarray | None]:
    """The paper's state ``[s_x, s_y, s_a]`` from the highest-confidence vehicle box.

    :returns: state, confidence, whether a vehicle was detected, and its box.
        With nothing detected the state is ``(0, 0, 0)`` and the confidence 0.
    """
    best = dets.best(VEHICLE)
    if best is None:
        return np.zeros(3, np.float32), 0.0, False, None
    box, conf = best
    cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
    s_x = (cx - width / 2) / (width / 2)
    s_y = (cy - height / 2) / (height / 2)
    area = max(box[2] - box[0], 0) * max(box[3] - box[1], 0) / (width * height)
    return np.array([s_x, s_y, G * area], np.float32), conf, True, box


class PTZEnv(gym.Env):
    """Steer a PTZ camera until the detector is sure about the target vehicle.

    ## Description
    A simulated PTZ camera on an 8 m mast overlooks roads at 40, 80 and
    140 m. A vehicle is parked on one of them or drives along the middle
    one; it may be far, small, in the dark or in fog. Each step runs one
    PTZ command for ``T_action = T_base / Z`` simulated seconds (vehicles
    move meanwhile), renders the view and runs a detector from the
    registry. The agent is rewarded for centring the most confident
    vehicle at the expected size and for the detector's confidence
    (COMPRF, :mod:`harness.reward`).

    ## Action Space
    ``Discrete(7)``, the paper's order:

    | Num | Action   | Effect                                   |
    |-----|----------|------------------------------------------|
    | 0   | right    | pan right at the pan speed               |
    | 1   | left     | pan left                                 |
    | 2   | up       | tilt up at the tilt speed                |
    | 3   | down     | tilt down                                |
    | 4   | zoom-in  | zoom in at the zoom speed                |
    | 5   | zoom-out | zoom out                                 |
    | 6   | stay     | hold still (time passes, vehicles move)  |

    ## Observation Space
    ``Box(3,)`` float32 ``[s_x, s_y, s_a]`` of the highest-confidence
    ``vehicle`` detection: ``s_x, s_y`` in [-1, 1] are the box centre's
    offset from the image centre over half the width/height (positive:
    right/below); ``s_a = G * box area / image area`` with ``G = 1 / a_e``,
    so 1 at the expected area. Nothing detected: ``(0, 0, 0)``.

    ## Rewards
    ``r = 0.7 r_pos + 0.3 r_con``, set to 0 below ``r_thres``; plus
    ``300 - s_t`` on the step that ends the episode by success.

    ## Starting State
    A scenario drawn from :class:`ScenarioDistribution` with the env's
    ``np_random`` (or the ``ScenarioSpec`` passed as ``options["scenario"]``);
    the camera aims at the target with a random offset at zoom 1.

    ## Episode End
    Terminated when the confidence stays above 0.9 for 20 consecutive
    actions (success); truncated after 256 actions. ``info["end_reason"]``
    says which; ``info["success"]`` is True on the step that meets the
    success rule (the rule lives here only; everything else reads it).

    ## Arguments
    ``detector`` (registry name or a :class:`Detector`), ``reward``
    (:class:`RewardConfig`), ``camera`` (:class:`CameraSpec`),
    ``scenarios`` (:class:`ScenarioDistribution`), ``render_mode``
    (``"rgb_array"``), ``detector_kwargs`` (e.g. ``{"threads": 1}`` for an
    ONNX detector in one of several worker processes).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        detector: str | Detector = "yolov8n-onnx",
        reward: RewardConfig | dict | None = None,
        camera: CameraSpec | dict | None = None,
        scenarios: ScenarioDistribution | dict | None = None,
        render_mode: Optional[str] = None,
        world: Any = None,
        detector_kwargs: Optional[dict] = None,
    ):
        if isinstance(detector, str):
            from detectors.registry import make_detector

            detector = make_detector(detector, **(detector_kwargs or {}))
        self.detector = detector
        self.reward_cfg = reward if isinstance(reward, RewardConfig) else RewardConfig(**(reward or {}))
        self.camera = camera if isinstance(camera, CameraSpec) else CameraSpec(**(camera or {}))
        self.scenarios = scenarios if isinstance(scenarios, ScenarioDistribution) else ScenarioDistribution(**(scenarios or {}))
        self.render_mode = render_mode
        self._world = world
        G = self.reward_cfg.G
        self.action_space = spaces.Discrete(len(PTZCommand))
        self._state_low = np.array([-1.0, -1.0, 0.0], np.float32)
        self._state_high = np.array([1.0, 1.0, G], np.float32)
        self.observation_space = spaces.Box(low=self._state_low, high=self._state_high, dtype=np.float32)
        self.scenario: ScenarioSpec | None = None
        self.frame = None
        self.detections: Detections | None = None

    @property
    def world(self):
        if self._world is None:
            self._world = shared_world()
        return self._world

    # --- gymnasium API ------------------------------------------------------------
    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        options = options or {}
        spec = options.get("scenario")
        if spec is None:
            spec = self.scenarios.sample(self.np_random, self.camera)
        elif isinstance(spec, dict):
            spec = ScenarioSpec(**spec)
        self.scenario = spec
        self.steps = 0
        self.streak = 0
        self.total_reward = 0.0
        self.steps_undetected = 0
        self.frame = self.world.initialize(spec)
        self._world_state = self.world.snapshot()
        ptz = self.world.ptz.state
        self._start_pan_tilt = (ptz.pan_deg, ptz.tilt_deg)
        obs, info = self._observe()
        return self._obs(obs, None), info

    def step(self, action):
        action = int(action)
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} is not in Discrete(7)")
        # another env in this process may have laid out its own scenario since: put ours back
        self.world.restore(self._world_state)
        self.world.step(action)
        self.frame = self.world.render()
        self._world_state = self.world.snapshot()
        self.steps += 1
        state, info = self._observe()
        cfg = self.reward_cfg
        terms = comprf(*state, info["confidence"], info["detected"], cfg)
        self.streak = self.streak + 1 if info["confidence"] > cfg.success_conf else 0
        terminated = self.streak >= cfg.success_steps
        truncated = not terminated and self.steps >= cfg.max_steps
        reward = terms.reward
        info.update(r_pos=terms.r_pos, r_con=terms.r_con, reward_unclipped=terms.unclipped, reward_clipped=terms.reward, action=action)
        info["success"] = terminated  # the success rule, decided here only
        if terminated:
            bonus = completion_bonus(self.steps, cfg)
            reward += bonus
            info["r_complete"] = bonus
            info["end_reason"] = "success"
        elif truncated:
            info["r_complete"] = 0.0
            info["end_reason"] = "truncated"
        self.total_reward += reward
        info["steps"] = self.steps
        info["total_reward"] = self.total_reward
        return self._obs(state, action), float(reward), terminated, truncated, info

    def render(self):
        return None if self.frame is None else self.frame.rgb

    # --- internals -------------------------------------------------------------------
    def _observe(self) -> tuple[np.ndarray, dict]:
        frame = self.frame
        h, w = frame.rgb.shape[:2]
        self.detections = self.detector.detect(frame.rgb)
        state, conf, detected, box = state_from_detections(self.detections, w, h, self.reward_cfg.G)
        # observations in a row, this one included, with nothing detected (0 when something is): what a
        # policy needs to tell "just lost it" from "swept and found nothing" (PTZSeek-v0)
        self.steps_undetected = 0 if detected else self.steps_undetected + 1
        target = frame.target
        ptz = self.world.ptz.state
        info = {
            "success": False,
            "state": state.copy(),
            "confidence": conf,
            "detected": detected,
            "box": None if box is None else np.asarray(box, np.float32),
            "pan": ptz.pan_deg,
            "tilt": ptz.tilt_deg,
            "zoom": ptz.zoom,
            "zoom_frac": self._zoom_frac(),
            **self._turned(),
            "steps_undetected": self.steps_undetected,
            "time_s": frame.time_s,
            "gt_box": None if target is None else np.asarray(target.box, np.float32),
            "gt_visible": 0.0 if target is None else target.visible_fraction,
            "gt_objects": [
                {"name": o.name, "cls": o.cls, "box": list(o.box), "is_target": o.is_target, "pixels": o.pixels}
                for o in frame.objects
            ],
            "camera_xyz": self.world.ptz.position(),
            "target_xyz": self.world.target_position(),
        }
        return state, info

    def _turned(self) -> dict[str, float]:
        """How far the camera has panned and tilted since the episode began (what its own encoders report)."""
        ptz = self.world.ptz.state
        return {"pan_from_start": ptz.pan_deg - self._start_pan_tilt[0], "tilt_from_start": ptz.tilt_deg - self._start_pan_tilt[1]}

    def _zoom_frac(self) -> float:
        """Zoom as a fraction of the episode's camera's range: 0 at the widest, 1 at the longest."""
        cam, zoom = self.world.ptz.spec, self.world.ptz.state.zoom
        return (zoom - cam.zoom_min) / (cam.zoom_max - cam.zoom_min)

    def _obs(self, state: np.ndarray, action: Optional[int]) -> np.ndarray:
        return np.clip(state, self._state_low, self._state_high).astype(np.float32)


#: length of ``PTZExtended-v0``'s observation: the 3-d state, detected flag, zoom, last action one-hot
EXTENDED_OBS_DIM = 3 + 2 + len(PTZCommand)


def extended_observation(obs: np.ndarray, zoom_frac: float, last_action: Optional[int]) -> np.ndarray:
    """``PTZExtended-v0``'s observation from ``PTZ-v0``'s: ``[s_x, s_y, s_a, detected, zoom, one-hot last action]``.

    :param obs: the 3-d ``PTZ-v0`` observation (``s_a = 0`` exactly when nothing is detected).
    :param zoom_frac: zoom as a fraction of its range, 0 at the widest (``info["zoom_frac"]``).
    :param last_action: the action that led here; ``None`` right after ``reset`` (all zeros).
    """
    onehot = np.zeros(len(PTZCommand), np.float32)
    if last_action is not None:
        onehot[int(last_action)] = 1.0
    return np.concatenate([_state_detected_zoom(obs, zoom_frac), onehot]).astype(np.float32)


def _state_detected_zoom(obs: np.ndarray, zoom_frac: float) -> np.ndarray:
    """``[s_x, s_y, s_a, detected, zoom]``: the features every extended observation starts with."""
    obs = np.asarray(obs, np.float32)
    return np.concatenate([obs, [float(obs[2] > 0), zoom_frac]]).astype(np.float32)


class PTZExtendedEnv(PTZEnv):
    """``PTZ-v0`` plus opt-in features: detected flag, zoom (0-1 over its range) and the last action one-hot.

    Registered as ``PTZExtended-v0``; never mixed into ``PTZ-v0``'s observation. A policy trained
    on it still runs in every suite: :class:`harness.policies.DQNPolicy` builds the same features
    from ``PTZ-v0``'s observation and info with :func:`extended_observation`.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        base = self.observation_space
        n = len(PTZCommand)
        self.observation_space = spaces.Box(
            low=np.concatenate([base.low, np.zeros(2 + n, np.float32)]),
            high=np.concatenate([base.high, np.ones(2 + n, np.float32)]),
            dtype=np.float32,
        )

    def _obs(self, state: np.ndarray, action: Optional[int]) -> np.ndarray:
        return extended_observation(super()._obs(state, action), self._zoom_frac(), action)


#: length of ``PTZSearch-v0``'s observation: ``PTZExtended-v0``'s plus the pan and tilt turned since the episode began
SEARCH_OBS_DIM = EXTENDED_OBS_DIM + 2
#: the turned pan and tilt are divided by these and clipped to [-1, 1]: two and a bit fields of view at zoom 1
SEARCH_SCALE_DEG = (30.0, 30.0)


def search_observation(obs: np.ndarray, info: dict, last_action: Optional[int]) -> np.ndarray:
    """``PTZSearch-v0``'s observation from ``PTZ-v0``'s and its info.

    ``[s_x, s_y, s_a, detected, zoom, one-hot last action, pan turned, tilt turned]``: the camera's
    own pan and tilt since the episode began (positive: left, up), over :data:`SEARCH_SCALE_DEG`.

    :param obs: the 3-d ``PTZ-v0`` observation.
    :param info: the env's info for that observation (``zoom_frac``, ``pan_from_start``, ``tilt_from_start``).
    :param last_action: the action that led here; ``None`` right after ``reset``.
    """
    return np.concatenate([extended_observation(obs, info["zoom_frac"], last_action), _turned_fraction(info)]).astype(np.float32)


def _turned_fraction(info: dict) -> np.ndarray:
    """The pan and tilt turned since the episode began, over :data:`SEARCH_SCALE_DEG`, clipped to [-1, 1]."""
    return np.clip([info["pan_from_start"] / SEARCH_SCALE_DEG[0], info["tilt_from_start"] / SEARCH_SCALE_DEG[1]], -1.0, 1.0)


class PTZSearchEnv(PTZEnv):
    """``PTZExtended-v0`` plus how far the camera has turned since the episode began: enough to search.

    Registered as ``PTZSearch-v0``. With ``PTZ-v0``'s state a lost target is the single point
    ``(0, 0, 0)``, so a deterministic policy does the same thing until it sees the target again
    and finds one on its side only; with the last action and the pan turned so far, it can
    sweep one way and come back. :class:`harness.policies.DQNPolicy` builds the same features
    from ``PTZ-v0``'s observation and info, so its policies run in every suite.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        base, n = self.observation_space, len(PTZCommand)
        self.observation_space = spaces.Box(
            low=np.concatenate([base.low, np.zeros(2 + n, np.float32), -np.ones(2, np.float32)]),
            high=np.concatenate([base.high, np.ones(2 + n, np.float32), np.ones(2, np.float32)]),
            dtype=np.float32,
        )

    def _obs(self, state: np.ndarray, action: Optional[int]) -> np.ndarray:
        return search_observation(super()._obs(state, action), {"zoom_frac": self._zoom_frac(), **self._turned()}, action)


#: length of ``PTZTurned-v0``'s observation: the 3-d state, detected flag, zoom, pan and tilt turned (no last action)
TURNED_OBS_DIM = 3 + 2 + 2


def turned_observation(obs: np.ndarray, info: dict, last_action: Optional[int] = None) -> np.ndarray:
    """``PTZTurned-v0``'s observation: ``[s_x, s_y, s_a, detected, zoom, pan turned, tilt turned]``.

    :func:`search_observation` without the last action's one-hot.

    :param obs: the 3-d ``PTZ-v0`` observation.
    :param info: the env's info for that observation (``zoom_frac``, ``pan_from_start``, ``tilt_from_start``).
    :param last_action: not used; the argument keeps the signature of the other builders.
    """
    return np.concatenate([_state_detected_zoom(obs, info["zoom_frac"]), _turned_fraction(info)]).astype(np.float32)


class PTZTurnedEnv(PTZEnv):
    """``PTZSearch-v0`` without the last action: the state, detected flag, zoom and how far the camera has turned.

    Registered as ``PTZTurned-v0``. Two policies trained with the last action's one-hot
    (``PTZExtended-v0``, ``PTZSearch-v0``) learned good training curves but poor greedy policies
    that never zoom in; this env keeps what a search needs (where the camera has been) and drops
    the one-hot, to tell the two apart. :class:`harness.policies.DQNPolicy` builds the same
    features from ``PTZ-v0``'s observation and info.
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        base = self.observation_space
        self.observation_space = spaces.Box(
            low=np.concatenate([base.low, np.zeros(2, np.float32), -np.ones(2, np.float32)]),
            high=np.concatenate([base.high, np.ones(2, np.float32), np.ones(2, np.float32)]),
            dtype=np.float32,
        )

    def _obs(self, state: np.ndarray, action: Optional[int]) -> np.ndarray:
        return turned_observation(super()._obs(state, action), {"zoom_frac": self._zoom_frac(), **self._turned()})


#: length of ``PTZSeek-v0``'s observation: ``PTZSearch-v0``'s plus the steps since the target was last detected
SEEK_OBS_DIM = SEARCH_OBS_DIM + 1
#: the steps since the target was last detected are divided by this and clipped to 1: an eighth of an episode
SEEK_SCALE_STEPS = 32.0


def seek_observation(obs: np.ndarray, info: dict, last_action: Optional[int]) -> np.ndarray:
    """``PTZSeek-v0``'s observation: :func:`search_observation` plus ``min(steps undetected / 32, 1)``.

    :param obs: the 3-d ``PTZ-v0`` observation.
    :param info: the env's info for that observation (``zoom_frac``, ``pan_from_start``, ``tilt_from_start``,
        ``steps_undetected``: observations in a row, this one included, with nothing detected).
    :param last_action: the action that led here; ``None`` right after ``reset``.
    """
    return np.append(search_observation(obs, info, last_action), _waited(info["steps_undetected"])).astype(np.float32)


def _waited(steps_undetected: int) -> float:
    """The steps since the target was last detected, over :data:`SEEK_SCALE_STEPS`, clipped to 1."""
    return min(steps_undetected / SEEK_SCALE_STEPS, 1.0)


class PTZSeekEnv(PTZSearchEnv):
    """``PTZSearch-v0`` plus how long nothing has been detected: a state that keeps changing while it searches.

    Registered as ``PTZSeek-v0``. With ``PTZSearch-v0``'s observation a policy that has swept
    one way and found nothing sees the same state on every step from then on (its last action
    and how far it turned stop changing), so it idles there and never turns back for a target
    on the other side (attempt 11, ``results/ANALYSIS.md``). The steps since the target was last
    detected (over :data:`SEEK_SCALE_STEPS`, clipped to 1) make "swept and found nothing" a state
    of its own. :class:`harness.policies.DQNPolicy` builds the same features from ``PTZ-v0``'s
    observation and info (``info["steps_undetected"]``).
    """

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        search = self.observation_space
        self.observation_space = spaces.Box(low=np.append(search.low, np.float32(0.0)),
                                            high=np.append(search.high, np.float32(1.0)), dtype=np.float32)

    def _obs(self, state: np.ndarray, action: Optional[int]) -> np.ndarray:
        return np.append(super()._obs(state, action), _waited(self.steps_undetected)).astype(np.float32)


def observation_builder(dim: int):
    """The function ``(obs, info, last_action) -> observation`` that rebuilds, from ``PTZ-v0``'s
    observation and info, the observation of the env whose observation is ``dim`` long; None for ``PTZ-v0``'s own."""
    return {EXTENDED_OBS_DIM: lambda obs, info, last: extended_observation(obs, info["zoom_frac"], last),
            SEARCH_OBS_DIM: search_observation, TURNED_OBS_DIM: turned_observation,
            SEEK_OBS_DIM: seek_observation}.get(dim)
