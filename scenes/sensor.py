"""What a real surveillance camera does to the picture: optics blur, sensor noise, JPEG.

:func:`apply_sensor` runs, in the camera's order, a slight Gaussian blur (the
lens), signal-dependent noise (the sensor, amplified by the auto gain in dark
scenes) and a JPEG round trip (the video stream). It is deterministic for a
seed and cheap (well under a millisecond at 320x240 apart from the JPEG
codec): the noise comes from a bank of Gaussian fields drawn once per frame
size, from which each frame takes one field at a seeded offset, instead of
drawing fresh noise every frame.

Noise model, in 8-bit levels of the encoded picture: a pixel at level ``v``
gets noise of variance ``(g * read)^2 + g * shot * v``, where ``g`` is the
auto gain. Dark pixels therefore carry more noise relative to their level
than bright ones, and a dark frame (night), which the camera's auto gain
would have brightened by ``g``, carries ``g`` times the read noise. The
rendered frame keeps its brightness; only the noise is scaled.
"""

from __future__ import annotations

import math
from functools import lru_cache

import cv2
import numpy as np
from pydantic import BaseModel, ConfigDict, Field

__all__ = ["SensorSpec", "apply_sensor", "noise_bank", "frame_hash"]

_BANK_SEED = 0x5E2502  # the fields are the same in every process
_BANK_PAD = 32  # each field is this much larger than the frame: per-frame offsets in [0, 32)
_NOISE_ONE = 16  # a bank field stores N(0, 1) noise times this, as int8 (clipped at 7.9 sigma)
_SIGMA_ONE = 8  # the per-level sigma table stores sigma times this, as uint8 (sigma < 32 levels)


class SensorSpec(BaseModel):
    """Optics, sensor noise and compression of the camera (defaults: a decent surveillance camera).

    Its own config rather than :mod:`scenes.spec`'s base class, so that ``CameraSpec`` can hold a
    ``SensorSpec`` without a circular import.
    """

    model_config = ConfigDict(extra="forbid", validate_assignment=True)

    enabled: bool = Field(True, description="False: apply_sensor returns the frame untouched")
    blur_sigma_px: float = Field(0.5, ge=0.0, le=5.0, description="lens blur, Gaussian sigma in pixels (0: none)")
    read_noise: float = Field(2.0, ge=0.0, le=20.0, description="read-noise sigma in 8-bit levels (of 255), at unit gain")
    shot_noise: float = Field(
        0.025, ge=0.0, le=1.0,
        description="shot-noise variance per level of signal: sigma^2 = (g*read)^2 + g*shot*level",
    )
    chroma_noise: float = Field(
        0.3, ge=0.0, le=1.0,
        description="share of the noise variance that differs between colour channels (the rest is grey)",
    )
    auto_gain_max: float = Field(
        3.0, ge=1.0, le=16.0,
        description="largest auto gain g; a frame darker than gain_target_level gets g = target / mean level",
    )
    gain_target_level: float = Field(90.0, gt=0.0, le=255.0, description="mean level (of 255) the auto gain aims for")
    jpeg_quality: int | None = Field(80, ge=1, le=100, description="JPEG quality of the video stream; None: no compression")
    noise_fields: int = Field(8, ge=1, le=64, description="noise fields in the bank (each frame takes one at an offset)")


# --- noise bank ---------------------------------------------------------------------
@lru_cache(maxsize=8)
def noise_bank(height: int, width: int, fields: int = 8, chroma: float = 0.3) -> np.ndarray:
    """Gaussian noise fields drawn once from a fixed seed, read-only.

    :param height: frame height.
    :param width: frame width.
    :param fields: how many fields.
    :param chroma: share of the variance independent per channel; the rest is shared (grey).
    :returns: int8 (fields, height + 32, width + 32, 3): N(0, 1) noise times 16.
    """
    rng = np.random.default_rng(_BANK_SEED)
    shape = (fields, height + _BANK_PAD, width + _BANK_PAD)
    grey = rng.standard_normal(shape, dtype=np.float32)[..., None]
    colour = rng.standard_normal((*shape, 3), dtype=np.float32)
    z = math.sqrt(1.0 - chroma) * grey + math.sqrt(chroma) * colour
    bank = np.clip(np.rint(z * _NOISE_ONE), -127, 127).astype(np.int8)
    bank.flags.writeable = False
    return bank


def frame_hash(seed) -> int:
    """A well-mixed 64-bit integer from an int, a sequence of ints, or a numpy Generator.

    :param seed: e.g. ``(scenario_seed, frame_index)``; a Generator is drawn from (advancing it).
    """
    if isinstance(seed, np.random.Generator):
        return int(seed.integers(0, 2**63))
    parts = (int(seed),) if np.isscalar(seed) else tuple(int(s) for s in seed)
    h = 0x243F6A8885A308D3
    for p in parts:  # splitmix64 over the parts
        h = (h ^ (p & 0xFFFFFFFFFFFFFFFF)) + 0x9E3779B97F4A7C15 & 0xFFFFFFFFFFFFFFFF
        h = (h ^ (h >> 30)) * 0xBF58476D1CE4E5B9 & 0xFFFFFFFFFFFFFFFF
        h = (h ^ (h >> 27)) * 0x94D049BB133111EB & 0xFFFFFFFFFFFFFFFF
        h ^= h >> 31
    return h


def _sigma_table(spec: SensorSpec, gain: float) -> np.ndarray:
    """Noise sigma per 8-bit level, times ``_SIGMA_ONE``, as uint8 (for cv2.LUT)."""
    level = np.arange(256, dtype=float)
    sigma = np.sqrt((gain * spec.read_noise) ** 2 + gain * spec.shot_noise * level)
    return np.clip(np.rint(sigma * _SIGMA_ONE), 0, 255).astype(np.uint8)


# --- the pipeline -----------------------------------------------------------------
def _gain(rgb: np.ndarray, spec: SensorSpec) -> float:
    mean = float(np.mean(cv2.mean(rgb)[:3]))
    return float(np.clip(spec.gain_target_level / max(mean, 1e-3), 1.0, spec.auto_gain_max))


def _blur(rgb: np.ndarray, spec: SensorSpec) -> np.ndarray:
    s = spec.blur_sigma_px
    if s <= 0:
        return rgb
    k = 2 * math.ceil(2.0 * s) + 1  # +-2 sigma holds 95% of the kernel; 3x3 at the default
    return cv2.GaussianBlur(rgb, (k, k), s)


def _noise(rgb: np.ndarray, spec: SensorSpec, h64: int) -> np.ndarray:
    if spec.read_noise <= 0 and spec.shot_noise <= 0:
        return rgb
    h, w, _ = rgb.shape
    bank = noise_bank(h, w, spec.noise_fields, spec.chroma_noise)
    k, dy, dx = h64 % len(bank), (h64 >> 16) % _BANK_PAD, (h64 >> 32) % _BANK_PAD
    field = bank[k, dy : dy + h, dx : dx + w]
    sigma = cv2.LUT(rgb, _sigma_table(spec, _gain(rgb, spec)))  # per pixel and channel, from its level
    # int16 fixed point: sigma * 8 times N * 16, scaled back by 128 and rounded (cv2 rounds)
    noise = cv2.multiply(sigma, field, scale=1.0 / (_SIGMA_ONE * _NOISE_ONE), dtype=cv2.CV_16S)
    out = cv2.add(rgb.astype(np.int16), noise)  # same-type add: several times faster than mixed
    return np.clip(out, 0, 255, out=out).astype(np.uint8)


def _jpeg(rgb: np.ndarray, spec: SensorSpec) -> np.ndarray:
    if spec.jpeg_quality is None:
        return rgb
    # the codec takes BGR: swapping first keeps its luma/chroma split right (chroma subsampling)
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, spec.jpeg_quality])
    if not ok:
        raise RuntimeError("cv2.imencode could not encode the frame as JPEG")
    return cv2.imdecode(buf, cv2.IMREAD_COLOR_RGB)


def apply_sensor(rgb: np.ndarray, spec: SensorSpec, seed) -> np.ndarray:
    """Blur, noise and JPEG-compress a rendered frame, as the camera would.

    :param rgb: uint8 (H, W, 3) RGB frame.
    :param spec: the sensor; ``enabled=False`` returns ``rgb`` itself.
    :param seed: picks this frame's noise: an int, a sequence of ints such as
        ``(scenario_seed, frame_index)``, or a numpy Generator (advanced by one draw).
        The same seed gives the same output.
    :returns: uint8 (H, W, 3) RGB frame (a new array when enabled).
    """
    if not spec.enabled:
        return rgb
    if rgb.dtype != np.uint8 or rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"apply_sensor needs a uint8 (H, W, 3) frame, got {rgb.dtype} {rgb.shape}")
    out = _blur(np.ascontiguousarray(rgb), spec)
    out = _noise(out, spec, frame_hash(seed))
    out = _jpeg(out, spec)
    return out.copy() if out is rgb else out
