"""Where a training's steps went: each episode of a run joined to the scene its env drew.

The Monitor CSVs of a run (``RUN/monitor/env{i}-from{step}.monitor.csv``) hold each episode's
length and end reason, not its scene. Scenes are drawn only by the env's ``np_random``, seeded
once per segment (``training.json``'s ``env_seed``, :func:`harness.train.segment_seed`), so
replaying the draws from that seed gives every episode's scene, in order. Grouped by weather,
lighting, route, speed level and decoy, that shows which scenes fill the replay buffer: an
episode that fails runs all 256 actions, one that succeeds often ends in 25, so a scene that
is hopeless for the detector takes a far larger share of the steps than of the episodes.
"""
from __future__ import annotations

import csv
import json
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path

from gymnasium.utils import seeding

from harness.env import ScenarioDistribution
from harness.errors import UserError
from harness.train import load_config
from scenes.atmosphere import lighting_name
from scenes.spec import CameraSpec, ScenarioSpec

__all__ = ["TrainingEpisode", "training_episodes", "GROUPINGS", "group_episodes", "scenes_table"]


@dataclass(frozen=True)
class TrainingEpisode:
    """One training episode: the scene drawn for it and how it ended."""

    scenario: ScenarioSpec
    length: int
    success: bool
    step: int
    """training step (all envs) at which the episode ended, approximately: segment start + envs x the env's steps"""


GROUPINGS = {
    "weather": lambda s: s.weather_name or "custom",
    "lighting": lambda s: lighting_name(s.hour, s.weather),
    "route": lambda s: s.route,
    "speed": lambda s: f"level {s.speed_level}" if s.route == "drive" else "static",
    "decoy": lambda s: "decoy" if s.decoys else "none",
}
"""how :func:`group_episodes` can split episodes, by name"""


def training_episodes(run_dir: Path | str, config: Path | str | None = None) -> list[TrainingEpisode]:
    """Every episode of a training run with its scene, all envs and segments.

    :param run_dir: the run folder (``training.json``, ``monitor/``; a run or shipped policy, or a stash).
    :param config: the training config (default ``RUN_DIR/config.yaml``, which ``harness train`` writes).
    :raises UserError: a folder that is not a training run (no config, no Monitor CSVs).
    """
    run = Path(run_dir)
    config = Path(config) if config is not None else run / "config.yaml"
    if not config.is_file():
        raise UserError(f"{run}: no training config {config} (harness train writes RUN_DIR/config.yaml; "
                        "for a stash, pass --config harness/configs/NAME.yaml)")
    cfg = load_config(config)
    monitors = sorted((run / "monitor").glob("env*-from*.monitor.csv"))
    if not monitors:
        raise UserError(f"{run}: no Monitor CSVs in {run / 'monitor'}")
    record = json.loads((run / "training.json").read_text()) if (run / "training.json").is_file() else {}
    # runs trained before segments recorded their seed: every segment was seeded with the config's
    seeds = {int(seg.get("from_step", 0)): seg.get("env_seed", cfg.seed) for seg in record.get("segments", [])}
    dist, camera = ScenarioDistribution(**cfg.scenarios), CameraSpec()
    episodes: list[TrainingEpisode] = []
    for path in monitors:
        rank, start = _parse_monitor_name(path)
        rng, _ = seeding.np_random(int(seeds.get(start, cfg.seed)) + rank)
        env_steps = 0
        with path.open() as fh:
            fh.readline()  # Monitor's JSON header
            for i, row in enumerate(csv.DictReader(fh), 1):
                env_steps += int(row["l"])
                scenario = dist.sample(rng, camera)
                # CSVs written since the column exists name each episode's scene: the replay must agree
                if row.get("scenario_seed") not in (None, "", "-1") and int(row["scenario_seed"]) != scenario.seed:
                    raise UserError(f"{path}: episode {i} ran on scene seed {row['scenario_seed']}, "
                                    f"but replaying the draws from seed {seeds.get(start, cfg.seed) + rank} gives "
                                    f"{scenario.seed}: {config} or the env_seed in training.json is not what this run trained with")
                episodes.append(TrainingEpisode(scenario, int(row["l"]), row.get("end_reason") == "success",
                                                start + cfg.n_envs * env_steps))
    return sorted(episodes, key=lambda e: e.step)


def _parse_monitor_name(path: Path) -> tuple[int, int]:
    name = path.name.split(".")[0]  # env0-from0040000
    env, start = name.split("-from")
    return int(env.removeprefix("env")), int(start)


def group_episodes(episodes: list[TrainingEpisode], by: str) -> list[dict]:
    """Episodes, share of the steps and success rate per group.

    :param by: one of :data:`GROUPINGS`, or several joined by ``+`` (``route+lighting``: one group per pair).
    """
    names = by.split("+")
    unknown = [n for n in names if n not in GROUPINGS]
    if unknown:
        raise UserError(f"unknown grouping {', '.join(map(repr, unknown))}: choose from {', '.join(GROUPINGS)} (or join them with +)")
    groups: dict[str, list[TrainingEpisode]] = defaultdict(list)
    for e in episodes:
        groups[", ".join(GROUPINGS[n](e.scenario) for n in names)].append(e)
    total = max(sum(e.length for e in episodes), 1)
    return [{"group": name, "episodes": len(g), "episode_share": len(g) / len(episodes),
             "step_share": sum(e.length for e in g) / total, "success": sum(e.success for e in g) / len(g),
             "mean_length": sum(e.length for e in g) / len(g)}
            for name, g in sorted(groups.items())]


def scenes_table(episodes: list[TrainingEpisode], groupings: list[str]) -> str:
    """A Markdown table: for each grouping and group, episodes, share of episodes and steps, success."""
    lines = ["| grouping | group | episodes | share of episodes | share of steps | success | mean length |",
             "|---|---|---|---|---|---|---|"]
    for by in groupings:
        for row in group_episodes(episodes, by):
            lines.append(f"| {by} | {row['group']} | {row['episodes']} | {row['episode_share']:.0%} | {row['step_share']:.0%} "
                         f"| {row['success']:.0%} | {row['mean_length']:.0f} |")
    return "\n".join(lines)
