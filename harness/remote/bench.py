"""Loopback benchmark: ``PING`` round trip, and steps/s of the same env in-process and over UDP."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

__all__ = ["BenchConfig", "run_benchmark"]


@dataclass
class BenchConfig:
    """What :func:`run_benchmark` measures.

    :param steps: env steps per case (episodes restart as needed).
    :param pings: ``PING`` round trips.
    :param detector: registry name of the detector (both envs).
    :param weights: weights file overriding the detector's.
    :param address: a running server to measure; None starts one in this process on 127.0.0.1.
    :param secret: shared secret for ``address`` (an in-process server gets it too).
    :param max_datagram: datagram size the client asks for.
    :param seed: seed of the first reset and of the actions.
    """

    steps: int = 40
    pings: int = 200
    detector: str = "yolov8n-onnx"
    weights: Optional[str] = None
    address: Optional[str] = None
    secret: Optional[str] = None
    max_datagram: int = 1400
    seed: int = 0


def _time_steps(env, actions: np.ndarray, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Seconds per step, and for a remote env the seconds of it the server's env took."""
    env.reset(seed=seed)
    times, inside = [], []
    for a in actions:
        t = time.perf_counter()
        _, _, term, trunc, _ = env.step(int(a))
        times.append(time.perf_counter() - t)
        inside.append(getattr(env.unwrapped, "env_ms", float("nan")) / 1e3)
        if term or trunc:
            env.reset()
    return np.array(times), np.array(inside)


def run_benchmark(cfg: BenchConfig, progress: Callable[[str], None] = lambda s: None) -> list[tuple[str, float, str]]:
    """Measure; returns ``(case, value, unit)`` rows.

    The in-process server shares this process's world and runs in a thread;
    cases run one after another, so they never render at the same time.
    """
    import gymnasium as gym

    import harness  # noqa: F401 - registers the envs
    from detectors.registry import make_detector

    from .client import ClientConfig, RemoteClient
    from .protocol import MAX_DATAGRAM
    from .server import PTZServer, ServerConfig

    def detector():
        return make_detector(cfg.detector, **({"weights": cfg.weights} if cfg.weights else {}))

    server = None
    address = cfg.address
    if address is None:
        progress("starting a server on 127.0.0.1 (builds the world and detector) ...")
        server = PTZServer(ServerConfig(port=0, detector=cfg.detector, secret=cfg.secret), detector=detector()).start()
        address = server.address_text
    rows: list[tuple[str, float, str]] = []
    actions = np.random.default_rng(cfg.seed).integers(0, 7, cfg.steps)
    try:
        progress(f"{cfg.pings} pings ...")
        client = RemoteClient(address, cfg.secret)
        try:
            client.ping(deadline_s=30.0)  # the first may wait for a server finishing its warm-up
            rtt = []
            for _ in range(cfg.pings):
                t = time.perf_counter()
                client.ping()
                rtt.append(time.perf_counter() - t)
        finally:
            client.close()
        rtt_ms = np.array(rtt) * 1e3
        rows += [("PING round trip, median", float(np.median(rtt_ms)), "ms"),
                 ("PING round trip, p95", float(np.percentile(rtt_ms, 95)), "ms")]

        cases = [(f"remote, JPEG, {cfg.max_datagram} B dgrams", dict(max_datagram=cfg.max_datagram)),
                 (f"remote, JPEG, {MAX_DATAGRAM} B dgrams", dict(max_datagram=MAX_DATAGRAM)),
                 ("remote, no frames", dict(max_datagram=cfg.max_datagram, frames=False))]
        for name, opts in cases:
            progress(f"{cfg.steps} steps: {name} ...")
            env = gym.make("PTZRemote-v0", address=address, secret=cfg.secret, detector=cfg.detector,
                           config=ClientConfig(**opts))
            try:
                t, inside = _time_steps(env, actions, cfg.seed)
            finally:
                env.close()
            # round trip minus the server's env time: what the bridge itself costs (JPEG, JSON, UDP),
            # free of the rendering noise that dominates whole steps
            rows += [(f"{name}: step, median", float(np.median(t)) * 1e3, "ms"),
                     (f"{name}: steps/s", len(t) / float(t.sum()), "1/s"),
                     (f"{name}: bridge overhead, median", float(np.median(t - inside)) * 1e3, "ms")]
        progress(f"{cfg.steps} steps: in-process PTZ-v0 ...")
        env = gym.make("PTZ-v0", detector=detector())
        try:
            t, _ = _time_steps(env, actions, cfg.seed)
        finally:
            env.close()
        local = float(np.median(t)) * 1e3
        rows += [("in-process PTZ-v0: step, median", local, "ms"), ("in-process PTZ-v0: steps/s", len(t) / float(t.sum()), "1/s")]
    finally:
        if server is not None:
            server.stop()
    return rows
