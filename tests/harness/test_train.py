import json
from dataclasses import replace

import pytest

from harness.train import DQNConfig, load_config, train


def _cfg(tmp_path, steps):
    return load_config(None, [f"total_timesteps={steps}", "learning_starts=50", "batch_size=32", "checkpoint_every=100",
                              "eval_every=0", f"out={tmp_path / 'run'}", "scenarios.routes=[near]"])


def test_paper_defaults():
    c = DQNConfig()
    assert (c.learning_rate, c.buffer_size, c.batch_size, c.gamma, c.target_update_interval, c.exploration_eps, c.total_timesteps) == (
        1e-3, 20_000, 256, 0.995, 100, 0.1, 158_720)


def test_smoke_training_and_resume(tmp_path):
    path = train(_cfg(tmp_path, 200), progress=False)
    assert path.is_file() and (path.parent / "config.yaml").is_file()
    assert json.loads((path.parent / "training.json").read_text())["num_timesteps"] == 200
    train(_cfg(tmp_path, 300), resume=True, progress=False)
    meta = json.loads((path.parent / "training.json").read_text())
    assert meta["num_timesteps"] == 300 and meta["resumed_from"].endswith("dqn_200_steps.zip")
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
