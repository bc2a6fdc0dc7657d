"""Episodes as MCAP files with Foxglove's protobuf schemas.

Topics (one message each per step unless noted):

| topic | schema | what |
|---|---|---|
| ``/camera/image`` | ``foxglove.CompressedImage`` | the frame, JPEG, ``frame_id`` ``camera_optical`` |
| ``/camera/calibration`` | ``foxglove.CameraCalibration`` | pinhole K/P at the current zoom |
| ``/camera/detections`` | ``foxglove.ImageAnnotations`` | every detection: a LINE_LOOP box and a "class 0.87" text |
| ``/camera/ground_truth`` | ``foxglove.ImageAnnotations`` | ground-truth boxes: the target (white), other objects such as decoys (grey) |
| ``/tf`` | ``foxglove.FrameTransform`` | ``world -> camera`` (PTZ pose) and ``camera -> camera_optical`` (two per step) |
| ``/world/scene`` | ``foxglove.SceneUpdate`` | the target as a sphere and the camera's line of sight |
| ``/agent/step`` | ``ptz_harness.Step`` | state, action, reward terms, confidence, pan/tilt/zoom: plot ``/agent/step.confidence`` |
| ``/agent/log`` | ``foxglove.Log`` | one line per step: action, reward, confidence; the end reason |

Metadata records: ``episode`` (run and episode ids), ``config`` and
``scenario`` (flattened keys plus the whole JSON under ``json``), and
``summary`` when the episode is closed.

Message log times are the env's simulated time in nanoseconds (strictly
increasing), so Foxglove plays an episode back at simulated speed.

Why the writer flushes itself: mcap's writer keeps a chunk in memory until it
reaches ``chunk_size`` (1 MiB by default, i.e. most of an episode), so a
killed process would leave a file with no messages. :class:`McapEpisodeWriter`
uses 64 KiB chunks and also closes the open chunk every ``flush_every``
steps; what a killed writer leaves is a header plus whole chunks, which
:func:`read_mcap` (and any streaming MCAP reader) reads up to the last flush
and :func:`recover_mcap` rewrites into a complete file.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Mapping, Optional

from .record import OPTICAL_FROM_BODY_XYZW, StepRecord, camera_quaternion_xyzw, focal_length_px

__all__ = [
    "TOPICS",
    "McapEpisodeWriter",
    "McapContents",
    "read_mcap",
    "has_footer",
    "recover_mcap",
    "step_message_class",
    "flatten_metadata",
]

TOPICS: dict[str, str] = {
    "/camera/image": "foxglove.CompressedImage",
    "/camera/calibration": "foxglove.CameraCalibration",
    "/camera/detections": "foxglove.ImageAnnotations",
    "/camera/ground_truth": "foxglove.ImageAnnotations",
    "/tf": "foxglove.FrameTransform",
    "/world/scene": "foxglove.SceneUpdate",
    "/agent/step": "ptz_harness.Step",
    "/agent/log": "foxglove.Log",
}

# Colours (RGBA 0-1): detections by class, ground truth white, as in the Rerun logs.
_CLASS_COLOURS = {"vehicle": (0.10, 0.90, 0.20, 1.0), "decoy": (1.0, 0.55, 0.0, 1.0)}
_OTHER_COLOUR = (0.2, 0.6, 1.0, 1.0)
_GT_COLOUR = (1.0, 1.0, 1.0, 1.0)
_GT_OTHER_COLOUR = (0.63, 0.63, 0.63, 1.0)

# The fields of ``ptz_harness.Step``, in field-number order. Scalars only, so every one of them is a
# plottable series in Foxglove; the type is built at run time so no generated ``_pb2`` module is needed.
_STEP_FIELDS: tuple[tuple[str, str], ...] = (
    ("step", "uint32"),
    ("time_s", "double"),
    ("action", "int32"),
    ("action_name", "string"),
    ("s_x", "double"),
    ("s_y", "double"),
    ("s_a", "double"),
    ("confidence", "double"),
    ("detected", "bool"),
    ("num_detections", "uint32"),
    ("r_pos", "double"),
    ("r_con", "double"),
    ("reward", "double"),
    ("reward_unclipped", "double"),
    ("reward_clipped", "double"),
    ("total_reward", "double"),
    ("r_complete", "double"),
    ("pan_deg", "double"),
    ("tilt_deg", "double"),
    ("zoom", "double"),
    ("gt_visible", "double"),
    ("target_distance_m", "double"),
    ("end_reason", "string"),
)

_STEP_CLASS: Any = None
_MAGIC = b"\x89MCAP0\r\n"


def step_message_class() -> Any:
    """The protobuf class ``ptz_harness.Step``, built once from a runtime descriptor."""
    global _STEP_CLASS
    if _STEP_CLASS is None:
        from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

        fdp = descriptor_pb2.FileDescriptorProto(name="ptz_harness/Step.proto", package="ptz_harness", syntax="proto3")
        msg = fdp.message_type.add(name="Step")
        types = {
            "uint32": descriptor_pb2.FieldDescriptorProto.TYPE_UINT32,
            "int32": descriptor_pb2.FieldDescriptorProto.TYPE_INT32,
            "double": descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE,
            "bool": descriptor_pb2.FieldDescriptorProto.TYPE_BOOL,
            "string": descriptor_pb2.FieldDescriptorProto.TYPE_STRING,
        }
        for number, (name, kind) in enumerate(_STEP_FIELDS, start=1):
            msg.field.add(name=name, number=number, type=types[kind], label=descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL)
        # A private pool: building the type twice (tests, reloads) must not clash with the default pool.
        pool = descriptor_pool.DescriptorPool()
        pool.Add(fdp)
        _STEP_CLASS = message_factory.GetMessageClass(pool.FindMessageTypeByName("ptz_harness.Step"))
    return _STEP_CLASS


def flatten_metadata(data: Any, prefix: str = "") -> dict[str, str]:
    """Flatten nested dicts and lists into dotted ``str -> str`` pairs (MCAP metadata holds strings only).

    :param data: a JSON-like value.
    :param prefix: key prefix for recursion.
    """
    out: dict[str, str] = {}
    if isinstance(data, Mapping):
        for k, v in data.items():
            out.update(flatten_metadata(v, f"{prefix}.{k}" if prefix else str(k)))
    elif isinstance(data, (list, tuple)) and any(isinstance(v, (Mapping, list, tuple)) for v in data):
        for i, v in enumerate(data):
            out.update(flatten_metadata(v, f"{prefix}.{i}" if prefix else str(i)))
    else:
        out[prefix or "value"] = data if isinstance(data, str) else json.dumps(data, default=str)
    return out


def _metadata_record(data: Any) -> dict[str, str]:
    """Flattened keys for Foxglove's metadata panel plus the exact JSON under ``json``, for programs."""
    record = flatten_metadata(data) if isinstance(data, Mapping) else {}
    record["json"] = json.dumps(data, default=str, sort_keys=True)
    return record


class McapEpisodeWriter:
    """Write one episode to an MCAP file, flushing whole chunks every few steps.

    :param path: the file to write (created or replaced).
    :param metadata: MCAP metadata records written first, name -> JSON-like value.
    :param base_hfov_deg: the camera's field of view at zoom 1, for the calibration and the optical frame.
    :param chunk_size: the largest chunk, in bytes, before it is written out.
    :param compression: ``"zstd"``, ``"lz4"`` or ``"none"``.
    :param flush_every: close the open chunk and flush the file every this many steps (0: only by size).
    """

    def __init__(
        self,
        path: str | Path,
        metadata: Optional[Mapping[str, Any]] = None,
        base_hfov_deg: float = 60.0,
        chunk_size: int = 64 * 1024,
        compression: str = "zstd",
        flush_every: int = 5,
    ):
        from mcap.writer import CompressionType, Writer

        comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}
        if compression not in comp:
            raise ValueError(f"unknown MCAP compression {compression!r}; known: {', '.join(comp)}")
        self.path = Path(path)
        self.base_hfov_deg = float(base_hfov_deg)
        self.flush_every = int(flush_every)
        self._file = open(self.path, "wb")
        # The data-section CRC lets a strict streaming reader check a finished file end to end (each chunk has its own).
        self._writer = Writer(self._file, chunk_size=int(chunk_size), compression=comp[compression], enable_data_crcs=True)
        from mcap_protobuf import __version__ as mp_version

        self._writer.start(profile="", library=f"ptz-harness; mcap-protobuf-support/{mp_version}")
        self._channels: dict[str, int] = {}
        self._seq: dict[str, int] = {}
        self._last_ns = -1
        self._steps_since_flush = 0
        self.steps_written = 0
        self.closed = False
        self._load_types()
        for name, value in (metadata or {}).items():
            self._writer.add_metadata(name, _metadata_record(value))
        for topic in TOPICS:
            self._channel(topic)
        self.flush()  # header and metadata are on disk now; schemas and channels travel in the first chunk

    def _load_types(self) -> None:
        from foxglove_schemas_protobuf.CameraCalibration_pb2 import CameraCalibration
        from foxglove_schemas_protobuf.Color_pb2 import Color
        from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
        from foxglove_schemas_protobuf.FrameTransform_pb2 import FrameTransform
        from foxglove_schemas_protobuf.ImageAnnotations_pb2 import ImageAnnotations
        from foxglove_schemas_protobuf.LinePrimitive_pb2 import LinePrimitive
        from foxglove_schemas_protobuf.Log_pb2 import Log
        from foxglove_schemas_protobuf.PointsAnnotation_pb2 import PointsAnnotation
        from foxglove_schemas_protobuf.SceneEntityDeletion_pb2 import SceneEntityDeletion
        from foxglove_schemas_protobuf.SceneUpdate_pb2 import SceneUpdate
        from google.protobuf.timestamp_pb2 import Timestamp

        self._T = dict(
            CameraCalibration=CameraCalibration, Color=Color, CompressedImage=CompressedImage, FrameTransform=FrameTransform,
            ImageAnnotations=ImageAnnotations, LinePrimitive=LinePrimitive, Log=Log, PointsAnnotation=PointsAnnotation,
            SceneEntityDeletion=SceneEntityDeletion, SceneUpdate=SceneUpdate, Timestamp=Timestamp, Step=step_message_class(),
        )
        self._classes = {
            "/camera/image": CompressedImage, "/camera/calibration": CameraCalibration,
            "/camera/detections": ImageAnnotations, "/camera/ground_truth": ImageAnnotations, "/tf": FrameTransform,
            "/world/scene": SceneUpdate, "/agent/step": self._T["Step"], "/agent/log": Log,
        }

    def _channel(self, topic: str) -> int:
        if topic not in self._channels:
            from mcap_protobuf.schema import register_schema

            schema_id = register_schema(self._writer, self._classes[topic])
            self._channels[topic] = self._writer.register_channel(topic=topic, message_encoding="protobuf", schema_id=schema_id)
            self._seq[topic] = 0
        return self._channels[topic]

    def _write(self, topic: str, msg: Any, t_ns: int) -> None:
        self._seq[topic] += 1
        self._writer.add_message(self._channels[topic], log_time=t_ns, data=msg.SerializeToString(), publish_time=t_ns,
                                 sequence=self._seq[topic])

    # --- messages --------------------------------------------------------------------
    def _colour(self, rgba: tuple[float, float, float, float]) -> Any:
        return self._T["Color"](r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])

    def _annotations(self, stamp: Any, boxes: Iterable[Any], labels: list[str], colours: list[tuple]) -> Any:
        T = self._T
        ann = T["ImageAnnotations"]()
        for (x0, y0, x1, y1), label, rgba in zip(boxes, labels, colours):
            col = self._colour(rgba)
            pts = ann.points.add(timestamp=stamp, type=T["PointsAnnotation"].LINE_LOOP, outline_color=col, thickness=2.0)
            for x, y in ((x0, y0), (x1, y0), (x1, y1), (x0, y1)):
                pts.points.add(x=float(x), y=float(y))
            text = ann.texts.add(timestamp=stamp, text=label, font_size=12.0, text_color=col,
                                 background_color=self._colour((0.0, 0.0, 0.0, 0.6)))
            # Above the box, or just inside it when the box touches the top edge.
            text.position.x = float(x0)
            text.position.y = float(y0) - 2.0 if y0 >= 14 else float(y0) + 12.0
        return ann

    def write_step(self, rec: StepRecord) -> None:
        """Write every topic of one step.

        :param rec: the step, from :func:`~harness.logging.record.make_record`.
        """
        if self.closed:
            raise ValueError(f"{self.path} is closed")
        T = self._T
        t_ns = max(int(round(rec.time_s * 1e9)), self._last_ns + 1)
        self._last_ns = t_ns
        stamp = T["Timestamp"](seconds=t_ns // 1_000_000_000, nanos=t_ns % 1_000_000_000)

        if rec.jpeg is not None:
            self._write("/camera/image", T["CompressedImage"](timestamp=stamp, frame_id="camera_optical", data=rec.jpeg,
                                                             format="jpeg"), t_ns)
            f = focal_length_px(rec.width, self.base_hfov_deg, rec.zoom)
            cx, cy = rec.width / 2, rec.height / 2
            self._write("/camera/calibration", T["CameraCalibration"](
                timestamp=stamp, frame_id="camera_optical", width=rec.width, height=rec.height, distortion_model="plumb_bob",
                D=[0.0] * 5, K=[f, 0, cx, 0, f, cy, 0, 0, 1], R=[1, 0, 0, 0, 1, 0, 0, 0, 1], P=[f, 0, cx, 0, 0, f, cy, 0, 0, 0, 1, 0],
            ), t_ns)

        colours = [_CLASS_COLOURS.get(n, _OTHER_COLOUR) for n in rec.det_class_names]
        self._write("/camera/detections", self._annotations(stamp, rec.det_boxes, rec.labels, colours), t_ns)
        gt_boxes, gt_labels, gt_target = rec.ground_truth()
        self._write("/camera/ground_truth", self._annotations(stamp, gt_boxes, gt_labels,
                                                              [_GT_COLOUR if t else _GT_OTHER_COLOUR for t in gt_target]), t_ns)

        qx, qy, qz, qw = camera_quaternion_xyzw(rec.pan_deg, rec.tilt_deg)
        cam = rec.camera_xyz
        tf = T["FrameTransform"](timestamp=stamp, parent_frame_id="world", child_frame_id="camera")
        tf.translation.x, tf.translation.y, tf.translation.z = (float(v) for v in cam)
        tf.rotation.x, tf.rotation.y, tf.rotation.z, tf.rotation.w = qx, qy, qz, qw
        self._write("/tf", tf, t_ns)
        # Re-sent every step (it is tiny) so the optical frame exists wherever a user seeks to.
        opt = T["FrameTransform"](timestamp=stamp, parent_frame_id="camera", child_frame_id="camera_optical")
        ox, oy, oz, ow = OPTICAL_FROM_BODY_XYZW
        opt.rotation.x, opt.rotation.y, opt.rotation.z, opt.rotation.w = ox, oy, oz, ow
        self._write("/tf", opt, t_ns)

        scene = T["SceneUpdate"]()
        distance = float("nan")
        if rec.target_xyz is not None:
            ent = scene.entities.add(timestamp=stamp, frame_id="world", id="target", frame_locked=False)
            sph = ent.spheres.add()
            sph.pose.position.x, sph.pose.position.y, sph.pose.position.z = (float(v) for v in rec.target_xyz)
            sph.pose.orientation.w = 1.0
            sph.size.x = sph.size.y = sph.size.z = 3.0
            sph.color.CopyFrom(self._colour((1.0, 0.2, 0.2, 0.8)))
            line = ent.lines.add(type=T["LinePrimitive"].LINE_STRIP, thickness=0.1, scale_invariant=False)  # camera -> target
            line.pose.orientation.w = 1.0
            line.points.add(x=float(cam[0]), y=float(cam[1]), z=float(cam[2]))
            line.points.add(x=float(rec.target_xyz[0]), y=float(rec.target_xyz[1]), z=float(rec.target_xyz[2]))
            line.color.CopyFrom(self._colour((1.0, 1.0, 0.0, 0.8)))
            distance = float(math.dist(cam, rec.target_xyz))
        else:
            # Scene entities live until replaced or deleted: without this the last target would stay drawn.
            scene.deletions.add(timestamp=stamp, type=T["SceneEntityDeletion"].MATCHING_ID, id="target")
        self._write("/world/scene", scene, t_ns)

        s = rec.state
        self._write("/agent/step", T["Step"](
            step=rec.step, time_s=rec.time_s, action=rec.action, action_name=rec.action_name,
            s_x=float(s[0]), s_y=float(s[1]), s_a=float(s[2]), confidence=rec.confidence, detected=rec.detected,
            num_detections=len(rec.det_scores), r_pos=rec.r_pos, r_con=rec.r_con, reward=rec.reward,
            reward_unclipped=rec.reward_unclipped, reward_clipped=rec.reward_clipped, total_reward=rec.total_reward,
            r_complete=rec.r_complete, pan_deg=rec.pan_deg, tilt_deg=rec.tilt_deg, zoom=rec.zoom,
            gt_visible=rec.gt_visible, target_distance_m=distance, end_reason=rec.end_reason,
        ), t_ns)
        text = (f"step {rec.step}: {rec.action_name}  reward {rec.reward:.3f}  (r_pos {rec.r_pos:.3f}, r_con {rec.r_con:.3f})  "
                f"confidence {rec.confidence:.3f}  zoom {rec.zoom:.2f}")
        if rec.end_reason:
            text += f"  -> episode ends: {rec.end_reason}"
        self._write("/agent/log", T["Log"](timestamp=stamp, level=T["Log"].INFO, message=text, name="agent"), t_ns)

        self.steps_written += 1
        self._steps_since_flush += 1
        if self.flush_every > 0 and self._steps_since_flush >= self.flush_every:
            self.flush()

    def flush(self) -> None:
        """Write the open chunk out and flush the file (no fsync: a killed process keeps what the OS has)."""
        self._writer.flush()
        self._steps_since_flush = 0

    def close(self, summary: Optional[Mapping[str, Any]] = None) -> None:
        """Write the summary metadata, the index and the footer; the file is then complete.

        :param summary: JSON-like episode summary (return, steps, end reason, ...).
        """
        if self.closed:
            return
        if summary is not None:
            self._writer.add_metadata("summary", _metadata_record(dict(summary)))
        self._writer.finish()
        self._file.flush()
        os.fsync(self._file.fileno())  # a completed episode should survive more than a killed process
        self._file.close()
        self.closed = True


# --- reading -------------------------------------------------------------------------
@dataclass
class McapContents:
    """What :func:`read_mcap` found in a file."""

    messages: dict[str, list[tuple[int, Any]]] = field(default_factory=dict)
    """topic -> [(log_time_ns, decoded protobuf message)] in file order"""
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    schemas: dict[str, str] = field(default_factory=dict)
    """topic -> schema name"""
    complete: bool = False
    """the file has its summary and footer (False: a killed writer's file, read up to its last flushed chunk)"""

    def count(self, topic: str) -> int:
        return len(self.messages.get(topic, []))

    def decoded(self, topic: str) -> list[Any]:
        return [m for _, m in self.messages.get(topic, [])]

    def json(self, name: str) -> Any:
        """The JSON value of a metadata record written by :class:`McapEpisodeWriter`."""
        return json.loads(self.metadata[name]["json"])


def has_footer(path: str | Path) -> bool:
    """Whether an MCAP file ends with the closing magic, i.e. its writer finished it."""
    size = os.path.getsize(path)
    if size < 2 * len(_MAGIC):
        return False
    with open(path, "rb") as f:
        f.seek(-len(_MAGIC), os.SEEK_END)
        return f.read() == _MAGIC


def read_mcap(path: str | Path, allow_truncated: bool = False) -> McapContents:
    """Read and decode every message of an MCAP file in strict mode (chunk and data CRCs checked).

    A complete file is read twice: with the seeking reader, which needs and
    checks the summary and footer, and with the streaming reader, which
    checks every record and the data-section CRC. A file without a footer
    (a killed writer's) is refused unless ``allow_truncated``, and then
    streamed up to its last whole record.

    :param path: the ``.mcap`` file.
    :param allow_truncated: accept a file that ends early instead of raising.
    :raises mcap.exceptions.McapError: the file is invalid (or truncated, unless allowed).
    """
    from mcap.exceptions import EndOfFile, McapError
    from mcap.reader import NonSeekingReader, make_reader
    from mcap_protobuf.decoder import DecoderFactory

    out = McapContents(complete=has_footer(path))
    if not out.complete and not allow_truncated:
        raise McapError(f"{path} has no MCAP footer: its writer did not finish (read it with allow_truncated=True, "
                        "or rewrite it with recover_mcap)")
    with open(path, "rb") as f:
        if out.complete:
            reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
            if reader.get_summary() is None:
                raise McapError(f"{path} has a footer but no summary section")
            for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=False):
                out.messages.setdefault(channel.topic, []).append((message.log_time, decoded))
                out.schemas[channel.topic] = schema.name
            for meta in reader.iter_metadata():
                out.metadata[meta.name] = dict(meta.metadata)
            f.seek(0)
        # The streaming pass validates the whole data section of a complete file, and is all a truncated one has.
        stream = NonSeekingReader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        streamed: dict[str, list[tuple[int, Any]]] = {}
        schemas: dict[str, str] = {}
        try:
            # log_time_order=False: sorting would read everything first and lose the prefix at a truncation.
            for schema, channel, message, decoded in stream.iter_decoded_messages(log_time_order=False):
                streamed.setdefault(channel.topic, []).append((message.log_time, decoded))
                schemas[channel.topic] = schema.name
        except EndOfFile:
            if out.complete:
                raise
        if out.complete:
            counts = {k: len(v) for k, v in streamed.items()}
            if counts != {k: len(v) for k, v in out.messages.items()}:
                raise McapError(f"{path}: the index and the data section disagree ({counts})")
        else:
            out.messages, out.schemas = streamed, schemas
            out.metadata = _stream_metadata(path)
    return out


def _stream_metadata(path: str | Path) -> dict[str, dict[str, str]]:
    """Metadata records of a possibly truncated file, by streaming its records."""
    from mcap.exceptions import EndOfFile
    from mcap.records import Metadata
    from mcap.stream_reader import StreamReader

    found: dict[str, dict[str, str]] = {}
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Metadata):
                    found[record.name] = dict(record.metadata)
        except EndOfFile:
            pass
    return found


def recover_mcap(src: str | Path, dst: str | Path) -> int:
    """Rewrite the readable part of a (killed writer's) MCAP file as a complete file.

    :param src: the truncated file.
    :param dst: the complete file to write.
    :returns: the number of messages recovered.
    """
    from mcap.exceptions import EndOfFile
    from mcap.records import Channel, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader
    from mcap.writer import Writer

    n = 0
    with open(src, "rb") as f, open(dst, "wb") as g:
        w = Writer(g, chunk_size=1024 * 1024)
        w.start(profile="", library="ptz-harness recover_mcap")
        schema_ids: dict[int, int] = {}
        channel_ids: dict[int, int] = {}
        try:
            for r in StreamReader(f, skip_magic=False).records:
                if isinstance(r, Schema) and r.id not in schema_ids:
                    schema_ids[r.id] = w.register_schema(r.name, r.encoding, r.data)
                elif isinstance(r, Channel) and r.id not in channel_ids:
                    channel_ids[r.id] = w.register_channel(r.topic, r.message_encoding, schema_ids.get(r.schema_id, 0),
                                                           dict(r.metadata))
                elif isinstance(r, Message):
                    w.add_message(channel_ids[r.channel_id], r.log_time, r.data, r.publish_time, r.sequence)
                    n += 1
                elif isinstance(r, Metadata):
                    w.add_metadata(r.name, dict(r.metadata))
        except EndOfFile:
            pass  # the killed writer's last, partial record
        w.finish()
    return n
