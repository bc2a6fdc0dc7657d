"""Can the target-lost scene be solved without privileged information? ``servo`` with a built-in search.

``servo@sweep=DEG,sweep_after=1`` (:class:`harness.policies.PanSweep`): ``servo`` while a vehicle is
detected; with nothing detected, the widest zoom, the starting tilt, and a pan that turns back at
+-DEG degrees from the start, reading only the camera's own encoders (what ``PTZSearch-v0``'s
observation holds). ``--memoryless`` never turns back (``sweep=inf``: always right), the best a
deterministic policy on PTZ-v0's 3-value state can do (it cannot tell which way it has gone). Runs
the ablation suite's "target lost" episodes (the same scenarios as its table) with YOLOv8n and
prints each episode and the success count.

    python scripts/target_lost_check.py --episodes 12                # 12 of 12 succeed
    python scripts/target_lost_check.py --episodes 12 --memoryless   # 7 of 12
"""

from __future__ import annotations

import argparse

from eval.suite import cell_scenario, load_suite
from harness.env import PTZEnv
from harness.policies import make_policy


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=12, help="episodes of the target-lost cell (the suite's scenarios)")
    parser.add_argument("--sweep", type=float, default=18.0, help="degrees either side of the start before the sweep turns")
    parser.add_argument("--memoryless", action="store_true", help="always pan right with nothing detected")
    args = parser.parse_args()
    name = f"servo@sweep={'inf' if args.memoryless else f'{args.sweep:g}'},sweep_after=1"
    policy = make_policy(name)
    suite = load_suite("ablation")
    cell = [c.name for c in suite.cells].index("target lost")
    env = PTZEnv(detector="yolov8n-onnx", detector_kwargs={"threads": 1})
    wins = 0
    for episode in range(args.episodes):
        obs, info = env.reset(seed=episode, options={"scenario": cell_scenario(suite, cell, episode)})
        policy.reset(episode)
        terminated = truncated = False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        wins += bool(terminated)
        print(f"episode {episode}: {'success' if terminated else 'fail'} after {info['steps']} actions", flush=True)
    print(f"{name}: {wins} of {args.episodes} succeed")


if __name__ == "__main__":
    main()
