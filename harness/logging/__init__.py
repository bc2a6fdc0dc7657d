"""Episode logging to MCAP (Foxglove) and Rerun, and the ``harness view`` command.

Importing this package is light: mcap, protobuf and rerun are imported by
the writers and readers when first used.

- :class:`EpisodeLogger` writes one episode to ``<episode_id>.mcap`` and/or
  ``<episode_id>.rrd`` (``.partial`` names until closed).
- :func:`read_mcap` / :func:`read_rrd` read them back (strict for MCAP),
  :func:`recover_mcap` completes a killed writer's MCAP file.
- :func:`logging_overhead` is the benchmark behind ``harness logging-bench``.
"""

from __future__ import annotations

from typing import Any

from .episode import FORMATS, EpisodeLogger, LogConfig, episode_paths, parse_formats

__all__ = [
    "FORMATS",
    "EpisodeLogger",
    "LogConfig",
    "episode_paths",
    "parse_formats",
    "read_mcap",
    "recover_mcap",
    "read_rrd",
    "logging_overhead",
]


def read_mcap(path: Any, allow_truncated: bool = False) -> Any:
    """See :func:`harness.logging.mcap_log.read_mcap`."""
    from .mcap_log import read_mcap as _read

    return _read(path, allow_truncated=allow_truncated)


def recover_mcap(src: Any, dst: Any) -> int:
    """See :func:`harness.logging.mcap_log.recover_mcap`."""
    from .mcap_log import recover_mcap as _recover

    return _recover(src, dst)


def read_rrd(path: Any) -> Any:
    """See :func:`harness.logging.rerun_log.read_rrd`."""
    from .rerun_log import read_rrd as _read

    return _read(path)


def logging_overhead(steps: int = 200, **kwargs: Any) -> dict[str, float]:
    """See :func:`harness.logging.bench.logging_overhead`."""
    from .bench import logging_overhead as _bench

    return _bench(steps, **kwargs)
