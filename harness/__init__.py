"""The PTZ gymnasium env, COMPRF reward, training, baselines, logging and the CLI.

``import harness`` registers the envs of :data:`harness.registration.ENV_IDS` (``PTZ-v0``
and its variants, ``PTZRemote-v0``, the surrogates) with gymnasium; ``gym.make("harness:PTZ-v0")``
does the same in one step.
"""

from .registration import ENV_IDS, register_envs

register_envs()

__all__ = ["ENV_IDS", "register_envs"]
