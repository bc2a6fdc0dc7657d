"""Can the target-lost scene be solved from PTZSearch-v0's features, without privileged information?

A scripted controller: ``servo`` while a vehicle is detected; with nothing detected it zooms out to the
widest and pans, reading only what PTZSearch-v0's observation holds (the detected flag, the zoom and
how far the camera has turned since the episode began). ``--sweep`` turns back at +-SWEEP degrees;
``--memoryless`` always pans right, the best a deterministic policy on PTZ-v0's 3-value state can do
(it cannot tell which way it has gone). Runs the ablation suite's "target lost" episodes (the same
scenarios as its table) with YOLOv8n and prints each episode and the success count.

    python scripts/target_lost_check.py --episodes 12            # sweep: 11 of 12 succeed
    python scripts/target_lost_check.py --episodes 12 --memoryless   # 6 of 12
"""

from __future__ import annotations

import argparse

from eval.suite import cell_scenario, load_suite
from harness.env import PTZEnv, search_observation
from harness.policies import ServoPolicy
from scenes.camera import PTZCommand


class SweepingServo:
    """``servo`` on a detected vehicle; otherwise widest zoom and a pan sweep between +-``sweep_deg``."""

    def __init__(self, sweep_deg: float | None):
        self.servo = ServoPolicy()
        self.sweep_deg = sweep_deg
        self.panning = PTZCommand.RIGHT
        self.last: int | None = None

    def act(self, obs, info) -> int:
        features = search_observation(obs, info, self.last)
        detected, zoom_frac, turned_deg = features[3], features[4], info["pan_from_start"]
        if detected:
            action = self.servo.act(obs, info)
        elif zoom_frac > 0:
            action = int(PTZCommand.ZOOM_OUT)
        else:
            if self.sweep_deg is not None:  # pan falls as the camera turns right
                if self.panning == PTZCommand.RIGHT and turned_deg < -self.sweep_deg:
                    self.panning = PTZCommand.LEFT
                elif self.panning == PTZCommand.LEFT and turned_deg > self.sweep_deg:
                    self.panning = PTZCommand.RIGHT
            action = int(self.panning)
        self.last = action
        return action


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=12, help="episodes of the target-lost cell (the suite's scenarios)")
    parser.add_argument("--sweep", type=float, default=18.0, help="degrees either side of the start before the sweep turns")
    parser.add_argument("--memoryless", action="store_true", help="always pan right with nothing detected")
    args = parser.parse_args()
    suite = load_suite("ablation")
    cell = [c.name for c in suite.cells].index("target lost")
    env = PTZEnv(detector="yolov8n-onnx", detector_kwargs={"threads": 1})
    wins = 0
    for episode in range(args.episodes):
        obs, info = env.reset(seed=episode, options={"scenario": cell_scenario(suite, cell, episode)})
        policy = SweepingServo(None if args.memoryless else args.sweep)
        terminated = truncated = False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(policy.act(obs, info))
        wins += bool(terminated)
        print(f"episode {episode}: {'success' if terminated else 'fail'} after {info['steps']} actions", flush=True)
    print(f"{'memoryless' if args.memoryless else f'sweep +-{args.sweep:g} deg'}: {wins} of {args.episodes} succeed")


if __name__ == "__main__":
    main()
