"""Time of day and weather: sun, sky, ambient light, and the weather composite.

SAPIEN's rasteriser has no sky and no fog. Both are done here as a
composite over the rendered colour, using the segmentation picture (sky is
where nothing was drawn) and the depth picture (fog thickens with distance).
Rain and snow are drawn as streaks and flakes from a seeded generator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from .spec import WeatherSpec

__all__ = ["Lighting", "lighting_for", "lighting_name", "composite_weather", "fog_coefficient"]


@dataclass(frozen=True)
class Lighting:
    """Everything lighting-related the world needs for one moment."""

    sun_dir: np.ndarray  # direction the sunlight travels (points down when the sun is up)
    sun_color: np.ndarray  # linear RGB intensity
    ambient: np.ndarray  # linear RGB
    sky_zenith: np.ndarray  # sRGB 0-1
    sky_horizon: np.ndarray  # sRGB 0-1
    fog_color: np.ndarray  # sRGB 0-1
    night: float  # 0 full day .. 1 full night: street lamps and vehicle lights scale with it
    sun_altitude_deg: float


def _lerp(a, b, t):
    return np.asarray(a, float) * (1 - t) + np.asarray(b, float) * t


def sun_angles(hour: float) -> tuple[float, float]:
    """Sun altitude and azimuth (degrees) for a simple equinox day: up at 6, down at 18."""
    day_phase = (hour - 6.0) / 12.0 * math.pi
    altitude = 62.0 * math.sin(day_phase)
    azimuth = (90.0 + (hour - 6.0) * 15.0) % 360.0  # east at 6, south at noon, west at 18
    return altitude, azimuth


#: sun altitude (degrees) above which a scene is "day" and below which it is "night"
DAY_ALTITUDE_DEG, NIGHT_ALTITUDE_DEG = 10.0, -6.0


def lighting_name(hour: float, weather: WeatherSpec | None = None) -> str:
    """"day", "dusk" (low sun to civil twilight) or "night", from the sun as :func:`lighting_for` places it."""
    alt = sun_angles(hour)[0]
    if weather is not None and weather.sun_altitude_deg is not None:
        alt = weather.sun_altitude_deg
    return "day" if alt >= DAY_ALTITUDE_DEG else "dusk" if alt > NIGHT_ALTITUDE_DEG else "night"


def lighting_for(hour: float, weather: WeatherSpec) -> Lighting:
    """Sun direction and colour, sky and ambient light for an hour and weather."""
    alt, az = sun_angles(hour)
    if weather.sun_altitude_deg is not None:
        alt = weather.sun_altitude_deg
    if weather.sun_azimuth_deg is not None:
        az = weather.sun_azimuth_deg
    a, z = math.radians(alt), math.radians(az)
    towards_sun = np.array([math.cos(a) * math.cos(z), math.cos(a) * math.sin(z), math.sin(a)])
    clouds = weather.cloudiness / 100.0
    # day factor: 0 below -6 deg (civil dusk), 1 above 10 deg
    day = float(np.clip((alt + 6.0) / 16.0, 0.0, 1.0))
    warm = float(np.clip(1.0 - alt / 30.0, 0.0, 1.0)) * day  # low sun is orange
    sun_rgb = _lerp([1.0, 0.97, 0.9], [1.0, 0.55, 0.25], warm)
    sun_strength = 3.2 * max(math.sin(a), 0.0) ** 0.5 * (1.0 - 0.8 * clouds)
    # ambient and sky brighten slowly after sunrise, so dawn and dusk read as such
    soft_day = float(np.clip((alt + 6.0) / 36.0, 0.0, 1.0))
    ambient = _lerp([0.07, 0.075, 0.11], _lerp([0.45, 0.48, 0.55], [0.55, 0.55, 0.57], clouds), soft_day)
    ambient = _lerp(ambient, ambient * np.array([1.1, 0.85, 0.7]), warm * (1 - clouds))
    zenith_day = _lerp([0.18, 0.38, 0.78], [0.55, 0.57, 0.6], clouds)
    horizon_day = _lerp([0.65, 0.78, 0.92], [0.7, 0.71, 0.72], clouds)
    horizon_dusk = _lerp([0.95, 0.55, 0.3], [0.5, 0.45, 0.45], clouds)
    zenith_night = np.array([0.01, 0.015, 0.04])
    horizon_night = np.array([0.04, 0.045, 0.08])
    horizon = _lerp(_lerp(horizon_night, horizon_dusk, min(day * 2, 1.0)), horizon_day, max(day * 2 - 1, 0.0))
    zenith = _lerp(zenith_night, zenith_day, soft_day)
    fog = _lerp([0.05, 0.055, 0.07], [0.72, 0.74, 0.76], day)
    return Lighting(
        sun_dir=-towards_sun,
        sun_color=sun_rgb * sun_strength * day,
        ambient=ambient,
        sky_zenith=zenith,
        sky_horizon=horizon,
        fog_color=fog,
        night=1.0 - day,
        sun_altitude_deg=alt,
    )


def fog_coefficient(weather: WeatherSpec) -> float:
    """Extinction per metre: density 65 hides ~95% of the light at about 120 m."""
    return 0.06 * (weather.fog_density / 100.0) ** 2


def composite_weather(
    rgb: np.ndarray,
    sky_mask: np.ndarray,
    depth: np.ndarray | None,
    view_elevation: np.ndarray,
    light: Lighting,
    weather: WeatherSpec,
    rng: np.random.Generator,
    shade: np.ndarray | None = None,
) -> np.ndarray:
    """Sky, fog and precipitation over a rendered frame.

    Works on colour planes (3, H, W): per-pixel factors then broadcast over the
    leading axis, which numpy does ~5x faster than over a trailing axis of 3.

    :param rgb: float sRGB frame (H, W, 3 or 4) in [0, 1]; not modified.
    :param sky_mask: True where nothing was drawn.
    :param depth: distance along the view axis per pixel (metres) or None without fog.
    :param view_elevation: per-row elevation of the view ray (radians), for the sky gradient.
    :param rng: generator for precipitation particles.
    :param shade: optional per-pixel factor, (H, W) or per channel (3, H, W), applied before the fog (shadows).
    :returns: uint8 sRGB frame (H, W, 3).
    """
    t = np.clip(view_elevation / math.radians(35.0), 0.0, 1.0)[:, None]
    sky_rows = (light.sky_horizon[None, :] * (1 - t) + light.sky_zenith[None, :] * t).astype(np.float32)
    out = np.ascontiguousarray(rgb[..., :3].transpose(2, 0, 1), dtype=np.float32)  # a copy
    for c in range(3):
        np.copyto(out[c], np.broadcast_to(sky_rows[:, c : c + 1], sky_mask.shape), where=sky_mask)
    if shade is not None:  # (H, W), or (3, H, W) per colour channel
        out *= shade if shade.ndim == 3 else shade[None]
    k = fog_coefficient(weather)
    if k > 0 and depth is not None:
        d = np.maximum(depth - weather.fog_distance_m, 0.0)
        d[sky_mask] = 1e4
        f = (1.0 - np.exp(-k * d)).astype(np.float32)
        clear = 1.0 - f
        for c in range(3):
            out[c] *= clear
            out[c] += np.float32(light.fog_color[c]) * f
    if weather.precipitation > 0:
        _precipitation(out, weather, light, rng)
    np.clip(out, 0.0, 1.0, out=out)
    out *= 255.0
    out += 0.5
    return cv2.merge(list(out.astype(np.uint8)))


_PRECIPITATION_BANK = 8  # pre-drawn particle layers per (kind, intensity, frame size)


@lru_cache(maxsize=16)
def _precipitation_bank(kind: str, intensity: int, h: int, w: int) -> np.ndarray:
    """``_PRECIPITATION_BANK`` particle layers (alpha 0-1, float32), drawn once from a fixed seed.

    Drawing a few hundred anti-aliased streaks or flakes with OpenCV costs ~3 ms a frame;
    picking and shifting a pre-drawn layer costs a tenth of that and looks the same.
    """
    rng = np.random.default_rng([intensity, 0 if kind == "rain" else 1, h, w])
    scale = (h * w) / (320 * 240)
    n = int(intensity * 3.0 * scale)
    bank = np.zeros((_PRECIPITATION_BANK, h, w), np.float32)
    for layer in bank:
        xs = rng.uniform(0, w, n)
        ys = rng.uniform(0, h, n)
        if kind == "rain":
            length = rng.uniform(0.03, 0.07, n) * h
            for x, y, L in zip(xs, ys, length):
                cv2.line(layer, (int(x), int(y)), (int(x - 0.15 * L), int(y + L)), 1.0, 1, cv2.LINE_AA)
        else:
            radius = rng.uniform(0.6, 1.8, n) * max(1.0, h / 240)
            for x, y, r in zip(xs, ys, radius):
                cv2.circle(layer, (int(x), int(y)), max(1, int(round(r))), 1.0, -1, cv2.LINE_AA)
    return bank


def _precipitation(planes: np.ndarray, weather: WeatherSpec, light: Lighting, rng: np.random.Generator) -> None:
    """Rain streaks or snowflakes over colour planes (3, H, W), in place."""
    _, h, w = planes.shape
    kind = weather.precipitation_kind
    bank = _precipitation_bank(kind, int(round(weather.precipitation)), h, w)
    # a seeded pick and a toroidal shift of a pre-drawn layer: fresh particles every frame
    layer = np.roll(bank[rng.integers(len(bank))], (int(rng.integers(h)), int(rng.integers(w))), axis=(0, 1))
    strength, tint = (0.35, (0.8, 0.82, 0.86)) if kind == "rain" else (0.8, (0.95, 0.95, 0.97))
    brightness = 0.25 + 0.75 * (1.0 - light.night)
    alpha = layer * np.float32(strength)
    dim = 1.0 - 0.15 * weather.precipitation / 100.0  # heavy precipitation dims the scene
    keep = (1.0 - alpha) * np.float32(dim)
    for c in range(3):
        planes[c] *= keep
        planes[c] += np.float32(tint[c] * brightness) * alpha
