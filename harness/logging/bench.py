"""Synthetic episodes (no SAPIEN, no detector) and the logging-overhead benchmark.

:func:`synthetic_steps` yields what a :class:`~harness.env.PTZEnv` episode
hands the logger: a frame that looks like a road scene (sky gradient, a
road, a vehicle-sized block that grows as the camera zooms, sensor noise),
:class:`~detectors.base.Detections`, and an ``info`` dict with every key the
env sets. The tests and :func:`logging_overhead` both use it.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any, Iterator, Optional

import numpy as np

__all__ = ["synthetic_steps", "logging_overhead"]


def synthetic_steps(steps: int, width: int = 320, height: int = 240, seed: int = 0,
                    end_reason: str = "truncated") -> Iterator[tuple[int, np.ndarray, Any, dict, Optional[int], Optional[float]]]:
    """Yield ``(step, frame_rgb, detections, info, action, reward)`` for step 0 (reset) to ``steps``.

    Every third step has no detection (empty boxes, zero confidence) and
    every fifth has no ground truth for the target, so loggers must handle
    both; odd steps have a decoy in view (in ``gt_objects``) that is also
    detected, except on the steps without detections.

    :param steps: actions after the reset frame.
    :param width: frame width.
    :param height: frame height.
    :param seed: seed of the noise and the actions.
    :param end_reason: the last step's ``end_reason``.
    """
    from detectors.base import Detections
    from harness.env import state_from_detections
    from harness.reward import RewardConfig

    rng = np.random.default_rng(seed)
    yy = np.linspace(0, 1, height, dtype=np.float32)[:, None, None]
    base = np.concatenate([np.broadcast_to(0.45 + 0.4 * (1 - yy), (height, width, 1)),
                           np.broadcast_to(0.55 + 0.3 * (1 - yy), (height, width, 1)),
                           np.broadcast_to(0.75 + 0.2 * (1 - yy), (height, width, 1))], axis=2)
    base[int(height * 0.55):] = (0.33, 0.33, 0.35)  # road
    base = (base * 255).astype(np.uint8)
    total = 0.0
    zoom, pan, tilt = 1.0, 5.0, -4.0
    for step in range(steps + 1):
        action = None if step == 0 else int(rng.integers(0, 7))
        if action == 4:
            zoom = min(zoom + 0.3, 16.0)
        elif action == 5:
            zoom = max(zoom - 0.3, 1.0)
        elif action in (0, 1):
            pan += -0.8 if action == 0 else 0.8
        elif action in (2, 3):
            tilt += 0.4 if action == 2 else -0.4
        frame = base.copy()
        bw, bh = int(18 * zoom), int(10 * zoom)
        cx = int(width / 2 + 40 * np.sin(step / 7)) - bw // 2
        cy = int(height * 0.6)
        x0, y0, x1, y1 = max(cx, 0), max(cy, 0), min(cx + bw, width - 1), min(cy + bh, height - 1)
        frame[y0:y1, x0:x1] = (180, 30, 30)
        noise = rng.integers(-6, 7, size=frame.shape, dtype=np.int16)
        frame = np.clip(frame.astype(np.int16) + noise, 0, 255).astype(np.uint8)
        gt = np.array([x0, y0, x1, y1], np.float32)
        conf = 0.0 if step % 3 == 2 else float(np.clip(0.3 + 0.04 * step * zoom / 2, 0, 0.99))
        if conf > 0:
            boxes = [gt + rng.normal(0, 1.5, 4).astype(np.float32)]
            scores, ids = [conf], [0]
            if step % 2:
                boxes.append(np.array([10, 150, 40, 170], np.float32))
                scores.append(0.41)
                ids.append(1)
            dets = Detections(np.array(boxes), np.array(scores), np.array(ids))
        else:
            dets = Detections()
        best = dets.best(0)
        state, _, _, _ = state_from_detections(dets, width, height, RewardConfig().G)
        info: dict[str, Any] = {
            "state": state, "confidence": conf, "detected": best is not None,
            "box": None if best is None else np.asarray(best[0], np.float32),
            "pan": pan, "tilt": tilt, "zoom": zoom, "time_s": 0.0 if step == 0 else step * 2.0 / zoom,
            "gt_box": None if step % 5 == 4 else gt, "gt_visible": 0.0 if step % 5 == 4 else 0.8,
            "gt_objects": ([] if step % 5 == 4 else [{"name": "target", "cls": "vehicle", "box": gt.tolist(), "is_target": True}])
                          + ([{"name": "decoy0", "cls": "decoy", "box": [10.0, 150.0, 40.0, 170.0], "is_target": False}]
                             if step % 2 else []),
            "camera_xyz": np.array([0.0, 0.0, 8.0]), "target_xyz": np.array([80.0, 40 * np.sin(step / 7) / 4, 0.0]),
        }
        reward: Optional[float] = None
        if step > 0:
            r_pos, r_con = 0.5 + 0.01 * (step % 10), conf
            reward = 0.7 * r_pos + 0.3 * r_con
            total += reward
            info.update(r_pos=r_pos, r_con=r_con, reward_unclipped=reward, reward_clipped=reward, action=action,
                        steps=step, total_reward=total)
            if step == steps:
                info.update(end_reason=end_reason, r_complete=0.0)
        yield step, frame, dets, info, action, reward


def logging_overhead(steps: int = 200, width: int = 320, height: int = 240, out_dir: Optional[str | Path] = None,
                     verbose: bool = True) -> dict[str, float]:
    """Milliseconds per step of logging at the default settings (JPEG frames, boxes, scalars).

    Measures :meth:`EpisodeLogger.log_step` alone (frames are made before
    the clock starts) for both formats together and for each alone, plus the
    JPEG encoding they share, and prints the figures.

    :param steps: steps per case.
    :param width: frame width.
    :param height: frame height.
    :param out_dir: where the files go (default: a temporary folder, removed).
    :param verbose: print the figures.
    :returns: wall ms per step by case (``both``, ``mcap``, ``rrd``, ``jpeg``), ``both_cpu`` (CPU ms per step of
        the two-format case, background threads included) and ``close_ms`` (closing that episode).
    """
    from .episode import EpisodeLogger
    from .record import encode_jpeg

    data = list(synthetic_steps(steps - 1, width, height))
    figures: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(out_dir) if out_dir is not None else Path(tmp)
        # Warm-up: the first logger pays for imports and schema building; not part of a step.
        EpisodeLogger(root, "bench", "warmup").close()
        for case, formats in (("both", ("mcap", "rrd")), ("mcap", ("mcap",)), ("rrd", ("rrd",))):
            log = EpisodeLogger(root, "bench", f"bench-{case}", formats=formats)
            t, c = time.perf_counter(), time.process_time()
            for step, frame, dets, info, action, reward in data:
                log.log_step(step, frame, dets, info, action, reward)
            figures[case] = 1e3 * (time.perf_counter() - t) / len(data)
            cpu = time.process_time()
            t = time.perf_counter()
            log.close({"steps": len(data) - 1})
            if case == "both":
                figures["close_ms"] = 1e3 * (time.perf_counter() - t)
                # CPU time of the whole process (the SDK's writer threads included) up to the close: the
                # figure to trust on a busy machine, where wall time also counts other processes' turns.
                figures["both_cpu"] = 1e3 * (cpu - c) / len(data)
        t = time.perf_counter()
        for _, frame, *_ in data:
            encode_jpeg(frame)
        figures["jpeg"] = 1e3 * (time.perf_counter() - t) / len(data)
    if verbose:
        for k, v in figures.items():
            unit = "ms" if k == "close_ms" else "ms/step"
            print(f"{k:>8s}: {v:7.3f} {unit}")
    return figures
