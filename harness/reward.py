"""COMPRF, the paper's comprehensive target-perception reward (section 3.3.3), as pure functions.

``r = w1 * r_pos + w2 * r_con`` with ``r_pos = 1 - (s_x^2 + s_y^2 + 2 A_e^2) / 4``,
``r_con`` the highest ``vehicle`` confidence, and ``A_e`` the relative error
of the box's area ratio ``a = s_a / G`` against the expected ratio ``a_e``.
Steps scoring below ``r_thres`` earn 0. An episode that holds confidence
above 0.9 for 20 consecutive actions ends early with the bonus ``300 - s_t``.

What the paper leaves open, settled here:

* ``G = 1 / a_e``, so ``s_a`` is 1 at the expected area.
* Nothing detected: the state is ``(0, 0, 0)`` (``s_a = 0`` never happens
  with a detection, so the agent can tell) and both ``r_pos`` and ``r_con``
  are 0: an empty view earns nothing.
* ``r_thres = 0.6``: a target roughly centred at a sensible size with
  moderate confidence clears it; a tiny or off-centre one does not. The
  ablation suite shows what removing it does. With ``r_pos`` or ``r_con``
  ablated the threshold is scaled by the remaining weights (0.3 or 0.7),
  which keeps it reachable.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydantic import ConfigDict
from pydantic.dataclasses import dataclass as validated_dataclass

__all__ = ["RewardConfig", "RewardTerms", "area_error", "comprf", "completion_bonus"]


@validated_dataclass(frozen=True, config=ConfigDict(extra="forbid"))
class RewardConfig:
    """COMPRF weights, threshold, episode rules and ablation switches.

    Validated when built: an unknown key or a value of the wrong type fails with the key named.
    """

    w_pos: float = 0.7
    """w1, weight of the position/size term"""
    w_con: float = 0.3
    """w2, weight of the confidence term"""
    a_e: float = 0.03
    """expected ratio of box area to image area"""
    gain: float | None = None
    """G in s_a = G * area ratio; None means 1 / a_e"""
    r_thres: float = 0.6
    """steps whose reward is below this earn 0"""
    use_threshold: bool = True
    """ablation switch: False is the paper's Without_rt"""
    use_pos: bool = True
    """ablation switch: False is Without_rp"""
    use_con: bool = True
    """ablation switch: False is Without_rc"""
    success_conf: float = 0.9
    """confidence that must be exceeded ..."""
    success_steps: int = 20
    """... for this many consecutive actions to end the episode early"""
    max_steps: int = 256
    """actions per episode at most (truncation)"""
    complete_bonus: float = 300.0
    """r_complete = complete_bonus - s_t on early success"""

    @property
    def G(self) -> float:
        return self.gain if self.gain is not None else 1.0 / self.a_e


@dataclass(frozen=True)
class RewardTerms:
    r_pos: float
    r_con: float
    unclipped: float
    reward: float


def area_error(a: float, a_e: float) -> float:
    """A_e: (a - a_e) / a_e below the expected area, (a - a_e) / (1 - a_e) above it."""
    return (a - a_e) / a_e if a < a_e else (a - a_e) / (1.0 - a_e)


def comprf(s_x: float, s_y: float, s_a: float, confidence: float, detected: bool, cfg: RewardConfig = RewardConfig()) -> RewardTerms:
    """One step's COMPRF reward.

    :param s_x: horizontal offset of the best vehicle box, in [-1, 1].
    :param s_y: vertical offset, in [-1, 1].
    :param s_a: G times the box's area ratio.
    :param confidence: the highest vehicle confidence in the frame (0 if none).
    :param detected: whether a vehicle was detected at all.
    """
    if detected:
        A = area_error(s_a / cfg.G, cfg.a_e)
        r_pos = 1.0 - (s_x * s_x + s_y * s_y + 2.0 * A * A) / 4.0
        r_con = float(confidence)
    else:
        r_pos, r_con = 0.0, 0.0
    r = (cfg.w_pos * r_pos if cfg.use_pos else 0.0) + (cfg.w_con * r_con if cfg.use_con else 0.0)
    # with a term ablated the threshold keeps its meaning relative to the reward still reachable
    thres = cfg.r_thres * ((cfg.w_pos if cfg.use_pos else 0.0) + (cfg.w_con if cfg.use_con else 0.0))
    clipped = 0.0 if cfg.use_threshold and r < thres else r
    return RewardTerms(r_pos=r_pos, r_con=r_con, unclipped=r, reward=clipped)


def completion_bonus(steps: int, cfg: RewardConfig = RewardConfig()) -> float:
    """r_complete = 300 - s_t if the task finished within the step limit, else 0."""
    return cfg.complete_bonus - steps if steps < cfg.max_steps else 0.0
