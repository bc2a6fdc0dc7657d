"""``PTZSurrogate-v0``: ``PTZ-v0`` on the world's geometry and a detector's measured response.

The same env class, reward, success rule, camera, routes and scenario distribution as
``PTZ-v0``; the world is :class:`scenes.geometry_world.GeometryWorld` (no rendering) and the
detector :class:`detectors.response.ResponseDetector`, which draws each frame's score from
what the named detector scored on rendered frames of the same lighting, weather and box
height (``detectors/weights/NAME.response.json``, written by ``harness detectors response``).
A step costs well under a millisecond, so a DQN trains at the paper's 158,720 steps in
minutes: a place to find out whether a training setup can learn to zoom at all before
spending two hours of rendering on it. It is a diagnostic, not the benchmark: what the
response table leaves out is listed in :mod:`detectors.response`, and every result that
counts is measured on ``PTZ-v0``. Its observation is ``PTZ-v0``'s, so a policy trained here
runs in every suite.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Optional

from detectors.response import DRAWS, FRAME_JITTER, ResponseDetector, ResponseTable, response_table_path
from scenes.geometry_world import GeometryWorld

from .env import PTZEnv, PTZSearchEnv, PTZSeekEnv
from .errors import UserError

__all__ = ["PTZSurrogateEnv", "PTZSearchSurrogateEnv", "PTZSeekSurrogateEnv", "evaluate_on_surrogate"]


class PTZSurrogateEnv(PTZEnv):
    """``PTZ-v0`` with :class:`GeometryWorld` and a :class:`ResponseDetector` (see the module docstring).

    :param detector: the registered detector whose measured response stands in for it.
    :param response: a response table file instead of ``detectors/weights/DETECTOR.response.json``.
    :param min_visible: passed to :class:`ResponseDetector`.
    :param draws: how the stand-in draws a frame's score (:data:`detectors.response.DRAWS`).
    :param frame_jitter: the frame-to-frame noise of a persistent draw.
    """

    def __init__(self, detector: str = "yolov8n-onnx", reward=None, camera=None, scenarios=None,
                 render_mode: Optional[str] = None, world: Any = None, detector_kwargs: Optional[dict] = None,
                 response: str | Path | None = None, min_visible: float = 0.5, draws: str = DRAWS[0],
                 frame_jitter: float = FRAME_JITTER):
        path = Path(response) if response is not None else response_table_path(detector)
        if not path.is_file():
            raise UserError(f"PTZSurrogate-v0: no measured response for {detector!r} at {path}; "
                            f"measure it with: harness detectors response --detector {detector}")
        world = GeometryWorld()  # always its own: a SAPIEN world passed in would not be used
        if draws not in DRAWS:
            raise UserError(f"PTZSurrogate-v0: draws must be one of {', '.join(DRAWS)}, not {draws!r}")
        stand_in = ResponseDetector(world, ResponseTable.load(path), min_visible, draws, frame_jitter)
        super().__init__(detector=stand_in, reward=reward,
                         camera=camera, scenarios=scenarios, render_mode=render_mode, world=world)
        self.detector_name = detector


class PTZSearchSurrogateEnv(PTZSearchEnv, PTZSurrogateEnv):
    """``PTZSearch-v0``'s observation (the state plus the last action, zoom and how far the camera has
    turned) on ``PTZSurrogate-v0``'s world and stand-in detector. Registered as ``PTZSearchSurrogate-v0``:
    whether a policy that can tell where it has looked learns to find a lost target, in minutes.
    Its policies run in every suite, as ``PTZSearch-v0``'s do."""


class PTZSeekSurrogateEnv(PTZSeekEnv, PTZSurrogateEnv):
    """``PTZSeek-v0``'s observation (the search observation plus the steps since the target was last
    detected) on ``PTZSurrogate-v0``'s world and stand-in detector. Registered as ``PTZSeekSurrogate-v0``.
    Its policies run in every suite, as ``PTZSeek-v0``'s do."""


def evaluate_on_surrogate(policy: str, scenarios: dict | None = None, episodes: int = 50, seed: int = 0,
                          detector: str = "yolov8n-onnx", response: str | Path | None = None,
                          draws: str = DRAWS[0]) -> dict[str, float]:
    """Play a policy on ``PTZSurrogate-v0``, episode ``i`` seeded ``seed + i``; a summary of what it did.

    :param policy: a policy name as the suites take it (``dqn``, ``servo``, ``dqn:PATH``, ...).
    :param scenarios: the :class:`~harness.env.ScenarioDistribution` fields the scenes are drawn with.
    :param draws: how the stand-in draws a frame's score (:data:`detectors.response.DRAWS`).
    :returns: episodes, success rate, mean R_total, median actions, the share of ``zoom_in`` actions,
        the median zoom at the end, and for the scenes that start aimed past the target (``away_prob``)
        the successes and episodes with the target to the right and to the left of the first view.
    """
    import numpy as np

    from scenes.camera import PTZCommand

    from .policies import make_policy

    env = PTZSurrogateEnv(detector, scenarios=scenarios, response=response, draws=draws)
    agent = make_policy(policy, seed=seed)
    successes, totals, steps, zooms, actions = [], [], [], [], []
    sides = {"right": [0, 0], "left": [0, 0]}  # aimed-away scenes: [successes, episodes] by the target's side
    for i in range(episodes):
        obs, info = env.reset(seed=seed + i)
        agent.reset(seed + i)
        done = False
        while not done:
            a = agent.act(obs, info)
            actions.append(a)
            obs, _, terminated, truncated, info = env.step(a)
            done = terminated or truncated
        successes.append(info["end_reason"] == "success")
        side = _target_side(env.scenario)
        if side is not None:
            sides[side][0] += successes[-1]
            sides[side][1] += 1
        totals.append(info["total_reward"])
        steps.append(info["steps"])
        zooms.append(info["zoom"])
    return {"episodes": episodes, "success": float(np.mean(successes)), "R_total": float(np.mean(totals)),
            "steps_median": float(np.median(steps)), "zoom_in_share": float(np.mean(np.array(actions) == PTZCommand.ZOOM_IN)),
            "final_zoom_median": float(np.median(zooms)),
            **{f"{side}_{what}": sides[side][k] for side in sides for k, what in enumerate(("successes", "episodes"))}}


def _target_side(spec) -> str | None:
    """Where a scene that starts aimed past its target has the target: "right" or "left" of the first
    view (pan grows to the left); None for a scene aimed at it."""
    if spec.initial_pan_deg is None:
        return None
    from scenes.routes import aim_at_start

    pan, _ = aim_at_start(spec)
    return "left" if pan > spec.initial_pan_deg else "right"
