import csv
import json
from dataclasses import replace

import pytest

from harness.errors import UserError
from harness.train import load_config, train
from harness.training_scenes import group_episodes, scenes_table, training_episodes


def _monitor_seeds(path):
    with path.open() as fh:
        fh.readline()
        return [int(row["scenario_seed"]) for row in csv.DictReader(fh)]


def test_replayed_scenes_are_the_ones_each_episode_ran_on_across_a_resume(tmp_path):
    cfg = load_config(None, ["total_timesteps=120", "learning_starts=50", "batch_size=32", "checkpoint_every=60",
                             "eval_every=0", f"out={tmp_path / 'run'}", "reward.max_steps=10",
                             "scenarios.weathers=[clear, fog]", "scenarios.routes=[near, far]"])
    train(cfg, progress=False)
    train(replace(cfg, total_timesteps=200), resume=True, progress=False)
    run = tmp_path / "run"
    first, resumed = (_monitor_seeds(run / "monitor" / f"env0-from{s:07d}.monitor.csv") for s in (0, 120))
    # the resumed segment draws scenes of its own, not the first segment's again
    assert first and resumed and first[: len(resumed)] != resumed
    episodes = training_episodes(run)
    assert [e.scenario.seed for e in episodes] == first + resumed
    assert all(e.length <= 10 for e in episodes) and [e.step for e in episodes] == sorted(e.step for e in episodes)
    rows = group_episodes(episodes, "weather")
    assert {r["group"] for r in rows} <= {"clear", "fog"}
    assert sum(r["episodes"] for r in rows) == len(episodes)
    assert sum(r["step_share"] for r in rows) == pytest.approx(1.0)
    crossed = group_episodes(episodes, "route+weather")
    assert all(", " in r["group"] for r in crossed) and sum(r["episodes"] for r in crossed) == len(episodes)
    assert "| weather | " in scenes_table(episodes, ["weather", "route"])
    with pytest.raises(UserError, match="unknown grouping 'wether'"):
        group_episodes(episodes, "wether")


def test_a_config_the_run_did_not_train_with_is_caught(tmp_path):
    cfg = load_config(None, ["total_timesteps=60", "learning_starts=50", "batch_size=32", "checkpoint_every=60",
                             "eval_every=0", f"out={tmp_path / 'run'}", "reward.max_steps=10"])
    train(cfg, progress=False)
    record = tmp_path / "run" / "training.json"
    meta = json.loads(record.read_text())
    assert meta["segments"][0]["env_seed"] == cfg.seed
    meta["segments"][0]["env_seed"] = cfg.seed + 7
    record.write_text(json.dumps(meta))
    with pytest.raises(UserError, match="not what this run trained with"):
        training_episodes(tmp_path / "run")
    with pytest.raises(UserError, match="no training config"):
        training_episodes(tmp_path)
