"""Image-space sun shadows and contact shadows on the flat ground.

SAPIEN's shadow maps cost +50-65% frame time on lavapipe, so the renderer
draws no shadows. The ground is flat (z = 0), which makes its sun shadows
cheap to compute exactly: the shadow of a convex occluder (a box, a sphere,
a vehicle's convex hull) is its parallel projection along the sunlight onto
z = 0, a convex polygon. :func:`ground_shadow_mask` projects those polygons
into the image with the PTZ camera (clipping them at the near plane) and
rasterises them with OpenCV, anti-aliased; :func:`contact_shadow_mask` adds
a soft ambient-occlusion blob under each vehicle. :func:`ground_shade` turns
both into a per-pixel factor for the ground pixels of the rendered frame
(``composite_weather(shade=...)`` applies it before the fog), and
:func:`apply_ground_shadows` applies it to a frame directly.

Only ground pixels are shadowed: a vehicle standing in a building's shadow
keeps its sunlit shading (a per-pixel shadow test for everything would need
a ray test per pixel and occluder, far too slow here).

Conventions (see :class:`scenes.camera.PTZCamera`): world z up, camera
space x forward, y left, z up; pixel u grows to the right, v downwards,
pixel i spanning [i, i + 1].
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np

from .atmosphere import Lighting
from .camera import PTZCamera

__all__ = [
    "ground_shadow_mask",
    "contact_shadow_mask",
    "apply_ground_shadows",
    "ground_shade",
    "shadow_factor",
    "clip_polygon_halfspace",
    "clip_polygon_near",
    "box_shadow_polygons",
    "model_to_world",
    "hull_vertices",
    "MIN_SUN_DOWN",
    "SUN_ANGULAR_DIAMETER_RAD",
]

#: Sun directions with a downward component below this (grazing or set sun) cast no shadow:
#: the shadows would smear out to the horizon.
MIN_SUN_DOWN = 0.05
#: The sun's disc seen from the earth; it sets how fast a penumbra widens behind an edge.
SUN_ANGULAR_DIAMETER_RAD = math.radians(0.53)
_GAMMA = 2.2  # SAPIEN's shaders write pow(linear, 1/2.2), a pure power law
_SHIFT = 4  # sub-pixel bits for cv2.fillPoly (1/16 px vertices)
_SUPERSAMPLE = 2  # sun-shadow polygons are drawn at this scale and averaged down
_ERODE = np.ones((2, 2), np.uint8)
_ELLIPSE_VERTICES = 20  # polygon for a sphere's elliptic shadow
_GUARD_PX = 1e5  # vertices further out than this are clipped to a guard band (int32 safety)
_CORNER_BITS = np.array([[(k >> 2) & 1, (k >> 1) & 1, k & 1] for k in range(8)], float)  # (8, 3)
_CORNER_WEIGHTS = np.array([4, 2, 1])  # corner index = bits @ weights


# --- geometry -----------------------------------------------------------------
def clip_polygon_halfspace(poly: np.ndarray, normal, offset: float = 0.0) -> np.ndarray:
    """Sutherland-Hodgman: the part of a convex or simple polygon where ``normal . p >= offset``.

    :param poly: (M, D) vertices in order (D = 2 or 3).
    :param normal: (D,) normal of the clipping plane, pointing into the kept side.
    :param offset: plane offset.
    :returns: (K, D) clipped polygon, K = 0 when nothing is left.
    """
    poly = np.asarray(poly, float)
    if len(poly) == 0:
        return poly.reshape(0, poly.shape[-1] if poly.ndim == 2 else 3)
    s = poly @ np.asarray(normal, float) - offset
    inside = s >= 0
    if inside.all():
        return poly
    if not inside.any():
        return poly[:0]
    out = []
    n = len(poly)
    for i in range(n):
        j = (i + 1) % n
        if inside[i]:
            out.append(poly[i])
        if inside[i] != inside[j]:  # the edge i -> j crosses the plane
            t = s[i] / (s[i] - s[j])
            out.append(poly[i] + t * (poly[j] - poly[i]))
    return np.array(out)


def clip_polygon_near(poly_cam: np.ndarray, near: float) -> np.ndarray:
    """Clip a camera-space polygon (M, 3) to the part in front of the plane ``x_cam = near``.

    :param poly_cam: vertices in camera space (x forward).
    :param near: distance of the clipping plane in front of the camera (metres, > 0).
    :returns: (K, 3) clipped polygon; K = 0 when it lies wholly behind.
    """
    return clip_polygon_halfspace(poly_cam, (1.0, 0.0, 0.0), near)


def model_to_world(points_model: np.ndarray, pose_xyyaw) -> np.ndarray:
    """Points of a vehicle (its bounding-box corners, its hull vertices) from its frame to the world.

    :param points_model: (P, 3) points in the vehicle frame (origin on the ground under its centre).
    :param pose_xyyaw: (x, y, yaw) of the vehicle on the ground (yaw in radians).
    """
    x, y, yaw = pose_xyyaw
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.asarray(points_model, float) @ rot.T + np.array([x, y, 0.0])


def hull_vertices(points: np.ndarray) -> np.ndarray:
    """The vertices (P, 3) of the convex hull of a point cloud: a vehicle's mesh vertices, once per
    model, for ``ground_shadow_mask(hulls=...)`` (its shadow needs only these).

    :param points: (N, 3) points, e.g. every vertex of a model in its own frame.
    """
    from scipy.spatial import ConvexHull

    pts = np.asarray(points, float).reshape(-1, 3)
    return pts[ConvexHull(pts).vertices]


def _unit_sun(sun_dir) -> np.ndarray | None:
    d = np.asarray(sun_dir, float)
    n = np.linalg.norm(d)
    if not np.isfinite(n) or n == 0:
        return None
    d = d / n
    return d if d[2] < -MIN_SUN_DOWN else None


def _ground_corners(occluders: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Points (..., 3) moved along the unit sunlight ``d`` onto z = 0: (..., 2)."""
    z = np.maximum(occluders[..., 2:3], 0.0)  # corners below the ground count from z = 0
    return occluders[..., :2] - d[:2] * (z / d[2])


def _hull_order(g: np.ndarray) -> np.ndarray:
    """Corner indices (K, M) of the convex hull of each set of 8 ground points, in order around it.

    A box's corners (order ``4*ix + 2*iy + iz``) project to a zonotope: the Minkowski sum of
    its three projected edge vectors. Its hull is walked without sorting any points: turn the
    three edge vectors into the upper half plane, sort them by angle, step through them from
    the lowest corner, then back. Sets that are not such a box use ``cv2.convexHull``. Repeated
    indices pad every hull to the same length M (6, or 8 for odd input).
    """
    k = len(g)
    gens = np.stack([g[:, 4] - g[:, 0], g[:, 2] - g[:, 0], g[:, 1] - g[:, 0]], axis=1)  # (K, 3, 2)
    recon = g[:, :1] + np.matmul(_CORNER_BITS, gens)
    ok = np.abs(recon - g).reshape(k, -1).max(axis=1) <= 1e-6 * (np.abs(g).reshape(k, -1).max(axis=1) + 1.0)
    flip = (gens[..., 1] < 0) | ((gens[..., 1] == 0) & (gens[..., 0] < 0))
    order = np.argsort(np.arctan2(np.where(flip, -gens[..., 1], gens[..., 1]),
                                  np.where(flip, -gens[..., 0], gens[..., 0])), axis=1)
    # the lowest corner has bit j set where edge j was flipped; each step sets or clears one bit
    start = flip @ _CORNER_WEIGHTS
    delta = np.take_along_axis(np.where(flip, -_CORNER_WEIGHTS, _CORNER_WEIGHTS), order, axis=1)
    steps = np.concatenate([np.zeros((k, 1), int), delta, -delta[:, :2]], axis=1)
    idx = start[:, None] + np.cumsum(steps, axis=1)  # (K, 6)
    bad = np.nonzero(~ok)[0]
    if len(bad):
        hulls = [cv2.convexHull(g[i].astype(np.float32), returnPoints=False).ravel() for i in bad]
        m = max(6, *(len(h) for h in hulls))
        if m > 6:
            idx = np.concatenate([idx, np.repeat(idx[:, -1:], m - 6, axis=1)], axis=1)
        for i, hull in zip(bad, hulls):
            idx[i] = np.concatenate([hull, np.repeat(hull[-1:], m - len(hull))])
    return idx


def box_shadow_polygons(occluders: np.ndarray, sun_dir) -> np.ndarray:
    """Shadows of boxes on the ground z = 0 as ordered convex polygons.

    The shadow of a box is the projection of the whole box along ``sun_dir``:
    for a box standing on the ground it includes the box's own footprint
    (base corners project onto themselves); a box floating above the ground
    (a tree canopy) casts only its projected shadow. Corners below the ground
    are lifted to z = 0. See :func:`_hull_order` for how the hull is found.

    :param occluders: (N, 8, 3) world-space box corners, order ``4*ix + 2*iy + iz``
        (any other order works through a slower general hull).
    :param sun_dir: direction the sunlight travels (must point down).
    :returns: (N, M, 2) ground-plane polygons in order around them (M = 6 for boxes; repeated
        vertices where the hull has fewer).
    """
    occ = np.asarray(occluders, float).reshape(-1, 8, 3)
    d = np.asarray(sun_dir, float)
    if len(occ) == 0:
        return np.zeros((0, 6, 2))
    g = _ground_corners(occ, d)
    idx = _hull_order(g)
    return np.take_along_axis(g, idx[..., None], axis=1)


class _View:
    """The camera's world-to-camera transform and intrinsics for one frame (matches PTZCamera.project)."""

    def __init__(self, camera: PTZCamera, shape: tuple[int, int]):
        st, spec = camera.state, camera.spec
        a, b = math.radians(st.pan_deg), math.radians(-st.tilt_deg)
        ca, sa, cb, sb = math.cos(a), math.sin(a), math.cos(b), math.sin(b)
        # R = Rz(pan) @ Ry(-tilt): its columns are the camera axes in the world
        self.rot = np.array([[ca * cb, -sa, ca * sb], [sa * cb, ca, sa * sb], [-sb, 0.0, cb]])
        self.pos = camera.position()
        h, w = shape
        sx, sy = w / spec.width, h / spec.height  # a mask at another size than the camera's
        self.fx = (spec.width / 2) / math.tan(camera.hfov_rad() / 2) * sx
        self.fy = (spec.height / 2) / math.tan(camera.vfov_rad() / 2) * sy
        self.cx, self.cy = w / 2, h / 2
        self.h, self.w = h, w

    def to_cam(self, pts_world: np.ndarray) -> np.ndarray:
        return (pts_world - self.pos) @ self.rot

    def ground_to_cam(self, xy: np.ndarray) -> np.ndarray:
        """Ground points (..., 2) at z = 0 into camera space (..., 3)."""
        return xy @ self.rot[:2] - self.pos @ self.rot

    def pixels(self, cam: np.ndarray) -> np.ndarray:
        x = cam[..., 0]
        return np.stack([self.cx - self.fx * cam[..., 1] / x, self.cy - self.fy * cam[..., 2] / x], axis=-1)

    def guard_planes(self, g: float) -> list[tuple[np.ndarray, float]]:
        """Half-spaces (through the eye) keeping pixels within ``g`` px of the frame."""
        return [
            (np.array([self.cx + g, -self.fx, 0.0]), 0.0),  # u >= -g
            (np.array([self.w + g - self.cx, self.fx, 0.0]), 0.0),  # u <= w + g
            (np.array([self.cy + g, 0.0, -self.fy]), 0.0),  # v >= -g
            (np.array([self.h + g - self.cy, 0.0, self.fy]), 0.0),  # v <= h + g
        ]


def _cull(cam: np.ndarray, view: _View, near: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixels (N, M, 2) of camera-space point sets (N, M, 3), and which sets to draw as they are
    (``direct``: all in front, near the frame) or after clipping (``clip``); the rest cannot show.
    Few numpy calls on purpose: this runs on every occluder every frame."""
    x = cam[..., 0]
    front = x > near
    all_front, any_front = front.all(axis=1), front.any(axis=1)
    inv = 1.0 / np.maximum(x, near)  # points behind get junk pixels, used only via all_front
    u = view.cx - view.fx * cam[..., 1] * inv
    v = view.cy - view.fy * cam[..., 2] * inv
    # reductions over contiguous rows: numpy is ~10x slower reducing (N, M, 2) over M
    u0, u1, v0, v1 = u.min(axis=1), u.max(axis=1), v.min(axis=1), v.max(axis=1)
    outside = (u1 < 0) | (u0 > view.w) | (v1 < 0) | (v0 > view.h)
    huge = np.maximum(np.maximum(-u0, u1), np.maximum(-v0, v1)) > _GUARD_PX
    uv = np.stack([u, v], axis=-1)
    direct = all_front & ~outside & ~huge
    clip = (any_front & ~all_front) | (all_front & ~outside & huge)
    return uv, direct, clip


def _image_polygons(
    cam: np.ndarray, uv: np.ndarray, direct: np.ndarray, clip: np.ndarray, view: _View, near: float
) -> tuple[list[np.ndarray], list[int]]:
    """Image polygons, ready to fill, of ordered camera-space polygons (K, M, 3) with their pixels
    (K, M, 2); ``direct`` ones are used as they are, ``clip`` ones clipped in camera space to the
    near plane (and a far guard band), then projected. Returns (polygons, their row indices)."""
    polys, kept = [], []
    for i in np.nonzero(direct | clip)[0]:
        if direct[i]:
            polys.append(uv[i])
        else:  # straddles the near plane or reaches far out: clip in camera space, then project
            pc = clip_polygon_near(cam[i], near)
            for normal, off in view.guard_planes(_GUARD_PX / 10):
                if len(pc) < 3:
                    break
                pc = clip_polygon_halfspace(pc, normal, off)
            if len(pc) < 3:
                continue
            q = view.pixels(pc)
            if q[:, 0].max() < 0 or q[:, 0].min() > view.w or q[:, 1].max() < 0 or q[:, 1].min() > view.h:
                continue
            polys.append(q)
        kept.append(int(i))
    return polys, kept


def _fixed_point(polys: list[np.ndarray], bias: float) -> list[np.ndarray]:
    """Polygons in cv2.fillPoly's fixed point (``_SHIFT`` fraction bits), moved by ``-bias`` px."""
    scale = float(1 << _SHIFT)
    if len({len(p) for p in polys}) == 1:  # one conversion for the lot
        return list(np.round((np.array(polys) - bias) * scale).astype(np.int32))
    return [np.round((p - bias) * scale).astype(np.int32) for p in polys]


def _fill(mask: np.ndarray, pts: list[np.ndarray]) -> None:
    for p in pts:  # one call each: a single call would XOR overlapping polygons (even-odd rule)
        cv2.fillPoly(mask, [p], 255, cv2.LINE_8, _SHIFT)


# --- masks -----------------------------------------------------------------------
def _sphere_shadows(spheres: np.ndarray, d: np.ndarray, n: int = _ELLIPSE_VERTICES) -> np.ndarray:
    """Shadows (M, n, 2) of spheres (M, 4: x, y, z, r) on z = 0: ellipses, r across the light's
    horizontal direction and r / |d_z| along it, as polygons with the ellipse's area."""
    c = spheres[:, :3]
    r = spheres[:, 3:4] * math.sqrt(2 * math.pi / (n * math.sin(2 * math.pi / n)))
    centre = c[:, :2] - d[:2] * (np.maximum(c[:, 2:3], 0.0) / d[2])
    horiz = float(np.hypot(d[0], d[1]))
    u = d[:2] / horiz if horiz > 1e-9 else np.array([1.0, 0.0])
    v = np.array([-u[1], u[0]])
    t = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    along, across = np.cos(t) / -d[2], np.sin(t)
    return centre[:, None, :] + r[:, :, None] * (along[None, :, None] * u + across[None, :, None] * v)


_STATIC_CACHE: dict = {}  # (kind, data hash, sun) -> ground shadows: static occluders under a fixed sun


def _static_shadows(kind: str, data: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ground polygons, top heights and centres of boxes (N, 8, 3) or spheres (M, 4) under the
    unit sunlight ``d``; cached, since the static world's shadows change only when the sun moves."""
    key = (kind, data.shape, hash(data.tobytes()), d.tobytes())
    hit = _STATIC_CACHE.get(key)
    if hit is None:
        if kind == "box":
            g = _ground_corners(data, d)
            hit = (np.take_along_axis(g, _hull_order(g)[..., None], axis=1), data[:, :, 2].max(axis=1), data.mean(axis=1))
        else:
            hit = (_sphere_shadows(data, d), data[:, 2] + data[:, 3], data[:, :3])
        if len(_STATIC_CACHE) > 64:  # a sun that moves every frame (time_flow): keep it small
            _STATIC_CACHE.clear()
        _STATIC_CACHE[key] = hit
    return hit


def ground_shadow_mask(
    occluders: np.ndarray,
    sun_dir,
    camera: PTZCamera,
    shape: tuple[int, int],
    blur_px: float = 0.0,
    penumbra: bool = True,
    near: float = 0.3,
    spheres: np.ndarray | None = None,
    hulls: Sequence[np.ndarray] = (),
) -> np.ndarray:
    """Where the sun's shadows of boxes, spheres and convex shapes fall on the ground z = 0.

    :param occluders: (N, 8, 3) world-space corners of boxes that cast shadows (buildings, tree
        canopies, vehicles' bounding boxes), corner order ``4*ix + 2*iy + iz`` (others work, slower).
    :param sun_dir: direction the sunlight travels (world, need not be unit length).
    :param camera: the PTZ camera whose view the mask is for.
    :param shape: (H, W) of the mask; a size other than the camera's scales the intrinsics.
    :param blur_px: extra Gaussian sigma (pixels) that softens every edge; the polygons are
        anti-aliased (drawn at 2x, averaged down) without it.
    :param penumbra: blur each shadow by its penumbra (the sun's 0.53 degree disc spread over
        the occluder-to-ground distance) where that is wider than a pixel or two in the image
        (zoomed views); one blur per shadow from its mean penumbra, rounded to 1, 2, 4 or 8 px.
    :param near: camera-space near plane (metres) the ground polygons are clipped against.
    :param spheres: (M, 4) rows ``(x, y, z, r)``: round occluders (tree canopies) whose shadows
        are exact ellipses.
    :param hulls: world-space point sets (P, 3), each casting the shadow of its convex hull
        (a vehicle's hull vertices: tighter than its bounding box, e.g. a sedan's low bonnet).
    :returns: float32 (H, W) in [0, 1], 1 = fully in shadow; zeros when the sun is set or grazing.
    """
    h, w = shape
    d = _unit_sun(sun_dir)
    if d is None:
        return np.zeros((h, w), np.float32)
    ss = _SUPERSAMPLE
    view = _View(camera, (h * ss, w * ss))  # polygons are drawn at 2x and averaged down: anti-aliasing
    groups = []  # (ground polygons (K, M, 2), top heights (K,), centres (K, 3))
    occ = np.asarray(occluders, float).reshape(-1, 8, 3)
    if len(occ):
        groups.append(_static_shadows("box", occ, d))
    if spheres is not None and len(spheres):
        groups.append(_static_shadows("sphere", np.asarray(spheres, float).reshape(-1, 4), d))
    for pts in hulls:
        p = np.asarray(pts, float).reshape(-1, 3)
        g = _ground_corners(p, d)
        hull = cv2.convexHull(g.astype(np.float32), returnPoints=False).ravel()
        groups.append((g[hull][None], p[:, 2].max(keepdims=True), p.mean(axis=0, keepdims=True)))
    if not groups:
        return np.zeros((h, w), np.float32)
    # one batch: every polygon padded to the same length by repeating its last vertex
    m = max(gp.shape[1] for gp, _, _ in groups)
    ground_polys = np.concatenate([np.concatenate([gp, np.repeat(gp[:, -1:], m - gp.shape[1], axis=1)], axis=1)
                                   for gp, _, _ in groups])
    tops = np.concatenate([t for _, t, _ in groups])
    centres = np.concatenate([c for _, _, c in groups])
    cam = view.ground_to_cam(ground_polys)
    uv, direct, clip = _cull(cam, view, near)  # all vertices at once
    polys, kept = _image_polygons(cam, uv, direct, clip, view, near)
    if not polys:
        return np.zeros((h, w), np.float32)
    tops, centres = tops[kept], centres[kept]
    sigmas = np.zeros(len(polys))
    if penumbra:
        # mean penumbra width on the ground: half the tallest corner's ray length times the sun's
        # disc; a Gaussian edge rises 10-90% over ~2.5 sigma. Rounded to 1, 2, 4, 8 px (one
        # blurred layer each) so a frame costs at most five blurs
        width_m = 0.5 * np.maximum(tops, 0.0) / -d[2] * SUN_ANGULAR_DIAMETER_RAD
        depth = np.maximum(view.to_cam(centres)[:, 0], near)
        need = width_m * (view.fx / ss) / depth / 2.5
        sigmas = np.where(need < 0.7, 0.0, 2.0 ** np.clip(np.round(np.log2(np.maximum(need, 1e-9))), 0, 3))
    out = np.zeros((h, w), np.uint8)
    for sigma in np.unique(sigmas):
        group = [polys[k] for k in np.nonzero(sigmas == sigma)[0]]
        total = math.hypot(blur_px, sigma)
        # each blur level is drawn only over its polygons' box (with room for the blur), and a
        # wide blur on a grid n times coarser (sigma ~2 there), then scaled back up
        n = 1 if total < 3 else int(min(2 ** math.floor(math.log2(total / 1.5)), 8))
        pts = np.concatenate(group) / ss
        pad = int(math.ceil(3 * total)) + 2
        x0, y0 = (np.maximum(np.floor(pts.min(axis=0)).astype(int) - pad, 0) // n) * n
        x1, y1 = np.minimum(np.ceil(pts.max(axis=0)).astype(int) + pad, (w, h))
        if x1 <= x0 or y1 <= y0:
            continue
        hc, wc = -(-(y1 - y0) // n), -(-(x1 - x0) // n)
        layer = _draw_layer([(p - (x0 * ss, y0 * ss)) / n for p in group], (hc, wc))
        if total > 0:
            layer = cv2.GaussianBlur(layer, (0, 0), total / n)
        if n > 1:
            layer = cv2.resize(layer, (wc * n, hc * n), interpolation=cv2.INTER_LINEAR)
        sub = out[y0:y1, x0:x1]
        np.maximum(sub, layer[: y1 - y0, : x1 - x0], out=sub)
    return np.multiply(out, 1.0 / 255.0, dtype=np.float32)


def _draw_layer(polys: list[np.ndarray], shape: tuple[int, int]) -> np.ndarray:
    """Anti-aliased coverage (uint8) on a grid ``shape`` of polygons given in coordinates of a
    grid twice as fine (``_SUPERSAMPLE``), drawn there and averaged down."""
    h, w = shape
    fine = np.zeros((h * _SUPERSAMPLE, w * _SUPERSAMPLE), np.uint8)
    # cv2.fillPoly fills every pixel within half a pixel of the polygon, i.e. it grows it by
    # that much on each side; a 2x2 erosion takes it back off (and moves it by half a pixel,
    # which the bias of 1 px instead of the pixel-centre 0.5 px undoes): unbiased to ~0.1 px
    _fill(fine, _fixed_point(polys, 1.0))
    return cv2.resize(cv2.erode(fine, _ERODE), (w, h), interpolation=cv2.INTER_AREA)


def contact_shadow_mask(
    footprints: np.ndarray,
    camera: PTZCamera,
    shape: tuple[int, int],
    margin_m: float = 0.3,
    softness_m: float = 0.35,
    near: float = 0.3,
) -> np.ndarray:
    """Soft dark blobs (ambient occlusion) on the ground under vehicles, whatever the weather.

    Each blob is a rounded rectangle (a superellipse) ``margin_m`` larger than the footprint on
    every side, projected into the image and blurred by ``softness_m`` (in pixels at its distance).

    :param footprints: (M, 5) rows ``(x, y, yaw, length, width)``: centre on the ground (metres),
        heading (radians) and size of each vehicle.
    :param camera: the PTZ camera.
    :param shape: (H, W) of the mask.
    :param margin_m: how far the blob reaches beyond the footprint.
    :param softness_m: Gaussian sigma of the blob's edge, metres on the ground.
    :param near: camera-space near plane for clipping.
    :returns: float32 (H, W) in [0, 1], 1 = full contact shadow.
    """
    h, w = shape
    out = np.zeros((h, w), np.uint8)
    fp = np.asarray(footprints, float).reshape(-1, 5)
    if len(fp) == 0:
        return out.astype(np.float32)
    view = _View(camera, (h, w))
    t = np.linspace(0, 2 * np.pi, 24, endpoint=False)
    c, s = np.cos(t), np.sin(t)
    ux, uy = np.sign(c) * np.sqrt(np.abs(c)), np.sign(s) * np.sqrt(np.abs(s))  # |x|^4 + |y|^4 = 1
    polys = []
    for x, y, yaw, length, width in fp:
        lx, ly = ux * (length / 2 + margin_m), uy * (width / 2 + margin_m)
        cy_, sy_ = math.cos(yaw), math.sin(yaw)
        polys.append(np.stack([x + cy_ * lx - sy_ * ly, y + sy_ * lx + cy_ * ly], axis=1))
    cam = view.ground_to_cam(np.array(polys))
    uv, direct, clip = _cull(cam, view, near)
    img_polys, kept = _image_polygons(cam, uv, direct, clip, view, near)
    cam_xy = view.pos[:2]
    for poly, i in zip(img_polys, kept):
        x, y = fp[i, :2]
        # the ground is foreshortened in v: measure softness_m along and across the line of sight
        radial = np.array([x, y]) - cam_xy
        radial /= max(float(np.linalg.norm(radial)), 1e-6)
        probe = np.array([[x, y, 0.0], [x + softness_m * radial[0], y + softness_m * radial[1], 0.0],
                          [x - softness_m * radial[1], y + softness_m * radial[0], 0.0]])
        pc = view.to_cam(probe)
        if (pc[:, 0] <= near).any():  # right under or beside the camera: a round blur
            sig_u = sig_v = float(np.clip(softness_m * view.fx / max(pc[0, 0], near), 0.6, 400.0))
        else:
            q = view.pixels(pc)
            sig_v = float(np.clip(np.linalg.norm(q[1] - q[0]), 0.6, 400.0))
            sig_u = float(np.clip(np.linalg.norm(q[2] - q[0]), 0.6, 400.0))
        pad = int(math.ceil(3 * max(sig_u, sig_v))) + 1
        lo = np.floor(poly.min(axis=0)).astype(int) - pad
        hi = np.ceil(poly.max(axis=0)).astype(int) + pad
        bx0, by0, bx1, by1 = max(lo[0], 0), max(lo[1], 0), min(hi[0], w), min(hi[1], h)
        if bx1 <= bx0 or by1 <= by0:
            continue
        # only the blob's neighbourhood is drawn and blurred; a wide blur runs on a patch n times
        # smaller per axis (the blob is smooth) and is scaled back up: a close-up costs no more
        nx, ny = max(1, int(sig_u // 3)), max(1, int(sig_v // 3))
        pw, ph = -(-(bx1 - bx0) // nx), -(-(by1 - by0) // ny)
        patch = np.zeros((ph, pw), np.uint8)
        _fill(patch, _fixed_point([(poly - (bx0, by0)) / (nx, ny)], 0.5))  # projected pixel i spans [i, i+1]
        patch = cv2.GaussianBlur(patch, (0, 0), sigmaX=sig_u / nx, sigmaY=sig_v / ny)
        if nx > 1 or ny > 1:
            patch = cv2.resize(patch, (pw * nx, ph * ny), interpolation=cv2.INTER_LINEAR)
        sub = out[by0:by1, bx0:bx1]
        np.maximum(sub, patch[: by1 - by0, : bx1 - bx0], out=sub)
    return np.multiply(out, 1.0 / 255.0, dtype=np.float32)


# --- shading ----------------------------------------------------------------------
def _light_terms(light: Lighting) -> tuple[np.ndarray, np.ndarray]:
    """Ambient and direct-sun light (linear RGB) on a horizontal diffuse surface, as SAPIEN shades it."""
    d = np.asarray(light.sun_dir, float)
    n = np.linalg.norm(d)
    cos_i = max(-d[2] / n, 0.0) if n > 0 else 0.0
    return np.asarray(light.ambient, float), np.asarray(light.sun_color, float) * cos_i / math.pi


def shadow_factor(light: Lighting) -> np.ndarray:
    """Linear-light factor (3,) a horizontal ground pixel keeps in full sun shadow.

    SAPIEN's minimal shader lights a diffuse surface with ``albedo * (ambient + sun * cos_i / pi)``
    (Lambert's ``1/pi`` is in its ``diffuse()``), so the share of the light left in shadow is
    ``ambient / (ambient + sun * cos_i / pi)``, per colour channel: shadows take the ambient
    light's bluer tint. Clouds already dim ``light.sun_color``; a set sun gives 1 (no shadow).

    :param light: the frame's lighting.
    """
    amb, sun = _light_terms(light)
    total = amb + sun
    return np.where(total > 0, amb / np.where(total > 0, total, 1.0), 1.0)


def _mask8(m: np.ndarray, ground8: np.ndarray) -> np.ndarray:
    m8 = m if m.dtype == np.uint8 else cv2.convertScaleAbs(m, alpha=255.0)  # rounds, saturates
    return m8 * ground8  # off the ground: level 0, factor 1


def ground_shade(
    ground_mask: np.ndarray,
    sun_mask: np.ndarray | None,
    contact_mask: np.ndarray | None,
    light: Lighting,
    contact_strength: float = 0.5,
    tint: bool = False,
) -> np.ndarray | None:
    """Per-pixel factor for the rendered (gamma-encoded) frame that darkens the ground's shadows.

    Light adds up linearly, so the factors are worked out in linear light. In sun shadow a
    pixel keeps its ambient share ``k`` (:func:`shadow_factor`): ``S = 1 - sun * (1 - k)``.
    The contact shadow takes ``contact_strength * contact`` of the ambient (sky) light that a
    vehicle hides from the ground at its base: ``C = 1 - 0.5 * contact * k``, the plain
    ``1 - 0.5 * contact`` without sun (overcast, night) and milder in full sun, whose light the
    vehicle's own box shadow already takes. The frame is SAPIEN's ``pow(linear, 1/2.2)``, so
    scaling its linear light by ``S * C`` is scaling the encoded value by ``(S * C) ** (1/2.2)``
    exactly: no per-pixel conversion. The factors come from 256-entry tables indexed by the masks
    quantised to 8 bits (steps under 0.4%).

    :param ground_mask: bool (H, W), True on ground and road pixels; the factor is 1 elsewhere.
    :param sun_mask: (H, W) in [0, 1] (float, or uint8 0-255) from :func:`ground_shadow_mask`, or None.
    :param contact_mask: (H, W) likewise from :func:`contact_shadow_mask`, or None.
    :param light: the frame's lighting (the same as the renderer used).
    :param contact_strength: share of the ambient light a full contact shadow removes.
    :param tint: per colour channel, (3, H, W): shadows take the ambient light's bluer tint.
        Otherwise one factor (H, W) from the luminance-weighted ambient share, the form
        ``composite_weather(shade=...)`` takes.
    :returns: float32 (H, W) or (3, H, W) factor in (0, 1], or None where no pixel changes.
    """
    k = shadow_factor(light)
    if not tint:  # the luminance share (Rec. 709 weights on linear light)
        amb, sun = _light_terms(light)
        lum = np.array([0.2126, 0.7152, 0.0722])
        total = float(lum @ (amb + sun))
        k = np.array([lum @ amb / total if total > 0 else 1.0])
    ground8 = np.asarray(ground_mask, bool).view(np.uint8)
    levels = np.arange(256)[:, None] / 255.0
    layers = []
    if sun_mask is not None and np.any(k < 1):
        layers.append((_mask8(sun_mask, ground8), 1.0 - levels * (1.0 - k)))
    if contact_mask is not None and contact_strength > 0:
        layers.append((_mask8(contact_mask, ground8), 1.0 - levels * (contact_strength * k)))
    boxes = [cv2.boundingRect(m8) for m8, _ in layers]  # where each mask is non-zero
    layers = [(m8, table, b) for (m8, table), b in zip(layers, boxes) if b[2] > 0]
    if not layers:
        return None
    out = np.ones((len(k), *ground8.shape), np.float32)
    for m8, table, (x, y, bw, bh) in layers:  # table lookups only inside the mask's box
        sub = m8[y : y + bh, x : x + bw]
        luts = (np.clip(table, 0.0, 1.0) ** (1.0 / _GAMMA)).astype(np.float32)
        for c in range(len(k)):
            plane = out[c, y : y + bh, x : x + bw]
            plane *= cv2.LUT(sub, np.ascontiguousarray(luts[:, c]))
    return out if tint else out[0]


def apply_ground_shadows(
    rgb: np.ndarray,
    ground_mask: np.ndarray,
    sun_mask: np.ndarray | None,
    contact_mask: np.ndarray | None,
    light: Lighting,
    contact_strength: float = 0.5,
    tint: bool = True,
) -> np.ndarray:
    """Darken ground pixels of a rendered frame by the sun and contact shadow masks.

    The factor is :func:`ground_shade`'s (see there for the light model and why it is applied
    to the encoded values directly).

    :param rgb: float frame (H, W, 3 or 4) in [0, 1], gamma 2.2 encoded as SAPIEN renders it.
    :param ground_mask: bool (H, W), True on ground and road pixels.
    :param sun_mask: (H, W) in [0, 1] from :func:`ground_shadow_mask`, or None.
    :param contact_mask: (H, W) in [0, 1] from :func:`contact_shadow_mask`, or None.
    :param light: the frame's lighting (the same as the renderer used).
    :param contact_strength: share of the ambient light a full contact shadow removes.
    :param tint: per colour channel (bluer shadows) rather than one luminance factor.
    :returns: a new float32 frame (H, W, 3); pixels off the ground are unchanged.
    """
    out = np.array(rgb[..., :3], dtype=np.float32)
    f = ground_shade(ground_mask, sun_mask, contact_mask, light, contact_strength, tint)
    if f is not None:  # same-shape multiplies: numpy broadcasting over a trailing 3 is slow
        out *= cv2.merge(list(f)) if tint else cv2.merge([f, f, f])
    return out
