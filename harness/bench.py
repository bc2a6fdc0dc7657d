"""Env and training throughput: steps/s in one process, in N workers, and DQN training steps/s."""

from __future__ import annotations

import time

__all__ = ["env_steps_per_second", "vec_env_steps_per_second", "train_steps_per_second"]


def env_steps_per_second(detector: str = "yolov8n-onnx", steps: int = 200, seed: int = 0) -> float:
    from .env import PTZEnv

    env = PTZEnv(detector=detector)
    env.reset(seed=seed)
    rng = __import__("numpy").random.default_rng(seed)
    for _ in range(5):
        env.step(int(rng.integers(7)))
    t = time.perf_counter()
    for _ in range(steps):
        _, _, term, trunc, _ = env.step(int(rng.integers(7)))
        if term or trunc:
            env.reset()
    return steps / (time.perf_counter() - t)


def vec_env_steps_per_second(n_envs: int, detector: str = "yolov8n-onnx", steps: int = 200) -> float:
    import numpy as np

    from .train import DQNConfig, make_vec_env

    venv = make_vec_env(DQNConfig(n_envs=n_envs, detector=detector))
    venv.reset()
    rng = np.random.default_rng(0)
    for _ in range(5):
        venv.step(rng.integers(7, size=n_envs))
    t = time.perf_counter()
    for _ in range(steps // n_envs):
        venv.step(rng.integers(7, size=n_envs))
    rate = (steps // n_envs) * n_envs / (time.perf_counter() - t)
    venv.close()
    return rate


def train_steps_per_second(steps: int = 1500, detector: str = "yolov8n-onnx") -> float:
    import tempfile

    from .train import DQNConfig, train

    with tempfile.TemporaryDirectory() as d:
        cfg = DQNConfig(total_timesteps=steps, learning_starts=200, detector=detector, eval_every=0, checkpoint_every=10**9, out=d)
        t = time.perf_counter()
        train(cfg, progress=False)
        return steps / (time.perf_counter() - t)
