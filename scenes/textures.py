"""Procedural, seeded textures for the static world: asphalt, grass, facades, foliage.

Everything is generated with numpy and OpenCV from ``np.random.default_rng(seed)``;
nothing is downloaded. Every generator returns a read-only ``uint8`` RGBA array
(alpha 255: SAPIEN's minimal shader discards texels whose alpha is 0 and blends
partial alpha with the black background) in sRGB, meant for a texture created with
``srgb=True``. Textures that repeat are tileable: every noise and every drawn line
wraps around the edges. Results are cached per argument set, so a second world in
the same process costs nothing.

Texture sizes and the metres one repeat covers (the static world's tile sizes):

========================  ===========  ============================================
generator                 pixels       one repeat
========================  ===========  ============================================
:func:`road`              512 x 2048   8 m across (the whole road) x 36 m along
:func:`grass`             1024 x 1024  32 m x 32 m
:func:`sidewalk`          256 x 512    2.5 m across (kerb at u = 0) x 5 m along
:func:`facade`            512 x 512    8 bays x 8 floors of 3 m: 24 m x 24 m
:func:`roof`              256 x 256    8 m x 8 m
:func:`foliage`           256 x 256    2 m x 2 m
:func:`bark`              128 x 256    0.6 m around x 2 m up
========================  ===========  ============================================
"""

from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

__all__ = [
    "FACADE_KINDS",
    "FACADE_BAYS",
    "FACADE_FLOORS",
    "ROAD_TILE_M",
    "road",
    "grass",
    "snow_cover",
    "sidewalk",
    "facade",
    "roof",
    "foliage",
    "bark",
    "wet",
    "snow_dusted",
    "scaled_emission",
]

#: Facade variants :func:`facade` draws.
FACADE_KINDS = ("concrete", "brick", "glass")
#: Window bays across and floors up in one facade repeat (3 m each).
FACADE_BAYS = 8
FACADE_FLOORS = 8
#: Metres one road repeat covers: across (the full road width) and along.
ROAD_TILE_M = (8.0, 36.0)


# --- tileable building blocks ------------------------------------------------------
def _resize_wrap(img: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Cubic upsampling of a periodic image by whole factors, wrapping around its edges.

    :param shape: (height, width), each a whole multiple of the image's.
    """
    (h, w), (ih, iw) = shape, img.shape[:2]
    ky, kx = h // ih, w // iw
    if ky == kx == 1:
        return img
    pad = 2  # cubic interpolation reaches two source pixels; padded by wrapping so the result tiles
    widths = ((pad, pad), (pad, pad)) + ((0, 0),) * (img.ndim - 2)
    up = cv2.resize(np.pad(img, widths, mode="wrap"), ((iw + 2 * pad) * kx, (ih + 2 * pad) * ky), interpolation=cv2.INTER_CUBIC)
    return up[pad * ky : pad * ky + h, pad * kx : pad * kx + w]


def _grid_noise(rng: np.random.Generator, shape: tuple[int, int], cells: tuple[int, int]) -> np.ndarray:
    """Smooth periodic noise: a random ``cells`` grid, cubic-upsampled with wrap-around.

    :param shape: (height, width) in pixels; each must be a multiple of its cell count.
    :param cells: (rows, cols) of random values per repeat.
    """
    g = rng.standard_normal(cells).astype(np.float32)
    # two stages: upsampling a tiny grid straight to full size would pay for two padding
    # cells of output on every side, which for coarse grids is most of the work
    mid = (min(shape[0], cells[0] * 4), min(shape[1], cells[1] * 4))
    return _resize_wrap(_resize_wrap(g, mid), shape)


def _fbm(rng: np.random.Generator, shape: tuple[int, int], cells: int, octaves: int, gain: float = 0.5) -> np.ndarray:
    """Fractal sum of :func:`_grid_noise` octaves, normalised to zero mean and unit std.

    Summed up a resolution pyramid (each octave at four pixels per cell), so only the
    last step works at full size.

    :param cells: cell count of the coarsest octave along the shorter side.
    """
    h, w = shape
    s = min(h, w)
    acc = None
    amp = 1.0
    for i in range(octaves):
        c = cells * 2**i
        if c > s:
            break
        res = (min(h, 4 * c * h // s), min(w, 4 * c * w // s))
        acc = np.zeros(res, np.float32) if acc is None else _resize_wrap(acc, res)
        acc += amp * _grid_noise(rng, res, (c * h // s, c * w // s))
        amp *= gain
    out = _resize_wrap(acc, shape)
    return (out - out.mean()) / (out.std() + 1e-6)


def _blur_wrap(img: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur that wraps around the edges (keeps a texture tileable)."""
    p = int(3 * sigma) + 1
    padded = np.pad(img, ((p, p), (p, p)) + ((0, 0),) * (img.ndim - 2), mode="wrap")
    out = cv2.GaussianBlur(padded, (0, 0), sigma)
    return out[p:-p, p:-p]


def _draw_wrapped(canvas: np.ndarray, draw) -> None:
    """Call ``draw(canvas, dx, dy)`` for the nine wrap offsets so shapes crossing an edge tile."""
    h, w = canvas.shape[:2]
    for dy in (-h, 0, h):
        for dx in (-w, 0, w):
            draw(canvas, dx, dy)


def _random_walk(rng: np.random.Generator, start, heading: float, steps: int, step_px: float, wiggle: float) -> np.ndarray:
    """A meandering polyline (a crack) as int32 points."""
    ang = heading + np.cumsum(rng.normal(0, wiggle, steps))
    d = np.stack([np.cos(ang), np.sin(ang)], 1) * step_px
    return (np.asarray(start, float) + np.vstack([[0, 0], np.cumsum(d, 0)])).astype(np.int32)


def _rgba(rgb: np.ndarray) -> np.ndarray:
    """float sRGB (H, W, 3) in [0, 1] -> read-only uint8 RGBA with opaque alpha."""
    rgb = np.maximum(np.asarray(rgb, np.float32), 0.0)  # convertScaleAbs would mirror negatives
    out = cv2.cvtColor(cv2.convertScaleAbs(rgb, alpha=255.0), cv2.COLOR_RGB2RGBA)
    out.setflags(write=False)  # cached: callers must copy before changing it
    return out


def _mix(a, b, t):
    """Per-pixel lerp between colours/images ``a`` and ``b`` by ``t`` (H, W)."""
    t = np.asarray(t, np.float32)[..., None]
    a = np.asarray(a, np.float32)
    return a + (np.asarray(b, np.float32) - a) * t


# --- ground ------------------------------------------------------------------------
@lru_cache(maxsize=8)
def road(seed: int = 0, width: int = 512, height: int = 2048) -> np.ndarray:
    """Asphalt with grain, wear, tyre tracks, cracks, repair patches and worn lane paint.

    One repeat spans :data:`ROAD_TILE_M`: u across the whole 8 m road (edge lines at
    ±3.8 m, a dashed centre line: 3 m dash, 6 m gap), v 36 m along it. Tileable along v
    (across, the road ends at the tile's edges anyway).

    :param seed: generator seed.
    :param width: pixels across (u).
    :param height: pixels along (v).
    :returns: (height, width, 4) uint8 sRGB.
    """
    rng = np.random.default_rng(seed)
    shape = (height, width)
    mx, my = width / ROAD_TILE_M[0], height / ROAD_TILE_M[1]  # pixels per metre
    x_m = (np.arange(width, dtype=np.float32) + 0.5) / mx - ROAD_TILE_M[0] / 2  # metres from the centre line
    # grey asphalt: one channel until the paint goes on (it is ~1M pixels: keep passes few)
    grain = rng.standard_normal(shape, dtype=np.float32)
    grain = 0.6 * grain + 0.8 * _blur_wrap(grain, 1.0)
    tone = 0.35 + 0.025 * _fbm(rng, shape, 2, 6, gain=0.6) + 0.03 * grain
    u = rng.random(shape, dtype=np.float32)
    tone += np.where(u < 0.015, 0.05 + 6.0 * u, 0.0)  # light stones in the aggregate
    # tyre tracks: polished, darker bands where the wheels run (lane centres ±1.8 m, wheels ±0.8 m)
    track = np.zeros(width, np.float32)
    for lane in (-1.8, 1.8):
        for wheel in (-0.8, 0.8):
            track += np.exp(-0.5 * ((x_m - lane - wheel) / 0.28) ** 2)
    tone -= 0.045 * track[None, :] * (0.7 + 0.3 * _grid_noise(rng, shape, (8, 1)))
    # oil drips down the lane centres, dusty lighter verges by the kerbs
    drip = np.exp(-0.5 * (np.minimum(np.abs(x_m - 1.8), np.abs(x_m + 1.8)) / 0.35) ** 2)[None, :]
    tone -= 0.06 * drip * np.clip(_fbm(rng, shape, 8, 3) - 0.3, 0, None)
    edge = np.clip((np.abs(x_m) - 3.3) / 0.7, 0, 1)[None, :]
    tone += 0.05 * edge * (0.6 + 0.4 * _grid_noise(rng, shape, (16, 2)))
    # repair patches: darker, smoother rectangles of newer asphalt
    patch = np.zeros(shape, np.float32)
    for _ in range(int(rng.integers(2, 5))):
        pw, ph = rng.uniform(0.8, 3.2) * mx, rng.uniform(1.2, 5.0) * my
        cx, cy = rng.uniform(pw / 2, width - pw / 2), rng.uniform(0, height)
        shade = float(rng.uniform(0.03, 0.07))
        _draw_wrapped(patch, lambda c, dx, dy: cv2.rectangle(
            c, (int(cx - pw / 2 + dx), int(cy - ph / 2 + dy)), (int(cx + pw / 2 + dx), int(cy + ph / 2 + dy)), shade, -1))
    tone -= patch * (1.0 + 0.25 * grain)  # the fine grain shows less inside
    # cracks: a few meandering ones, some sealed with dark tar; they cross the paint too
    cracks = np.zeros(shape, np.float32)
    for _ in range(int(rng.integers(5, 9))):
        along = rng.random() < 0.6  # most cracks run along the road
        heading = np.pi / 2 + rng.normal(0, 0.2) if along else rng.uniform(0, np.pi)
        pts = _random_walk(rng, (rng.uniform(0.1, 0.9) * width, rng.uniform(0, height)), heading,
                           int(rng.integers(20, 70)), rng.uniform(4, 8), 0.25)
        sealed = rng.random() < 0.4
        thick, strength = (3, 0.7) if sealed else (1, 0.8)
        _draw_wrapped(cracks, lambda c, dx, dy: cv2.polylines(c, [pts + (dx, dy)], False, strength, thick, cv2.LINE_AA))
    tone += (0.18 - tone) * cracks
    # paint: edge lines and a dashed centre line, worn by traffic and weather
    paint = np.zeros(shape, np.float32)
    for side in (-3.8, 3.8):
        c = (side + ROAD_TILE_M[0] / 2) * mx
        paint[:, int(c - 0.06 * mx) : int(c + 0.06 * mx) + 1] = 1.0
    c = ROAD_TILE_M[0] / 2 * mx
    for k in range(4):  # 3 m dash every 9 m
        y0 = int((k * 9.0 + 1.0) * my)
        paint[y0 : y0 + int(3.0 * my), int(c - 0.08 * mx) : int(c + 0.08 * mx) + 1] = 1.0
    lanes = paint.any(axis=0)  # only the painted columns need the wear pattern
    cols = np.nonzero(np.convolve(lanes, np.ones(9), "same") > 0)[0]
    sub = paint[:, cols]
    wear = _fbm(rng, (height, width), 16, 4)[:, cols] * 0.5 + 0.3 * grain[:, cols]
    sub *= np.clip(1.2 + 0.45 * wear - 0.5 * track[cols][None, :], 0, 1) * (1 - cracks[:, cols])
    sub = cv2.GaussianBlur(sub, (0, 0), 0.7)  # the painted columns are far from the tile's u edges
    t = 0.92 * sub
    rgb = np.empty(shape + (3,), np.float32)
    for ch, (tint, col) in enumerate(zip((1.0, 1.0, 1.03), (0.82, 0.82, 0.78))):
        rgb[..., ch] = tone * tint
        band = rgb[:, cols, ch]
        rgb[:, cols, ch] = band + (col + 0.04 * grain[:, cols] - band) * t
    return _rgba(rgb)


@lru_cache(maxsize=8)
def grass(seed: int = 0, size: int = 1024) -> np.ndarray:
    """Grass with shade variation, dry and bare earth patches and a fine blade texture.

    :param seed: generator seed.
    :param size: pixels per side; one repeat is meant for 32 m.
    :returns: tileable (size, size, 4) uint8 sRGB.
    """
    rng = np.random.default_rng(seed)
    # the colour varies slowly: mix it at a quarter of the size, then add full-size detail
    lo = (size // 4, size // 4)
    lush, yellow = np.array([0.42, 0.53, 0.29]), np.array([0.55, 0.6, 0.33])
    dry, earth = np.array([0.62, 0.58, 0.4]), np.array([0.5, 0.42, 0.31])
    col = _mix(lush, yellow, np.clip(0.5 + 0.35 * _fbm(rng, lo, 4, 4), 0, 1))
    col = _mix(col, dry, np.clip(_fbm(rng, lo, 8, 4) - 0.7, 0, 1) * 0.8)
    col = _mix(col, earth, np.clip((_fbm(rng, lo, 4, 6, gain=0.55) - 1.5) * 2.0, 0, 1))
    col = _resize_wrap(col, (size, size))
    # blades: fine noise, a little blurred so it reads as tufts rather than sand
    shape = (size, size)
    fine = rng.standard_normal(shape, dtype=np.float32)
    shade = 1.0 + 0.08 * fine + 0.25 * _blur_wrap(fine, 1.2)
    shade -= 0.1 * np.clip(_fbm(rng, shape, 64, 2), 0, None)  # shadows between clumps
    return _rgba(col * shade[..., None])


@lru_cache(maxsize=4)
def snow_cover(seed: int = 0, size: int = 1024) -> np.ndarray:
    """Snow over grass: mostly white with drifts, a few tufts and dark earth showing.

    :param seed: generator seed.
    :param size: pixels per side (use the same tile as :func:`grass`).
    :returns: tileable (size, size, 4) uint8 sRGB.
    """
    rng = np.random.default_rng(seed)
    shape = (size, size)
    drift = _fbm(rng, shape, 4, 5)
    rgb = np.ones(shape + (3,), np.float32) * np.array([0.9, 0.91, 0.94]) * (1 + 0.03 * drift)[..., None]
    show = np.clip(_fbm(rng, shape, 32, 3) - 1.6, 0, 1)  # tufts poking through
    rgb = _mix(rgb, np.array([0.45, 0.5, 0.36]), show)
    rgb *= (1 + 0.02 * rng.standard_normal(shape).astype(np.float32))[..., None]
    return _rgba(np.clip(rgb, 0, 1))


@lru_cache(maxsize=4)
def sidewalk(seed: int = 0, width: int = 256, height: int = 512) -> np.ndarray:
    """Concrete slabs with joints and stains, a granite kerb along u = 0.

    One repeat is meant for 2.5 m across (kerb 0.2 m wide at the road side) x 5 m along;
    mirror u for the other side of the road.

    :param seed: generator seed.
    :param width: pixels across.
    :param height: pixels along.
    :returns: tileable-along-v (height, width, 4) uint8 sRGB.
    """
    rng = np.random.default_rng(seed)
    shape = (height, width)
    m = width / 2.5  # pixels per metre
    tone = 0.62 + 0.03 * _fbm(rng, shape, 2, 6) + 0.025 * rng.standard_normal(shape).astype(np.float32)
    rgb = np.repeat(tone[..., None], 3, 2) * np.array([1.0, 0.99, 0.96], np.float32)
    kerb_px = int(0.2 * m)
    # slabs: 1.15 m x 1.25 m with dark joints and a little tone per slab
    joints = np.zeros(shape, np.float32)
    for y in np.arange(0.6 * m, height, 1.25 * m):  # joints off the tile's edge, 4 slabs per 5 m
        joints[int(y) : int(y) + 2, kerb_px:] = 1.0
    for x in np.arange(kerb_px, width, 1.15 * m):
        joints[:, int(x) : int(x) + 2] = 1.0
    rgb = _mix(rgb, np.array([0.35, 0.35, 0.34]), 0.7 * joints)
    rows = int(round(height / (1.25 * m)))
    slab = rng.normal(0, 0.025, (rows, 3))
    yi = ((np.arange(height) - 0.6 * m) // (1.25 * m)).astype(int) % rows
    xi = np.clip(((np.arange(width) - kerb_px) / (1.15 * m)).astype(int), 0, 2)
    rgb += slab[yi][:, xi][..., None].astype(np.float32)
    # stains and gum spots
    stain = np.clip(_fbm(rng, shape, 8, 4) - 1.4, 0, 1)
    rgb *= (1 - 0.15 * stain)[..., None]
    # kerb: lighter granite stones, 1 m long with joints, a darker gutter line in front
    kerb = 0.72 + 0.04 * rng.standard_normal((height, kerb_px)).astype(np.float32)
    rgb[:, :kerb_px] = kerb[..., None] * np.array([0.98, 0.98, 0.97])
    for y in np.arange(0.5 * m, height, 1.0 * m):
        rgb[int(y) : int(y) + 2, :kerb_px] *= 0.6
    rgb[:, :2] *= 0.55
    return _rgba(np.clip(rgb, 0, 1))


# --- buildings ---------------------------------------------------------------------
_LIT_COLOURS = np.array([[1.0, 0.78, 0.48], [1.0, 0.88, 0.66], [0.86, 0.92, 1.0]], np.float32)


@lru_cache(maxsize=12)
def facade(kind: str = "concrete", seed: int = 0, size: int = 512, lit_share: float = 0.35) -> tuple[np.ndarray, np.ndarray]:
    """A facade with a window grid, and its night emission (lit windows, the rest black).

    One repeat is :data:`FACADE_BAYS` bays x :data:`FACADE_FLOORS` floors of 3 m, with
    the ground at the image's bottom row; every window has a frame, some have blinds
    or curtains drawn part way.

    :param kind: one of :data:`FACADE_KINDS`: ``concrete`` (punched windows in panels),
        ``brick`` (white frames, stone sills) or ``glass`` (a curtain wall of mullions
        and spandrels).
    :param seed: generator seed (window states, weathering, which windows are lit).
    :param size: pixels per side.
    :param lit_share: share of windows lit at night (glass offices light more).
    :returns: (albedo, emission): tileable (size, size, 4) uint8 sRGB each.
    """
    if kind not in FACADE_KINDS:
        raise ValueError(f"facade kind {kind!r}: known kinds are {', '.join(FACADE_KINDS)}")
    rng = np.random.default_rng([seed, FACADE_KINDS.index(kind)])
    shape = (size, size)
    bay, floor = size / FACADE_BAYS, size / FACADE_FLOORS  # pixels per 3 m
    m = bay / 3.0  # pixels per metre
    grain = rng.standard_normal(shape).astype(np.float32)
    dirt = _fbm(rng, shape, 4, 5)
    if kind == "concrete":
        wall_rgb = np.array([0.74, 0.72, 0.68]) * rng.uniform(0.9, 1.05)
        rgb = np.ones(shape + (3,), np.float32) * wall_rgb * (1 + 0.025 * dirt + 0.03 * grain)[..., None]
        win_w, win_h, sill = 1.6, 1.5, 0.9
        frame_rgb, frame_m = np.array([0.3, 0.31, 0.32]), 0.07
    elif kind == "brick":
        base = np.array([0.55, 0.3, 0.22]) * rng.uniform(0.9, 1.1)
        # bricks: ~9 cm courses (two pixels at 512) of ~24 cm bricks with half-brick offsets,
        # each brick a little different; finer courses would only alias
        courses, bricks = size // 2, size // 5
        ys = np.arange(size) * courses // size
        half = np.arange(size) * bricks * 2 // size
        idx = ((half[None, :] + (ys % 2)[:, None]) // 2) % bricks
        tone = rng.normal(0, 0.07, (courses, bricks)).astype(np.float32)[ys[:, None], idx]
        rgb = np.ones(shape + (3,), np.float32) * base * (1 + tone + 0.03 * dirt + 0.04 * grain)[..., None]
        mortar = np.zeros(shape, np.float32)
        mortar[(np.arange(size) * courses % size) < courses, :] = 1.0  # the first row of each course
        rgb = _mix(rgb, np.array([0.62, 0.6, 0.56]), 0.45 * mortar)
        win_w, win_h, sill = 1.3, 1.7, 0.85
        frame_rgb, frame_m = np.array([0.88, 0.88, 0.85]), 0.08
    else:  # glass curtain wall
        rgb = np.ones(shape + (3,), np.float32) * np.array([0.62, 0.64, 0.66])
        win_w, win_h, sill = 3.0 - 0.12, 2.1, 0.8
        frame_rgb, frame_m = np.array([0.6, 0.62, 0.64]), 0.06
        lit_share = min(1.0, lit_share * 1.5)
    emission = np.zeros(shape + (3,), np.float32)
    glass_tint = {"concrete": [0.24, 0.28, 0.32], "brick": [0.2, 0.22, 0.25], "glass": [0.22, 0.33, 0.38]}[kind]
    yy = np.arange(size, dtype=np.float32)[:, None]
    for f in range(FACADE_FLOORS):
        floor_bottom = size - f * floor  # row of this floor's slab (ground at the bottom)
        if kind == "glass":  # spandrel: an opaque band at slab height
            y0, y1 = int(floor_bottom - sill * m), int(floor_bottom)
            rgb[max(y0, 0) : y1] = np.array([0.2, 0.23, 0.25]) * (1 + 0.03 * grain[max(y0, 0) : y1, :, None])
        elif kind == "concrete":  # slab edge: a slightly darker band
            y0, y1 = int(floor_bottom - 0.25 * m), int(floor_bottom)
            rgb[max(y0, 0) : y1] *= 0.9
        for b in range(FACADE_BAYS):
            x0 = b * bay + (bay - win_w * m) / 2
            x1 = x0 + win_w * m
            y1 = floor_bottom - sill * m
            y0 = y1 - win_h * m
            xa, xb, ya, yb = int(round(x0)), int(round(x1)), int(round(y0)), int(round(y1))
            fm = max(1, int(round(frame_m * m)))
            # glass: the sky's reflection brightens its top, each pane a little different
            sky = rng.uniform(0.85, 1.25)
            grad = (1.25 - 0.45 * (yy[ya:yb] - ya) / max(yb - ya, 1)) * sky
            pane = np.array(glass_tint, np.float32)[None, None, :] * grad[..., None]
            rgb[ya:yb, xa:xb] = pane
            state = rng.random()
            inner = (slice(ya + fm, yb - fm), slice(xa + fm, xb - fm))
            if state < 0.25:  # blinds drawn part way: light slats from the top
                drop = int((yb - ya - 2 * fm) * rng.uniform(0.3, 1.0))
                slats = 0.55 + 0.12 * ((np.arange(drop) // 2) % 2)[:, None, None]
                rgb[ya + fm : ya + fm + drop, xa + fm : xb - fm] = slats * np.array([0.95, 0.93, 0.88])
            elif state < 0.4:  # curtains on both sides
                cw = int((xb - xa) * rng.uniform(0.15, 0.35))
                cur = np.array([0.7, 0.62, 0.5]) * rng.uniform(0.7, 1.1)
                rgb[inner[0], xa + fm : xa + fm + cw] = cur
                rgb[inner[0], xb - fm - cw : xb - fm] = cur
            # frame and mullion
            rgb[ya : ya + fm, xa:xb] = frame_rgb
            rgb[yb - fm : yb, xa:xb] = frame_rgb
            rgb[ya:yb, xa : xa + fm] = frame_rgb
            rgb[ya:yb, xb - fm : xb] = frame_rgb
            mid = (xa + xb) // 2
            rgb[ya:yb, mid - fm // 2 : mid - fm // 2 + fm] = frame_rgb
            if kind == "brick":  # stone sill and lintel
                rgb[yb : yb + fm + 1, xa - fm : xb + fm] = np.array([0.8, 0.78, 0.72])
                rgb[ya - fm - 1 : ya, xa - fm : xb + fm] = np.array([0.75, 0.73, 0.68])
            elif kind == "concrete":  # dirt running down from the sill
                run = int(rng.uniform(0.3, 0.9) * m)
                rgb[yb : yb + run, xa:xb] *= np.linspace(0.88, 1.0, run, dtype=np.float32)[:, None, None]
            if rng.random() < lit_share:
                col = _LIT_COLOURS[rng.integers(3) if kind != "glass" else 2] * rng.uniform(0.55, 1.0)
                glow = np.ones((yb - ya - 2 * fm, xb - xa - 2 * fm, 1), np.float32)
                if state < 0.25:  # light comes through the blinds dimmer
                    glow *= 0.6
                glow *= 1.0 - 0.25 * (np.arange(glow.shape[0]) / max(glow.shape[0], 1))[:, None, None]
                emission[inner[0], inner[1]] = col * glow
                emission[inner[0], mid - fm // 2 : mid - fm // 2 + fm] = 0.0
    rgb *= (1 - 0.05 * np.clip(dirt, 0, None))[..., None]  # weathering over everything
    return _rgba(np.clip(rgb, 0, 1)), _rgba(np.clip(emission, 0, 1))


@lru_cache(maxsize=4)
def roof(seed: int = 0, size: int = 256) -> np.ndarray:
    """A flat roof: grey bitumen sheets with seams, gravel grain and water stains.

    :param seed: generator seed.
    :param size: pixels per side; one repeat is meant for 8 m.
    :returns: tileable (size, size, 4) uint8 sRGB.
    """
    rng = np.random.default_rng(seed)
    shape = (size, size)
    tone = 0.42 + 0.03 * _fbm(rng, shape, 2, 5) + 0.05 * rng.standard_normal(shape).astype(np.float32)
    rgb = np.repeat(tone[..., None], 3, 2) * np.array([1.0, 0.99, 0.97], np.float32)
    for y in range(size // 16, size, size // 8):  # 1 m sheets, seams off the tile's edge
        rgb[y : y + 1] *= 0.75
    stain = np.clip(_fbm(rng, shape, 4, 4) - 0.8, 0, 1)
    rgb *= (1 - 0.2 * stain)[..., None]
    return _rgba(np.clip(rgb, 0, 1))


# --- trees -------------------------------------------------------------------------
@lru_cache(maxsize=4)
def foliage(seed: int = 0, size: int = 256, hue: float = 0.0) -> np.ndarray:
    """Leafy noise: clumps of lit leaves over dark gaps.

    :param seed: generator seed.
    :param size: pixels per side; one repeat is meant for 2 m.
    :param hue: 0 a fresh deciduous green, 1 a darker, bluer green; in between mixes.
    :returns: tileable (size, size, 4) uint8 sRGB.
    """
    rng = np.random.default_rng(seed)
    shape = (size, size)
    clumps = _fbm(rng, shape, 4, 3)
    leaves = _fbm(rng, shape, 32, 2)
    v = 0.55 * clumps + 0.7 * leaves + 0.25 * rng.standard_normal(shape).astype(np.float32)
    t = np.clip(0.5 + 0.28 * v, 0, 1)
    dark = _mix([0.1, 0.2, 0.07], [0.06, 0.16, 0.09], np.full(shape, hue))
    lit = _mix([0.45, 0.62, 0.24], [0.3, 0.48, 0.26], np.full(shape, hue))
    rgb = _mix(dark, lit, t**1.2)
    rgb = _mix(rgb, np.array([0.55, 0.62, 0.3]), np.clip(leaves - 1.8, 0, 1) * 0.6)  # sunlit tips
    return _rgba(np.clip(rgb, 0, 1))


@lru_cache(maxsize=4)
def bark(seed: int = 0, width: int = 128, height: int = 256) -> np.ndarray:
    """Grey-brown bark with vertical furrows.

    :param seed: generator seed.
    :param width: pixels around the trunk.
    :param height: pixels up; one repeat is meant for 0.6 m around x 2 m up.
    :returns: tileable (height, width, 4) uint8 sRGB.
    """
    rng = np.random.default_rng(seed)
    shape = (height, width)
    furrows = _grid_noise(rng, shape, (4, 16)) + 0.5 * _grid_noise(rng, shape, (16, 32))
    tone = 0.36 + 0.06 * np.tanh(furrows) + 0.03 * rng.standard_normal(shape).astype(np.float32)
    rgb = np.repeat(tone[..., None], 3, 2) * np.array([1.0, 0.86, 0.7], np.float32)
    return _rgba(np.clip(rgb, 0, 1))


# --- variants for weather and night ------------------------------------------------
def wet(rgba: np.ndarray, wetness: float) -> np.ndarray:
    """A wet version of a texture: darker, more saturated, darkest in its low (dark) spots.

    :param rgba: uint8 sRGB texture.
    :param wetness: 0 dry .. 1 soaked.
    :returns: a new read-only uint8 array.
    """
    rgb = rgba[..., :3].astype(np.float32) / 255.0
    if wetness <= 0:
        return rgba
    lum = rgb.mean(axis=2, keepdims=True)
    low = np.clip(1.0 - lum / max(float(lum.mean()), 1e-3), 0, 1)  # darker spots hold water
    dark = 1.0 - wetness * (0.3 + 0.3 * low)
    sat = lum + (rgb - lum) * (1 + 0.3 * wetness)
    out = _rgba(np.clip(sat * dark, 0, 1))
    return out


def snow_dusted(rgba: np.ndarray, seed: int = 0, cover: float = 0.75) -> np.ndarray:
    """A texture under a patchy layer of snow (sidewalks, roofs).

    :param rgba: uint8 sRGB texture (tileable textures stay tileable).
    :param seed: generator seed of the snow's patches.
    :param cover: share of the surface under snow.
    """
    rng = np.random.default_rng([seed, 7])
    h, w = rgba.shape[:2]
    s = min(h, w)
    n = _fbm(rng, (h, w), max(2, s // 64), 4)
    mask = np.clip((n + 2.0 * cover - 0.9) * 1.5, 0, 1)
    rgb = rgba[..., :3].astype(np.float32) / 255.0
    snow = np.array([0.9, 0.91, 0.94], np.float32) * (1 + 0.03 * rng.standard_normal((h, w, 1)).astype(np.float32))
    return _rgba(np.clip(_mix(rgb * 0.85, snow, mask), 0, 1))


def scaled_emission(rgba: np.ndarray, strength: float, linear: bool = False) -> np.ndarray:
    """An emission texture whose linear-light values are ``strength`` (0..1) times ``rgba``'s.

    :param rgba: uint8 sRGB emission texture.
    :param strength: linear-light factor.
    :param linear: encode the result as linear values (for a texture made with
        ``srgb=False``: a glow needs no sRGB precision in the darks, and skipping the
        decode saves lavapipe a little per texel) instead of sRGB.
    """
    f = float(np.clip(strength, 0.0, 1.0))
    rgb = rgba[..., :3].astype(np.float32) / 255.0
    return _rgba(rgb**2.2 * f if linear else rgb * f ** (1 / 2.2))
