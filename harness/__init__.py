"""The PTZ gymnasium env, COMPRF reward, training, baselines, logging and the CLI.

``import harness`` registers ``PTZ-v0``, ``PTZExtended-v0`` and ``PTZRemote-v0``
with gymnasium; ``gym.make("harness:PTZ-v0")`` does the same in one step.
"""

from .registration import ENV_IDS, register_envs

register_envs()

__all__ = ["ENV_IDS", "register_envs"]
