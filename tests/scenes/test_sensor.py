"""Camera sensor effects: blur, noise, JPEG (pure numpy and OpenCV, no rendering)."""

import math
import time

import numpy as np
import pydantic
import pytest

from scenes.sensor import SensorSpec, apply_sensor, frame_hash, noise_bank

H, W = 240, 320
NOISE_ONLY = SensorSpec(blur_sigma_px=0.0, jpeg_quality=None)


def scene(seed=0):
    """A frame with flat areas, edges and texture, like a render."""
    rng = np.random.default_rng(seed)
    img = np.zeros((H, W, 3), np.uint8)
    img[:120] = (110, 150, 200)  # sky
    img[120:] = (60, 90, 40)  # grass
    img[150:200, 80:240] = (180, 30, 30)  # a red car
    img[200:] = np.clip(70 + rng.normal(0, 12, (40, W, 1)), 0, 255).astype(np.uint8)  # textured road
    return img


def flat(level):
    return np.full((H, W, 3), level, np.uint8)


def test_same_seed_same_frame_other_seed_other_noise():
    img, spec = scene(), SensorSpec()
    a = apply_sensor(img, spec, (7, 3))
    assert np.array_equal(a, apply_sensor(img, spec, (7, 3)))
    assert not np.array_equal(a, apply_sensor(img, spec, (7, 4)))
    assert np.array_equal(apply_sensor(img, spec, np.random.default_rng(5)), apply_sensor(img, spec, np.random.default_rng(5)))
    assert frame_hash((7, 3)) != frame_hash((3, 7)) and frame_hash(7) == frame_hash((7,))


def test_disabled_is_identity():
    img = scene()
    out = apply_sensor(img, SensorSpec(enabled=False), 1)
    assert out is img


def test_output_shape_dtype_and_input_untouched():
    img = scene()
    keep = img.copy()
    out = apply_sensor(img, SensorSpec(), 0)
    assert out.shape == img.shape and out.dtype == np.uint8
    assert np.array_equal(img, keep)
    with pytest.raises(ValueError):
        apply_sensor(img.astype(np.float32), SensorSpec(), 0)


def test_noise_follows_the_model():
    spec = NOISE_ONLY
    img = flat(128)  # mean 128: no auto gain
    d = apply_sensor(img, spec, 3).astype(float) - 128
    want = math.sqrt(spec.read_noise**2 + spec.shot_noise * 128)
    assert abs(d.mean()) < 0.05
    assert d.std() == pytest.approx(want, rel=0.05)


def test_dark_pixels_get_relatively_more_noise():
    img = flat(200)
    img[:, : W // 2] = 20  # one frame, half dark half bright (mean 110: unit gain)
    d = apply_sensor(img, NOISE_ONLY, 11).astype(float) - img
    dark, bright = d[:, : W // 2].std(), d[:, W // 2 :].std()
    assert dark / 20 > 3 * bright / 200  # relative to the signal
    assert bright > dark  # shot noise grows with the signal in absolute terms


def test_dark_frames_get_more_noise_from_the_auto_gain():
    night = flat(20)
    mixed = flat(200)
    mixed[:, : W // 2] = 20
    n_night = (apply_sensor(night, NOISE_ONLY, 2).astype(float) - 20)[:, : W // 2].std()
    n_day = (apply_sensor(mixed, NOISE_ONLY, 2).astype(float) - 20)[:, : W // 2].std()
    assert n_night > 2.0 * n_day  # gain 3 at night
    capped = SensorSpec(blur_sigma_px=0.0, jpeg_quality=None, auto_gain_max=1.0)
    n_capped = (apply_sensor(night, capped, 2).astype(float) - 20).std()
    assert n_capped == pytest.approx(n_day, rel=0.1)


def test_jpeg_is_lossy_but_close_and_keeps_colours():
    img = scene()
    spec = SensorSpec(blur_sigma_px=0.0, read_noise=0.0, shot_noise=0.0, jpeg_quality=80)
    out = apply_sensor(img, spec, 0)
    assert out.shape == (H, W, 3) and out.dtype == np.uint8
    assert not np.array_equal(out, img)
    mse = ((out.astype(float) - img) ** 2).mean()
    assert 10 * math.log10(255**2 / mse) > 30  # PSNR
    r, g, b = out[175, 160].astype(int)
    assert r > 150 and g < 60 and b < 60  # still red: the codec got its channel order right


def _high_frequency_energy(img):
    g = img.astype(float).mean(axis=2)
    lap = g[1:-1, 1:-1] * 4 - g[:-2, 1:-1] - g[2:, 1:-1] - g[1:-1, :-2] - g[1:-1, 2:]
    return (lap**2).mean()


def test_blur_reduces_high_frequency_energy():
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (H, W, 3)).astype(np.uint8)
    blurred = apply_sensor(img, SensorSpec(read_noise=0.0, shot_noise=0.0, jpeg_quality=None), 0)
    assert _high_frequency_energy(blurred) < 0.5 * _high_frequency_energy(img)
    assert abs(blurred.astype(float).mean() - img.mean()) < 0.5  # energy moves, brightness stays


def test_noise_bank_is_cached_and_read_only():
    a = noise_bank(H, W, 8, 0.3)
    assert a is noise_bank(H, W, 8, 0.3)
    assert a.dtype == np.int8 and a.shape == (8, H + 32, W + 32, 3)
    assert not a.flags.writeable
    z = a.astype(float) / 16
    assert z.std() == pytest.approx(1.0, rel=0.02)
    corr = np.corrcoef(z[0, ..., 0].ravel(), z[0, ..., 1].ravel())[0, 1]
    assert corr == pytest.approx(0.7, abs=0.02)  # 30% of the variance differs between channels


def test_spec_is_strict():
    with pytest.raises(pydantic.ValidationError):
        SensorSpec(noise=3.0)
    with pytest.raises(pydantic.ValidationError):
        SensorSpec(jpeg_quality=0)
    assert SensorSpec(jpeg_quality=None).jpeg_quality is None
    assert SensorSpec.model_validate_json(SensorSpec().model_dump_json()) == SensorSpec()


def test_cheap_enough():
    img, spec = scene(), SensorSpec()
    apply_sensor(img, spec, 0)
    t = time.perf_counter()
    for i in range(20):
        apply_sensor(img, spec, i)
    assert (time.perf_counter() - t) / 20 < 0.01  # generous for loaded CI; ~0.6 ms on two idle cores
