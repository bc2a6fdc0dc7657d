import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import harness  # noqa: F401 - registers the envs
from detectors.response import HEIGHT_BINS_PX, ResponseTable
from harness.errors import UserError


def _table(tmp_path, small=0.5, large=0.97, edge_px=24):
    """Every condition: ``small`` below ``edge_px`` tall, ``large`` from there (a far car must be zoomed on)."""
    per_bin = [[small if lo < edge_px else large] for lo in HEIGHT_BINS_PX[:-1]]
    conditions = [f"{l}, {w}" for l in ("day", "dusk", "night") for w in ("clear", "overcast", "fog", "rain", "snow")]
    return ResponseTable("test", "v", {c: per_bin for c in conditions}).save(tmp_path / "response.json")


def test_surrogate_passes_the_env_checkers_and_repeats_an_episode_from_its_seed(tmp_path):
    import gymnasium as gym
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("PTZSurrogate-v0", response=_table(tmp_path))
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped)
    runs = []
    for _ in range(2):
        obs, _ = env.reset(seed=3)
        trace = [obs]
        for a in [4, 0, 6, 1, 5] * 4:
            trace.append(env.step(a)[0])
        runs.append(np.array(trace))
    assert np.array_equal(*runs)


def test_a_detector_without_a_measured_response_is_named_with_the_command_to_measure_it(tmp_path):
    from harness.surrogate import PTZSurrogateEnv

    with pytest.raises(UserError, match="harness detectors response --detector ssdlite-onnx"):
        PTZSurrogateEnv(detector="ssdlite-onnx", response=tmp_path / "none.json")


def test_the_oracle_succeeds_on_a_far_car_only_by_zooming_in(tmp_path):
    """Privileged steering solves the surrogate task, and only by zooming: the far car is 14-20 px at zoom 1."""
    from harness.policies import OraclePolicy, StaticPolicy
    from harness.surrogate import PTZSurrogateEnv
    from scenes.spec import CameraSpec, random_scenario

    env = PTZSurrogateEnv(response=_table(tmp_path))
    results = {}
    for name, policy in (("oracle", OraclePolicy(CameraSpec())), ("static", StaticPolicy())):
        spec = random_scenario(np.random.default_rng(1), hours=(9.0, 15.0), weathers=["clear"], routes=["far"],
                               camera=CameraSpec(), aim_offset_frac=0.5)  # an SUV, 16 px tall at zoom 1
        obs, info = env.reset(options={"scenario": spec})
        assert info["gt_box"][3] - info["gt_box"][1] < 20
        done = False
        while not done:
            obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
            done = terminated or truncated
        results[name] = (info["end_reason"], info["zoom"], info["steps"])
    assert results["oracle"][0] == "success" and results["oracle"][1] > 1.2 and results["oracle"][2] < 60
    assert results["static"][0] == "truncated"


def test_a_dqn_trains_on_the_surrogate_through_harness_train(tmp_path):
    from harness.train import load_config, train

    cfg = load_config(None, ["total_timesteps=300", "learning_starts=50", "batch_size=32", "checkpoint_every=300",
                             "eval_every=0", f"out={tmp_path / 'run'}", "env_id=PTZSurrogate-v0"])
    cfg = replace(cfg, env_kwargs={"response": str(_table(tmp_path))})
    path = train(cfg, progress=False)
    record = json.loads((path.parent / "training.json").read_text())
    assert path.is_file() and record["num_timesteps"] == 300
    import hashlib

    table = Path(cfg.env_kwargs["response"])  # the policy names the table its stand-in drew from
    assert record["segments"][0]["stand_in"]["sha256"] == hashlib.sha256(table.read_bytes()).hexdigest()[:12]


def test_the_search_surrogate_observes_what_ptz_search_observes_and_its_policy_plays_on_ptz_surrogate(tmp_path):
    import gymnasium as gym

    from harness.env import search_observation
    from harness.policies import DQNPolicy
    from harness.train import load_config, train

    search = gym.make("PTZSearchSurrogate-v0", response=_table(tmp_path)).unwrapped
    plain = gym.make("PTZSurrogate-v0", response=_table(tmp_path)).unwrapped
    assert search.observation_space.shape == gym.make("PTZSearch-v0").observation_space.shape
    obs_s, _ = search.reset(seed=5)
    obs_p, info = plain.reset(seed=5)
    assert np.allclose(obs_s, search_observation(obs_p, info, None))
    for a in [0, 0, 4, 2]:  # the same world and detector draws: the extra features are PTZ-v0's obs and info
        obs_s = search.step(a)[0]
        obs_p, _, _, _, info = plain.step(a)
        assert np.allclose(obs_s, search_observation(obs_p, info, a))
    assert obs_s[-2] != 0  # it has panned, and says so

    cfg = load_config(None, ["total_timesteps=200", "learning_starts=50", "batch_size=32", "checkpoint_every=200",
                             "eval_every=0", f"out={tmp_path / 'run'}", "env_id=PTZSearchSurrogate-v0"])
    cfg = replace(cfg, env_kwargs={"response": str(_table(tmp_path))})
    path = train(cfg, progress=False)
    assert json.loads((path.parent / "training.json").read_text())["segments"][0]["stand_in"]
    agent = DQNPolicy(path)  # builds the search features from PTZ-v0's observation and info
    obs, info = plain.reset(seed=1)
    agent.reset(1)
    assert agent.act(obs, info) in range(7)


def test_the_seek_observation_counts_the_steps_since_the_target_was_last_detected(tmp_path):
    import gymnasium as gym

    from harness.env import SEEK_SCALE_STEPS, seek_observation
    from harness.policies import DQNPolicy
    from harness.train import load_config, train

    away = {"routes": ("near",), "weathers": ("clear",), "hours": (12.0, 12.0), "speed_levels": (1,), "away_prob": 1.0}
    seek = gym.make("PTZSeekSurrogate-v0", response=_table(tmp_path), scenarios=away).unwrapped
    plain = gym.make("PTZSurrogate-v0", response=_table(tmp_path), scenarios=away).unwrapped
    obs_s, _ = seek.reset(seed=2)
    obs_p, info = plain.reset(seed=2)
    assert not info["detected"] and info["steps_undetected"] == 1  # aimed past the target: lost from the first frame
    waited = []
    for a in [6] * 6:  # stay: the view hardly changes, the wait does
        obs_s = seek.step(a)[0]
        obs_p, _, _, _, info = plain.step(a)
        assert np.allclose(obs_s, seek_observation(obs_p, info, a))
        waited.append(obs_s[-1])
    assert np.allclose(waited, np.arange(2, 8) / SEEK_SCALE_STEPS)  # a state of its own on every step
    assert seek_observation(obs_p, {**info, "steps_undetected": 10_000}, 6)[-1] == 1.0  # clipped

    seen = gym.make("PTZSurrogate-v0", response=_table(tmp_path), scenarios={**away, "away_prob": 0.0}).unwrapped
    assert seen.reset(seed=2)[1]["steps_undetected"] == 0  # something detected: no wait

    cfg = load_config(None, ["total_timesteps=200", "learning_starts=50", "batch_size=32", "checkpoint_every=200",
                             "eval_every=0", f"out={tmp_path / 'run'}", "env_id=PTZSeekSurrogate-v0"])
    cfg = replace(cfg, env_kwargs={"response": str(_table(tmp_path))})
    agent = DQNPolicy(train(cfg, progress=False))  # rebuilds the wait from PTZ-v0's info
    obs, info = plain.reset(seed=1)
    agent.reset(1)
    assert agent._features is seek_observation and agent.act(obs, info) in range(7)


def test_a_training_episode_can_give_up_after_a_run_of_steps_with_nothing_detected(tmp_path):
    import gymnasium as gym

    from harness.train import DQNConfig, GiveUpAfter, make_vec_env

    away = {"routes": ("near",), "weathers": ("clear",), "hours": (12.0, 12.0), "speed_levels": (1,), "away_prob": 1.0}
    env = GiveUpAfter(gym.make("PTZSurrogate-v0", response=_table(tmp_path), scenarios=away), steps=5)
    _, info = env.reset(seed=2)
    assert info["steps_undetected"] == 1
    ends = [env.step(6)[2:4] for _ in range(4)]  # stay: observations 2..5 with nothing detected
    assert ends[:3] == [(False, False)] * 3 and ends[3] == (False, True)  # truncated, not terminated
    assert env.unwrapped.steps == 4
    with pytest.raises(ValueError, match="give_up_after"):
        DQNConfig(give_up_after=0)

    # only the envs the policy learns from give up; an evaluation env plays on
    cfg = DQNConfig(env_id="PTZSurrogate-v0", env_kwargs={"response": str(_table(tmp_path))}, scenarios=away, give_up_after=3)
    for training, steps in ((True, 2), (False, 8)):
        venv = make_vec_env(cfg, training=training)
        venv.reset()
        for step in range(1, 9):
            done = venv.step([6])[2][0]
            if done:
                break
        assert step == steps and (venv.buf_infos[0].get("end_reason") == "gave_up") == training
        venv.close()


def test_a_training_with_ez_greedy_exploration_resumes_with_it(tmp_path):
    from harness.exploration import TemporallyExtendedDQN
    from harness.policies import DQNPolicy
    from harness.train import load_config, train

    over = ["total_timesteps=200", "learning_starts=50", "batch_size=32", "checkpoint_every=100", "eval_every=0",
            f"out={tmp_path / 'run'}", "env_id=PTZSurrogate-v0", "exploration_repeat=3"]
    cfg = replace(load_config(None, over), env_kwargs={"response": str(_table(tmp_path))})
    train(cfg, progress=False)
    path = train(replace(cfg, total_timesteps=300), resume=True, progress=False)
    again = TemporallyExtendedDQN.load(path, device="cpu")
    assert again.num_timesteps == 300 and again.exploration_repeat == 3.0  # not the default: kept across the resume
    assert DQNPolicy(path).act(np.zeros(3, np.float32), {}) in range(7)  # plays as any DQN does


def test_surrogate_eval_counts_the_lost_targets_found_on_each_side(tmp_path):
    from harness.surrogate import evaluate_on_surrogate

    away = {"routes": ["near"], "weathers": ["clear"], "hours": [12.0, 12.0], "speed_levels": [1], "away_prob": 1.0}
    # oracle knows where the target is: it finds it on either side; static never turns, so never
    found = evaluate_on_surrogate("oracle", away, episodes=8, response=_table(tmp_path))
    assert found["right_episodes"] + found["left_episodes"] == 8 and min(found["right_episodes"], found["left_episodes"]) > 0
    assert found["right_successes"] == found["right_episodes"] and found["left_successes"] == found["left_episodes"]
    still = evaluate_on_surrogate("static", away, episodes=8, response=_table(tmp_path))
    assert still["right_successes"] == still["left_successes"] == 0 and still["success"] == 0
    aimed = evaluate_on_surrogate("static", {**away, "away_prob": 0.0}, episodes=2, response=_table(tmp_path))
    assert aimed["right_episodes"] == aimed["left_episodes"] == 0  # aimed at the target: no side to count
