"""Run one evaluation episode and measure it (executed inside a worker process).

Each worker keeps its SAPIEN scene, detectors and policies between jobs.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

__all__ = ["EpisodeJob", "run_episode", "decoy_vehicle_score", "judge_decoy", "conditions_of", "HOLD_STEPS"]

#: "detector + policy" confidence is the mean over the episode's last HOLD_STEPS steps
HOLD_STEPS = 20
#: a decoy counts as "taken for a vehicle" while a vehicle box of this score overlaps it
DECOY_SCORE = 0.5


@dataclass
class EpisodeJob:
    id: str
    suite: str
    cell: str
    detector: str
    policy: str
    episode: int
    seed: int
    scenario_json: str
    max_steps: int = 256
    log_dir: Optional[str] = None
    """write MCAP and Rerun logs of the episode here (None: no logs)"""
    run_id: str = "run"
    policy_version: str = ""
    """the learned policy's weights fingerprint (:func:`harness.policies.policy_version`); "" for a baseline"""
    detector_version: str = ""
    """the detector's weights fingerprint (:func:`detectors.registry.detector_version`)"""
    aim: str = "target"
    """where the cell's camera starts: ``target``, ``decoy`` (the oracle then inspects the decoy) or ``away``"""
    extra: dict[str, Any] = field(default_factory=dict)


_ENVS: dict[str, Any] = {}
_POLICIES: dict[str, Any] = {}


def _env(detector: str, max_steps: int):
    from harness.env import PTZEnv

    key = detector
    if key not in _ENVS:
        _ENVS[key] = PTZEnv(detector=detector)
    env = _ENVS[key]
    from dataclasses import replace

    env.reward_cfg = replace(env.reward_cfg, max_steps=max_steps)
    return env


def _policy(name: str, seed: int, camera, aim: str = "target"):
    from harness.policies import OraclePolicy, ServoPolicy, make_policy

    if name not in _POLICIES:
        _POLICIES[name] = make_policy(name, seed=seed)
    p = _POLICIES[name]
    if isinstance(p, ServoPolicy) and p.camera != camera:  # its dead zones follow the scenario's camera
        p = _POLICIES[name] = p.for_camera(camera)
    if isinstance(p, OraclePolicy):  # a camera started on a decoy: the oracle inspects it (Table 3's upper bound)
        p.follow = "decoy" if aim == "decoy" else "target"
    p.reset(seed)
    return p


def _iou(a, b) -> float:
    x0, y0 = max(a[0], b[0]), max(a[1], b[1])
    x1, y1 = min(a[2], b[2]), min(a[3], b[3])
    inter = max(x1 - x0, 0) * max(y1 - y0, 0)
    union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter
    return inter / union if union > 0 else 0.0


def decoy_vehicle_score(detections, gt_objects: list[dict]) -> float | None:
    """Best 'vehicle' score on a box overlapping a decoy (IoU >= 0.3); None when no decoy is in view."""
    decoys = [o["box"] for o in gt_objects if o["cls"] == "decoy"]
    if not decoys:
        return None
    best = 0.0
    for box, score, cls in zip(detections.boxes, detections.scores, detections.class_ids):
        if cls == 0 and any(_iou(box, d) >= 0.3 for d in decoys):
            best = max(best, float(score))
    return best


def conditions_of(spec) -> dict:
    """What a table may group episodes by: lighting, weather preset, route (and speed level when driving)."""
    from scenes.atmosphere import lighting_name

    out = {"lighting": lighting_name(spec.hour, spec.weather), "weather": spec.weather_name, "route": spec.route,
           "hour": round(spec.hour, 2)}
    if spec.route == "drive":
        out["speed_level"] = spec.speed_level
    return out


def run_episode(job: EpisodeJob) -> dict:
    """Run a job to its end and return its measurements (JSON-serialisable)."""
    from scenes.spec import ScenarioSpec

    t0 = time.time()
    env = _env(job.detector, job.max_steps)
    spec = ScenarioSpec.model_validate_json(job.scenario_json)
    policy = _policy(job.policy, job.seed, spec.camera, job.aim)
    obs, info = env.reset(seed=job.seed, options={"scenario": spec})
    logger = None
    if job.log_dir:
        from harness.logging import EpisodeLogger

        logger = EpisodeLogger(Path(job.log_dir), run_id=job.run_id, episode_id=job.id.replace("/", "__").replace(" ", "_"),
                               config={"job": {k: v for k, v in job.__dict__.items() if k != "scenario_json"}},
                               scenario_json=job.scenario_json)
        logger.log_step(0, env.frame.rgb, env.detections, info, None, 0.0)
    confs = [float(info["confidence"])]
    zooms = [float(info["zoom"])]
    decoy = [decoy_vehicle_score(env.detections, info["gt_objects"])]
    rewards = []
    actions, r_pos, r_con, clipped, detected = [], [], [], [], []
    success = False
    done = False
    while not done:
        action = policy.act(obs, info)
        obs, reward, terminated, truncated, info = env.step(action)
        rewards.append(float(reward))
        actions.append(int(action))
        r_pos.append(info["r_pos"]), r_con.append(info["r_con"]), detected.append(bool(info["detected"]))
        clipped.append(info["reward_clipped"] == 0.0 and info["reward_unclipped"] > 0.0)
        confs.append(float(info["confidence"]))
        zooms.append(float(info["zoom"]))
        decoy.append(decoy_vehicle_score(env.detections, info["gt_objects"]))
        success = success or info["success"]
        if logger is not None:
            logger.log_step(info["steps"], env.frame.rgb, env.detections, info, action, reward)
        done = terminated or truncated
    if logger is not None:
        logger.close({"R_total": sum(rewards), "success": success, "end_reason": info.get("end_reason")})
    tail = confs[1:][-HOLD_STEPS:] or confs
    result = {
        "id": job.id, "suite": job.suite, "cell": job.cell, "detector": job.detector, "policy": job.policy,
        "episode": job.episode, "seed": job.seed, "policy_version": job.policy_version,
        "detector_version": job.detector_version,
        "steps": len(rewards), "success": bool(success),
        "end_reason": info.get("end_reason"), "R_total": float(sum(rewards)),
        "first_conf": confs[0], "final_conf": float(np.mean(tail)),
        "conf_trace": [round(c, 4) for c in confs], "zoom_trace": [round(z, 3) for z in zooms],
        # what the policy did and what each reward term gave (why a policy wins or loses, not only whether)
        "action_trace": "".join(str(a) for a in actions),
        "r_pos_mean": round(float(np.mean(r_pos)), 4) if r_pos else 0.0,
        "r_con_mean": round(float(np.mean(r_con)), 4) if r_con else 0.0,
        "clipped_frac": round(float(np.mean(clipped)), 4) if clipped else 0.0,
        "detected_frac": round(float(np.mean(detected)), 4) if detected else 0.0,
        "wall_s": round(time.time() - t0, 2),
        "conditions": conditions_of(spec),
    }
    if any(d is not None for d in decoy):
        trace = [None if d is None else round(d, 4) for d in decoy]
        result.update(decoy_trace=trace, **judge_decoy(trace))
    return result


def judge_decoy(trace: list) -> dict:
    """Table 3's verdict from a decoy's per-step ``vehicle`` score (None: the decoy out of view).

    Judged false: the decoy is in view in the last ``HOLD_STEPS`` steps and no ``vehicle`` box of
    ``DECOY_SCORE`` or more lies on it there. A camera that has looked away from the decoy has not
    judged it. ``judged_false_step``: the first step after which it is never again taken for a vehicle.
    """
    seen = [d if d is not None else 0.0 for d in trace]
    in_view = any(d is not None for d in trace[-HOLD_STEPS:])
    judged = in_view and max(seen[-HOLD_STEPS:]) < DECOY_SCORE
    when = None
    if judged:
        above = [i for i, d in enumerate(seen) if d >= DECOY_SCORE]
        when = (above[-1] + 1) if above else 0
    return {"mistaken_at_start": bool(seen[0] >= DECOY_SCORE), "judged_false": bool(judged),
            "judged_false_step": when, "decoy_in_view_at_end": in_view}
