"""Low-poly primitives merged into one triangle mesh per material, with world-scale UVs.

The static world has hundreds of boxes, cylinders and spheres. Drawn one
by one they cost lavapipe about 8 ms a frame in draw calls alone; merged
into one mesh per material they cost almost nothing.

Texture coordinates are in texture repeats at a fixed number of metres per
repeat (the material's *tile size*), so a texture keeps its scale whatever the
size of the box it is on:

* box sides: u runs left to right as seen from outside, v runs *down* from one
  repeat above the box's base (so an image's bottom row sits on the base: a facade
  image drawn with the ground at its bottom stands upright), both from the face's
  lower-left corner;
* box tops and bottoms: u along x, v along y from the box's (x, y) minimum corner,
  or swapped (``swap_top_uv``), e.g. for a road that runs along x;
* cylinders: u around (a whole number of repeats, so there is no seam), v down as on
  box sides; caps planar;
* spheres: u around and v from pole to pole, each a whole number of repeats close
  to the sphere's circumference and half-circumference in metres.

A negative tile size mirrors that axis, e.g. a kerb drawn at u = 0 for the other
side of the road.
"""

from __future__ import annotations

import numpy as np

__all__ = ["MeshBatch"]

_BOX_FACES = [  # normal, two in-plane axes
    ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
    ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
    ((0, 1, 0), (0, 0, 1), (1, 0, 0)),
    ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
    ((0, 0, 1), (1, 0, 0), (0, 1, 0)),
    ((0, 0, -1), (0, 1, 0), (1, 0, 0)),
]
_Z = np.array([0.0, 0.0, 1.0])


def _axis_uv(d: np.ndarray, tile: float) -> np.ndarray:
    """Distances ``d`` (metres, from the face's origin) to repeats; a negative tile mirrors."""
    return d / tile + (1.0 if tile < 0 else 0.0)


def _face_uv(vs: np.ndarray, n: np.ndarray, lo: np.ndarray, tile, offset, swap: bool) -> np.ndarray:
    """UVs of one box face's vertices (see the module docstring for the conventions)."""
    tu, tv = tile
    if abs(n[2]) > 0.5:  # top or bottom
        du, dv = vs[:, 0] - lo[0], vs[:, 1] - lo[1]
        if swap:
            du, dv = dv, du
        return np.stack([_axis_uv(du, tu) + offset[0], _axis_uv(dv, tv) + offset[1]], 1)
    right = np.cross(-n, _Z)  # to the viewer's right when looking at the face from outside
    du = vs @ right - (vs @ right).min()
    dz = vs[:, 2] - lo[2]
    return np.stack([_axis_uv(du, tu) + offset[0], offset[1] - _axis_uv(dz, tv)], 1)


def _box(center, half, tile=(1.0, 1.0), top_tile=None, offset=(0.0, 0.0), swap_top=False, bottom=True):
    """Box faces as ``{"side": ..., "top": ...}``, each (vertices, normals, uvs, triangles) or None."""
    lo = center - half
    out = {"side": ([], [], [], []), "top": ([], [], [], [])}
    for n, a, b in _BOX_FACES:
        if n[2] < 0 and not bottom:
            continue
        n, a, b = np.array(n, float), np.array(a, float), np.array(b, float)
        part = "top" if n[2] > 0 else "side"
        vs = np.array([(n + sa * a + sb * b) * half + center for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1))])
        face_tile = top_tile if (part == "top" and top_tile is not None) else tile
        uv = _face_uv(vs, n, lo, face_tile, offset, swap_top)
        pv, pn, pu, pt = out[part]
        base = sum(len(v) for v in pv)
        pv.append(vs)
        pn.append(np.repeat(n[None], 4, 0))
        pu.append(uv)
        pt.append(np.array([(base, base + 1, base + 2), (base, base + 2, base + 3)]))
    return {k: tuple(np.concatenate(x) for x in parts) if parts[0] else None for k, parts in out.items()}


def _vertical_cylinder(center, radius, half_height, tile=(1.0, 1.0), sides=8, caps=(True, True)):
    ang = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    ring = np.stack([np.cos(ang), np.sin(ang), np.zeros(sides)], 1)
    tu, tv = tile
    reps = max(1, round(2 * np.pi * radius / abs(tu)))  # whole repeats around: no seam
    vs, ns, uvs, ts = [], [], [], []
    for i in range(sides):  # side quads, smooth normals
        j = (i + 1) % sides
        base = len(vs)
        for k, kk, z in ((i, i, -1), (j, i + 1, -1), (j, i + 1, 1), (i, i, 1)):
            vs.append(center + ring[k] * radius + np.array([0, 0, z * half_height]))
            ns.append(ring[k])
            uvs.append((kk / sides * reps, -(z + 1) * half_height / tv))
        ts += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    for z, keep in zip((-1, 1), caps):  # caps, planar
        if not keep:
            continue
        base = len(vs)
        vs.append(center + np.array([0, 0, z * half_height]))
        ns.append((0, 0, z))
        uvs.append((radius / tu, radius / tv))
        for k in range(sides):
            vs.append(center + ring[k] * radius + np.array([0, 0, z * half_height]))
            ns.append((0, 0, z))
            uvs.append(((1 + ring[k][0]) * radius / tu, (1 + ring[k][1]) * radius / tv))
        for k in range(sides):
            a, b = base + 1 + k, base + 1 + (k + 1) % sides
            ts.append((base, a, b) if z > 0 else (base, b, a))
    return np.array(vs, float), np.array(ns, float), np.array(uvs, float), np.array(ts)


def _sphere(center, radius, tile=(1.0, 1.0), rings=5, sectors=8):
    tu, tv = tile
    ru = max(1, round(2 * np.pi * radius / abs(tu)))  # whole repeats: no seam where u wraps
    rv = max(1, round(np.pi * radius / abs(tv)))
    vs, ns, uvs = [], [], []
    for i in range(rings + 1):
        phi = np.pi * i / rings
        for j in range(sectors + 1):
            th = 2 * np.pi * j / sectors
            n = np.array([np.sin(phi) * np.cos(th), np.sin(phi) * np.sin(th), np.cos(phi)])
            vs.append(center + radius * n)
            ns.append(n)
            uvs.append((j / sectors * ru, i / rings * rv))
    ts = []
    for i in range(rings):
        for j in range(sectors):
            a = i * (sectors + 1) + j
            b = a + sectors + 1
            if i > 0:  # at the poles one of the two triangles has no area: every triangle costs
                ts.append((a, b, a + 1))
            if i < rings - 1:
                ts.append((a + 1, b, b + 1))
    return np.array(vs), np.array(ns), np.array(uvs, float), np.array(ts)


def _pair(t) -> tuple[float, float]:
    if np.ndim(t) == 0:
        return (float(t), float(t))
    tu, tv = t
    return (float(tu), float(tv))


class MeshBatch:
    """Collects primitives per material key, then builds one static entity.

    :param tile_m: material key -> metres one texture repeat covers, a number or
        (along u, along v); keys not listed use ``default_tile_m``.
    :param default_tile_m: tile size for keys without one (untextured materials).
    """

    def __init__(self, tile_m: dict | None = None, default_tile_m: float = 1.0):
        self._parts: dict[str, list] = {}
        self._tile = {k: _pair(v) for k, v in (tile_m or {}).items()}
        self._default = _pair(default_tile_m)

    def tile(self, key: str) -> tuple[float, float]:
        """Metres per texture repeat (u, v) for a material key."""
        return self._tile.get(key, self._default)

    def _add(self, key, mesh):
        self._parts.setdefault(key, []).append(mesh)

    def box(
        self,
        key: str,
        center,
        half,
        *,
        top_key: str | None = None,
        tile=None,
        top_tile=None,
        uv_offset=(0.0, 0.0),
        swap_top_uv: bool = False,
        bottom: bool = True,
    ) -> None:
        """An axis-aligned box.

        :param key: material of the sides (and the top unless ``top_key`` is given).
        :param center: box centre (x, y, z), metres.
        :param half: half extents, metres.
        :param top_key: material of the top face (a roof, say); defaults to ``key``.
        :param tile: metres per repeat for the sides, overriding the key's tile size.
        :param top_tile: metres per repeat for the top, overriding ``top_key``'s.
        :param uv_offset: (u, v) added to every UV, in repeats (e.g. a whole number of
            window bays so two buildings show different parts of a facade).
        :param swap_top_uv: run the top's u along y and v along x.
        :param bottom: include the bottom face (nothing standing on the ground needs it).
        """
        center, half = np.asarray(center, float), np.asarray(half, float)
        side_tile = _pair(tile) if tile is not None else self.tile(key)
        tk = top_key or key
        tt = _pair(top_tile) if top_tile is not None else (side_tile if tk == key and tile is not None else self.tile(tk))
        faces = _box(center, half, side_tile, tt, uv_offset, swap_top_uv, bottom)
        if faces["side"] is not None:
            self._add(key, faces["side"])
        if faces["top"] is not None:
            self._add(tk, faces["top"])

    def cylinder(
        self, key: str, center, radius: float, half_height: float, *, tile=None, sides: int = 8,
        bottom: bool = True, top: bool = True,
    ) -> None:
        """A vertical cylinder with caps.

        :param key: material key.
        :param center: centre (x, y, z), metres.
        :param radius: metres.
        :param half_height: metres.
        :param tile: metres per repeat (around, up), overriding the key's tile size.
        :param sides: facets around.
        :param bottom: include the bottom cap (nothing standing on the ground needs it).
        :param top: include the top cap.
        """
        t = _pair(tile) if tile is not None else self.tile(key)
        self._add(key, _vertical_cylinder(np.asarray(center, float), radius, half_height, t, sides, (bottom, top)))

    def sphere(self, key: str, center, radius: float, *, tile=None, rings: int = 5, sectors: int = 8) -> None:
        """A UV sphere.

        :param key: material key.
        :param center: centre (x, y, z), metres.
        :param radius: metres.
        :param tile: metres per repeat (around, pole to pole), overriding the key's tile size.
        :param rings: facets from pole to pole.
        :param sectors: facets around.
        """
        t = _pair(tile) if tile is not None else self.tile(key)
        self._add(key, _sphere(np.asarray(center, float), radius, t, rings, sectors))

    def arrays(self, key: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Merged (vertices, triangles, normals, uvs) of one material key, as SAPIEN takes them."""
        vs, ns, us, ts, off = [], [], [], [], 0
        for v, n, u, t in self._parts[key]:
            vs.append(v)
            ns.append(n)
            us.append(u)
            ts.append(t + off)
            off += len(v)
        return (
            np.concatenate(vs).astype(np.float32),
            np.concatenate(ts).astype(np.uint32),
            np.concatenate(ns).astype(np.float32),
            np.concatenate(us).astype(np.float32),
        )

    @property
    def keys(self) -> list[str]:
        """Material keys with at least one primitive."""
        return list(self._parts)

    def triangle_count(self) -> int:
        """Triangles over all materials."""
        return sum(len(t) for parts in self._parts.values() for *_, t in parts)

    def build(self, scene, materials: dict, name: str = "static_world", near=None, last: tuple = ()):
        """Add one entity holding a triangle mesh per material to ``scene``.

        :param near: a point (the camera): primitives and materials are drawn nearest first,
            so the depth test rejects what they hide before it is shaded (lavapipe shades
            every fragment that passes, and a lit fragment is most of a frame's cost).
        :param last: material keys drawn after all others (e.g. the ground under the roads).
        """
        import sapien

        keys = list(self._parts)
        if near is not None:
            p = np.asarray(near, float)
            dist = lambda part: float(np.linalg.norm(part[0].mean(axis=0) - p))
            for k in keys:
                self._parts[k].sort(key=dist)
            keys.sort(key=lambda k: np.median([dist(part) for part in self._parts[k]]))
        keys.sort(key=lambda k: k in last)
        body = sapien.render.RenderBodyComponent()
        for key in keys:
            v, t, n, uv = self.arrays(key)
            body.attach(sapien.render.RenderShapeTriangleMesh(v, t, n, uv, materials[key]))
        entity = sapien.Entity()
        entity.set_name(name)
        entity.add_component(body)
        scene.add_entity(entity)
        return entity
