"""Temporally-extended epsilon-greedy exploration ("ez-greedy", Dabney, Ostrovski and Barreto 2021).

Plain epsilon-greedy explores one step at a time: a run of ten random pans the same way, which
a policy needs to find a target it swept away from, comes up with probability about
``(eps / 7) ** 10``, so the value of coming back is never experienced. ez-greedy keeps
epsilon-greedy's rule for when to explore and, when it does, repeats the random action for a
duration drawn from a zeta distribution: with exponent 2, one exploration in 16 holds its
action for ten steps or more. On the surrogate it did not teach the DQN to search, and cost it
the far road (attempt 12, ``results/ANALYSIS.md``); it is kept as an option, off by default.
"""
from __future__ import annotations

import numpy as np
from stable_baselines3 import DQN

__all__ = ["TemporallyExtendedDQN"]


class TemporallyExtendedDQN(DQN):
    """SB3's DQN whose exploratory actions are held for several steps (ez-greedy).

    In each env, while a held action has steps left it is taken; otherwise, with probability
    ``exploration_rate`` (SB3's epsilon and its schedule, unchanged) a uniformly random action
    is drawn and held for ``n`` steps, ``n`` drawn from ``zeta(exploration_repeat)`` and capped
    at ``max_repeat``; otherwise the greedy action. Greedy play (``deterministic=True``) is
    DQN's. Saved and loaded as SB3's DQN is; a ``policy.zip`` it writes loads with ``DQN.load``.

    :param exploration_repeat: exponent of the zeta distribution of the hold (Dabney et al.: 2).
    :param max_repeat: the longest hold, in steps.
    """

    def __init__(self, *args, exploration_repeat: float = 2.0, max_repeat: int = 32, **kwargs):
        if exploration_repeat <= 1:
            raise ValueError(f"exploration_repeat: the zeta exponent must be above 1, got {exploration_repeat}")
        self.exploration_repeat = exploration_repeat
        self.max_repeat = max_repeat
        super().__init__(*args, **kwargs)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_held_action", "_hold_left"]

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = False):
        if deterministic or not self.policy.is_vectorized_observation(observation):
            return super().predict(observation, state, episode_start, deterministic)
        action, state = self.policy.predict(observation, state, episode_start, deterministic=True)
        action = np.array(action)
        n = len(action)
        if getattr(self, "_hold_left", None) is None or len(self._hold_left) != n:
            self._held_action, self._hold_left = np.zeros(n, np.int64), np.zeros(n, np.int64)
        for i in range(n):
            if self._hold_left[i] == 0 and np.random.rand() < self.exploration_rate:
                self._held_action[i] = self.action_space.sample()
                self._hold_left[i] = min(int(np.random.zipf(self.exploration_repeat)), self.max_repeat)
            if self._hold_left[i] > 0:
                action[i] = self._held_action[i]
                self._hold_left[i] -= 1
        return action, state
