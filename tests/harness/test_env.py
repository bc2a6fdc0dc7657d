import gymnasium as gym
import numpy as np
import pytest

import harness  # noqa: F401 - registers the envs
from detectors.base import DetectorError
from harness.env import PTZEnv, state_from_detections
from detectors.base import Detections, Detector
from scenes.spec import ScenarioSpec


@pytest.fixture(scope="module")
def env():
    e = gym.make("PTZ-v0")
    yield e
    e.close()


def test_checkers_pass(env):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped)


def test_spaces_follow_the_paper(env):
    assert env.action_space.n == 7
    assert env.observation_space.shape == (3,)


def test_same_seed_same_episode(env):
    def roll(seed):
        obs, _ = env.reset(seed=seed)
        out = [obs]
        for a in [4, 4, 0, 1, 6, 2, 3, 5]:
            obs, r, *_ = env.step(a)
            out.append(np.append(obs, r))
        return out

    a, b = roll(5), roll(5)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    c = roll(6)
    assert not all(np.array_equal(x, y) for x, y in zip(a, c))
    # an episode after another one (as in a suite's worker, which reuses its env) is the same as the first
    d = roll(5)
    assert all(np.array_equal(x, y) for x, y in zip(a, d))


def test_info_carries_every_step(env):
    env.reset(seed=1)
    _, _, _, _, info = env.step(6)
    for key in ("state", "confidence", "r_pos", "r_con", "reward_unclipped", "pan", "tilt", "zoom", "gt_box"):
        assert key in info, key
    assert info["state"].shape == (3,)


def test_truncation_and_end_reason():
    e = PTZEnv(reward={"max_steps": 3})
    e.reset(seed=2, options={"scenario": ScenarioSpec(route="far", hour=23.0, initial_pan_deg=120.0)})
    for i in range(3):
        _, _, term, trunc, info = e.step(6)
    assert trunc and not term and info["end_reason"] == "truncated"


class _SureDetector(Detector):
    """Always one centred vehicle box at a fixed score: env logic without trained weights."""

    def __init__(self, score: float):
        super().__init__()
        self.score = score

    def _detect_batch(self, frames):
        h, w = frames[0].shape[:2]
        return [Detections([[w * 0.4, h * 0.4, w * 0.6, h * 0.6]], [self.score], [0]) for _ in frames]


def test_success_ends_early_with_bonus():
    e = PTZEnv(detector=_SureDetector(0.95))
    spec = ScenarioSpec(route="near", hour=12.0, vehicle_type="sedan", aim_offset_frac=0.0)
    obs, info = e.reset(seed=0, options={"scenario": spec})
    assert info["confidence"] > 0.9
    total = 0.0
    for step in range(1, 40):
        obs, r, term, trunc, info = e.step(6)
        total += r
        if term:
            break
    assert term and info["end_reason"] == "success" and step == 20
    assert info["r_complete"] == pytest.approx(300 - 20)
    assert info["total_reward"] == pytest.approx(total)


def test_nothing_detected_state_is_zero():
    state, conf, detected, box = state_from_detections(Detections(), 320, 240, 33.3)
    assert not detected and conf == 0.0 and box is None and np.all(state == 0)
    state, conf, detected, _ = state_from_detections(Detections([[160, 120, 224, 156]], [0.7], [0]), 320, 240, 1 / 0.03)
    assert detected and conf == pytest.approx(0.7)
    assert state[0] == pytest.approx(0.2) and state[1] == pytest.approx(0.15)
    assert state[2] == pytest.approx(64 * 36 / (320 * 240) / 0.03)


def test_extended_variants_are_opt_in():
    for env_id, dim in (("PTZExtended-v0", 12), ("PTZSearch-v0", 14), ("PTZTurned-v0", 7), ("PTZSeek-v0", 15)):
        e = gym.make(env_id)
        obs, info = e.reset(seed=0)
        assert obs.shape == (dim,) and e.observation_space.contains(obs)
        assert info["pan_from_start"] == info["tilt_from_start"] == 0.0


def test_a_distribution_can_start_the_camera_aimed_past_its_target():
    import math

    from harness.env import ScenarioDistribution
    from scenes.camera import look_at_angles
    from scenes.routes import route_for
    from scenes.spec import CameraSpec

    cam = CameraSpec()
    plain = ScenarioDistribution(routes=("near", "medium"))
    assert plain.sample(np.random.default_rng(3), cam) == ScenarioDistribution(routes=("near", "medium"), away_prob=0.0).sample(
        np.random.default_rng(3), cam)
    assert plain.sample(np.random.default_rng(3), cam).initial_pan_deg is None  # aimed at the target, as before
    sides = []
    for seed in range(8):
        spec = ScenarioDistribution(routes=("near", "medium"), away_prob=1.0).sample(np.random.default_rng(seed), cam)
        x, y, _ = route_for(spec).pose(0.0)
        pan, _ = look_at_angles([*cam.mount_xy_m, cam.mount_height_m], [x, y, 0.8])
        off = (spec.initial_pan_deg - pan) / cam.base_hfov_deg
        assert 0.6 <= abs(off) <= 0.9
        sides.append(math.copysign(1, off))
    assert set(sides) == {-1, 1}  # either side: the first frame cannot say which way to look
    with pytest.raises(Exception, match="away_prob"):
        ScenarioDistribution(away_prob=1.5)


def test_a_distribution_can_mix_in_others_each_with_its_probability():
    from harness.env import ScenarioDistribution
    from scenes.spec import CameraSpec

    cam = CameraSpec()
    base = dict(routes=("near", "medium"), hours=(20.0, 22.0), decoy_prob=0.0)
    # an empty mix draws nothing more: the same scenes as before
    assert ScenarioDistribution(**base).sample(np.random.default_rng(4), cam) == ScenarioDistribution(**base, mix=()).sample(
        np.random.default_rng(4), cam)
    mixed = ScenarioDistribution(**base, mix=({"prob": 0.3, "routes": ["far"], "hours": [8.0, 9.0]},))
    rng = np.random.default_rng(0)
    specs = [mixed.sample(rng, cam) for _ in range(400)]
    far = [s for s in specs if s.route == "far"]
    assert 0.22 < len(far) / len(specs) < 0.38
    assert all(8.0 <= s.hour <= 9.0 for s in far)  # the component's own fields
    assert all(s.decoys == [] for s in far)  # and the base's, where it leaves one out
    assert all(20.0 <= s.hour <= 22.0 and s.route in ("near", "medium") for s in specs if s.route != "far")
    for bad, words in ((({"routes": ["far"]},), "needs a prob"), (({"prob": 0.7}, {"prob": 0.6}), "add up to 1.3"),
                       (({"prob": 0.5, "routs": ["far"]},), "routs"), (({"prob": 2.0},), "mix[0].prob")):
        with pytest.raises(Exception, match=words.replace("[", r"\[").replace(".", r"\.")):
            ScenarioDistribution(mix=bad)


def test_unknown_detector_and_bad_action():
    with pytest.raises(DetectorError, match="known"):
        gym.make("PTZ-v0", detector="yolo9000")
    e = PTZEnv()
    e.reset(seed=0)
    with pytest.raises(ValueError, match="Discrete"):
        e.step(9)


def test_info_success_marks_the_step_that_meets_the_rule():
    e = PTZEnv(detector=_SureDetector(0.95), reward={"success_steps": 3})
    _, info = e.reset(seed=0, options={"scenario": ScenarioSpec(route="near", hour=12.0, aim_offset_frac=0.0)})
    assert info["success"] is False
    flags = [e.step(6)[4]["success"] for _ in range(3)]
    assert flags == [False, False, True]
    e2 = PTZEnv(detector=_SureDetector(0.5), reward={"max_steps": 4})
    e2.reset(seed=0, options={"scenario": ScenarioSpec(route="near", hour=12.0)})
    assert not any(e2.step(6)[4]["success"] for _ in range(4))


def test_envs_sharing_a_world_do_not_disturb_each_other(world):
    """An evaluation env laying out its scenario mid-episode must not change the training env's episode."""
    a_spec = ScenarioSpec(seed=3, route="drive", speed_level=3, hour=10.0)
    b_spec = ScenarioSpec(seed=8, route="far", hour=20.0)
    actions = [0, 4, 6, 2, 5, 1]
    alone = PTZEnv(detector=_SureDetector(0.95), world=world)
    alone.reset(seed=0, options={"scenario": a_spec})
    expected = [alone.step(a)[4]["gt_box"] for a in actions]
    frames = [alone.frame.rgb.copy()]
    a = PTZEnv(detector=_SureDetector(0.95), world=world)
    b = PTZEnv(detector=_SureDetector(0.95), world=world)
    a.reset(seed=0, options={"scenario": a_spec})
    got = []
    for i, act in enumerate(actions):
        if i == 2:
            b.reset(seed=0, options={"scenario": b_spec})  # lays the world out for another scenario
        got.append(a.step(act)[4]["gt_box"])
        b.step(6) if i >= 2 else None
    boxes = lambda bs: [None if b is None else tuple(float(v) for v in b) for b in bs]  # noqa: E731
    assert boxes(got) == boxes(expected) and any(b is not None for b in got)
    assert np.array_equal(a.frame.rgb, frames[0])
