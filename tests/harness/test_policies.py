import numpy as np
import pytest

from harness.policies import PolicyError, RandomPolicy, ServoPolicy, StaticPolicy, make_policy
from scenes.camera import PTZCommand
from scenes.spec import CameraSpec


def test_servo_centres_then_zooms():
    p = ServoPolicy()
    assert p.act(np.array([0.5, 0.1, 0.2]), {}) == PTZCommand.RIGHT
    assert p.act(np.array([-0.5, 0.1, 0.2]), {}) == PTZCommand.LEFT
    assert p.act(np.array([0.0, -0.4, 0.2]), {}) == PTZCommand.UP
    assert p.act(np.array([0.0, 0.4, 0.2]), {}) == PTZCommand.DOWN
    assert p.act(np.array([0.0, 0.0, 0.2]), {}) == PTZCommand.ZOOM_IN
    assert p.act(np.array([0.0, 0.0, 1.0]), {"zoom": 2.0}) == PTZCommand.STAY
    assert p.act(np.array([0.0, 0.0, 5.0]), {"zoom": 3.0}) == PTZCommand.ZOOM_OUT
    assert p.act(np.array([0.0, 0.0, 5.0]), {"zoom": 1.0}) == PTZCommand.STAY  # already at the widest
    assert p.act(np.zeros(3), {}) == PTZCommand.ZOOM_OUT


def test_servo_dead_zone_follows_the_camera_step():
    """Centred to within half a step, the servo holds; a camera with bigger steps gets a wider dead zone."""
    cam = CameraSpec()
    step_x = 2 * cam.step_fractions()[0]  # one pan action in s_x units
    p = ServoPolicy(cam)
    assert p.act(np.array([0.5 * step_x, 0.0, 1.0]), {"zoom": 2.0}) == PTZCommand.STAY
    # after one corrective step a target just outside the dead zone lands inside it, never beyond
    s_x = p.dead_zone[0] * 1.01
    assert p.act(np.array([s_x, 0.0, 1.0]), {"zoom": 2.0}) == PTZCommand.RIGHT
    assert abs(s_x - step_x) < p.dead_zone[0]
    fast = ServoPolicy(CameraSpec(pan_speed_dps=2 * cam.pan_speed_dps))
    assert fast.dead_zone[0] == pytest.approx(2 * p.dead_zone[0])


def test_servo_zooms_only_while_it_gets_closer_to_a_e():
    cam = CameraSpec()
    p = ServoPolicy(cam)
    for zoom in (1.0, 2.0, 4.0):
        f = cam.zoom_area_factor(zoom)
        assert f > 1.0
        # just below a_e but within the margin of one zoom step: zooming would overshoot further
        a = p.a_e / f**0.55
        assert p.act(np.array([0.0, 0.0, a * p.G]), {"zoom": zoom}) == PTZCommand.STAY
        a = p.a_e / f**0.7
        assert p.act(np.array([0.0, 0.0, a * p.G]), {"zoom": zoom}) == PTZCommand.ZOOM_IN


def test_static_and_random():
    assert StaticPolicy().act(np.zeros(3), {}) == PTZCommand.STAY
    a = [RandomPolicy(3).act(None, {}) for _ in range(1)]
    r = RandomPolicy(3)
    seq = [r.act(None, {}) for _ in range(20)]
    r.reset(3)
    assert seq == [r.act(None, {}) for _ in range(20)] and len(set(seq)) > 3 and a[0] == seq[0]


def test_unknown_policy_and_bad_checkpoint(tmp_path):
    with pytest.raises(PolicyError, match="did you mean 'servo'"):
        make_policy("servoo")
    with pytest.raises(PolicyError, match="not found"):
        make_policy(f"dqn:{tmp_path / 'missing.zip'}")
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"not a zip file at all" * 100)
    with pytest.raises(PolicyError, match="could not load"):
        make_policy(f"dqn:{bad}")


class _ConstantDetector:
    """A detector stub: one fixed box at a fixed score, whatever the frame (env logic without weights)."""

    name = "constant"

    def __init__(self, score: float):
        from detectors.base import Detections

        self._dets = Detections([[150, 110, 170, 130]], [score], [0])

    def detect(self, frame):
        return self._dets


def _run_oracle(spec, score=0.95, steps=60):
    from harness.env import PTZEnv
    from harness.policies import OraclePolicy

    env = PTZEnv(detector=_ConstantDetector(score), reward={"success_steps": 10**6})  # no early end
    policy = OraclePolicy(spec.camera)
    obs, info = env.reset(seed=0, options={"scenario": spec})
    actions = []
    for _ in range(steps):
        a = policy.act(obs, info)
        actions.append(a)
        obs, _, _, _, info = env.step(a)
    return info, actions, policy


def test_oracle_centres_the_true_box_at_the_expected_size_and_holds():
    from scenes.spec import ScenarioSpec

    spec = ScenarioSpec(seed=4, route="far", hour=12.0, aim_offset_frac=0.8)
    info, actions, policy = _run_oracle(spec)
    x0, y0, x1, y1 = info["gt_box"]
    cam = spec.camera
    s_x, s_y = ((x0 + x1) / 2 - cam.width / 2) / (cam.width / 2), ((y0 + y1) / 2 - cam.height / 2) / (cam.height / 2)
    assert abs(s_x) <= policy.dead_zone[0] and abs(s_y) <= policy.dead_zone[1]
    a = (x1 - x0) * (y1 - y0) / (cam.width * cam.height)
    f = cam.zoom_area_factor(info["zoom"])
    assert policy.a_e / f <= a <= policy.a_e * f  # within one zoom step of a_e: the detector is sure, no need to go on
    assert set(actions[-15:]) == {PTZCommand.STAY}  # settled, no oscillation


class _RisingDetector(_ConstantDetector):
    """Unsure, and a little surer on every frame: as if each zoom-in helped."""

    def __init__(self):
        super().__init__(0.5)
        self.calls = 0

    def detect(self, frame):
        from detectors.base import Detections

        self.calls += 1
        return Detections(self._dets.boxes, [min(0.5 + 0.005 * self.calls, 0.89)], [0])


def _area(info, cam):
    x0, y0, x1, y1 = info["gt_box"]
    return (x1 - x0) * (y1 - y0) / (cam.width * cam.height)


def test_oracle_finds_a_target_out_of_view():
    from scenes.camera import look_at_angles
    from scenes.spec import ScenarioSpec

    base = ScenarioSpec(seed=2, route="medium", hour=12.0)
    pan, tilt = look_at_angles([0, 0, base.camera.mount_height_m], [80.0, base.along_m, 0.8])
    lost = base.model_copy(update={"initial_pan_deg": pan + 12.0, "initial_tilt_deg": tilt})  # 0.8 of the view away
    info, _, _ = _run_oracle(lost)
    assert info["gt_box"] is not None


def test_oracle_zooms_past_a_e_only_while_confidence_rises():
    from harness.env import PTZEnv
    from harness.policies import OraclePolicy
    from scenes.spec import ScenarioSpec

    spec = ScenarioSpec(seed=5, route="far", hour=12.0, aim_offset_frac=0.0)
    cam = spec.camera
    flat, _, policy = _run_oracle(spec, score=0.5)  # unsure and never surer: `patience` tries past a_e, then hold
    f = cam.zoom_area_factor(flat["zoom"])
    assert _area(flat, cam) <= policy.a_e * f ** (policy.patience + 1)
    env = PTZEnv(detector=_RisingDetector(), reward={"success_steps": 10**6})
    oracle = OraclePolicy(cam)
    obs, info = env.reset(seed=0, options={"scenario": spec})
    for _ in range(60):
        obs, _, _, _, info = env.step(oracle.act(obs, info))
    assert _area(info, cam) > 2.5 * policy.a_e  # kept zooming while it helped


def test_oracle_keeps_a_driving_target_in_view():
    from scenes.spec import ScenarioSpec

    spec = ScenarioSpec(seed=7, route="drive", speed_level=4, hour=12.0, aim_offset_frac=0.3)
    from harness.env import PTZEnv
    from harness.policies import OraclePolicy

    env = PTZEnv(detector=_ConstantDetector(0.95), reward={"success_steps": 10**6})
    policy = OraclePolicy(spec.camera)
    obs, info = env.reset(seed=0, options={"scenario": spec})
    in_view = []
    for _ in range(80):
        obs, _, _, _, info = env.step(policy.act(obs, info))
        in_view.append(info["gt_box"] is not None)
    assert all(in_view[10:])  # once found, never lost while it drives
    assert info["zoom"] > 1.0  # and it zoomed in on it


def test_oracle_follows_a_decoy_when_told_to():
    """Table 3's upper bound: started on a decoy, the oracle centres and zooms in on the decoy's true box."""
    from eval.suite import cell_scenario, load_suite
    from harness.env import PTZEnv
    from harness.policies import OraclePolicy

    suite = load_suite("false-target")
    spec = cell_scenario(suite, 0, 0)
    env = PTZEnv(detector=_ConstantDetector(0.95), reward={"success_steps": 10**6})
    policy = OraclePolicy(spec.camera, follow="decoy")
    obs, info = env.reset(seed=0, options={"scenario": spec})

    def decoy_box(info):
        return next(o["box"] for o in info["gt_objects"] if o["cls"] == "decoy")

    first = decoy_box(info)
    for _ in range(40):
        obs, _, _, _, info = env.step(policy.act(obs, info))
    x0, y0, x1, y1 = decoy_box(info)
    cam = spec.camera
    assert abs((x0 + x1) / 2 - cam.width / 2) <= policy.dead_zone[0] * cam.width / 2
    assert (x1 - x0) * (y1 - y0) > 4 * (first[2] - first[0]) * (first[3] - first[1])  # zoomed in on it
    assert info["gt_box"] is None  # the real vehicle, parked out of view, never mattered
    with pytest.raises(PolicyError, match="follows the target or a decoy"):
        OraclePolicy(follow="car")


def test_the_runner_tells_the_oracle_to_inspect_a_decoy_the_camera_starts_on():
    from eval.episode import _policy
    from eval.runner import plan_jobs
    from eval.suite import load_suite

    jobs = plan_jobs([load_suite("false-target"), load_suite("distance")], "quick")
    assert {j.aim for j in jobs if j.suite == "false-target"} == {"decoy"}
    assert {j.aim for j in jobs if j.suite == "distance"} == {"target"}
    camera = CameraSpec()
    assert _policy("oracle", 0, camera, "decoy").follow == "decoy"
    assert _policy("oracle", 0, camera, "target").follow == "target"


@pytest.mark.parametrize("variant", ["extended", "search", "turned"])
def test_a_policy_trained_on_an_extended_env_runs_on_ptz_v0(tmp_path, variant):
    """DQNPolicy rebuilds PTZExtended-v0's, PTZSearch-v0's and PTZTurned-v0's features from PTZ-v0's, step for step."""
    from stable_baselines3 import DQN

    from harness.env import (PTZEnv, PTZExtendedEnv, PTZSearchEnv, PTZTurnedEnv, extended_observation, search_observation,
                             turned_observation)
    from harness.inspect_policy import q_values
    from harness.policies import DQNPolicy
    from scenes.spec import ScenarioSpec

    env_cls, features = {
        "extended": (PTZExtendedEnv, lambda obs, info, last: extended_observation(obs, info["zoom_frac"], last)),
        "search": (PTZSearchEnv, search_observation),
        "turned": (PTZTurnedEnv, turned_observation),
    }[variant]
    spec = ScenarioSpec(route="near", hour=12.0, aim_offset_frac=0.5)
    ext, base = env_cls(detector=_ConstantDetector(0.8)), PTZEnv(detector=_ConstantDetector(0.8))
    obs_e, _ = ext.reset(seed=0, options={"scenario": spec})
    obs_b, info = base.reset(seed=0, options={"scenario": spec})
    assert ext.observation_space.contains(obs_e)
    last = None
    for a in [4, 4, 0, 6, 5, 2]:  # zoom in twice, pan, stay, zoom out, tilt: zoom, turn and last action all change
        np.testing.assert_allclose(features(obs_b, info, last), obs_e, atol=1e-6)
        obs_e = ext.step(a)[0]
        obs_b, _, _, _, info = base.step(a)
        last = a
    assert 0.0 < info["zoom_frac"] < 1.0
    assert info["pan_from_start"] < 0 < info["tilt_from_start"]  # turned right (pan falls), then up
    if variant in ("search", "turned"):
        np.testing.assert_allclose(obs_e[-2:], [info["pan_from_start"] / 30.0, info["tilt_from_start"] / 30.0], atol=1e-6)

    DQN("MlpPolicy", ext, learning_starts=0, seed=0).save(tmp_path / "ext.zip")
    policy = DQNPolicy(tmp_path / "ext.zip")
    assert policy.extended
    policy.reset()
    obs_b, info = base.reset(seed=0, options={"scenario": spec})
    obs_e, _ = ext.reset(seed=0, options={"scenario": spec})
    for _ in range(3):
        a = policy.act(obs_b, info)
        assert a == int(policy.model.predict(obs_e, deterministic=True)[0])
        obs_b, _, _, _, info = base.step(a)
        obs_e = ext.step(a)[0]
    assert q_values(policy.model, np.array([[0.0, 0.0, 1.0]])).shape == (1, 7)  # policy maps take the 3-d state


def test_epsilon_greedy_option_on_a_learned_policy():
    from harness.policies import split_policy_options

    assert split_policy_options("dqn") == ("dqn", {})
    assert split_policy_options("dqn@eps=0.05") == ("dqn", {"eps": 0.05})
    for bad, why in (("dqn@epsilon=0.1", "unknown option"), ("dqn@eps=lots", "must be a number"),
                     ("dqn@eps=2", "between 0 and 1"), ("servo@eps=0.1", "baseline")):
        with pytest.raises(PolicyError, match=why):
            make_policy(bad)
    greedy, noisy = make_policy("dqn"), make_policy("dqn@eps=0.5")
    assert noisy.name == "dqn@eps=0.5" and noisy.eps == 0.5
    obs = np.array([0.5, 0.0, 1.0], np.float32)
    best = greedy.act(obs, {})

    def actions(seed):
        noisy.reset(seed)
        return [noisy.act(obs, {}) for _ in range(200)]

    first = actions(3)
    assert first == actions(3)  # seeded per episode: the same episode acts the same
    share = sum(a != best for a in first) / len(first)
    assert 0.3 < share < 0.55  # random half the time, and 1 in 7 of those is the greedy action anyway


def test_a_policy_trained_against_other_detector_weights_is_stale(tmp_path, monkeypatch):
    import json
    import shutil

    import harness.policies as policies
    from detectors.registry import WEIGHTS_DIR, _REGISTRY, detector_version, register

    weights = tmp_path / "det.onnx"
    shutil.copy(WEIGHTS_DIR / "yolov8n.onnx", weights)
    register("test-in-loop", "detectors.onnx:OnnxDetector", weights=str(weights))
    try:
        (tmp_path / "pol").mkdir()
        card = tmp_path / "pol" / "card.json"
        monkeypatch.setattr(policies, "POLICIES_DIR", tmp_path)
        monkeypatch.setitem(policies._SHIPPED, "dqn-test", "pol")
        card.write_text(json.dumps({"detector": "test-in-loop", "detector_versions": [detector_version("test-in-loop")]}))
        assert policies.stale_policy("dqn-test") is None and policies.stale_policy("dqn-test@eps=0.05") is None
        card.write_text(json.dumps({"detector": "test-in-loop", "detector_versions": ["0123456789ab"]}))
        why = policies.stale_policy("dqn-test")
        assert "0123456789ab" in why and detector_version("test-in-loop") in why and "train_policies.sh pol" in why
        card.write_text(json.dumps({"detector": "test-in-loop"}))  # a card that does not say: taken as current
        assert policies.stale_policy("dqn-test") is None
        assert policies.stale_policy("servo") is None
    finally:
        _REGISTRY.pop("test-in-loop", None)



def test_pan_sweep_widens_levels_then_sweeps_both_ways():
    """With nothing detected the sweep zooms out, returns to the starting tilt, and pans out and back about the start."""
    from harness.policies import PanSweep

    cam = CameraSpec()
    sweep = PanSweep(cam, half_width_deg=9.0, after=2)
    lost = {"steps_undetected": 2, "zoom": 1.0, "tilt_from_start": 0.0, "pan_from_start": 0.0}
    assert not sweep.takes_over({**lost, "steps_undetected": 1}) and sweep.takes_over(lost)
    assert sweep.act(None, {**lost, "zoom": 2.5}) == PTZCommand.ZOOM_OUT
    step = cam.tilt_speed_dps * cam.t_base_s
    assert sweep.act(None, {**lost, "tilt_from_start": 2 * step}) == PTZCommand.DOWN
    assert sweep.act(None, {**lost, "tilt_from_start": -2 * step}) == PTZCommand.UP
    assert sweep.act(None, {**lost, "tilt_from_start": 0.4 * step}) == PTZCommand.RIGHT  # within half a step: level
    # pan falls as the camera turns right: right to -9, back left to +9, right again
    pans = []
    pan = 0.0
    for _ in range(20):
        a = sweep.act(None, {**lost, "pan_from_start": pan})
        pans.append(pan)
        pan += -3.0 if a == PTZCommand.RIGHT else 3.0
    assert min(pans) == -9.0 and max(pans) == 9.0 and pans[:5] == [0.0, -3.0, -6.0, -9.0, -6.0]
    sweep.reset()
    assert sweep.act(None, {**lost, "pan_from_start": 6.0}) == PTZCommand.RIGHT  # a new episode starts to the right


def test_pan_sweep_keeps_the_camera_through_a_flickering_detection():
    """Once searching, one observation with a detection (a weak box at the frame's edge) does not end
    the search; ``confirm`` in a row do, and the next loss waits ``after`` again."""
    from harness.policies import PanSweep

    sweep = PanSweep(after=3, confirm=2)
    waits = [1, 2, 3, 0, 1, 0, 0, 0, 1, 2, 3]
    assert [sweep.takes_over({"steps_undetected": w}) for w in waits] == [
        False, False, True, True, True, True, False, False, False, False, True]
    sweep.reset()
    assert not sweep.takes_over({"steps_undetected": 0})
    at_once = PanSweep(after=1, confirm=1)
    assert at_once.takes_over({"steps_undetected": 1}) and not at_once.takes_over({"steps_undetected": 0})
    with pytest.raises(PolicyError, match="confirm"):
        PanSweep(confirm=0)


def test_sweep_option_hands_the_camera_over_only_while_nothing_is_detected():
    from harness.policies import split_policy_options

    assert split_policy_options("dqn@sweep=18,sweep_after=2") == ("dqn", {"sweep": 18.0, "sweep_after": 2})
    for bad, why in (("dqn@sweep=0", "above 0"), ("dqn@sweep=nan", "above 0"), ("dqn@sweep=18,sweep_after=0", "1 or more"),
                     ("dqn@sweep_after=3", "give sweep"), ("dqn@sweep=18,sweep_after=1.5", "whole number")):
        with pytest.raises(PolicyError, match=why):
            split_policy_options(bad)
    greedy, hybrid = make_policy("dqn"), make_policy("dqn@sweep=18,sweep_after=3")
    assert hybrid.sweep.half_width_deg == 18.0 and hybrid.sweep.after == 3 and greedy.sweep is None
    obs = np.zeros(3, np.float32)
    info = {"zoom": 1.0, "tilt_from_start": 0.0, "pan_from_start": 0.0}
    for waited in (0, 1, 2):  # short of the wait, the learned policy acts
        assert hybrid.act(obs, {**info, "steps_undetected": waited}) == greedy.act(obs, {**info, "steps_undetected": waited})
    assert hybrid.act(obs, {**info, "steps_undetected": 3}) == PTZCommand.RIGHT
    assert hybrid.act(obs, {**info, "steps_undetected": 3, "zoom": 3.0}) == PTZCommand.ZOOM_OUT


def test_servo_takes_the_sweep_and_keeps_it_for_another_camera():
    """``servo@sweep=DEG`` is servo with the same search; the other baselines take no options."""
    from harness.policies import PanSweep, ServoPolicy, policy_version, split_policy_options

    assert split_policy_options("servo@sweep=12,sweep_after=2") == ("servo", {"sweep": 12.0, "sweep_after": 2})
    for bad, why in (("servo@eps=0.1", "unknown option"), ("oracle@sweep=18", "not the baseline 'oracle'"),
                     ("static@sweep=18", "not the baseline"), ("servo@sweep=0", "above 0")):
        with pytest.raises(PolicyError, match=why):
            split_policy_options(bad)
    assert policy_version("servo@sweep=18") == policy_version("servo") + f"+sweep{PanSweep.revision}"
    assert policy_version("dqn@sweep=18") == policy_version("dqn") + f"+sweep{PanSweep.revision}"
    plain, searching = make_policy("servo"), make_policy("servo@sweep=12,sweep_after=2")
    assert isinstance(searching, ServoPolicy) and plain.sweep is None and searching.sweep.after == 2
    lost = np.zeros(3, np.float32)
    info = {"zoom": 1.0, "tilt_from_start": 0.0, "pan_from_start": 0.0}
    assert searching.act(lost, {**info, "steps_undetected": 1}) == plain.act(lost, info) == PTZCommand.ZOOM_OUT
    assert searching.act(lost, {**info, "steps_undetected": 2}) == PTZCommand.RIGHT
    assert searching.act(lost, {**info, "steps_undetected": 2, "pan_from_start": -12.5}) == PTZCommand.LEFT
    searching.reset()
    assert searching.act(lost, {**info, "steps_undetected": 2, "pan_from_start": -5.0}) == PTZCommand.RIGHT
    wide = CameraSpec(tilt_speed_dps=2 * CameraSpec().tilt_speed_dps)
    moved = searching.for_camera(wide)
    assert moved.camera == wide and moved.sweep.camera == wide and moved.sweep.half_width_deg == 12.0
    assert moved.dead_zone != searching.dead_zone
    assert make_policy("oracle").for_camera(wide).camera == wide


def test_the_sweep_finds_a_target_aimed_past_on_either_side():
    """On the surrogate (the world's geometry, a detector's measured response), scenes aimed past the
    target: the shipped dqn alone finds it on at most one side; with the sweep it finds it on both."""
    from harness.surrogate import evaluate_on_surrogate

    scenes = {"routes": ["medium"], "hours": [10.0, 14.0], "weathers": ["clear"], "away_prob": 1.0}
    with_sweep = evaluate_on_surrogate("dqn@sweep=18", scenes, episodes=12, seed=0)
    assert with_sweep["right_successes"] > 0 and with_sweep["left_successes"] > 0
    alone = evaluate_on_surrogate("dqn", scenes, episodes=12, seed=0)
    assert with_sweep["success"] > alone["success"]
