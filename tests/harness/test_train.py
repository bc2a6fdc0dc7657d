import json
from dataclasses import replace

import numpy as np
import pytest

from harness.train import DQNConfig, load_config, train


def _cfg(tmp_path, steps):
    return load_config(None, [f"total_timesteps={steps}", "learning_starts=50", "batch_size=32", "checkpoint_every=100",
                              "eval_every=0", f"out={tmp_path / 'run'}", "scenarios.routes=[near]"])


def test_paper_defaults():
    c = DQNConfig()
    assert (c.learning_rate, c.buffer_size, c.batch_size, c.gamma, c.target_update_interval, c.exploration_eps, c.total_timesteps) == (
        1e-3, 20_000, 256, 0.995, 100, 0.1, 158_720)


def test_an_exploration_schedule_starts_high_and_falls_to_exploration_eps(tmp_path):
    from stable_baselines3 import DQN

    assert DQNConfig().exploration_initial_eps is None  # the paper's constant epsilon by default
    cfg = load_config(None, ["total_timesteps=100", "learning_starts=50", "batch_size=32", "checkpoint_every=100", "eval_every=0",
                             f"out={tmp_path / 'run'}", "scenarios.routes=[near]", "exploration_initial_eps=1.0",
                             "exploration_fraction=0.5"])
    model = DQN.load(str(train(cfg, progress=False)), device="cpu")
    # SB3's schedule takes the share of training left: 1 at the start, 0 at the end
    assert model.exploration_schedule(1.0) == pytest.approx(1.0)
    assert model.exploration_schedule(0.75) == pytest.approx(0.55)
    assert model.exploration_schedule(0.4) == pytest.approx(0.1)
    with pytest.raises(ValueError, match="exploration_initial_eps"):
        load_config(None, ["exploration_initial_eps=1.5"])


def test_smoke_training_and_resume(tmp_path):
    path = train(_cfg(tmp_path, 200), progress=False)
    assert path.is_file() and (path.parent / "config.yaml").is_file()
    assert json.loads((path.parent / "training.json").read_text())["num_timesteps"] == 200
    train(_cfg(tmp_path, 300), resume=True, progress=False)
    meta = json.loads((path.parent / "training.json").read_text())
    assert meta["num_timesteps"] == 300 and meta["resumed_from"].endswith("dqn_200_steps.zip")
    assert [(seg["from_step"], seg["to_step"]) for seg in meta["segments"]] == [(0, 200), (200, 300)]
    assert all(seg["finished"] for seg in meta["segments"])
    assert meta["wall_seconds_total"] == pytest.approx(sum(seg["seconds"] for seg in meta["segments"]), abs=0.2)
    assert meta["training_seconds_total"] == pytest.approx(meta["wall_seconds_total"], abs=0.2)  # no pause
    assert meta["segments"][0]["machine"]["cpus"] >= 1


def test_a_long_gap_between_steps_counts_as_paused_not_as_training(tmp_path, monkeypatch):
    from harness import train as train_module
    from harness.train import TrainingRecord

    clock = iter([0.0, 1.0, 2.0, 1002.0, 1003.0])  # monotonic time at construction, then at each step
    monkeypatch.setattr(train_module.time, "monotonic", lambda: next(clock))
    record = TrainingRecord(tmp_path, None)
    for _ in range(4):
        record.tick()
    record.write(40)
    meta = json.loads((tmp_path / "training.json").read_text())
    assert meta["segments"][0]["paused_seconds"] == 1000.0  # the one gap over PAUSE_S; the 1 s ones are steps
    assert meta["training_seconds_total"] == pytest.approx(meta["wall_seconds_total"] - 1000.0)


def test_a_killed_segment_counts_up_to_the_checkpoint_it_is_resumed_from(tmp_path):
    train(_cfg(tmp_path, 300), progress=False)
    ckpts = tmp_path / "run" / "checkpoints"
    for steps in (200, 300):  # as if killed after the checkpoint at 100
        (ckpts / f"dqn_{steps}_steps.zip").unlink()
    train(_cfg(tmp_path, 350), resume=True, progress=False)
    meta = json.loads((tmp_path / "run" / "training.json").read_text())
    (first, second) = meta["segments"]
    assert (first["from_step"], first["to_step"], second["from_step"]) == (0, 100, 100)
    assert second["to_step"] == meta["num_timesteps"] >= 350  # SB3 finishes its last rollout of train_freq steps


def test_learning_curve_spans_resumed_segments(tmp_path):
    from harness.train import learning_curve

    cfg = replace(_cfg(tmp_path, 120), reward={"max_steps": 25})
    train(cfg, progress=False)
    train(replace(cfg, total_timesteps=240), resume=True, progress=False)
    run = tmp_path / "run"
    # a resumed run starts new monitor files rather than overwriting the first segment's episodes
    assert sorted(p.name for p in (run / "monitor").iterdir()) == ["env0-from0000000.monitor.csv", "env0-from0000120.monitor.csv"]
    df = learning_curve(run)
    assert len(df["r"]) >= 240 // 25 - 1 and (df["l"] <= 25).all()
    assert (np.diff(df["steps"]) > 0).all() and df["steps"][-1] <= 240
    assert set(df["success"]) <= {0.0, 1.0} and ((df["success_rate"] >= 0) & (df["success_rate"] <= 1)).all()
    png = run / "learning_curve.png"
    assert png.is_file() and png.stat().st_size > 5_000
    with pytest.raises(ValueError, match="no monitor files"):
        learning_curve(tmp_path / "elsewhere")
    with pytest.raises(ValueError, match="n_envs=1"):
        train(replace(_cfg(tmp_path, 400), n_envs=2), resume=True, progress=False)


def test_config_errors_name_the_key(tmp_path):
    with pytest.raises(ValueError, match="'gama'.*did you mean 'gamma'"):
        load_config(None, ["gama=0.9"])
    with pytest.raises(ValueError, match="batch_size: expected an integer"):
        load_config(None, ["batch_size=big"])
    with pytest.raises(ValueError, match="gamma"):
        load_config(None, ["gamma=2"])
    bad = tmp_path / "c.yaml"
    bad.write_text("- a list\n")
    with pytest.raises(ValueError, match="mapping"):
        load_config(bad)


def test_corrupt_checkpoint_is_reported(tmp_path):
    ckpt = tmp_path / "run" / "checkpoints"
    ckpt.mkdir(parents=True)
    (ckpt / "dqn_100_steps.zip").write_bytes(b"garbage" * 200)
    with pytest.raises(ValueError, match="could not load checkpoint"):
        train(_cfg(tmp_path, 200), resume=True, progress=False)


def test_ablation_configs_are_the_base_plus_one_override():
    from dataclasses import asdict

    from harness.train import load_config

    base = asdict(load_config("harness/configs/dqn.yaml"))
    for name, key in (("rcon", "use_con"), ("rpos", "use_pos"), ("rthres", "use_threshold")):
        cfg = asdict(load_config(f"harness/configs/dqn_no_{name}.yaml"))
        differ = {k for k in base if base[k] != cfg[k]}
        assert differ == {"reward", "out"} and cfg["reward"] == {key: False}


def test_every_shipped_config_loads_and_differs_from_dqn_only_where_it_says():
    from dataclasses import asdict
    from pathlib import Path

    from harness.train import load_config

    base = asdict(load_config("harness/configs/dqn.yaml"))
    # the attempts made before dqn.yaml took gamma 0.95 keep the paper's 0.995 (base: dqn_gamma0995.yaml)
    expected = {"dqn_seed1": {"seed"}, "dqn_seed2": {"seed"}, "dqn_day": {"scenarios"}, "dqn_gamma0995": {"gamma"}, "dqn_surrogate": {"env_id", "eval_every"},
                "dqn_far": {"gamma", "scenarios"}, "dqn_mix": {"gamma", "scenarios"}, "dqn_rthres075": {"gamma", "reward"},
                "dqn_extended": {"gamma", "env_id"}, "dqn_search": {"gamma", "env_id", "scenarios"}, "dqn_turned": {"gamma", "env_id", "scenarios"}, "dqn_explore": {"gamma", "train_freq", "gradient_steps"},
                "dqn_literal": {"gamma", "exploration_initial_eps", "eval_every", "train_freq", "gradient_steps"},
                "dqn_no_rcon": {"reward"}, "dqn_no_rpos": {"reward"}, "dqn_no_rthres": {"reward"}}
    names = sorted(p.stem for p in Path("harness/configs").glob("*.yaml") if p.stem != "dqn")
    assert names == sorted(expected)  # a new config is added here with what it changes
    for name in names:
        cfg = asdict(load_config(f"harness/configs/{name}.yaml"))
        assert {k for k in base if base[k] != cfg[k]} == expected[name] | {"out"}, name
        assert cfg["out"] == f"runs/train/{name}"


def test_a_shipped_config_that_differs_from_its_yaml_is_reported_by_key(tmp_path):
    import yaml
    from dataclasses import asdict

    from harness.train import shipped_config_changes

    cfg = load_config("harness/configs/dqn_no_rpos.yaml")
    shipped = tmp_path / "config.yaml"
    written = asdict(cfg)
    shipped.write_text(yaml.safe_dump({**written, "out": "elsewhere", "eval_every": 0}))
    assert shipped_config_changes(shipped, cfg) == []  # bookkeeping keys do not count
    del written["net_arch"]  # a key added to DQNConfig after the policy shipped: taken at its default
    shipped.write_text(yaml.safe_dump({**written, "gamma": 0.995}))
    assert shipped_config_changes(shipped, cfg) == ["gamma: 0.995 -> 0.95"]


def test_evaluation_env_has_a_world_of_its_own():
    from harness.env import shared_world
    from harness.train import DQNConfig, make_vec_env

    cfg = DQNConfig(total_timesteps=10, n_envs=1)
    train_env, eval_env = make_vec_env(cfg), make_vec_env(cfg, offset=10_000, own_world=True)
    try:
        assert train_env.envs[0].unwrapped.world is shared_world()
        assert eval_env.envs[0].unwrapped.world is not shared_world()
    finally:
        train_env.close()
        eval_env.close()


def test_learning_curve_drops_episodes_a_resumed_run_redid(tmp_path):
    """A run killed at step 150 and resumed from its checkpoint at 100 redoes steps 100-150: counted once."""
    from harness.train import learning_curve

    mon = tmp_path / "monitor"
    mon.mkdir()

    def write(name, t_start, episodes):
        rows = "".join(f"{r},{n},{t},{why}\n" for r, n, t, why in episodes)
        (mon / name).write_text(f'#{{"t_start": {t_start}, "env_id": "PTZ-v0"}}\nr,l,t,end_reason\n{rows}')

    write("env0-from0000000.monitor.csv", 1000.0, [(1.0, 50, 5.0, "truncated"), (2.0, 50, 10.0, "truncated"),
                                                    (290.0, 50, 15.0, "success")])  # killed after step 150
    write("env0-from0000100.monitor.csv", 2000.0, [(3.0, 50, 5.0, "truncated"), (295.0, 25, 8.0, "success")])
    curve = learning_curve(tmp_path, window=2)
    assert curve["steps"].tolist() == [50, 100, 150, 175]
    assert curve["r"].tolist() == [1.0, 2.0, 3.0, 295.0]
    assert curve["success"].tolist() == [0, 0, 0, 1] and curve["success_rate"].tolist() == [0, 0, 0, 0.5]

    # several runs on one plot (variants compared by success rate); it must be told where to write
    from harness.train import plot_learning_curve

    other = tmp_path / "other"
    (other / "monitor").mkdir(parents=True)
    (other / "monitor" / "env0-from0000000.monitor.csv").write_text(
        '#{"t_start": 0.0}\nr,l,t,end_reason\n290.0,30,1.0,success\n5.0,256,2.0,truncated\n')
    png = plot_learning_curve([tmp_path, other], tmp_path / "both.png", window=2)
    assert png.stat().st_size > 5_000
    with pytest.raises(ValueError, match="name the PNG"):
        plot_learning_curve([tmp_path, other])


def test_greedy_evaluations_span_resumed_segments_and_reach_the_curve(tmp_path):
    from harness.train import greedy_evaluations, plot_learning_curve

    cfg = replace(_cfg(tmp_path, 100), reward={"max_steps": 10}, eval_every=50, eval_episodes=1)
    run = tmp_path / "run"
    assert greedy_evaluations(run) is None
    train(cfg, progress=False)
    train(replace(cfg, total_timesteps=150), resume=True, progress=False)
    assert sorted(p.name for p in (run / "eval").iterdir()) == ["from0000000", "from0000100"]  # the first is not overwritten
    ev = greedy_evaluations(run)
    assert ev["steps"].tolist() == [50, 100, 150] and ev["episodes"] == 1
    assert ((ev["success_rate"] >= 0) & (ev["success_rate"] <= 1)).all() and np.isfinite(ev["r_mean"]).all()
    png = plot_learning_curve(run, tmp_path / "curve.png", window=2)
    assert png.stat().st_size > 5_000


def test_ship_policy_copies_the_policy_its_curve_and_card(tmp_path, monkeypatch):
    import harness.policies as policies
    from harness.train import ship_policy

    monkeypatch.setattr(policies, "POLICIES_DIR", tmp_path / "shipped")
    cfg = replace(_cfg(tmp_path, 120), reward={"max_steps": 25})
    train(cfg, progress=False)
    dest = ship_policy(tmp_path / "run", "mini", command="harness train mini")
    assert {p.name for p in dest.iterdir()} >= {"policy.zip", "config.yaml", "training.json", "card.json", "learning_curve.png",
                                                "policy_map.png", "monitor", "tb"}
    card = json.loads((dest / "card.json").read_text())
    assert card["command"] == "harness train mini" and card["num_timesteps"] == 120 and card["n_envs"] == 1
    assert card["training"]["segments"][0]["machine"]["cpus"] >= 1
    from detectors.registry import detector_version

    assert card["detector_versions"] == [detector_version(cfg.detector)] and len(card["detector_versions"][0]) == 12
    assert card["policy_map"]["nothing detected"] in ("right", "left", "up", "down", "zoom_in", "zoom_out", "stay")


def test_ez_greedy_holds_each_exploratory_action_and_plays_greedy_as_dqn_does(tmp_path):
    import gymnasium as gym
    from stable_baselines3 import DQN
    from stable_baselines3.common.vec_env import DummyVecEnv

    from harness.exploration import TemporallyExtendedDQN

    env = DummyVecEnv([lambda: gym.make("CartPole-v1")] * 2)
    model = TemporallyExtendedDQN("MlpPolicy", env, exploration_initial_eps=1.0, exploration_final_eps=1.0,
                                  learning_starts=0, seed=3, device="cpu")
    model.exploration_rate = 1.0  # explore at every step that is not holding an action already
    obs = np.zeros((2, 4), np.float32)
    runs, holds = [], [[], []]
    for _ in range(400):
        model.predict(obs)
        for i in range(2):
            holds[i].append(int(model._hold_left[i]))
    for seq in holds:  # a hold counts down to 0, then a new one is drawn
        starts = [t for t in range(1, len(seq)) if seq[t] >= seq[t - 1]]
        runs += [seq[t] + 1 for t in starts]
    assert max(runs) <= 32 and max(runs) > 4 and 1 in runs  # zeta(2): mostly 1, now and then long
    assert len(set(runs)) > 3

    model.exploration_rate = 0.0
    greedy = model.predict(obs, deterministic=True)[0]
    assert np.array_equal(greedy, model.policy.predict(obs, deterministic=True)[0])
    model.save(tmp_path / "m.zip")
    assert np.array_equal(DQN.load(tmp_path / "m.zip", device="cpu").predict(obs, deterministic=True)[0], greedy)
    again = TemporallyExtendedDQN.load(tmp_path / "m.zip", device="cpu")
    assert again.exploration_repeat == 2.0 and again.max_repeat == 32
    with pytest.raises(ValueError, match="exploration_repeat"):
        TemporallyExtendedDQN("MlpPolicy", env, exploration_repeat=1.0)
    from harness.train import DQNConfig
    with pytest.raises(ValueError, match="exploration_repeat"):
        DQNConfig(exploration_repeat=0.5)
