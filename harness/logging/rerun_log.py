"""Episodes as Rerun ``.rrd`` recordings, one :class:`rerun.RecordingStream` per episode.

Entity paths (:data:`ENTITIES`):

- ``camera/image`` the frame (JPEG, as logged to MCAP), with
  ``camera/image/detections`` (boxes labelled "class 0.87", coloured by
  class) and ``camera/image/ground_truth`` (the target's box, white, and
  any other object in view, e.g. a decoy, grey; labelled "gt 65%", the
  target's visible fraction, or "gt decoy", shown on hover);
- ``metrics/{confidence,r_pos,r_con,reward,reward_unclipped,total_reward}``
  and ``ptz/{pan,tilt,zoom}`` scalars, and ``state`` (three series:
  ``s_x, s_y, s_a``, the policy's observation);
- ``agent/action`` one text line per step (the chosen action and its reward);
- ``world/camera`` the PTZ pose (``Transform3D``) with a pinhole frustum at
  ``world/camera/image``, ``world/target`` and ``world/line_of_sight`` in 3-D;
- ``episode/config``, ``episode/scenario`` (static JSON documents) and
  ``episode/summary`` when the episode closes.

Timelines: ``step`` (0 is the reset frame) and ``sim_time`` (the env's
simulated seconds).

The layout (camera, 3-D scene, metric plots, action log) is a blueprint file,
``ptz-harness.rbl``, written once per episode folder (:func:`write_blueprint`)
and opened with the recordings by ``harness view``. Why not inside each
``.rrd``: in rerun-sdk 0.41 every ``save(default_blueprint=...)`` leaks the
blueprint's stream (two threads and ~1.7 MB per episode, for the life of the
process), which a long suite cannot afford.

Why the stream is flushed on a short interval: a killed process keeps only
what reached the file. The SDK's batcher writes every ``flush_tick_s``
seconds on its own thread, and :class:`RerunEpisodeWriter` also starts a
flush every ``flush_every`` steps (without waiting for it: the writer thread
finishes it milliseconds later), so a killed writer's file (no footer) holds
every step up to the last flush; ``rerun rrd verify --check-footers false``
accepts it and :func:`read_rrd` reads it.
"""

from __future__ import annotations

import json
import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Optional

import numpy as np

from .record import StepRecord, camera_quaternion_xyzw, focal_length_px

__all__ = ["ENTITIES", "APPLICATION_ID", "BLUEPRINT_NAME", "RerunEpisodeWriter", "RrdContents", "read_rrd", "recording_id",
           "default_blueprint", "write_blueprint"]

APPLICATION_ID = "ptz-harness"
BLUEPRINT_NAME = f"{APPLICATION_ID}.rbl"
_BLUEPRINT_BYTES: Optional[bytes] = None

ENTITIES: dict[str, str] = {
    "image": "camera/image",
    "detections": "camera/image/detections",
    "ground_truth": "camera/image/ground_truth",
    "confidence": "metrics/confidence",
    "r_pos": "metrics/r_pos",
    "r_con": "metrics/r_con",
    "reward": "metrics/reward",
    "reward_unclipped": "metrics/reward_unclipped",
    "total_reward": "metrics/total_reward",
    "state": "state",
    "pan": "ptz/pan",
    "tilt": "ptz/tilt",
    "zoom": "ptz/zoom",
    "action": "agent/action",
    "camera": "world/camera",
    "pinhole": "world/camera/image",
    "target": "world/target",
    "line_of_sight": "world/line_of_sight",
    "config": "episode/config",
    "scenario": "episode/scenario",
    "summary": "episode/summary",
}

# The same colours as the MCAP annotations, packed 0xRRGGBBAA: Rerun converts uint32 arrays without the
# per-call shape guessing it does for tuples (~60 us a call, a tenth of a step's logging).
_CLASS_COLOURS = {"vehicle": 0x1AE633FF, "decoy": 0xFF8C00FF}
_OTHER_COLOUR = 0x3399FFFF
_GT_COLOUR = 0xFFFFFFFF
_GT_OTHER_COLOUR = 0xA0A0A0FF
_TARGET_COLOUR = np.array([0xFF3232FF], np.uint32)
_LINE_COLOUR = np.array([0xFFFF00FF], np.uint32)


def recording_id(run_id: str, episode_id: str) -> str:
    """The recording id of an episode: run and episode, so the viewer groups and names them."""
    return f"{run_id}/{episode_id}"


def default_blueprint() -> Any:
    """Camera with boxes and the 3-D scene on the left; rewards, state, PTZ and actions on the right."""
    import rerun.blueprint as rrb

    E = ENTITIES
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial2DView(origin="camera/image", name="camera"),
                rrb.Spatial3DView(origin="world", name="scene"),
            ),
            rrb.Vertical(
                # y fixed to [0, 1]: the completion bonus (~250, last step) would flatten every trace;
                # its value is in the actions log and the episode summary
                rrb.TimeSeriesView(origin="/", name="confidence and reward",
                                   contents=[E["confidence"], E["r_pos"], E["r_con"], E["reward"]],
                                   axis_y=rrb.ScalarAxis(range=(-0.02, 1.05), zoom_lock=False)),
                rrb.TimeSeriesView(origin="state", name="state (s_x, s_y, s_a)"),
                rrb.TimeSeriesView(origin="/", name="pan and tilt (deg)", contents=[E["pan"], E["tilt"]]),
                rrb.TimeSeriesView(origin="/", name="zoom", contents=[E["zoom"]]),
                rrb.TextLogView(origin="agent", name="actions"),
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline="step"),
        collapse_panels=False,
    )


def write_blueprint(out_dir: str | Path) -> Path:
    """Write :func:`default_blueprint` as ``<out_dir>/ptz-harness.rbl`` unless it is there already.

    Built once per process (see the module notes on the SDK's leak) and
    written atomically, so parallel workers sharing a folder never leave
    half a file.

    :param out_dir: the episode folder.
    :returns: the blueprint file.
    """
    global _BLUEPRINT_BYTES
    path = Path(out_dir) / BLUEPRINT_NAME
    if path.is_file():
        return path
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{BLUEPRINT_NAME}.{os.getpid()}.tmp")
    if _BLUEPRINT_BYTES is None:
        default_blueprint().save(APPLICATION_ID, tmp)
        _BLUEPRINT_BYTES = tmp.read_bytes()
    else:
        tmp.write_bytes(_BLUEPRINT_BYTES)
    os.replace(tmp, path)
    return path


def _json_document(value: Any) -> str:
    return "```json\n" + json.dumps(value, indent=2, sort_keys=True, default=str) + "\n```"


class RerunEpisodeWriter:
    """Write one episode to an ``.rrd`` file.

    :param path: the file to write (created or replaced).
    :param run_id: the run's id.
    :param episode_id: the episode's id.
    :param config: the run's resolved config, logged as a static document.
    :param scenario: the scenario (JSON-like), logged as a static document.
    :param base_hfov_deg: the camera's field of view at zoom 1, for the pinhole.
    :param flush_every: flush the stream every this many steps (0: only by the batcher's tick).
    :param flush_tick_s: the SDK batcher's flush interval in seconds.
    """

    def __init__(
        self,
        path: str | Path,
        run_id: str,
        episode_id: str,
        config: Optional[Mapping[str, Any]] = None,
        scenario: Any = None,
        base_hfov_deg: float = 60.0,
        flush_every: int = 5,
        flush_tick_s: float = 0.2,
    ):
        import rerun as rr

        self._rr = rr
        self.path = Path(path)
        self.base_hfov_deg = float(base_hfov_deg)
        self.flush_every = int(flush_every)
        self.steps_written = 0
        self.closed = False
        self._steps_since_flush = 0
        self._last: dict[str, Any] = {}
        self.recording_id = recording_id(run_id, episode_id)
        batcher = rr.ChunkBatcherConfig(flush_tick=float(flush_tick_s))
        self.rec = rr.RecordingStream(APPLICATION_ID, recording_id=self.recording_id, batcher_config=batcher)
        self.rec.save(self.path)  # the layout is the folder's blueprint file: see write_blueprint
        self.rec.send_recording_name(f"{run_id} / {episode_id}")
        self.rec.send_property("episode", rr.AnyValues(run_id=str(run_id), episode_id=str(episode_id)))
        self._log_static(config, scenario)
        self.rec.flush(timeout_sec=0.0)

    def _log_static(self, config: Optional[Mapping[str, Any]], scenario: Any) -> None:
        rr, rec, E = self._rr, self.rec, ENTITIES
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        md = "text/markdown"
        if config is not None:
            rec.log(E["config"], rr.TextDocument(_json_document(config), media_type=md), static=True)
        if scenario is not None:
            rec.log(E["scenario"], rr.TextDocument(_json_document(scenario), media_type=md), static=True)
        # Series names and colours, so the plots have readable legends.
        styles = {"confidence": (255, 200, 0), "r_pos": (60, 160, 255), "r_con": (255, 80, 160), "reward": (80, 220, 80),
                  "reward_unclipped": (150, 150, 150), "total_reward": (200, 120, 255), "pan": (255, 150, 60),
                  "tilt": (60, 200, 200), "zoom": (220, 220, 80)}
        for key, colour in styles.items():
            rec.log(E[key], rr.SeriesLines(names=key, colors=[colour]), static=True)
        rec.log(E["state"], rr.SeriesLines(names=["s_x", "s_y", "s_a"], colors=[(255, 90, 90), (90, 255, 90), (90, 90, 255)]),
                static=True)

    def write_step(self, rec: StepRecord) -> None:
        """Log one step on the ``step`` and ``sim_time`` timelines.

        :param rec: the step, from :func:`~harness.logging.record.make_record`.
        """
        if self.closed:
            raise ValueError(f"{self.path} is closed")
        rr, r, E = self._rr, self.rec, ENTITIES
        r.set_time("step", sequence=rec.step)
        r.set_time("sim_time", duration=rec.time_s)
        if rec.jpeg is not None:
            r.log(E["image"], rr.EncodedImage(contents=rec.jpeg, media_type="image/jpeg"))
        # Empty boxes are logged too: Rerun shows the latest value, so a step without detections must clear them.
        colours = np.array([_CLASS_COLOURS.get(n, _OTHER_COLOUR) for n in rec.det_class_names], np.uint32)
        r.log(E["detections"], rr.Boxes2D(array=rec.det_boxes, array_format=rr.Box2DFormat.XYXY, labels=rec.labels,
                                          colors=colours, show_labels=True))
        # Ground truth: the target (white) and any other object in view (grey), e.g. the decoys. The same
        # components with or without a box, so the rows share one chunk layout.
        gt_boxes, gt_labels, gt_target = rec.ground_truth()
        r.log(E["ground_truth"], rr.Boxes2D(array=gt_boxes, array_format=rr.Box2DFormat.XYXY, labels=gt_labels,
                                            colors=np.array([_GT_COLOUR if t else _GT_OTHER_COLOUR for t in gt_target], np.uint32),
                                            # on hover only: drawn, they sit on the detection's label when
                                            # the boxes coincide (a centred target, the usual case)
                                            show_labels=False))

        # The state is one entity with three series: one log call instead of three (each costs ~40 us).
        r.log(E["state"], rr.Scalars(np.asarray(rec.state, np.float64)))
        scalars = {"confidence": rec.confidence, "pan": rec.pan_deg, "tilt": rec.tilt_deg, "zoom": rec.zoom,
                   "total_reward": rec.total_reward,
                   "r_pos": rec.r_pos, "r_con": rec.r_con, "reward": rec.reward, "reward_unclipped": rec.reward_unclipped}
        for key, value in scalars.items():
            if not math.isnan(value):  # the reset step has no reward terms: a gap, not a zero
                r.log(E[key], rr.Scalars(float(value)))

        text = f"{rec.action_name}  reward {rec.reward:.3f}  confidence {rec.confidence:.3f}"
        if rec.end_reason:
            text += f"  -> episode ends: {rec.end_reason}"
        r.log(E["action"], rr.TextLog(text, level="INFO" if not rec.end_reason else "WARN"))

        # The 3-D scene is logged only when it changes (Rerun shows the latest value): about a fifth of the
        # per-step logging time otherwise, and most actions change only one of pose, zoom or target.
        cam = rec.camera_xyz
        position = tuple(float(v) for v in cam)
        if self._changed("pose", (*position, rec.pan_deg, rec.tilt_deg)):
            q = camera_quaternion_xyzw(rec.pan_deg, rec.tilt_deg)
            r.log(E["camera"], rr.Transform3D(translation=cam, quaternion=rr.Quaternion(xyzw=q)))
        if rec.width and self._changed("optics", (rec.zoom, rec.width, rec.height)):
            r.log(E["pinhole"], rr.Pinhole(focal_length=focal_length_px(rec.width, self.base_hfov_deg, rec.zoom),
                                           width=rec.width, height=rec.height, camera_xyz=rr.ViewCoordinates.FLU,
                                           image_plane_distance=5.0))
        target = None if rec.target_xyz is None else tuple(float(v) for v in rec.target_xyz)
        if self._changed("target", (position, target)):
            if target is not None:
                r.log(E["target"], rr.Points3D([target], radii=[1.5], colors=_TARGET_COLOUR, labels=["target"]))
                r.log(E["line_of_sight"], rr.LineStrips3D([[cam, target]], colors=_LINE_COLOUR, radii=[0.05]))
            else:
                r.log(E["target"], rr.Clear(recursive=False))
                r.log(E["line_of_sight"], rr.Clear(recursive=False))

        self.steps_written += 1
        self._steps_since_flush += 1
        if self.flush_every > 0 and self._steps_since_flush >= self.flush_every:
            self.flush()

    def _changed(self, key: str, value: Any) -> bool:
        if self._last.get(key) == value:
            return False
        self._last[key] = value
        return True

    def flush(self, wait: bool = False) -> None:
        """Push everything logged so far to the file.

        :param wait: block until it is written. The periodic flush does not wait (a blocking one costs
            ~2 ms): the SDK's writer thread writes it moments later, so a kill loses at most those moments.
        """
        self.rec.flush(timeout_sec=1e38 if wait else 0.0)
        self._steps_since_flush = 0

    def close(self, summary: Optional[Mapping[str, Any]] = None) -> None:
        """Log the summary, flush, and write the footer.

        :param summary: JSON-like episode summary, logged as ``episode/summary`` and a recording property.
        """
        if self.closed:
            return
        rr = self._rr
        if summary is not None:
            summary = dict(summary)
            self.rec.log(ENTITIES["summary"], rr.TextDocument(_json_document(summary), media_type="text/markdown"))
            scalars = {k: v for k, v in summary.items() if isinstance(v, (int, float, str, bool))}
            if scalars:
                self.rec.send_property("summary", rr.AnyValues(**scalars))
        self.rec.flush()
        self.rec.disconnect()  # finalises the file sink: footer and manifest
        self.closed = True
        # Without this, each finished recording keeps its batcher and stream threads (two per episode, and
        # their memory) until the process ends: dropping the last reference makes it orphaned, and the
        # SDK's cleanup call then joins them.
        self.rec = None
        import rerun_bindings

        cleanup = getattr(rerun_bindings, "flush_and_cleanup_orphaned_recordings", None)
        if cleanup is not None:
            cleanup()


# --- reading -------------------------------------------------------------------------
@dataclass
class RrdContents:
    """What :func:`read_rrd` found in a recording: rows per entity path and the scalar series."""

    application_id: str = ""
    recording_id: str = ""
    rows: dict[str, int] = field(default_factory=dict)
    """entity path (no leading slash) -> number of temporal rows"""
    scalars: dict[str, dict[int, Any]] = field(default_factory=dict)
    """entity path -> {step: value} (a list of values for an entity with several series, e.g. ``state``)"""
    labels: dict[str, dict[int, list[str]]] = field(default_factory=dict)
    """boxes entity path -> {step: labels}"""
    boxes: dict[str, dict[int, int]] = field(default_factory=dict)
    """boxes entity path -> {step: number of boxes}"""
    texts: dict[str, dict[int, str]] = field(default_factory=dict)
    """text log entity path -> {step: text}"""
    static: set[str] = field(default_factory=set)
    """entity paths with static data"""


def read_rrd(path: str | Path) -> RrdContents:
    """Read an ``.rrd`` file back with Rerun's own reader (footer optional, e.g. a killed writer's file).

    :param path: the ``.rrd`` file.
    """
    from rerun.chunk import RrdReader

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "no footer": expected of a killed writer's file
        reader = RrdReader(path)
        out = RrdContents()
        stores = reader.recordings()
        if stores:
            out.application_id, out.recording_id = stores[0].application_id, stores[0].recording_id
        for chunk in reader.stream():
            entity = chunk.entity_path.lstrip("/")
            if chunk.is_static:
                out.static.add(entity)
                continue
            rb = chunk.to_record_batch()
            cols = rb.schema.names
            if "step" not in cols:
                continue
            steps = rb.column("step").to_pylist()
            out.rows[entity] = out.rows.get(entity, 0) + len(steps)
            if "Scalars:scalars" in cols:
                vals = rb.column("Scalars:scalars").to_pylist()
                series = out.scalars.setdefault(entity, {})
                for s, v in zip(steps, vals):
                    if v:
                        series[int(s)] = float(v[0]) if len(v) == 1 else [float(x) for x in v]
            if "Boxes2D:half_sizes" in cols:
                sizes = rb.column("Boxes2D:half_sizes").to_pylist()
                labels = rb.column("Boxes2D:labels").to_pylist() if "Boxes2D:labels" in cols else [None] * len(steps)
                for s, hs, lab in zip(steps, sizes, labels):
                    out.boxes.setdefault(entity, {})[int(s)] = len(hs or [])
                    out.labels.setdefault(entity, {})[int(s)] = list(lab or [])
            if "TextLog:text" in cols:
                for s, t in zip(steps, rb.column("TextLog:text").to_pylist()):
                    out.texts.setdefault(entity, {})[int(s)] = t[0] if isinstance(t, list) else t
    return out
