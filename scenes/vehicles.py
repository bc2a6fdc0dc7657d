"""Vehicle and decoy models built in code as triangle meshes, one per role.

Every model lives in its own frame (x forward, y left, z up, origin on the
ground under the centre) and fits inside ``[-L/2, L/2] x [-W/2, W/2] x [0, H]``
for its :attr:`Model.length`, :attr:`Model.width` and :attr:`Model.height`,
which the ground-truth boxes rely on. A piece's ``role`` says how it is
coloured: ``body`` takes the scenario's colour, ``head`` and ``tail`` glow at
night, the rest have fixed materials. :meth:`Model.meshes` merges all pieces
of a role into one mesh, so that a vehicle costs one draw call per role.

The shapes are built from a few helpers: :class:`_Prism` extrudes a side
profile (x, z) across the width with chamfered edges and an inward lean
(tumblehome), which gives bodies with wheel arches and tapering cabins;
glass, lights and trim are thin convex slabs laid on a prism's faces;
wheels are lathed tyres and rims. Faces are flat-shaded (one normal per
triangle, vertices not shared) except the round sides of tyres and rims.

Seven vehicle types (sedan, SUV, pickup, van, bus, truck, sports car) have
wheels, windows and lights. Two decoys are meant to pass for a vehicle from
far away but not up close: ``cutout`` is a flat printed car side on a board
cut to its outline, with stakes; ``block`` is a car-sized painted shape with
windows and wheels painted on. Both wear car paint (see :mod:`scenes.world`).
The block's outline is two stacked boxes, not a car's, which the detectors
see even at 13 px (the README's Known limits).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy.spatial import ConvexHull

__all__ = ["ROLES", "Part", "Model", "build_model", "MODEL_BUILDERS"]

Role = Literal["body", "glass", "tire", "rim", "head", "tail", "trim", "board", "stake", "print_dark"]
#: Every role a model may use, in drawing order.
ROLES: tuple[str, ...] = ("body", "glass", "tire", "rim", "head", "tail", "trim", "board", "stake", "print_dark")

_Mesh = tuple[np.ndarray, np.ndarray, np.ndarray]  # vertices (N, 3), normals (N, 3), triangles (M, 3)

# How far glass, lamps and other skins stand proud of the face they lie on. The depth buffer
# resolves only about 4 mm at 140 m (near plane 0.3 m), so thinner gaps z-fight when zoomed in.
_GLASS_OUT = 0.012


@dataclass(frozen=True)
class Part:
    """A box standing in for one piece of a model (its bounding box), for box-only renderers.

    :param shape: always ``"box"`` here (``"cylinder"``: ``size`` is (radius, half length) along y).
    :param size: half sizes (x, y, z).
    :param pos: centre in the model frame.
    :param role: how it is coloured.
    """

    shape: Literal["box", "cylinder"]
    size: tuple[float, ...]
    pos: tuple[float, float, float]
    role: Role


@dataclass
class Model:
    """A vehicle or decoy: triangle-mesh pieces with roles, its extent and its headlight positions.

    :param name: model name, e.g. ``"sedan"``.
    :param length: extent along x (the model spans ``[-length/2, length/2]``).
    :param width: extent along y (``[-width/2, width/2]``).
    :param height: extent along z (``[0, height]``).
    :param headlights: model-frame points where the night spot lights sit.
    :param is_decoy: ``True`` for the cutout and the block.
    """

    name: str
    length: float = 4.5
    width: float = 1.8
    height: float = 1.5
    headlights: list[tuple[float, float, float]] = field(default_factory=list)
    is_decoy: bool = False
    pieces: list[tuple[str, _Mesh]] = field(default_factory=list, repr=False)

    def add(self, role: Role, mesh: _Mesh) -> None:
        """Add one piece (vertices, normals, triangles) with its role."""
        if len(mesh[2]):
            self.pieces.append((role, mesh))

    def meshes(self) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
        """All pieces of each role merged into one mesh.

        :returns: role -> (vertices (N, 3) float32, normals (N, 3) float32, uvs (N, 2) float32,
            triangles (M, 3) uint32), in the model frame; triangles wind counter-clockwise seen
            from outside. UVs are a side projection (x along the length, z up the height).
        """
        out = {}
        for role in ROLES:
            group = [m for r, m in self.pieces if r == role]
            if not group:
                continue
            v, n, t = _merge(*group)
            v = v.astype(np.float32)
            uv = np.stack([v[:, 0] / self.length + 0.5, v[:, 2] / self.height], 1).astype(np.float32)
            out[role] = (v, n.astype(np.float32), uv, t.astype(np.uint32))
        return out

    @property
    def parts(self) -> list[Part]:
        """The bounding box of every piece: a coarse stand-in for renderers that only draw boxes."""
        boxes = []
        for role, (v, _, _) in self.pieces:
            lo, hi = v.min(0), v.max(0)
            boxes.append(Part("box", tuple(((hi - lo) / 2).tolist()), tuple(((hi + lo) / 2).tolist()), role))
        return boxes

    def triangle_count(self) -> int:
        """Triangles over all pieces (what one instance costs the rasteriser)."""
        return sum(len(t) for _, (_, _, t) in self.pieces)


# --- geometry helpers ------------------------------------------------------------------------------


def _normalize(a: np.ndarray) -> np.ndarray:
    return a / np.linalg.norm(a, axis=-1, keepdims=True)


def _flat(tris, hints) -> _Mesh:
    """Flat-shaded triangles, each wound so that its normal points along its outward ``hint``.

    :param tris: (K, 3, 3) corner positions.
    :param hints: (K, 3) or (3,) rough outward directions; degenerate triangles are dropped.
    """
    tris = np.array(tris, float).reshape(-1, 3, 3)
    hints = np.broadcast_to(np.asarray(hints, float), (len(tris), 3))
    cr = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    keep = np.linalg.norm(cr, axis=1) > 1e-9
    tris, cr, hints = tris[keep], cr[keep], hints[keep]
    flip = (cr * hints).sum(1) < 0
    tris[flip] = tris[flip][:, [0, 2, 1]]
    cr[flip] *= -1
    n = np.repeat(_normalize(cr), 3, axis=0)
    v = tris.reshape(-1, 3)
    return v, n, np.arange(len(v)).reshape(-1, 3)


def _quads(quads, hints) -> _Mesh:
    """Flat-shaded quads (K, 4, 3), each split into two triangles."""
    q = np.asarray(quads, float).reshape(-1, 4, 3)
    h = np.broadcast_to(np.asarray(hints, float), (len(q), 3))
    tris = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    return _flat(tris, np.concatenate([h, h]))


def _merge(*meshes: _Mesh) -> _Mesh:
    vs, ns, ts, off = [], [], [], 0
    for v, n, t in meshes:
        vs.append(v)
        ns.append(n)
        ts.append(t + off)
        off += len(v)
    return np.concatenate(vs), np.concatenate(ns), np.concatenate(ts)


def _hull(points) -> _Mesh:
    """The convex hull of some points, flat-shaded: lights, mirrors, glass slabs, chamfered boxes."""
    p = np.asarray(points, float)
    h = ConvexHull(p)
    return _flat(p[h.simplices], h.equations[:, :3])


def _chamfered_box(center, half, c: float) -> _Mesh:
    """A box with every edge cut at 45 degrees by ``c`` (26 faces)."""
    hx, hy, hz = half
    c = min(c, 0.49 * min(half))
    pts = []
    for sx in (-1, 1):
        for sy in (-1, 1):
            for sz in (-1, 1):
                pts += [(sx * hx, sy * (hy - c), sz * (hz - c)), (sx * (hx - c), sy * hy, sz * (hz - c)),
                        (sx * (hx - c), sy * (hy - c), sz * hz)]
    return _hull(np.array(pts) + np.asarray(center, float))


def _slab(poly3d, normal, out: float = _GLASS_OUT, back: float = 0.012) -> _Mesh:
    """A thin convex slab on a planar convex polygon: its front face ``out`` proud along ``normal``."""
    p = np.asarray(poly3d, float)
    n = _normalize(np.asarray(normal, float))
    return _hull(np.concatenate([p + out * n, p - back * n]))


def _area2(poly: np.ndarray) -> float:
    x, z = poly[:, 0], poly[:, 1]
    return float(np.dot(x, np.roll(z, -1)) - np.dot(np.roll(x, -1), z))


def _ccw(poly) -> np.ndarray:
    p = np.asarray(poly, float)
    return p if _area2(p) > 0 else p[::-1].copy()


def _inset(poly: np.ndarray, d: float) -> np.ndarray:
    """A counter-clockwise polygon with every edge moved inwards by ``d`` (mitred corners)."""
    e = _normalize(np.roll(poly, -1, 0) - poly)
    inward = np.stack([-e[:, 1], e[:, 0]], 1)  # left of each edge is inside
    prev = np.roll(inward, 1, 0)
    k = np.maximum(1.0 + (prev * inward).sum(1), 0.3)  # mitre length, capped at hairpins
    return poly + d * (prev + inward) / k[:, None]


def _triangulate(poly: np.ndarray) -> list[tuple[int, int, int]]:
    """Ear-clip a simple counter-clockwise polygon; collinear vertices are dropped, not triangulated."""
    idx = list(range(len(poly)))
    out: list[tuple[int, int, int]] = []

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    while len(idx) > 3:
        n = len(idx)
        for k in range(n):
            i0, i1, i2 = idx[k - 1], idx[k], idx[(k + 1) % n]
            a, b, c = poly[i0], poly[i1], poly[i2]
            cr = cross(a, b, c)
            scale = np.linalg.norm(b - a) * np.linalg.norm(c - b) + 1e-12
            if abs(cr) / scale < 1e-7:
                idx.pop(k)  # a straight run: nothing to fill
                break
            if cr < 0:
                continue  # reflex corner
            inside = False
            for j in idx:
                if j in (i0, i1, i2):
                    continue
                p = poly[j]
                if cross(a, b, p) >= -1e-12 and cross(b, c, p) >= -1e-12 and cross(c, a, p) >= -1e-12:
                    inside = True
                    break
            if not inside:
                out.append((i0, i1, i2))
                idx.pop(k)
                break
        else:  # rounding left no clean ear: clip the first corner anyway
            out.append((idx[-1], idx[0], idx[1]))
            idx.pop(0)
    if len(idx) == 3 and abs(cross(*poly[idx])) > 1e-12:
        out.append(tuple(idx))
    return out


def _clip(poly: np.ndarray, axis: int, value: float, keep_above: bool) -> np.ndarray:
    """Sutherland-Hodgman: the part of a convex polygon with ``p[axis] >= value`` (or ``<=``)."""
    s = 1.0 if keep_above else -1.0
    out = []
    n = len(poly)
    for i in range(n):
        a, b = poly[i], poly[(i + 1) % n]
        da, db = s * (a[axis] - value), s * (b[axis] - value)
        if da >= 0:
            out.append(a)
        if da * db < 0:
            out.append(a + (b - a) * (da / (da - db)))
    return np.array(out).reshape(-1, 2)


def _arch(cx: float, cz: float, radius: float, z_bottom: float, n: int = 9) -> list[tuple[float, float]]:
    """Profile points of a wheel arch over (cx, cz), from its rear foot to its front foot on ``z_bottom``."""
    a = math.asin(float(np.clip((cz - z_bottom) / radius, -1.0, 1.0)))
    return [(cx + radius * math.cos(t), cz + radius * math.sin(t)) for t in np.linspace(math.pi + a, -a, n)]


def _arc_band(cx: float, cz: float, r0: float, r1: float, z_bottom: float, n: int = 9) -> np.ndarray:
    """A (x, z) polygon: the ring between radii r0 < r1 over an arch, cut at ``z_bottom`` (flares, liners)."""
    outer = _arch(cx, cz, r1, z_bottom, n)
    inner = _arch(cx, cz, r0, z_bottom, n)[::-1]
    return _ccw(np.array(outer + inner))


def _disc(cx: float, cz: float, r: float, n: int = 16) -> np.ndarray:
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([cx + r * np.cos(t), cz + r * np.sin(t)], 1)


@dataclass
class _Prism:
    """A side profile (x, z) extruded across y, with chamfered edges and sides that lean in.

    The +y side face lies on ``y = y1 - taper * (z - z_ref)``, the -y face mirrors it about
    the slab's centre; a band of width ``chamfer`` runs round the profile between each side
    face and the top/front/rear faces, so no edge is a hard 90-degree box edge.

    :param profile: simple polygon (x, z), any winding.
    :param y0: lowest y of the slab (at ``z_ref``).
    :param y1: highest y of the slab (at ``z_ref``).
    :param chamfer: width of the bevel round the profile on each side.
    :param taper: how far each side face moves inwards per metre of height.
    """

    profile: np.ndarray
    y0: float
    y1: float
    chamfer: float = 0.0
    taper: float = 0.0

    def __post_init__(self):
        self.profile = _ccw(self.profile)
        self.z_ref = float(self.profile[:, 1].min())

    def side_y(self, z, sign: int = 1):
        """y of the +y (``sign`` 1) or -y side face at height z."""
        lean = self.taper * (np.asarray(z, float) - self.z_ref)
        return self.y1 - lean if sign > 0 else self.y0 + lean

    def side_normal(self, sign: int) -> np.ndarray:
        return _normalize(np.array([0.0, float(sign), self.taper]))

    def _at(self, pts: np.ndarray, sign: int, inset: float) -> np.ndarray:
        y = self.side_y(pts[:, 1], sign) - sign * inset
        return np.stack([pts[:, 0], y, pts[:, 1]], 1)

    def mesh(self) -> _Mesh:
        P = self.profile
        c = self.chamfer
        Q = _inset(P, c) if c > 0 else P
        j = np.roll(np.arange(len(P)), -1)
        e = P[j] - P
        out = _normalize(np.stack([e[:, 1], np.zeros(len(P)), -e[:, 0]], 1))  # outward, right of each edge
        Pa, Pb = self._at(P, 1, c), self._at(P, -1, c)
        Qa, Qb = self._at(Q, 1, 0.0), self._at(Q, -1, 0.0)
        parts = [_quads(np.stack([Pb, Pb[j], Pa[j], Pa], 1), out)]
        if c > 0:
            up = np.array([0.0, 1.0, 0.0])
            parts.append(_quads(np.stack([Pa, Pa[j], Qa[j], Qa], 1), out + up))
            parts.append(_quads(np.stack([Pb, Pb[j], Qb[j], Qb], 1), out - up))
        tri = np.array(_triangulate(Q)).reshape(-1, 3)
        parts.append(_flat(Qa[tri], self.side_normal(1)))
        parts.append(_flat(Qb[tri], self.side_normal(-1)))
        return _merge(*parts)

    def side_panel(self, poly_xz, sign: int, out: float = _GLASS_OUT) -> _Mesh:
        """A thin slab on a side face covering the convex polygon ``poly_xz`` (windows, seams, lamps)."""
        p = np.asarray(poly_xz, float)
        return _slab(self._at(p, sign, 0.0), self.side_normal(sign), out)

    def band_panel(self, i: int, t0: float, t1: float, margin: float, out: float = _GLASS_OUT,
                   halves: bool = False, gap: float = 0.0) -> list[_Mesh]:
        """A slab on the band face of profile edge ``i`` (windscreen, rear window, grille).

        :param i: index of the edge's first vertex in the (counter-clockwise) profile.
        :param t0: where the slab starts along the edge (0..1).
        :param t1: where it ends along the edge.
        :param margin: gap to the chamfers on either side.
        :param halves: split into a left and a right panel ``gap`` apart (split screens, rear doors).
        """
        P = self.profile
        a, b = P[i], P[(i + 1) % len(P)]
        e = b - a
        n = _normalize(np.array([e[1], 0.0, -e[0]]))
        pa, pb = a + t0 * e, a + t1 * e
        ya = (self.side_y(pa[1], 1) - self.side_y(pa[1], -1)) / 2 - self.chamfer - margin
        yb = (self.side_y(pb[1], 1) - self.side_y(pb[1], -1)) / 2 - self.chamfer - margin
        yc = (self.y0 + self.y1) / 2
        spans = [((-ya, -gap / 2), (-yb, -gap / 2)), ((gap / 2, ya), (gap / 2, yb))] if halves else [((-ya, ya), (-yb, yb))]
        panels = []
        for (a0, a1), (b0, b1) in spans:
            quad = [(pa[0], yc + a0, pa[1]), (pa[0], yc + a1, pa[1]), (pb[0], yc + b1, pb[1]), (pb[0], yc + b0, pb[1])]
            panels.append(_slab(quad, n, out))
        return panels

    def windows(self, pillar: float, z_min: float, z_max: float = 1e9, cuts: tuple[tuple[float, float], ...] = ()) -> list[np.ndarray]:
        """Side-window outlines (x, z): the profile shrunk by the pillar width, cut to a height band.

        :param pillar: width of the pillars and roof rail round the glass.
        :param z_min: lowest glass edge (just above the belt line).
        :param z_max: highest glass edge.
        :param cuts: (x, width) of the pillars between windows.
        """
        base = _inset(self.profile, self.chamfer + pillar)
        base = _clip(_clip(base, 1, z_min, True), 1, z_max, False)
        polys = [base]
        for x, w in cuts:
            nxt = []
            for p in polys:
                for part in (_clip(p, 0, x + w / 2, True), _clip(p, 0, x - w / 2, False)):
                    if len(part) >= 3 and abs(_area2(part)) > 1e-4:
                        nxt.append(part)
            polys = nxt
        return polys


def _lathe(profile, center, sign: int, sides: int = 16) -> _Mesh:
    """Revolve a closed (radius, axial) profile round an axis along y; smooth round, flat along the profile.

    :param profile: closed loop of (r, a) points, ``a`` measured outwards along ``sign * y``.
    :param center: a point on the axis (where a = 0).
    :param sign: +1 for a wheel on the left (+y) side, -1 on the right.
    """
    p = np.asarray(profile, float)
    if _area2(p) < 0:
        p = p[::-1]
    c = np.asarray(center, float)
    ang = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    radial = np.stack([np.cos(ang), np.zeros(sides), np.sin(ang)], 1)
    axis = np.array([0.0, float(sign), 0.0])
    vs, ns, ts = [], [], []
    for k in range(len(p)):
        (r0, a0), (r1, a1) = p[k], p[(k + 1) % len(p)]
        dr, da = r1 - r0, a1 - a0
        if math.hypot(dr, da) < 1e-9:
            continue
        nr, na = da, -dr  # right of the segment: outside for a counter-clockwise (r, a) loop
        nn = math.hypot(nr, na)
        nr, na = nr / nn, na / nn
        base = sum(len(v) for v in vs)
        ring0 = c + r0 * radial + a0 * axis
        ring1 = c + r1 * radial + a1 * axis
        normal = _normalize(nr * radial + na * axis)
        vs.append(np.concatenate([ring0, ring1]))
        ns.append(np.concatenate([normal, normal]))
        for i in range(sides):
            i2 = (i + 1) % sides
            q = [base + i, base + i2, base + sides + i2, base + sides + i]
            for tri in ((q[0], q[1], q[2]), (q[0], q[2], q[3])):
                ts.append(tri)
    v, n, t = np.concatenate(vs), np.concatenate(ns), np.array(ts)
    # wind every triangle to agree with its vertex normals, drop the slivers at the axis
    cr = np.cross(v[t[:, 1]] - v[t[:, 0]], v[t[:, 2]] - v[t[:, 0]])
    good = np.linalg.norm(cr, axis=1) > 1e-10
    t, cr = t[good], cr[good]
    flip = (cr * n[t].sum(1)).sum(1) < 0
    t[flip] = t[flip][:, [0, 2, 1]]
    return v, n, t


# --- shared vehicle parts ---------------------------------------------------------------------------


def _wheels(m: Model, xs, radius: float, width: float, y_face: float, rim_frac: float = 0.62) -> None:
    """Tyres (rounded shoulders) and dished rims at each x, both sides; outer faces at |y| = ``y_face``."""
    s = min(0.05, 0.2 * width)
    rr = radius * rim_frac
    tyre = [(rr, 0.0), (radius - s, 0.0), (radius - 0.3 * s, -0.3 * s), (radius, -s), (radius, -width + s),
            (radius - 0.3 * s, -width + 0.3 * s), (radius - s, -width), (rr, -width)]
    rim = [(0.0, -0.012), (0.22 * rr, -0.012), (0.3 * rr, -0.03), (0.8 * rr, -0.035), (1.02 * rr, -0.01),
           (1.02 * rr, -0.6 * width), (0.0, -0.6 * width)]
    # dark openings between five spokes, on the rim's dish: reads as an alloy wheel up close
    gaps = []
    for k in range(5):
        phi = 2 * np.pi * k / 5 + np.pi / 2
        gaps.append([(r * math.cos(phi + d), r * math.sin(phi + d)) for r in (0.38 * rr, 0.74 * rr)
                     for d in ((-0.42, 0.42) if r > 0.5 * rr else (-0.2, 0.2))])
    for x in xs:
        for sign in (1, -1):
            center = np.array([x, sign * y_face, radius])
            m.add("tire", _lathe(tyre, center, sign))
            m.add("rim", _lathe(rim, center, sign))
            axis = np.array([0.0, sign, 0.0])
            for g in gaps:
                pts = [center + (px, -0.025 * sign, pz) for px, pz in g]
                m.add("print_dark", _slab(pts, axis, 0.004, 0.004))


def _liners(m: Model, xs, cz: float, radius: float, z_bottom: float, half_width: float) -> None:
    """Dark wheel wells: what shows through an arch above and beside the tyre."""
    for x in xs:
        well = _ccw(np.array(_arch(x, cz, radius - 0.01, z_bottom) + [(x, z_bottom)]))
        m.add("print_dark", _Prism(well, -half_width, half_width).mesh())


def _surface_x(profile: np.ndarray, z: float, front: bool) -> float:
    """x where the horizontal line at height z leaves the profile at the front (or the rear)."""
    xs = []
    for a, b in zip(profile, np.roll(profile, -1, 0)):
        if (a[1] - z) * (b[1] - z) <= 0 and a[1] != b[1]:
            xs.append(a[0] + (b[0] - a[0]) * (z - a[1]) / (b[1] - a[1]))
    return max(xs) if front else min(xs)


def _end_face(m: Model, body: _Prism, z0: float, z1: float, front: bool, proud: float):
    """Two points (x, z) on a plane just outside the nose (or tail) between heights z0 and z1.

    The chord between the surface points at z0 and z1 is pushed out past any bulge of the
    profile in between, then by ``proud``, and kept inside the model's length.
    """
    zs = np.linspace(z0, z1, 9)
    xs = np.array([_surface_x(body.profile, z, front) for z in zs])
    sign = 1.0 if front else -1.0
    chord = xs[0] + (xs[-1] - xs[0]) * (zs - z0) / (z1 - z0)
    push = max(0.0, float(np.max(sign * (xs - chord)))) + proud
    x0, x1 = xs[0] + sign * push, xs[-1] + sign * push
    over = max(sign * x0, sign * x1) - m.length / 2
    if over > 0:  # never past the model's extent
        x0, x1 = x0 - sign * over, x1 - sign * over
    return np.array([x0, z0]), np.array([x1, z1])


def _lamps(m: Model, role: Role, body: _Prism, z0: float, z1: float, y_in: float, y_out: float, depth: float,
           wrap: float = 0.0) -> None:
    """A pair of lamps on the nose (``head``) or tail (``tail``) between heights z0 and z1, mirrored in y.

    The lamp's front stands just proud of the face; its back reaches ``depth`` into the body
    and, with ``wrap``, round the corner onto the side so that it shows from the side too.
    """
    front = role == "head"
    a, b = _end_face(m, body, z0, z1, front, _GLASS_OUT)
    inward = -1.0 if front else 1.0
    for sign in (1, -1):
        face = [(p[0], sign * y, p[1]) for p in (a, b) for y in (y_in, y_out)]
        back = [(p[0] + inward * depth, sign * y, p[1]) for p in (a, b) for y in (y_in, y_out + wrap)]
        m.add(role, _hull(face + back))
    if front:
        m.headlights += [(m.length / 2 + 0.1, s * (y_in + y_out) / 2, (z0 + z1) / 2) for s in (1, -1)]


def _bumpers(m: Model, body: _Prism, z0: float, z1: float, role: Role = "print_dark") -> None:
    """Rubbing strips across the nose and tail, wrapping a little round the corners."""
    hy = float(body.side_y(z0, 1)) + 0.008
    for front in (True, False):
        a, b = _end_face(m, body, z0, z1, front, 0.01)
        x = max(a[0], b[0]) if front else min(a[0], b[0])
        hx = 0.12
        m.add(role, _chamfered_box((x - np.sign(x) * hx, 0, (z0 + z1) / 2), (hx, hy, (z1 - z0) / 2), 0.02))


def _grille(m: Model, body: _Prism, z0: float, z1: float, half_y: float, role: Role = "print_dark") -> None:
    """A grille on the nose between the headlights."""
    a, b = _end_face(m, body, z0, z1, True, 0.01)
    pts = [(p[0] - dx, y, p[1]) for p in (a, b) for y in (-half_y, half_y) for dx in (0.0, 0.08)]
    m.add(role, _hull(pts))


def _seams(m: Model, body: _Prism, xs, z0: float, z1: float, role: Role = "print_dark", w: float = 0.014) -> None:
    """Door shut lines: thin dark strips on both sides of the body."""
    for x in xs:
        for sign in (1, -1):
            m.add(role, body.side_panel([(x - w / 2, z0), (x + w / 2, z0), (x + w / 2, z1), (x - w / 2, z1)], sign, 0.008))


def _handles(m: Model, body: _Prism, xs, z: float) -> None:
    for x in xs:
        for sign in (1, -1):
            m.add("trim", body.side_panel([(x - 0.12, z - 0.018), (x + 0.05, z - 0.018), (x + 0.05, z + 0.018),
                                           (x - 0.12, z + 0.018)], sign, 0.016))


def _side_glass(m: Model, cabin: _Prism, polys) -> None:
    for p in polys:
        for sign in (1, -1):
            m.add("glass", cabin.side_panel(p, sign))


def _mirrors(m: Model, x: float, z: float, y_root: float, y_tip: float) -> None:
    """Door mirrors: a small wedge on a stalk, body-coloured."""
    for sign in (1, -1):
        pts = [(x + dx, sign * y, z + dz) for y in (y_root, y_tip) for dx, dz in
               ((0.0, 0.0), (-0.12, 0.0), (-0.12, 0.13), (0.0, 0.11))]
        m.add("body", _hull(pts))


# --- vehicles ---------------------------------------------------------------------------------------


@dataclass
class _CarSpec:
    """The numbers that make a sedan, an SUV or a sports car (see :func:`_car`)."""

    name: str
    length: float
    width: float
    height: float
    wheel_x: tuple[float, float]  # front, rear axle
    wheel_r: float
    tyre_w: float
    arch_r: float
    z_sill: float  # lowest edge of the body between the wheels
    body_top: list[tuple[float, float]]  # profile from the front bottom corner over the top to the rear bottom
    cabin: list[tuple[float, float]]  # greenhouse: rear foot, front foot, windscreen top, roof..., rear window top
    cabin_hw: float  # half width of the greenhouse at its foot
    cabin_taper: float
    belt: float  # belt line: the body's top under the side windows
    pillars: tuple[tuple[float, float], ...]  # (x, width) between the side windows
    head: tuple[float, float]  # z range of the headlights
    tail: tuple[float, float]
    seams: tuple[float, ...]  # x of the door shut lines
    handles: tuple[float, ...]
    mirror: tuple[float, float]  # x, z
    bumper: tuple[float, float]  # z range of the bumper strips
    grille: tuple[float, float, float]  # z0, z1, half width
    body_taper: float = 0.06
    chamfer: float = 0.05
    rim_frac: float = 0.62


def _car(s: _CarSpec) -> tuple[Model, _Prism, _Prism]:
    """A car body with wheel arches, a tapering greenhouse with glass, wheels, lights, mirrors and seams."""
    m = Model(s.name, length=s.length, width=s.width, height=s.height)
    hw = s.width / 2
    xf, xr = s.wheel_x
    cz = s.wheel_r
    x_end = s.body_top[-1][0]
    profile = [(x_end + 0.06, s.z_sill), *_arch(xr, cz, s.arch_r, s.z_sill), *_arch(xf, cz, s.arch_r, s.z_sill), *s.body_top]
    body = _Prism(np.array(profile), -hw + 0.01, hw - 0.01, s.chamfer, s.body_taper)
    m.add("body", body.mesh())
    cabin = _Prism(np.array(s.cabin), -s.cabin_hw, s.cabin_hw, s.chamfer, s.cabin_taper)
    m.add("body", cabin.mesh())
    # the cabin profile runs rear foot -> front foot -> windscreen -> roof -> rear window
    n = len(cabin.profile)
    for p in cabin.band_panel(1, 0.02, 0.95, 0.05) + cabin.band_panel(n - 1, 0.06, 0.96, 0.07):
        m.add("glass", p)
    _side_glass(m, cabin, cabin.windows(0.055, s.belt + 0.03, cuts=s.pillars))
    _liners(m, (xf, xr), cz, s.arch_r, s.z_sill, hw - 0.12)
    _wheels(m, (xf, xr), s.wheel_r, s.tyre_w, hw - 0.035, s.rim_frac)
    _lamps(m, "head", body, *s.head, hw * 0.45, hw - 0.1, 0.16, wrap=0.09)
    _lamps(m, "tail", body, *s.tail, hw * 0.5, hw - 0.08, 0.12, wrap=0.07)
    _bumpers(m, body, *s.bumper)
    _grille(m, body, *s.grille)
    _seams(m, body, s.seams, s.z_sill + 0.05, s.belt - 0.02)
    _handles(m, body, s.handles, s.belt - 0.1)
    _mirrors(m, s.mirror[0], s.mirror[1], s.cabin_hw - 0.1, hw - 0.005)
    return m, body, cabin


def sedan() -> Model:
    m, _, _ = _car(_CarSpec(
        "sedan", 4.6, 1.8, 1.45, wheel_x=(1.36, -1.34), wheel_r=0.31, tyre_w=0.2, arch_r=0.37, z_sill=0.2,
        body_top=[(2.2, 0.2), (2.28, 0.28), (2.29, 0.55), (2.25, 0.66), (2.06, 0.75), (1.4, 0.81), (0.9, 0.86),
                  (-1.35, 0.9), (-1.92, 0.92), (-2.19, 0.9), (-2.27, 0.78), (-2.29, 0.4), (-2.25, 0.26)],
        cabin=[(-1.62, 0.8), (1.02, 0.8), (0.07, 1.4), (-0.25, 1.445), (-0.7, 1.45), (-1.0, 1.42)],
        cabin_hw=0.78, cabin_taper=0.25, belt=0.88, pillars=((-0.3, 0.09),),
        head=(0.54, 0.65), tail=(0.79, 0.88), seams=(0.93, -0.3, -0.97), handles=(0.35, -0.72), mirror=(0.86, 0.9),
        bumper=(0.3, 0.38), grille=(0.4, 0.52, 0.36),
    ))
    return m


def suv() -> Model:
    s = _CarSpec(
        "suv", 4.8, 1.95, 1.8, wheel_x=(1.45, -1.4), wheel_r=0.37, tyre_w=0.24, arch_r=0.44, z_sill=0.34,
        body_top=[(2.3, 0.34), (2.37, 0.42), (2.39, 0.78), (2.35, 0.92), (2.2, 0.99), (1.5, 1.04), (1.05, 1.08),
                  (-2.2, 1.1), (-2.35, 1.06), (-2.39, 0.92), (-2.39, 0.46), (-2.35, 0.38)],
        cabin=[(-2.33, 1.02), (1.15, 1.02), (0.32, 1.74), (0.0, 1.78), (-1.95, 1.78), (-2.25, 1.72)],
        cabin_hw=0.88, cabin_taper=0.18, belt=1.08, pillars=((-0.45, 0.1), (-1.5, 0.14)),
        head=(0.8, 0.92), tail=(0.9, 1.04), seams=(1.0, -0.42, -1.0), handles=(0.42, -0.85), mirror=(0.98, 1.1),
        bumper=(0.4, 0.6), grille=(0.64, 0.9, 0.4), body_taper=0.05, chamfer=0.06,
    )
    m, _, _ = _car(s)
    # dark plastic flares round the arches and along the sills, roof rails
    hw = s.width / 2
    for x in s.wheel_x:
        flare = _arc_band(x, s.wheel_r, s.arch_r, s.arch_r + 0.07, s.z_sill)
        m.add("print_dark", _Prism(flare, -hw, hw).mesh())
    sill = np.array([(s.wheel_x[1] + s.arch_r, s.z_sill), (s.wheel_x[0] - s.arch_r, s.z_sill),
                     (s.wheel_x[0] - s.arch_r - 0.02, s.z_sill + 0.12), (s.wheel_x[1] + s.arch_r + 0.02, s.z_sill + 0.12)])
    m.add("print_dark", _Prism(sill, -hw, hw).mesh())
    for sign in (1, -1):
        m.add("print_dark", _chamfered_box((-0.95, sign * 0.6, 1.79), (0.85, 0.03, 0.01), 0.008))
    return m


def sports() -> Model:
    m, _, _ = _car(_CarSpec(
        "sports", 4.4, 1.9, 1.22, wheel_x=(1.38, -1.3), wheel_r=0.33, tyre_w=0.26, arch_r=0.38, z_sill=0.14,
        body_top=[(2.1, 0.14), (2.18, 0.2), (2.19, 0.35), (2.12, 0.48), (1.75, 0.63), (1.3, 0.76), (0.7, 0.8),
                  (-1.4, 0.84), (-1.95, 0.87), (-2.16, 0.82), (-2.19, 0.56), (-2.17, 0.22)],
        cabin=[(-2.0, 0.74), (0.82, 0.74), (-0.02, 1.18), (-0.35, 1.22), (-0.8, 1.21), (-1.2, 1.12)],
        cabin_hw=0.8, cabin_taper=0.35, belt=0.8, pillars=((-0.95, 0.1),),
        head=(0.38, 0.47), tail=(0.64, 0.78), seams=(0.72, -0.88), handles=(-0.6,), mirror=(0.65, 0.82),
        bumper=(0.15, 0.22), grille=(0.22, 0.34, 0.5), body_taper=0.08, chamfer=0.06, rim_frac=0.7,
    ))
    m.add("body", _chamfered_box((-2.05, 0, 0.9), (0.12, 0.8, 0.02), 0.01))  # spoiler lip
    return m


def pickup() -> Model:
    L, W, H = 5.4, 1.95, 1.95
    hw = W / 2
    m = Model("pickup", length=L, width=W, height=H)
    xf, xr, r, ar, zs = 1.75, -1.6, 0.4, 0.47, 0.42
    top = [(2.62, zs), (2.68, 0.5), (2.69, 0.95), (2.64, 1.1), (2.4, 1.17), (1.2, 1.23), (0.95, 1.25),
           (-0.62, 1.25), (-0.62, 0.93), (-2.69, 0.93), (-2.69, 0.5), (-2.65, zs + 0.02)]
    profile = [(-2.6, zs), *_arch(xr, r, ar, zs), *_arch(xf, r, ar, zs), *top]
    body = _Prism(np.array(profile), -hw + 0.01, hw - 0.01, 0.05, 0.03)
    m.add("body", body.mesh())
    cabin = _Prism(np.array([(-0.62, 1.18), (0.95, 1.18), (0.26, 1.9), (0.0, 1.95), (-0.5, 1.95), (-0.6, 1.9)]),
                   -0.88, 0.88, 0.05, 0.2)
    m.add("body", cabin.mesh())
    for p in cabin.band_panel(1, 0.08, 0.95, 0.05) + cabin.band_panel(5, 0.1, 0.75, 0.12):
        m.add("glass", p)
    _side_glass(m, cabin, cabin.windows(0.055, 1.28, cuts=((-0.02, 0.1),)))
    # open bed: side walls and a tailgate standing on the body's floor, a dark liner on the floor
    wall_y = float(body.side_y(0.93, 1))
    wall_profile = np.array([(-2.69, 0.9), (-0.64, 0.9), (-0.64, 1.25), (-2.69, 1.25)])
    for sign in (1, -1):
        y_in, y_out = sorted((sign * (wall_y - 0.07), sign * wall_y))
        wall = _Prism(wall_profile, y_in, y_out, 0.015)
        m.add("body", wall.mesh())
    m.add("body", _Prism(np.array([(-2.69, 0.9), (-2.61, 0.9), (-2.61, 1.24), (-2.69, 1.24)]),
                         -wall_y + 0.05, wall_y - 0.05, 0.015).mesh())
    m.add("print_dark", _chamfered_box((-1.63, 0, 0.935), (0.97, wall_y - 0.075, 0.01), 0.005))
    _liners(m, (xf, xr), r, ar, zs, hw - 0.12)
    _wheels(m, (xf, xr), r, 0.26, hw - 0.04, 0.6)
    _lamps(m, "head", body, 0.94, 1.06, hw * 0.5, hw - 0.1, 0.16, wrap=0.08)
    _lamps(m, "tail", wall, 0.96, 1.2, hw - 0.16, hw - 0.02, 0.08)
    _grille(m, body, 0.62, 0.92, 0.5, "trim")
    _bumpers(m, body, 0.46, 0.6, "trim")
    _seams(m, body, (0.92, -0.05, -0.6), zs + 0.05, 1.22)
    _handles(m, body, (0.4, -0.45), 1.12)
    _mirrors(m, 0.85, 1.24, 0.76, hw - 0.005)
    return m


def van() -> Model:
    L, W, H = 5.0, 2.0, 2.3
    hw = W / 2
    m = Model("van", length=L, width=W, height=H)
    xf, xr, r, ar, zs = 1.65, -1.55, 0.35, 0.42, 0.3
    top = [(2.4, zs), (2.47, 0.38), (2.49, 0.7), (2.45, 0.88), (2.22, 1.0), (1.85, 1.1), (1.7, 1.15),
           (-2.49, 1.15), (-2.49, 0.4), (-2.45, zs + 0.02)]
    profile = [(-2.39, zs), *_arch(xr, r, ar, zs), *_arch(xf, r, ar, zs), *top]
    body = _Prism(np.array(profile), -hw + 0.01, hw - 0.01, 0.06, 0.03)
    m.add("body", body.mesh())
    upper = _Prism(np.array([(-2.485, 1.1), (1.74, 1.1), (1.05, 2.2), (0.8, 2.285), (-2.36, 2.3), (-2.475, 2.25)]),
                   -0.97, 0.97, 0.08, 0.06)
    m.add("body", upper.mesh())
    # windscreen, split rear-door windows, cab / sliding-door / rear side windows
    for p in upper.band_panel(1, 0.06, 0.93, 0.06) + upper.band_panel(5, 0.2, 0.75, 0.1, halves=True, gap=0.1):
        m.add("glass", p)
    _side_glass(m, upper, upper.windows(0.06, 1.22, 1.85, cuts=((0.55, 0.14), (-0.6, 0.12))))
    _liners(m, (xf, xr), r, ar, zs, hw - 0.12)
    _wheels(m, (xf, xr), r, 0.22, hw - 0.04, 0.58)
    _lamps(m, "head", body, 0.72, 0.86, hw * 0.5, hw - 0.1, 0.15, wrap=0.08)
    _lamps(m, "tail", body, 0.55, 1.1, hw - 0.14, hw - 0.02, 0.06)
    _grille(m, body, 0.46, 0.68, 0.5)
    _bumpers(m, body, 0.32, 0.45)
    for x in (1.22, 0.55, -0.62):  # front doors and the sliding door: shut lines up into the upper box
        _seams(m, body, (x,), zs + 0.08, 1.13)
        _seams(m, upper, (x,), 1.12, 2.05)
    _handles(m, body, (0.75, -0.45), 1.02)
    _mirrors(m, 1.55, 1.2, 0.85, hw - 0.005)
    return m


def bus() -> Model:
    L, W, H = 11.0, 2.5, 3.1
    hw = W / 2
    m = Model("bus", length=L, width=W, height=H)
    xf, xr, r, ar, zs = 3.5, -2.9, 0.5, 0.58, 0.32
    top = [(5.43, zs), (5.485, 0.45), (5.485, 1.15), (5.405, 2.8), (5.31, 2.96), (5.1, 3.0), (-5.2, 3.0), (-5.405, 2.94),
           (-5.485, 2.75), (-5.485, 0.45), (-5.43, zs + 0.02)]
    profile = [(-5.39, zs), *_arch(xr, r, ar, zs), *_arch(xf, r, ar, zs), *top]
    body = _Prism(np.array(profile), -hw + 0.01, hw - 0.01, 0.1, 0.015)
    m.add("body", body.mesh())
    P = body.profile
    front = int(np.argmin(np.abs(P[:, 0] - 5.485) + np.abs(P[:, 1] - 1.15)))
    rear = int(np.argmin(np.abs(P[:, 0] + 5.485) + np.abs(P[:, 1] - 2.75)))
    for p in body.band_panel(front, 0.03, 0.94, 0.05, halves=True, gap=0.08) + body.band_panel(rear, 0.12, 0.45, 0.15):
        m.add("glass", p)
    # window band: panes between slim pillars; the door is on the right (-y) at the front
    edges = np.linspace(-5.05, 4.9, 9)
    for x0, x1 in zip(edges[:-1], edges[1:]):
        pane = [(x0 + 0.07, 1.78), (x1 - 0.07, 1.78), (x1 - 0.07, 2.68), (x0 + 0.07, 2.68)]
        for sign in (1, -1):
            if sign > 0 or x1 < 4.0:
                m.add("glass", body.side_panel(pane, sign))
    for x0, x1 in ((4.1, 4.53), (4.57, 5.0)):
        m.add("glass", body.side_panel([(x0, 0.55), (x1, 0.55), (x1, 2.7), (x0, 2.7)], -1))
    for sign in (1, -1):
        m.add("trim", body.side_panel([(-5.3, 1.0), (5.3, 1.0), (5.3, 1.1), (-5.3, 1.1)], sign, 0.01))
    m.add("body", _chamfered_box((-1.0, 0, 3.05), (1.4, 0.8, 0.05), 0.03))  # roof air conditioner
    _liners(m, (xf, xr), r, ar, zs, hw - 0.15)
    _wheels(m, (xf, xr), r, 0.3, hw - 0.04, 0.6)
    _lamps(m, "head", body, 0.55, 0.78, 0.65, hw - 0.08, 0.1, wrap=0.06)
    _lamps(m, "tail", body, 0.6, 1.05, hw - 0.22, hw - 0.05, 0.08)
    _bumpers(m, body, 0.34, 0.5)
    m.add("print_dark", _chamfered_box((5.42, 0, 2.86), (0.03, 0.9, 0.07), 0.01))  # destination sign
    _mirrors(m, 5.35, 2.3, 1.05, hw - 0.005)
    return m


def truck() -> Model:
    L, W, H = 8.5, 2.45, 3.6
    hw = W / 2
    m = Model("truck", length=L, width=W, height=H)
    r, ar, zs = 0.52, 0.6, 0.6
    xf, rear_axles = 3.2, (-2.35, -3.45)
    top = [(4.15, zs), (4.21, 0.72), (4.235, 1.3), (4.235, 1.95), (4.165, 2.85), (4.05, 3.02), (3.85, 3.08),
           (2.02, 3.08), (1.95, 2.98), (1.95, zs + 0.05)]
    cab = _Prism(np.array([(1.98, zs), *_arch(xf, r, ar, zs), *top]), -hw + 0.02, hw - 0.02, 0.09, 0.02)
    m.add("body", cab.mesh())
    ws = int(np.argmin(np.abs(cab.profile[:, 0] - 4.235) + np.abs(cab.profile[:, 1] - 1.95)))
    for p in cab.band_panel(ws, 0.04, 0.95, 0.06, halves=True, gap=0.06):
        m.add("glass", p)
    for sign in (1, -1):
        m.add("glass", cab.side_panel([(2.95, 1.95), (4.05, 1.95), (3.98, 2.78), (2.95, 2.78)], sign))
    _seams(m, cab, (2.85,), 0.75, 2.85)
    _handles(m, cab, (2.75,), 1.75)
    _grille(m, cab, 1.1, 1.8, 0.85)
    # cargo box, chassis, fuel tanks, rear under-run bar with the tail lights
    m.add("trim", _Prism(np.array([(-4.25, 1.1), (1.82, 1.1), (1.82, 3.6), (-4.25, 3.6)]), -hw, hw, 0.04).mesh())
    m.add("print_dark", _chamfered_box((-1.2, 0, 0.86), (3.0, 0.5, 0.2), 0.02))
    for sign in (1, -1):
        m.add("trim", _chamfered_box((0.9, sign * 0.82, 0.82), (0.55, 0.3, 0.2), 0.06))
    bar = _Prism(np.array([(-4.24, 0.66), (-4.08, 0.66), (-4.08, 0.9), (-4.24, 0.9)]), -hw + 0.06, hw - 0.06, 0.02)
    m.add("print_dark", bar.mesh())
    _liners(m, (xf,), r, ar, zs, hw - 0.15)
    _wheels(m, (xf, *rear_axles), r, 0.3, hw - 0.06, 0.58)
    _lamps(m, "head", cab, 0.85, 1.0, 0.65, hw - 0.1, 0.1, wrap=0.06)
    _lamps(m, "tail", bar, 0.72, 0.86, hw - 0.35, hw - 0.08, 0.05)
    m.add("print_dark", _chamfered_box((4.12, 0, 0.76), (0.12, hw - 0.03, 0.1), 0.03))  # front bumper
    _mirrors(m, 4.0, 2.2, 1.05, hw - 0.005)
    return m


# --- decoys -----------------------------------------------------------------------------------------

_SEDAN_SIDE = np.array([(-2.18, 0.2), (2.2, 0.2), (2.28, 0.28), (2.29, 0.55), (2.25, 0.66), (2.06, 0.75), (1.4, 0.81),
                        (0.9, 0.86), (-1.35, 0.9), (-1.92, 0.92), (-2.19, 0.9), (-2.27, 0.78), (-2.29, 0.4), (-2.25, 0.26)])
_SEDAN_CABIN = np.array([(-1.52, 0.88), (0.93, 0.88), (0.07, 1.4), (-0.25, 1.445), (-0.7, 1.45), (-1.0, 1.42)])


def cutout() -> Model:
    """A printed car side on a thin board cut to the car's outline, held up by two stakes.

    The board is thin along the model's y axis and its print is on the +y
    face, which faces the camera mast when the model stands on a road (see
    :mod:`scenes.world`). From afar it is a car: a body in car paint, dark
    windows and dark wheels standing on the road. Up close it is flat, has a
    light rim where the board shows round the print, printed hubcaps, no
    lights, and stakes behind it.
    """
    m = Model("cutout", length=4.68, width=0.1, height=1.56, is_decoy=True)
    front = -0.006  # the board's printed face; each printed layer stands 15 mm proud of the one below
    lift = np.array([0.0, 0.08])  # the printed tyres stand on the road
    wheels = ((1.36, 0.31), (-1.34, 0.31))

    def board(poly) -> None:
        m.add("board", _Prism(_inset(_ccw(np.asarray(poly) + lift), -0.03), -0.03, front, 0.006).mesh())

    def print_on(role: Role, poly, level: int) -> None:
        m.add(role, _Prism(np.asarray(poly) + lift, front, front + 0.015 * level).mesh())

    board(_SEDAN_SIDE)
    board(_SEDAN_CABIN)
    for x, z in wheels:
        board(_disc(x, z, 0.36))
    print_on("body", _SEDAN_SIDE, 1)
    print_on("body", _SEDAN_CABIN, 1)
    for w in _Prism(_SEDAN_CABIN, -0.8, 0.8).windows(0.06, 0.93, cuts=((-0.3, 0.09),)):
        print_on("print_dark", w, 2)
    for x, z in wheels:
        print_on("print_dark", _disc(x, z, 0.36), 2)  # arch shadow and tyre
        print_on("board", _disc(x, z, 0.19), 3)  # printed hubcap
    for x in (1.9, -1.9):
        m.add("stake", _chamfered_box((x, -0.04, 0.45), (0.04, 0.01, 0.45), 0.006))
    return m


def block() -> Model:
    """A car-sized painted shape: windows and wheels painted on flat sides, no arches, glass or lights.

    From afar its size, paint and dark patches are a car's, its outline (a
    box with a box cabin, black wheels with no hubcaps) less so; up close it
    is a matte box with bevelled edges and nothing standing proud of it.
    """
    m = Model("block", length=4.5, width=1.81, height=1.45, is_decoy=True)  # the paint stands 4 mm proud
    lower = _Prism(np.array([(-2.25, 0.0), (2.25, 0.0), (2.25, 0.9), (-2.25, 0.9)]), -0.9, 0.9, 0.06)
    upper = _Prism(np.array([(-1.5, 0.86), (0.9, 0.86), (0.9, 1.45), (-1.5, 1.45)]), -0.82, 0.82, 0.05, 0.08)
    m.add("body", lower.mesh())
    m.add("body", upper.mesh())
    for sign in (1, -1):
        for w in upper.windows(0.07, 0.95, 1.38, cuts=((-0.35, 0.1),)):
            m.add("print_dark", upper.side_panel(w, sign, out=0.004))
        for x in (1.45, -1.45):
            m.add("print_dark", lower.side_panel(_disc(x, 0.34, 0.34), sign, out=0.004))  # painted wheels
    return m


MODEL_BUILDERS = {
    "sedan": sedan,
    "suv": suv,
    "pickup": pickup,
    "van": van,
    "bus": bus,
    "truck": truck,
    "sports": sports,
    "cutout": cutout,
    "block": block,
}


def build_model(name: str) -> Model:
    """A named vehicle or decoy model.

    :param name: one of :data:`MODEL_BUILDERS`.
    :raises ValueError: for an unknown name.
    """
    try:
        return MODEL_BUILDERS[name]()
    except KeyError:
        raise ValueError(f"unknown model {name!r}; known: {', '.join(MODEL_BUILDERS)}") from None
