"""Does PTZSurrogate-v0's stand-in score a scene's first frame as the real detector does?

Resets PTZ-v0 (rendered, YOLOv8n) and PTZSurrogate-v0 (geometry, YOLOv8n's measured response) with the
same seeds on a suite's first cell and compares the first frame's target height and detector score:
the mean, the share above 0.9 (the success threshold) and the share missed, overall and per weather.
The scenes are the same; the scores are compared as distributions (the stand-in's quantile for an
episode is its own draw, not the rendered car's).

    python scripts/surrogate_first_frames.py --suite confidence --episodes 100   # about 40 s
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import harness  # noqa: F401 - registers the envs
from eval.suite import load_suite
from harness.surrogate import PTZSurrogateEnv


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="confidence", help="suite whose first cell draws the scenes")
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--seed", type=int, default=2000)
    parser.add_argument("--draws", default="persistent", help="the stand-in's draws: persistent or independent")
    args = parser.parse_args()

    scenarios = dict(load_suite(args.suite).cells[0].distribution)
    real = gym.make("PTZ-v0", scenarios=scenarios).unwrapped
    stand_in = PTZSurrogateEnv(scenarios=scenarios, draws=args.draws)
    rows = []
    for i in range(args.episodes):
        _, seen = real.reset(seed=args.seed + i)
        _, drawn = stand_in.reset(seed=args.seed + i)
        rows.append((real.world.spec.weather_name or "clear", seen["confidence"], drawn["confidence"],
                     seen["gt_box"][3] - seen["gt_box"][1], drawn["gt_box"][3] - drawn["gt_box"][1]))
    real.close()

    def line(label: str, sel: list) -> str:
        r, s = np.array([x[1] for x in sel]), np.array([x[2] for x in sel])
        return (f"{label:10s} n={len(sel):3d}  PTZ-v0: mean {r.mean():.3f}, >0.9 {np.mean(r > 0.9):.0%}, missed {np.mean(r == 0):.0%}"
                f"  |  surrogate: mean {s.mean():.3f}, >0.9 {np.mean(s > 0.9):.0%}, missed {np.mean(s == 0):.0%}")

    heights = np.array([(x[3], x[4]) for x in rows])
    print(f"{args.suite}, first frames of {args.episodes} episodes (seeds {args.seed}-{args.seed + args.episodes - 1}); "
          f"target height median {np.median(heights[:, 0]):.1f} px rendered, {np.median(heights[:, 1]):.1f} px in the geometry")
    print(line("all", rows))
    for weather in sorted({x[0] for x in rows}):
        print(line(weather, [x for x in rows if x[0] == weather]))


if __name__ == "__main__":
    main()
