"""One logged step in a format-neutral form, and the geometry both writers share.

:func:`make_record` turns what the env hands out (the frame, the
:class:`~detectors.base.Detections`, the step's ``info`` dict) into a
:class:`StepRecord` once per step, so the JPEG is encoded once and the MCAP
and Rerun writers log the same numbers. Nothing here imports mcap or rerun.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Optional, Sequence

import numpy as np

__all__ = [
    "ACTION_NAMES",
    "StepRecord",
    "make_record",
    "encode_jpeg",
    "camera_quaternion_xyzw",
    "OPTICAL_FROM_BODY_XYZW",
    "focal_length_px",
    "warm_up",
]

#: The env's action order (kept here so the loggers need not import the env, and with it SAPIEN-facing modules).
ACTION_NAMES: tuple[str, ...] = ("right", "left", "up", "down", "zoom_in", "zoom_out", "stay")

#: Rotation from the camera body frame (x forward, y left, z up; the env's convention) to the optical frame
#: (x right, y down, z forward) that Foxglove's camera models and image panels expect.
OPTICAL_FROM_BODY_XYZW: tuple[float, float, float, float] = (0.5, -0.5, 0.5, -0.5)

_NAN = float("nan")


@dataclass
class StepRecord:
    """What one step logs, in plain Python and numpy types.

    Reward terms are NaN on the reset step (step 0), where there is none:
    plots then show a gap instead of a misleading zero.
    """

    step: int
    time_s: float
    width: int
    height: int
    jpeg: Optional[bytes]
    det_boxes: np.ndarray  # (N, 4) xyxy pixels
    det_scores: np.ndarray  # (N,)
    det_class_ids: np.ndarray  # (N,)
    det_class_names: list[str]
    gt_box: Optional[np.ndarray]  # (4,) xyxy pixels or None
    gt_visible: float
    gt_others: list[tuple[str, np.ndarray]]  # (class, xyxy) of every other object in view: decoys, other vehicles
    state: np.ndarray  # (3,) s_x, s_y, s_a
    confidence: float
    detected: bool
    action: int  # -1 on the reset step
    action_name: str
    reward: float
    r_pos: float
    r_con: float
    reward_unclipped: float
    reward_clipped: float
    total_reward: float
    r_complete: float
    pan_deg: float
    tilt_deg: float
    zoom: float
    camera_xyz: np.ndarray
    target_xyz: Optional[np.ndarray]
    end_reason: str = ""

    @property
    def labels(self) -> list[str]:
        """``"vehicle 0.87"`` per detection: class and confidence, for both viewers."""
        return [f"{n} {s:.2f}" for n, s in zip(self.det_class_names, self.det_scores)]

    def ground_truth(self) -> tuple[np.ndarray, list[str], list[bool]]:
        """Every ground-truth box in view: boxes (N, 4), labels, and which one is the target (listed first)."""
        boxes, labels, is_target = [], [], []
        if self.gt_box is not None:
            boxes.append(self.gt_box)
            labels.append(f"gt {self.gt_visible:.0%}")
            is_target.append(True)
        for cls, box in self.gt_others:
            boxes.append(box)
            labels.append(f"gt {cls}")
            is_target.append(False)
        arr = np.asarray(boxes, np.float32).reshape(-1, 4)
        return arr, labels, is_target


def encode_jpeg(frame_rgb: np.ndarray, quality: int = 85) -> bytes:
    """Encode an RGB uint8 (H, W, 3) frame as JPEG.

    OpenCV's encoder is used where it is installed (about 0.3 ms at
    320x240); Pillow otherwise.

    :param frame_rgb: the frame, RGB channel order.
    :param quality: JPEG quality 1-100.
    """
    frame_rgb = np.ascontiguousarray(frame_rgb)
    if frame_rgb.dtype != np.uint8 or frame_rgb.ndim != 3 or frame_rgb.shape[2] != 3:
        raise ValueError(f"frame must be RGB uint8 (H, W, 3), got {frame_rgb.dtype} {frame_rgb.shape}")
    try:
        import cv2
    except ImportError:  # pragma: no cover - the project pins opencv
        import io

        from PIL import Image

        buf = io.BytesIO()
        Image.fromarray(frame_rgb).save(buf, format="JPEG", quality=int(quality))
        return buf.getvalue()
    ok, data = cv2.imencode(".jpg", cv2.cvtColor(frame_rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError("JPEG encoding failed")
    return data.tobytes()


def warm_up() -> None:
    """Import the JPEG encoder now (OpenCV's import takes ~0.1 s)."""
    try:
        import cv2  # noqa: F401
    except ImportError:  # pragma: no cover
        from PIL import Image  # noqa: F401


def camera_quaternion_xyzw(pan_deg: float, tilt_deg: float) -> tuple[float, float, float, float]:
    """The camera body's orientation in the world, as in :meth:`scenes.camera.PTZCamera.quaternion_wxyz`.

    ``Rz(pan) @ Ry(-tilt)`` written out, so logging needs no scipy.

    :param pan_deg: pan, degrees (0 looks along +x, positive turns left).
    :param tilt_deg: tilt, degrees (negative looks down).
    """
    a = math.radians(pan_deg) / 2
    b = math.radians(-tilt_deg) / 2
    ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
    return (-sa * sb, ca * sb, sa * cb, ca * cb)


def focal_length_px(width: int, base_hfov_deg: float, zoom: float) -> float:
    """Focal length in pixels (square pixels) at ``zoom``, as the world's camera model computes it.

    :param width: image width in pixels.
    :param base_hfov_deg: horizontal field of view at zoom 1.
    :param zoom: zoom factor.
    """
    half = math.tan(math.radians(base_hfov_deg) / 2) / max(float(zoom), 1e-6)
    return (width / 2) / half


def _f(info: Mapping[str, Any], key: str, default: float = _NAN) -> float:
    v = info.get(key)
    return default if v is None else float(v)


def _vec(v: Any, n: int) -> Optional[np.ndarray]:
    if v is None:
        return None
    a = np.asarray(v, np.float64).reshape(-1)
    return a[:n] if a.size >= n else None


def _other_objects(objects: Any) -> list[tuple[str, np.ndarray]]:
    """``(class, box)`` of the env's ``gt_objects`` that are not the target."""
    out = []
    for o in objects or ():
        box = _vec(o.get("box"), 4) if isinstance(o, Mapping) else None
        if box is not None and not o.get("is_target", False):
            out.append((str(o.get("cls", "object")), box))
    return out


def make_record(
    step: int,
    frame_rgb: Optional[np.ndarray],
    detections: Any,
    info: Mapping[str, Any],
    action: Optional[int],
    reward: Optional[float],
    jpeg_quality: int = 85,
    action_names: Sequence[str] = ACTION_NAMES,
) -> StepRecord:
    """Build the record of one step.

    :param step: 0 for the reset frame, then the env's step count.
    :param frame_rgb: RGB uint8 (H, W, 3) frame, or None to log no image.
    :param detections: a :class:`~detectors.base.Detections` (anything with ``boxes``, ``scores``,
        ``class_ids`` and ``class_names``), or None for none.
    :param info: the env's ``info`` dict of this step (keys missing on the reset step are NaN).
    :param action: the action that led to this frame; None on the reset step.
    :param reward: the reward the env returned for this step; None on the reset step.
    :param jpeg_quality: JPEG quality of the logged frame.
    :param action_names: names of the actions, by index.
    """
    if frame_rgb is not None:
        h, w = int(frame_rgb.shape[0]), int(frame_rgb.shape[1])
        jpeg = encode_jpeg(frame_rgb, jpeg_quality)
    else:
        h = w = 0
        jpeg = None
    if detections is None or len(detections.scores) == 0:
        boxes = np.zeros((0, 4), np.float32)
        scores = np.zeros(0, np.float32)
        class_ids = np.zeros(0, np.int64)
        names: list[str] = []
    else:
        boxes = np.asarray(detections.boxes, np.float32).reshape(-1, 4)
        scores = np.asarray(detections.scores, np.float32).reshape(-1)
        class_ids = np.asarray(detections.class_ids, np.int64).reshape(-1)
        names = [str(n) for n in detections.class_names]
    if action is None and info.get("action") is not None and step > 0:
        action = int(info["action"])
    a = -1 if action is None else int(action)
    action_name = "reset" if a < 0 else (action_names[a] if a < len(action_names) else str(a))
    state = _vec(info.get("state"), 3)
    cam = _vec(info.get("camera_xyz"), 3)
    return StepRecord(
        step=int(step),
        time_s=_f(info, "time_s", 0.0),
        width=w,
        height=h,
        jpeg=jpeg,
        det_boxes=boxes,
        det_scores=scores,
        det_class_ids=class_ids,
        det_class_names=names,
        gt_box=_vec(info.get("gt_box"), 4),
        gt_visible=_f(info, "gt_visible", 0.0),
        gt_others=_other_objects(info.get("gt_objects")),
        state=np.zeros(3) if state is None else state,
        confidence=_f(info, "confidence", 0.0),
        detected=bool(info.get("detected", False)),
        action=a,
        action_name=action_name,
        reward=_NAN if reward is None else float(reward),
        r_pos=_f(info, "r_pos"),
        r_con=_f(info, "r_con"),
        reward_unclipped=_f(info, "reward_unclipped"),
        reward_clipped=_f(info, "reward_clipped"),
        total_reward=_f(info, "total_reward", 0.0 if step == 0 else _NAN),
        r_complete=_f(info, "r_complete"),
        pan_deg=_f(info, "pan", 0.0),
        tilt_deg=_f(info, "tilt", 0.0),
        zoom=_f(info, "zoom", 1.0),
        camera_xyz=np.zeros(3) if cam is None else cam,
        target_xyz=_vec(info.get("target_xyz"), 3),
        end_reason=str(info.get("end_reason") or ""),
    )
