"""One episode to MCAP and/or Rerun: :class:`EpisodeLogger`.

Files: ``<out_dir>/<episode_id>.mcap`` and ``<out_dir>/<episode_id>.rrd``
(plus ``<out_dir>/ptz-harness.rbl``, the Rerun layout, shared by the folder).
While the episode runs they are named ``<episode_id>.partial.mcap`` and
``<episode_id>.partial.rrd`` and renamed when :meth:`EpisodeLogger.close`
finishes them. Why this scheme: a run that is killed mid-episode leaves a
``.partial`` file that is still readable up to its last flushed step (the
loggers flush every ``flush_every`` steps), the name says it is incomplete,
and it keeps its extension so Foxglove and Rerun still open it; whatever has
the final name is a finished, indexed file.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional, Sequence

from .record import ACTION_NAMES, make_record, warm_up

__all__ = ["EpisodeLogger", "LogConfig", "FORMATS", "parse_formats", "episode_paths"]

FORMATS: tuple[str, ...] = ("mcap", "rrd")


def parse_formats(value: str | Iterable[str] | None) -> tuple[str, ...]:
    """Formats from a flag or config value: ``"mcap,rrd"``, ``["rrd"]``, ``"none"`` or ``""`` (nothing).

    :param value: the flag's or config's value.
    :raises ValueError: an unknown format, with the known ones.
    """
    if value is None:
        return ()
    items = value.replace("+", ",").split(",") if isinstance(value, str) else list(value)
    out: list[str] = []
    for item in items:
        item = str(item).strip().lower().lstrip(".")
        if item in ("", "none", "off"):
            continue
        if item == "all":
            out.extend(f for f in FORMATS if f not in out)
            continue
        if item not in FORMATS:
            raise ValueError(f"unknown log format {item!r}; known: {', '.join(FORMATS)} (or 'all', 'none')")
        if item not in out:
            out.append(item)
    return tuple(out)


@dataclass
class LogConfig:
    """Episode-logging settings, for suite and training configs.

    :param formats: which files to write per episode (empty: none).
    :param flush_every: steps between flushes; a killed run loses at most this many steps.
    :param jpeg_quality: quality of the logged frames.
    :param mcap_chunk_size: the largest MCAP chunk in bytes.
    :param mcap_compression: ``zstd``, ``lz4`` or ``none``.
    :param rrd_flush_tick_s: how often the Rerun SDK writes batched data by itself.
    """

    formats: tuple[str, ...] = FORMATS
    flush_every: int = 5
    jpeg_quality: int = 85
    mcap_chunk_size: int = 64 * 1024
    mcap_compression: str = "zstd"
    rrd_flush_tick_s: float = 0.2

    def __post_init__(self) -> None:
        self.formats = parse_formats(self.formats)
        if self.flush_every < 0:
            raise ValueError(f"flush_every must be >= 0, got {self.flush_every}")
        if not 1 <= self.jpeg_quality <= 100:
            raise ValueError(f"jpeg_quality must be in 1..100, got {self.jpeg_quality}")


def episode_paths(out_dir: str | Path, episode_id: str, partial: bool = False) -> dict[str, Path]:
    """Where an episode's files go, by format.

    :param out_dir: the episode folder.
    :param episode_id: the episode's id (its file stem).
    :param partial: the names used while the episode is being written.
    """
    stem = f"{episode_id}.partial" if partial else episode_id
    return {fmt: Path(out_dir) / f"{stem}.{fmt}" for fmt in FORMATS}


def _jsonable(value: Any) -> Any:
    """A JSON-like copy of ``value``: numpy scalars and arrays, paths, dataclasses and pydantic models converted."""
    return json.loads(json.dumps(value, default=_default))


def _default(o: Any) -> Any:
    if hasattr(o, "model_dump"):
        return o.model_dump(mode="json")
    if hasattr(o, "__dataclass_fields__"):
        return asdict(o)
    if hasattr(o, "tolist"):
        return o.tolist()
    if isinstance(o, (set, frozenset)):
        return sorted(o)
    return str(o)


class EpisodeLogger:
    """Log one episode, step by step, to ``<episode_id>.mcap`` and/or ``<episode_id>.rrd``.

    Use as a context manager or call :meth:`close`; an exception inside the
    ``with`` block finishes the files (so they are valid) but leaves them
    under their ``.partial`` names, since the episode did not complete.

    :param out_dir: the folder for the files (created).
    :param run_id: the run's id.
    :param episode_id: the episode's id; also the file stem (no path separators).
    :param formats: ``("mcap", "rrd")``, either one, or ``()`` for nothing (every call is then a no-op).
    :param config: the run's resolved config (JSON-like), written as metadata.
    :param scenario_json: the scenario as JSON (``ScenarioSpec.model_dump_json()``; a dict or the spec itself also do),
        written as metadata.
    :param flush_every: steps between flushes of both files (a killed run loses at most this many steps).
    :param jpeg_quality: JPEG quality of the logged frames.
    :param mcap_chunk_size: the largest MCAP chunk in bytes.
    :param mcap_compression: ``zstd``, ``lz4`` or ``none``.
    :param rrd_flush_tick_s: the Rerun SDK's own flush interval in seconds.
    :param base_hfov_deg: the camera's field of view at zoom 1 (default: the scenario's camera, else the default camera's).
    :param action_names: names of the actions, by index.
    """

    def __init__(
        self,
        out_dir: str | Path,
        run_id: str,
        episode_id: str,
        formats: Sequence[str] | str = FORMATS,
        config: Optional[Mapping[str, Any]] = None,
        scenario_json: Optional[str | Mapping[str, Any]] = None,
        flush_every: int = 5,
        jpeg_quality: int = 85,
        mcap_chunk_size: int = 64 * 1024,
        mcap_compression: str = "zstd",
        rrd_flush_tick_s: float = 0.2,
        base_hfov_deg: Optional[float] = None,
        action_names: Sequence[str] = ACTION_NAMES,
    ):
        episode_id = str(episode_id)
        if not episode_id or "/" in episode_id or os.sep in episode_id or episode_id in (".", ".."):
            raise ValueError(f"episode_id must be a plain file stem, got {episode_id!r}")
        self.out_dir = Path(out_dir)
        self.run_id = str(run_id)
        self.episode_id = episode_id
        self.formats = parse_formats(formats)
        self.jpeg_quality = int(jpeg_quality)
        self.action_names = tuple(action_names)
        self.closed = False
        self.aborted = False
        self.steps = 0
        self.log_seconds = 0.0
        """wall time spent in :meth:`log_step`, for the overhead figure"""
        self.config = None if config is None else _jsonable(dict(config))
        if scenario_json is None or isinstance(scenario_json, str):
            self.scenario = None if scenario_json is None else json.loads(scenario_json)
        else:  # a ScenarioSpec or a dict: accepted too
            self.scenario = _jsonable(scenario_json)
        if base_hfov_deg is None:
            from scenes.spec import CameraSpec

            camera = (self.scenario or {}).get("camera") or {}
            base_hfov_deg = float(camera.get("base_hfov_deg", CameraSpec().base_hfov_deg))
        self.partial_paths = {f: p for f, p in episode_paths(self.out_dir, episode_id, partial=True).items() if f in self.formats}
        self.paths = {f: p for f, p in episode_paths(self.out_dir, episode_id).items() if f in self.formats}
        self._mcap = self._rrd = None
        if not self.formats:
            return
        warm_up()  # the JPEG encoder's import belongs to the set-up, not to the first step's time
        self.out_dir.mkdir(parents=True, exist_ok=True)
        episode_meta = {"run_id": self.run_id, "episode_id": episode_id, "formats": list(self.formats),
                        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
                        "action_names": list(self.action_names)}
        try:
            if "mcap" in self.formats:
                from .mcap_log import McapEpisodeWriter

                meta: dict[str, Any] = {"episode": episode_meta}
                if self.config is not None:
                    meta["config"] = self.config
                if self.scenario is not None:
                    meta["scenario"] = self.scenario
                self._mcap = McapEpisodeWriter(self.partial_paths["mcap"], metadata=meta, base_hfov_deg=base_hfov_deg,
                                               chunk_size=mcap_chunk_size, compression=mcap_compression, flush_every=flush_every)
            if "rrd" in self.formats:
                from .rerun_log import RerunEpisodeWriter, write_blueprint

                write_blueprint(self.out_dir)
                self._rrd = RerunEpisodeWriter(self.partial_paths["rrd"], self.run_id, episode_id, config=self.config,
                                               scenario=self.scenario, base_hfov_deg=base_hfov_deg, flush_every=flush_every,
                                               flush_tick_s=rrd_flush_tick_s)
        except BaseException:
            self._finish(None)
            raise

    @classmethod
    def from_config(cls, cfg: LogConfig, out_dir: str | Path, run_id: str, episode_id: str, **kwargs: Any) -> "EpisodeLogger":
        """An :class:`EpisodeLogger` with a :class:`LogConfig`'s settings.

        :param cfg: the settings.
        :param out_dir: the folder for the files.
        :param run_id: the run's id.
        :param episode_id: the episode's id.
        :param kwargs: ``config``, ``scenario_json`` and the other constructor arguments.
        """
        return cls(out_dir, run_id, episode_id, formats=cfg.formats, flush_every=cfg.flush_every, jpeg_quality=cfg.jpeg_quality,
                   mcap_chunk_size=cfg.mcap_chunk_size, mcap_compression=cfg.mcap_compression,
                   rrd_flush_tick_s=cfg.rrd_flush_tick_s, **kwargs)

    @property
    def enabled(self) -> bool:
        return bool(self.formats)

    def log_step(self, step: int, frame_rgb: Any, detections: Any, info: Mapping[str, Any],
                 action: Optional[int] = None, reward: Optional[float] = None) -> None:
        """Log one step to every format.

        :param step: 0 for the reset frame, then the env's step count.
        :param frame_rgb: RGB uint8 (H, W, 3) frame (``env.unwrapped.frame.rgb``), or None.
        :param detections: the step's :class:`~detectors.base.Detections` (``env.unwrapped.detections``), or None.
        :param info: the env's ``info`` dict.
        :param action: the action that led to this frame (None on the reset step).
        :param reward: the reward ``env.step`` returned (None on the reset step).
        """
        if not self.formats:
            return
        if self.closed:
            raise ValueError(f"episode {self.episode_id} is closed")
        t = time.perf_counter()
        rec = make_record(step, frame_rgb, detections, info, action, reward, self.jpeg_quality, self.action_names)
        if self._mcap is not None:
            self._mcap.write_step(rec)
        if self._rrd is not None:
            self._rrd.write_step(rec)
        self.steps += 1
        self.log_seconds += time.perf_counter() - t

    def log_env(self, env: Any, info: Mapping[str, Any], action: Optional[int] = None, reward: Optional[float] = None) -> None:
        """Log the env's current frame and detections: call after ``reset`` (no action) and after each ``step``.

        :param env: a :class:`~harness.env.PTZEnv`, possibly wrapped.
        :param info: the ``info`` that ``reset`` or ``step`` returned.
        :param action: the action passed to ``step``.
        :param reward: the reward ``step`` returned.
        """
        base = getattr(env, "unwrapped", env)
        frame = getattr(base, "frame", None)
        step = int(info.get("steps", 0)) if action is not None else 0
        self.log_step(step, None if frame is None else frame.rgb, getattr(base, "detections", None), info, action, reward)

    def flush(self) -> None:
        """Flush both files now (they also flush every ``flush_every`` steps)."""
        if self._mcap is not None:
            self._mcap.flush()
        if self._rrd is not None:
            self._rrd.flush(wait=True)

    def close(self, summary: Optional[Mapping[str, Any]] = None) -> dict[str, Path]:
        """Finish the files and give them their final names.

        :param summary: JSON-like episode summary (return, steps, end reason, ...), written to both files.
        :returns: the finished files, by format.
        """
        if self.closed:
            return dict(self.partial_paths if self.aborted else self.paths)
        summary = dict(_jsonable(dict(summary or {})))
        summary.setdefault("steps_logged", self.steps)
        summary.setdefault("log_ms_per_step", round(1e3 * self.log_seconds / max(self.steps, 1), 3))
        self._finish(summary)
        for fmt, partial in self.partial_paths.items():
            os.replace(partial, self.paths[fmt])
        return dict(self.paths)

    def _finish(self, summary: Optional[dict]) -> None:
        """Close the writers (files stay valid); the first error is raised after both were tried."""
        errors: list[BaseException] = []
        for writer in (self._mcap, self._rrd):
            if writer is None:
                continue
            try:
                writer.close(summary)
            except BaseException as e:  # noqa: BLE001 - the other writer must still be closed
                errors.append(e)
        self.closed = True
        if errors:
            raise errors[0]

    def abort(self, reason: str = "aborted") -> dict[str, Path]:
        """Finish the files without calling the episode complete: they keep their ``.partial`` names.

        :param reason: why, written to the files' summary.
        :returns: the partial files, by format.
        """
        if not self.closed:
            self.aborted = True
            self._finish({"aborted": True, "reason": reason, "steps_logged": self.steps})
        return dict(self.partial_paths)

    def __enter__(self) -> "EpisodeLogger":
        return self

    def __exit__(self, exc_type: Any, exc: Any, tb: Any) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort(f"{exc_type.__name__}: {exc}")
