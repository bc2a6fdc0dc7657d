"""Gymnasium registration with string entry points (no import of SAPIEN or torch here)."""

from __future__ import annotations

import gymnasium as gym

__all__ = ["register_envs", "ENV_IDS", "SURROGATE_ENV_IDS"]

ENV_IDS = {
    "PTZ-v0": "harness.env:PTZEnv",
    "PTZExtended-v0": "harness.env:PTZExtendedEnv",
    "PTZSearch-v0": "harness.env:PTZSearchEnv",
    "PTZTurned-v0": "harness.env:PTZTurnedEnv",
    "PTZSeek-v0": "harness.env:PTZSeekEnv",
    "PTZRemote-v0": "harness.remote:PTZRemoteEnv",
    "PTZSurrogate-v0": "harness.surrogate:PTZSurrogateEnv",
    "PTZSearchSurrogate-v0": "harness.surrogate:PTZSearchSurrogateEnv",
    "PTZSeekSurrogate-v0": "harness.surrogate:PTZSeekSurrogateEnv",
}

#: the envs whose detector is a stand-in drawing from a measured response table (no rendering)
SURROGATE_ENV_IDS = tuple(env_id for env_id, entry in ENV_IDS.items() if entry.startswith("harness.surrogate:"))


def register_envs() -> None:
    """Register the harness envs (idempotent)."""
    for env_id, entry in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry, max_episode_steps=None, disable_env_checker=False)
