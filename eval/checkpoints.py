"""Choose a training run's checkpoint by a greedy evaluation on scenes drawn as its training drew them.

A DQN's last checkpoint need not be its best greedy policy: two policies in ``results/ANALYSIS.md``
had good training curves (under epsilon 0.1) and poor greedy ones, and SB3's in-training
evaluation (5 episodes every 10,000 steps) is too small to tell checkpoints apart. Here every
checkpoint plays the same N episodes (the same scenarios, paired), greedily, under ``PTZ-v0``'s
reward, through the suite runner; the best is the highest success rate, ties broken by R_total.
The winner's figure is optimistic (the best of several noisy estimates): evaluate the chosen
policy on the suites before reading anything into it.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import yaml

from .runner import read_results, run_suite
from .tables import Stat, diff_ci, stat

__all__ = ["CheckpointScore", "best_of", "find_checkpoints", "select_checkpoint", "write_selection"]

_STEP = re.compile(r"dqn_(\d+)_steps\.zip$")


@dataclass
class CheckpointScore:
    """One checkpoint's greedy evaluation."""

    steps: int
    path: Path
    success: Stat
    r_total: Stat
    per_episode: dict[int, tuple[float, float]]
    """episode index -> (success, R_total), for paired comparisons"""


def find_checkpoints(run_dir: Path | str, last: Optional[int] = None) -> list[tuple[int, Path]]:
    """``(steps, zip)`` of a run's checkpoints and its final ``policy.zip``, by steps; the ``last`` N only if given.

    :raises FileNotFoundError: a folder with no checkpoint at all.
    """
    run_dir = Path(run_dir)
    found = {int(m[1]): p for p in (run_dir / "checkpoints").glob("dqn_*_steps.zip") if (m := _STEP.search(p.name))}
    record = run_dir / "training.json"
    if (run_dir / "policy.zip").is_file() and record.is_file():
        found[int(json.loads(record.read_text())["num_timesteps"])] = run_dir / "policy.zip"
    if not found:
        raise FileNotFoundError(f"{run_dir}: no checkpoints (checkpoints/dqn_N_steps.zip) and no policy.zip to evaluate")
    ordered = sorted(found.items())
    return ordered[-last:] if last else ordered


def _suite(run_dir: Path, checkpoints: list[tuple[int, Path]], episodes: int, seed: int, max_steps: int) -> dict:
    cfg = yaml.safe_load((run_dir / "config.yaml").read_text())
    return {
        "name": "checkpoints",
        "description": f"greedy evaluation of the checkpoints of {run_dir}, on scenes drawn as its training drew them",
        "table": "smoke",
        "detectors": [cfg.get("detector", "yolov8n-onnx")],
        "policies": [f"dqn:{path.resolve()}" for _, path in checkpoints],
        "baselines": [],
        "cells": [{"name": "training", "distribution": cfg.get("scenarios") or {}}],
        "episodes": {"quick": episodes, "paper": episodes},
        "seed": seed,
        "max_steps": max_steps,
    }


def select_checkpoint(run_dir: Path | str, out: Path | str | None = None, episodes: int = 30, last: Optional[int] = None,
                      workers: int = 1, seed: int = 7, max_steps: int = 256, resume: bool = False) -> list[CheckpointScore]:
    """Evaluate a run's checkpoints greedily on the same ``episodes`` scenes each; returns them by steps.

    :param run_dir: a ``harness train`` run folder (``config.yaml``, ``checkpoints/``, maybe ``policy.zip``).
    :param out: the evaluation's run folder (default ``RUN_DIR/selection``).
    :param last: only the last N checkpoints (the final policy counts as one).
    :param seed: the scenes' seed (another stream than training's).
    :param resume: continue an interrupted evaluation in ``out``.
    """
    run_dir = Path(run_dir)
    if not (run_dir / "config.yaml").is_file():
        raise FileNotFoundError(f"{run_dir}: not a training run folder (no config.yaml)")
    if episodes < 2:
        raise ValueError(f"--episodes must be 2 or more, got {episodes}")
    checkpoints = find_checkpoints(run_dir, last)
    out = Path(out) if out is not None else run_dir / "selection"
    out.mkdir(parents=True, exist_ok=True)
    suite_path = out / "suite.yaml"
    suite_path.write_text(yaml.safe_dump(_suite(run_dir, checkpoints, episodes, seed, max_steps), sort_keys=False))
    run_suite(str(suite_path), scale="quick", out=out, workers=workers, resume=resume, log_episodes=False)
    results = read_results(out)
    scores = []
    for steps, path in checkpoints:
        mine = [r for r in results if r["policy"] == f"dqn:{path.resolve()}"]
        per_episode = {r["episode"]: (float(r["success"]), float(r["R_total"])) for r in mine}
        scores.append(CheckpointScore(steps, path, stat(v[0] for v in per_episode.values()),
                                      stat(v[1] for v in per_episode.values()), per_episode))
    return scores


def best_of(scores: list[CheckpointScore]) -> CheckpointScore:
    """The highest success rate, ties broken by R_total, then by the later checkpoint."""
    return max(scores, key=lambda s: (s.success.mean, s.r_total.mean, s.steps))


def write_selection(scores: list[CheckpointScore], out: Path | str) -> Path:
    """``selection.md`` (a table: each checkpoint against the last) and ``selection.png`` in ``out``; returns the table."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    out = Path(out)
    best, final = best_of(scores), scores[-1]
    lines = ["| steps | checkpoint | success | R_total | success − last [95% CI] |", "|---|---|---|---|---|"]
    for s in scores:
        mark = " **(best)**" if s is best else ""
        versus = "–" if s is final else diff_ci({k: v[0] for k, v in s.per_episode.items()},
                                                 {k: v[0] for k, v in final.per_episode.items()}, pct=True)
        lines.append(f"| {s.steps:,}{mark} | `{s.path.name}` | {s.success.fmt(pct=True)} | {s.r_total.fmt(1)} | {versus} |")
    n = best.success.n
    lines += ["", f"Greedy, {n} episodes per checkpoint on the same scenes (paired), drawn as the training drew them. "
              f"Best: {best.steps:,} steps (`{best.path}`). The best of {len(scores)} noisy estimates is optimistic: "
              "judge the chosen checkpoint on the suites, not on this figure."]
    table = out / "selection.md"
    table.write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(figsize=(6, 3.2))
    xs = [s.steps for s in scores]
    ax.errorbar(xs, [s.success.mean for s in scores],
                yerr=[[s.success.mean - s.success.lo for s in scores], [s.success.hi - s.success.mean for s in scores]],
                fmt="o-", capsize=3)
    ax.plot([best.steps], [best.success.mean], "r*", ms=14, label="best")
    ax.xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda x, _: f"{x / 1000:g}k"))
    ax.set(xlabel="training steps", ylabel="greedy success rate", ylim=(-0.05, 1.05),
           title=f"checkpoints, {n} greedy episodes each (95% CI)")
    ax.grid(alpha=0.3)
    ax.legend(loc="best")
    fig.tight_layout()
    fig.savefig(out / "selection.png", dpi=110)
    plt.close(fig)
    return table
