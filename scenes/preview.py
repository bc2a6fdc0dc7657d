"""A labelled contact sheet of the world and a rendering benchmark."""

from __future__ import annotations

import time
from pathlib import Path

import cv2
import numpy as np

from .camera import PTZCamera, look_at_angles
from .spec import ROUTE_DISTANCES_M, DECOY_TYPES, VEHICLE_TYPES, CameraSpec, DecoySpec, ScenarioSpec, WeatherSpec
from .world import World

__all__ = ["contact_sheet", "condition_sheet", "benchmark"]

_HOURS = (6.8, 12.0, 17.6, 22.0)
_WEATHERS = ("clear", "overcast", "fog", "rain", "snow")


def _label(img: np.ndarray, text: str) -> np.ndarray:
    out = img.copy()
    cv2.rectangle(out, (0, 0), (out.shape[1], 18), (0, 0, 0), -1)
    cv2.putText(out, text, (4, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (255, 255, 255), 1, cv2.LINE_AA)
    return out


def _draw_boxes(img: np.ndarray, frame) -> np.ndarray:
    out = img.copy()
    for o in frame.objects:
        x0, y0, x1, y1 = (int(v) for v in o.box)
        color = (0, 255, 0) if o.cls == "vehicle" else (0, 140, 255)  # BGR: green, orange
        cv2.rectangle(out, (x0, y0), (x1 - 1, y1 - 1), color, 1)
    return out


def _row_title(width: int, text: str) -> np.ndarray:
    bar = np.full((26, width, 3), 40, np.uint8)
    cv2.putText(bar, text, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
    return bar


def contact_sheet(out: Path, world: World | None = None, width: int = 320, height: int = 240) -> Path:
    """Render times of day x weather, every vehicle type and decoy, and a zoom series.

    :param out: PNG path to write (parent folders are created).
    :returns: the path written.
    """
    world = world or World(CameraSpec(width=width, height=height))
    cam = CameraSpec(width=width, height=height)
    cols = 5
    blank = np.zeros((height, width, 3), np.uint8)
    rows: list[np.ndarray] = []

    def grid(tiles: list[np.ndarray]) -> None:
        while len(tiles) % cols:
            tiles.append(blank)
        for i in range(0, len(tiles), cols):
            rows.append(np.hstack(tiles[i : i + cols]))

    sheet_w = width * cols
    rows.append(_row_title(sheet_w, "Time of day (rows) x weather preset (columns): sedan on the medium road, zoom 1"))
    tiles = []
    for hour in _HOURS:
        for weather in _WEATHERS:
            spec = ScenarioSpec.with_weather(
                weather, seed=3, hour=hour, route="medium", vehicle_type="sedan", vehicle_color=(0.1, 0.25, 0.7),
                initial_zoom=1.0, aim_offset_frac=0.0, camera=cam,
            )
            f = world.initialize(spec)
            tiles.append(_label(f.rgb[..., ::-1], f"{hour:04.1f} h  {weather}"))
    grid(tiles)
    rows.append(_row_title(sheet_w, "Every vehicle type and both decoys (near road, noon; green/orange: ground-truth boxes)"))
    tiles = []
    palette = [(0.75, 0.08, 0.06), (0.05, 0.15, 0.6), (0.85, 0.85, 0.85), (0.08, 0.4, 0.12), (0.9, 0.6, 0.05), (0.3, 0.3, 0.32), (0.6, 0.1, 0.6)]
    for i, name in enumerate(VEHICLE_TYPES):
        spec = ScenarioSpec(seed=i, hour=11.0, route="near", vehicle_type=name, vehicle_color=palette[i], initial_zoom=1.6 if name not in ("bus", "truck") else 1.0, aim_offset_frac=0.0, camera=cam)
        f = world.initialize(spec)
        tiles.append(_label(_draw_boxes(f.rgb[..., ::-1], f), name))
    pan, tilt = look_at_angles(PTZCamera(cam).position(), [ROUTE_DISTANCES_M['near'] + 1.8, 0.0, 0.9])
    for kind in DECOY_TYPES:
        # the decoy stands where the (hidden-away) target would be looked at
        spec = ScenarioSpec(seed=9, hour=11.0, route="near", along_m=60.0, decoys=[DecoySpec(kind=kind, route="near", along_m=0.0)],
                            initial_zoom=1.6, initial_pan_deg=pan, initial_tilt_deg=tilt, camera=cam)
        f = world.initialize(spec)
        tiles.append(_label(_draw_boxes(f.rgb[..., ::-1], f), f"decoy: {kind}"))
    grid(tiles)
    rows.append(_row_title(sheet_w, "Zoom series of one far target (140 m, noon): 1x, 2x, 4x, 7x, 10x"))
    tiles = []
    for z in (1.0, 2.0, 4.0, 7.0, 10.0):
        spec = ScenarioSpec(seed=1, hour=12.0, route="far", vehicle_type="suv", vehicle_color=(0.85, 0.85, 0.85), initial_zoom=z, aim_offset_frac=0.0, camera=cam)
        f = world.initialize(spec)
        t = f.target
        size = f"{t.box[2]-t.box[0]:.0f}x{t.box[3]-t.box[1]:.0f}px" if t else "no box"
        tiles.append(_label(_draw_boxes(f.rgb[..., ::-1], f), f"zoom {z:g}x  target {size}"))
    grid(tiles)
    return _write(out, np.vstack(rows))


def condition_sheet(out: Path, world: World | None = None) -> Path:
    """Four views (near, medium, far, medium zoomed 3x) under clear, overcast, night, fog and snow.

    The same scenarios render on any version of the world, so two sheets compare looks
    (the README's before/after pair).
    """
    cam = CameraSpec(base_hfov_deg=15.0, zoom_min=1.0, zoom_max=10.0)
    world = world or World(cam)
    views = [
        ("near, noon", dict(route="near", hour=12.0, vehicle_type="sedan", vehicle_color=(0.1, 0.25, 0.7))),
        ("medium, 15 h", dict(route="medium", hour=15.0, vehicle_type="suv", vehicle_color=(0.75, 0.08, 0.06))),
        ("far, 9 h", dict(route="far", hour=9.0, vehicle_type="van", vehicle_color=(0.85, 0.85, 0.85))),
        ("medium x3, 11 h", dict(route="medium", hour=11.0, vehicle_type="pickup", vehicle_color=(0.08, 0.4, 0.12), initial_zoom=3.0)),
    ]
    rows = []
    for label, kw in views:
        tiles = []
        for cond in ("clear", "overcast", "night", "fog", "snow"):
            weather = "clear" if cond == "night" else cond
            hour = 22.0 if cond == "night" else kw["hour"]
            spec = ScenarioSpec(**{**kw, "hour": hour}, seed=5, aim_offset_frac=0.0, camera=cam,
                                weather=WeatherSpec.preset(weather), weather_name=weather)
            tiles.append(_label(world.initialize(spec).rgb[..., ::-1], f"{label}, {cond}"))
        rows.append(np.hstack(tiles))
    return _write(out, np.vstack(rows))


def _write(out: Path, sheet: np.ndarray) -> Path:
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.stem + ".tmp" + out.suffix)
    params = [cv2.IMWRITE_JPEG_QUALITY, 88] if out.suffix.lower() in (".jpg", ".jpeg") else []
    cv2.imwrite(str(tmp), sheet, params)
    tmp.replace(out)  # never leave a half-written sheet behind
    return out


def benchmark(frames: int = 40) -> list[tuple[str, float]]:
    """ms per rendered frame (day/night/fog at 320x240 and 640x480) and per PTZ step."""
    results = []
    for w, h in ((320, 240), (640, 480)):
        world = World(CameraSpec(width=w, height=h))
        cam = CameraSpec(width=w, height=h)
        cases = {
            "day": ScenarioSpec(hour=12.0, camera=cam, aim_offset_frac=0.0),
            "night": ScenarioSpec(hour=22.0, camera=cam, aim_offset_frac=0.0),
            "fog": ScenarioSpec(hour=12.0, weather=WeatherSpec.preset("fog"), weather_name="fog", camera=cam, aim_offset_frac=0.0),
        }
        for name, spec in cases.items():
            world.initialize(spec)
            for _ in range(3):
                world.render()
            t = time.perf_counter()
            for _ in range(frames):
                world.render()
            results.append((f"frame {w}x{h} {name}", (time.perf_counter() - t) / frames * 1000))
        if (w, h) == (320, 240):
            world.initialize(ScenarioSpec(route="drive", speed_level=4, camera=cam, aim_offset_frac=0.0))
            t = time.perf_counter()
            for i in range(frames):
                world.step(i % 7)
                world.render()
            results.append(("PTZ step + frame 320x240 day", (time.perf_counter() - t) / frames * 1000))
    return results
