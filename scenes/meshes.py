"""Low-poly primitives merged into one triangle mesh per material.

The static world has hundreds of boxes, cylinders and spheres. Drawn one
by one they cost lavapipe about 8 ms a frame in draw calls alone; merged
into one mesh per material they cost almost nothing.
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


def _box(center, half):
    vs, ns, ts = [], [], []
    for n, a, b in _BOX_FACES:
        n, a, b = np.array(n, float), np.array(a, float), np.array(b, float)
        base = len(vs)
        for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            vs.append((n + sa * a + sb * b) * half + center)
            ns.append(n)
        ts += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    return np.array(vs), np.array(ns), np.array(ts)


def _vertical_cylinder(center, radius, half_height, sides=8):
    ang = np.linspace(0, 2 * np.pi, sides, endpoint=False)
    ring = np.stack([np.cos(ang), np.sin(ang), np.zeros(sides)], 1)
    vs, ns, ts = [], [], []
    for i in range(sides):  # side quads, smooth normals
        j = (i + 1) % sides
        base = len(vs)
        for k, z in ((i, -1), (j, -1), (j, 1), (i, 1)):
            vs.append(center + ring[k] * radius + np.array([0, 0, z * half_height]))
            ns.append(ring[k])
        ts += [(base, base + 1, base + 2), (base, base + 2, base + 3)]
    for z in (-1, 1):  # caps
        base = len(vs)
        vs.append(center + np.array([0, 0, z * half_height]))
        ns.append((0, 0, z))
        for k in range(sides):
            vs.append(center + ring[k] * radius + np.array([0, 0, z * half_height]))
            ns.append((0, 0, z))
        for k in range(sides):
            a, b = base + 1 + k, base + 1 + (k + 1) % sides
            ts.append((base, a, b) if z > 0 else (base, b, a))
    return np.array(vs, float), np.array(ns, float), np.array(ts)


def _sphere(center, radius, rings=5, sectors=8):
    vs, ns = [], []
    for i in range(rings + 1):
        phi = np.pi * i / rings
        for j in range(sectors + 1):
            th = 2 * np.pi * j / sectors
            n = np.array([np.sin(phi) * np.cos(th), np.sin(phi) * np.sin(th), np.cos(phi)])
            vs.append(center + radius * n)
            ns.append(n)
    ts = []
    for i in range(rings):
        for j in range(sectors):
            a = i * (sectors + 1) + j
            b = a + sectors + 1
            ts += [(a, b, a + 1), (a + 1, b, b + 1)]
    return np.array(vs), np.array(ns), np.array(ts)


class MeshBatch:
    """Collects primitives per material key, then builds one static entity."""

    def __init__(self):
        self._parts: dict[str, list] = {}

    def _add(self, key, mesh):
        self._parts.setdefault(key, []).append(mesh)

    def box(self, key: str, center, half) -> None:
        self._add(key, _box(np.asarray(center, float), np.asarray(half, float)))

    def cylinder(self, key: str, center, radius: float, half_height: float) -> None:
        self._add(key, _vertical_cylinder(np.asarray(center, float), radius, half_height))

    def sphere(self, key: str, center, radius: float) -> None:
        self._add(key, _sphere(np.asarray(center, float), radius))

    def build(self, scene, materials: dict, name: str = "static_world"):
        """Add one entity holding a triangle mesh per material to ``scene``."""
        import sapien

        body = sapien.render.RenderBodyComponent()
        for key, meshes in self._parts.items():
            vs, ns, ts, off = [], [], [], 0
            for v, n, t in meshes:
                vs.append(v)
                ns.append(n)
                ts.append(t + off)
                off += len(v)
            v = np.concatenate(vs).astype(np.float32)
            shape = sapien.render.RenderShapeTriangleMesh(
                v,
                np.concatenate(ts).astype(np.uint32),
                np.concatenate(ns).astype(np.float32),
                np.zeros((len(v), 2), np.float32),
                materials[key],
            )
            body.attach(shape)
        entity = sapien.Entity()
        entity.set_name(name)
        entity.add_component(body)
        scene.add_entity(entity)
        return entity
