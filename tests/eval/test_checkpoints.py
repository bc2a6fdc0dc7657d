"""Choosing a training run's checkpoint by a greedy evaluation (eval.checkpoints, `harness select-checkpoint`)."""

import json
import sys
from dataclasses import asdict

import gymnasium as gym
import numpy as np
import pytest
import yaml

from eval.checkpoints import CheckpointScore, best_of, find_checkpoints, select_checkpoint, write_selection
from eval.runner import read_results
from eval.tables import stat


class _Spaces(gym.Env):
    """PTZ-v0's spaces only: enough to build and save a DQN without a world."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
    action_space = gym.spaces.Discrete(7)


def _always(action: int, path):
    """Save a DQN whose greedy action is ``action`` whatever it sees."""
    import torch
    from stable_baselines3 import DQN

    model = DQN("MlpPolicy", _Spaces(), learning_starts=0, seed=0)
    last = model.q_net.q_net[-1]
    with torch.no_grad():
        last.weight.zero_()
        last.bias.copy_(torch.nn.functional.one_hot(torch.tensor(action), 7).float())
    model.save(path)


def _run(tmp_path, steps_actions):
    from harness.train import load_config

    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    cfg = load_config(None, [f"out={run}", "scenarios.routes=[near]", "scenarios.weathers=[clear]", "scenarios.hours=[11, 13]"])
    (run / "config.yaml").write_text(yaml.safe_dump(asdict(cfg)))
    for steps, action in steps_actions:
        _always(action, run / "checkpoints" / f"dqn_{steps}_steps.zip")
    return run


def test_every_checkpoint_plays_the_same_scenes_with_its_own_weights(tmp_path):
    run = _run(tmp_path, [(10, 6), (20, 4), (30, 6)])  # stay, zoom in, stay
    assert [s for s, _ in find_checkpoints(run)] == [10, 20, 30] and [s for s, _ in find_checkpoints(run, last=2)] == [20, 30]
    scores = select_checkpoint(run, episodes=2, last=2, max_steps=6)
    assert [s.steps for s in scores] == [20, 30] and all(s.success.n == 2 for s in scores)
    results = read_results(run / "selection")
    assert len(results) == 4 and {r["detector"] for r in results} == {"yolov8n-onnx"}
    by_ckpt = {r["policy"].rsplit("_", 2)[-2]: r for r in results if r["episode"] == 0}
    assert set(by_ckpt["20"]["action_trace"]) == {"4"} and set(by_ckpt["30"]["action_trace"]) == {"6"}
    # the same scenario for each checkpoint (paired), drawn from the training's distribution
    assert len({r["conditions"]["weather"] for r in results}) == 1 and {r["conditions"]["weather"] for r in results} == {"clear"}
    assert all(set(s.per_episode) == {0, 1} for s in scores)
    table = write_selection(scores, run / "selection").read_text()
    assert "| 20 " in table and "dqn_30_steps.zip" in table and "(best)" in table
    assert (run / "selection" / "selection.png").stat().st_size > 5_000


def _score(steps, successes, returns):
    return CheckpointScore(steps, None, stat(successes), stat(returns), dict(enumerate(zip(successes, returns))))


def test_the_best_checkpoint_is_the_most_successful_then_the_highest_return():
    a, b, c = _score(10, [1, 0], [200, 100]), _score(20, [1, 1], [150, 150]), _score(30, [1, 1], [160, 160])
    assert best_of([a, b, c]) is c
    assert best_of([a, b]) is b  # more successes beat a higher return
    assert best_of([b, _score(40, [1, 1], [150, 150])]).steps == 40  # a tie goes to the later checkpoint


def test_cli_names_what_is_wrong_and_ships_the_best(tmp_path, monkeypatch, capsys):
    import harness.policies as policies
    from harness.cli import main

    with pytest.raises(SystemExit) as e:
        main(["select-checkpoint", str(tmp_path)])
    assert e.value.code == 2 and "no config.yaml" in " ".join(capsys.readouterr().err.split())
    empty = _run(tmp_path / "empty", [])
    with pytest.raises(SystemExit) as e:
        main(["select-checkpoint", str(empty)])
    assert e.value.code == 2 and "no checkpoints" in " ".join(capsys.readouterr().err.split())

    run = _run(tmp_path, [(10, 6), (20, 6)])
    (run / "training.json").write_text(json.dumps({"num_timesteps": 25, "segments": []}))  # the run went on past its last checkpoint
    monkeypatch.setattr(policies, "POLICIES_DIR", tmp_path / "shipped")
    argv = ["select-checkpoint", str(run), "--episodes", "2", "--max-steps", "4", "--ship", "mini"]
    monkeypatch.setattr(sys, "argv", ["harness", *argv])  # the card records the command line
    main(argv)
    card = json.loads((tmp_path / "shipped" / "mini" / "card.json").read_text())
    assert card["checkpoint"]["file"] == "dqn_20_steps.zip" and card["checkpoint"]["episodes"] == 2
    assert card["num_timesteps"] == 20 and card["training"]["num_timesteps"] == 25  # the policy's steps, and the run's
    assert card["command"] == "harness " + " ".join(argv)
    assert "selection.md" in capsys.readouterr().out
