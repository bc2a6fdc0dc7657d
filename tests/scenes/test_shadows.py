"""Image-space ground shadows (pure numpy and OpenCV, no rendering)."""

import math

import numpy as np
import pytest

from scenes.atmosphere import lighting_for
from scenes.camera import PTZCamera, look_at_angles
from scenes.shadows import (
    apply_ground_shadows,
    box_shadow_polygons,
    ground_shade,
    clip_polygon_near,
    contact_shadow_mask,
    ground_shadow_mask,
    shadow_factor,
    model_to_world,
)
from scenes.spec import CameraSpec, WeatherSpec

SHAPE = (240, 320)


def box(center, half):
    c, h = np.asarray(center, float), np.asarray(half, float)
    return np.array([c + h * [sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])


def camera_at(target, zoom=2.0):
    cam = PTZCamera(CameraSpec(base_hfov_deg=60.0, width=320, height=240))
    pan, tilt = look_at_angles(cam.position(), target)
    cam.reset(pan, tilt, zoom)
    return cam


def polygon_area(p):
    x, y = p[:, 0], p[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _subpixel_grid(k):
    """Sample points (H*k, W*k, 2) at the centres of k x k sub-pixels."""
    h, w = SHAPE
    v, u = (np.mgrid[0 : h * k, 0 : w * k] + 0.5) / k
    return np.stack([u, v], axis=-1)


def _coverage(inside, k):
    h, w = SHAPE
    return inside.reshape(h, k, w, k).mean(axis=(1, 3))


def polygon_coverage(poly_uv, k=4):
    """Share of each pixel inside a convex image polygon, by sub-pixel sampling (no OpenCV)."""
    p = _subpixel_grid(k)
    centre = poly_uv.mean(axis=0)
    inside = np.ones(p.shape[:2], bool)
    for a, b in zip(poly_uv, np.roll(poly_uv, -1, axis=0)):
        n = np.array([b[1] - a[1], a[0] - b[0]])
        if np.dot(centre - a, n) < 0:
            n = -n
        inside &= (p - a) @ n >= 0
    return _coverage(inside, k)


def assert_close_coverage(mask, truth):
    edge = ((truth > 0) & (truth < 1)).sum()  # pixels the outline crosses
    assert truth.sum() > 150
    assert mask.sum() == pytest.approx(truth.sum(), rel=0.03)  # area for area
    assert np.abs(mask - truth).sum() < 0.25 * edge  # and in the same place, to a fraction of a pixel


def test_overhead_sun_shadow_is_the_footprint():
    cam = camera_at([40, 0, 0])
    b = box([40, 0, 2], [2, 1, 2])
    poly = box_shadow_polygons(b[None], [0, 0, -1])[0]
    assert poly[:, 0].min() == pytest.approx(38) and poly[:, 0].max() == pytest.approx(42)
    assert poly[:, 1].min() == pytest.approx(-1) and poly[:, 1].max() == pytest.approx(1)
    assert polygon_area(poly) == pytest.approx(8.0)
    mask = ground_shadow_mask(b[None], [0, 0, -1], cam, SHAPE, penumbra=False)
    base = b[b[:, 2] == 0][[0, 1, 3, 2]]  # the footprint in order around it
    assert_close_coverage(mask, polygon_coverage(cam.project(base)))
    assert mask.max() == pytest.approx(1.0)


def test_lower_sun_lengthens_the_shadow_away_from_the_sun():
    b = box([40, 0, 2], [1, 1, 2])
    sun = np.array([-1.0, 0.0, -1.0])  # light travels towards -x at 45 degrees
    poly = box_shadow_polygons(b[None], sun)[0]
    # the 4 m tall box throws a 4 m shadow along -x (the horizontal part of the light's travel)
    assert poly[:, 0].min() == pytest.approx(39 - 4)
    assert poly[:, 0].max() == pytest.approx(41)
    assert poly[:, 1].min() == pytest.approx(-1) and poly[:, 1].max() == pytest.approx(1)
    lower = box_shadow_polygons(b[None], [-2.0, 0.0, -1.0])[0]
    assert lower[:, 0].min() == pytest.approx(39 - 8)  # lower sun, longer shadow
    assert polygon_area(lower) > polygon_area(poly)
    cam = camera_at([38, 0, 0])
    high = ground_shadow_mask(b[None], [0, 0, -1], cam, SHAPE).sum()
    low = ground_shadow_mask(b[None], sun, cam, SHAPE).sum()
    assert low > 2 * high


def _ray_hits_box(origins, direction, lo, hi):
    """Slab test: does the ray from each origin along ``direction`` (t > 0) meet the box?"""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - origins) / direction
        t2 = (hi - origins) / direction
    tmin = np.nanmax(np.minimum(t1, t2), axis=1)
    tmax = np.nanmin(np.maximum(t1, t2), axis=1)
    return (tmax >= np.maximum(tmin, 0)) & (tmax > 0)


@pytest.mark.parametrize("sun", [(0.3, -0.4, -0.8), (-0.9, 0.5, -0.35), (0.0, 0.0, -1.0)])
def test_mask_matches_a_per_pixel_ray_test(sun):
    """A ground point is in shadow iff the ray from it towards the sun meets the box."""
    cam = camera_at([80, 10, 0], zoom=3.0)
    lo, hi = np.array([77.0, 8.0, 0.0]), np.array([83.0, 12.0, 6.0])
    b = box((lo + hi) / 2, (hi - lo) / 2)
    mask = ground_shadow_mask(b[None], sun, cam, SHAPE, penumbra=False)
    # back-project sub-pixel centres onto z = 0 (camera axes from the pan/tilt)
    from scipy.spatial.transform import Rotation

    k = 4
    h, w = SHAPE
    fx = (w / 2) / math.tan(cam.hfov_rad() / 2)
    fy = (h / 2) / math.tan(cam.vfov_rad() / 2)
    uv = _subpixel_grid(k).reshape(-1, 2)
    rays_cam = np.stack([np.ones(len(uv)), (w / 2 - uv[:, 0]) / fx, (h / 2 - uv[:, 1]) / fy], axis=-1)
    rot = Rotation.from_euler("ZY", [cam.state.pan_deg, -cam.state.tilt_deg], degrees=True).as_matrix()
    rays = rays_cam @ rot.T
    eye = cam.position()
    t = -eye[2] / rays[:, 2]
    ground = eye + t[:, None] * rays
    towards_sun = -np.asarray(sun) / np.linalg.norm(sun)
    hit = _ray_hits_box(ground, towards_sun, lo, hi) & (t > 0)
    assert_close_coverage(mask, _coverage(hit.reshape(h * k, w * k), k))


def test_sphere_shadow_is_an_ellipse():
    cam = camera_at([40, 0, 0], zoom=1.0)
    sphere = np.array([[40.0, 0.0, 5.0, 2.0]])
    over = ground_shadow_mask(np.zeros((0, 8, 3)), [0, 0, -1], cam, SHAPE, spheres=sphere, penumbra=False)
    low = ground_shadow_mask(np.zeros((0, 8, 3)), [-1, 0, -1], cam, SHAPE, spheres=sphere, penumbra=False)
    assert over.sum() > 30 and low.sum() > 1.2 * over.sum()  # longer along the light's travel
    from scenes.shadows import _sphere_shadows

    ell = _sphere_shadows(sphere, np.array([-1.0, 0.0, -1.0]) / math.sqrt(2))[0]
    assert polygon_area(ell) == pytest.approx(math.pi * 2 * 2 * math.sqrt(2), rel=1e-6)
    assert ell[:, 0].mean() == pytest.approx(35.0)  # the centre, 5 m up, moves 5 m along -x
    assert ell[:, 1].max() - ell[:, 1].min() == pytest.approx(4.0, rel=0.02)  # r across the light


def test_hull_points_cast_the_same_shadow_as_the_box():
    from scenes.shadows import hull_vertices

    cam = camera_at([40, 0, 0], zoom=2.0)
    b = box([40, 0, 1], [2, 1, 1])
    sun = [0.4, 0.6, -0.7]
    cloud = np.random.default_rng(1).uniform(b.min(axis=0), b.max(axis=0), (200, 3))
    pts = hull_vertices(np.concatenate([b, cloud]))
    assert len(pts) == 8
    a = ground_shadow_mask(b[None], sun, cam, SHAPE)
    h = ground_shadow_mask(np.zeros((0, 8, 3)), sun, cam, SHAPE, hulls=[pts])
    assert np.abs(a - h).max() < 1e-6 and a.sum() > 100


def test_penumbra_softens_long_shadows_in_zoomed_views():
    b = box([150, 0, 25], [8, 8, 25])  # 50 m tall
    sun = np.array([0.5, 0.5, -0.7])
    poly = box_shadow_polygons(b[None], sun)[0]
    cam = camera_at([*poly.mean(axis=0), 0], zoom=8.0)
    sharp = ground_shadow_mask(b[None], sun, cam, SHAPE, penumbra=False)
    soft = ground_shadow_mask(b[None], sun, cam, SHAPE, penumbra=True)
    assert sharp.sum() > 1000
    partial = lambda m: ((m > 0.05) & (m < 0.95)).sum()
    assert partial(soft) > 3 * partial(sharp)
    assert soft.sum() == pytest.approx(sharp.sum(), rel=0.05)  # blurred, not grown
    wide = camera_at([*poly.mean(axis=0), 0], zoom=1.0)  # a pixel covers more than the penumbra
    assert np.array_equal(ground_shadow_mask(b[None], sun, wide, SHAPE, penumbra=True),
                          ground_shadow_mask(b[None], sun, wide, SHAPE, penumbra=False))


def test_floating_canopy_casts_only_its_projection():
    b = box([30, 0, 6], [2, 2, 2])  # 4-8 m above the ground
    poly = box_shadow_polygons(b[None], [-1.0, 0.0, -1.0])[0]
    assert poly[:, 0].min() == pytest.approx(28 - 8) and poly[:, 0].max() == pytest.approx(32 - 4)


def test_general_corner_order_falls_back_to_a_hull():
    b = box([40, 0, 2], [2, 1, 2])
    shuffled = b[np.random.default_rng(0).permutation(8)]
    a = box_shadow_polygons(b[None], [0.4, 0.2, -1])[0]
    c = box_shadow_polygons(shuffled[None], [0.4, 0.2, -1])[0]
    assert polygon_area(a) == pytest.approx(polygon_area(c))


def test_box_behind_the_camera_yields_nothing():
    cam = camera_at([40, 0, 0])
    behind = box([-30, 0, 5], [3, 3, 5])
    assert not np.any(ground_shadow_mask(behind[None], [0.2, 0.1, -1], cam, SHAPE))
    # a long shadow that starts behind the camera and reaches into the view is clipped, not lost
    long_one = box([-5, 0, 15], [2, 2, 15])
    m = ground_shadow_mask(long_one[None], [3.0, 0.0, -1.0], cam, SHAPE)
    assert np.isfinite(m).all() and m.max() <= 1.0
    assert m.sum() > 100


def test_occluders_out_of_view_are_culled():
    cam = camera_at([40, 0, 0], zoom=4.0)
    far_side = box([40, 200, 3], [3, 3, 3])
    assert not np.any(ground_shadow_mask(far_side[None], [0, 0, -1], cam, SHAPE))


def test_clip_keeps_a_polygon_in_front_and_cuts_a_straddling_one():
    front = np.array([[5.0, -1, -2], [6, 1, -2], [7, 0, -2]])
    assert np.array_equal(clip_polygon_near(front, 0.5), front)
    square = np.array([[-1.0, -1, -8], [3, -1, -8], [3, 1, -8], [-1, 1, -8]])
    cut = clip_polygon_near(square, 1.0)
    assert len(cut) == 4
    assert cut[:, 0].min() == pytest.approx(1.0)
    assert polygon_area(cut[:, :2]) == pytest.approx(2 * 2)
    assert len(clip_polygon_near(square - [10, 0, 0], 1.0)) == 0


def test_night_or_grazing_sun_gives_zeros():
    cam = camera_at([40, 0, 0])
    b = box([40, 0, 2], [2, 1, 2])[None]
    for sun in ([0.5, 0, 0.3], [1.0, 0.0, -0.02], [0, 0, 0]):
        assert not np.any(ground_shadow_mask(b, sun, cam, SHAPE))
    night = lighting_for(23.0, WeatherSpec())
    assert np.allclose(shadow_factor(night), 1.0)


def test_contact_shadow_under_a_vehicle():
    cam = camera_at([40, 0, 0], zoom=4.0)
    m = contact_shadow_mask(np.array([[40.0, 0.0, 0.3, 4.5, 1.8]]), cam, SHAPE)
    c = cam.project(np.array([[40.0, 0.0, 0.0]]))[0]
    assert m[int(c[1]), int(c[0])] > 0.95  # dark under the centre
    assert m.max() <= 1.0 and 0 < (m > 0.05).mean() < 0.2
    behind = contact_shadow_mask(np.array([[-40.0, 0.0, 0.0, 4.5, 1.8]]), cam, SHAPE)
    assert not behind.any()


def test_model_to_world():
    corners = np.array([[sx * 2, sy * 1, z] for sx in (-1, 1) for sy in (-1, 1) for z in (0.0, 1.5)])
    w = model_to_world(corners, (10.0, 5.0, math.pi / 2))
    assert w[:, 0].min() == pytest.approx(9) and w[:, 0].max() == pytest.approx(11)
    assert w[:, 1].min() == pytest.approx(3) and w[:, 1].max() == pytest.approx(7)


def test_apply_darkens_only_ground_pixels():
    light = lighting_for(12.0, WeatherSpec())
    rgb = np.full((*SHAPE, 3), 0.5, np.float32)
    ground = np.zeros(SHAPE, bool)
    ground[120:] = True
    sun = np.zeros(SHAPE, np.float32)
    sun[100:140, 100:200] = 1.0  # straddles the ground's edge
    contact = np.zeros(SHAPE, np.float32)
    contact[200:210, 10:20] = 1.0
    out = apply_ground_shadows(rgb, ground, sun, contact, light)
    assert out.dtype == np.float32 and out.shape == rgb.shape
    assert np.array_equal(out[~ground], rgb[~ground])  # off the ground: untouched
    shaded = out[130, 150]
    k = shadow_factor(light)
    assert np.allclose(shaded, 0.5 * k ** (1 / 2.2), atol=0.5 / 255)  # the ambient share, in linear light
    assert np.all(shaded < 0.5)
    assert shaded[2] / shaded[0] > 1.0  # shadows take the bluer ambient tint
    assert np.all(out[205, 15] < 0.5) and np.all(out[205, 15] > shaded)
    assert np.array_equal(out[230, 300], rgb[230, 300])  # ground in the sun
    assert np.array_equal(rgb, np.full_like(rgb, 0.5))  # the input stays untouched


def test_ground_shade_is_one_factor_for_composite_weather():
    light = lighting_for(15.0, WeatherSpec())
    ground = np.zeros(SHAPE, bool)
    ground[100:] = True
    sun = np.zeros(SHAPE, np.float32)
    assert ground_shade(ground, sun, None, light) is None  # nothing to do: composite skips it
    sun[50:150, 10:20] = 1.0
    f = ground_shade(ground, sun, None, light)
    assert f.shape == SHAPE and f.dtype == np.float32
    assert np.all(f[:100] == 1.0) and np.all(f[150:] == 1.0)
    k = shadow_factor(light) ** (1 / 2.2)
    assert k.min() - 0.01 < f[120, 15] < k.max() + 0.01
    tinted = ground_shade(ground, sun, None, light, tint=True)
    assert tinted.shape == (3, *SHAPE) and tinted[2, 120, 15] > tinted[0, 120, 15]


def test_contact_shadow_alone_under_overcast():
    light = lighting_for(12.0, WeatherSpec(cloudiness=100.0))
    rgb = np.full((*SHAPE, 3), 0.6, np.float32)
    ground = np.ones(SHAPE, bool)
    contact = np.zeros(SHAPE, np.float32)
    contact[10, 10] = 1.0
    out = apply_ground_shadows(rgb, ground, None, contact, light)
    # the overcast sun still lights a little; with no sun at all it is exactly 1 - 0.5 contact
    assert np.all(out[10, 10] < 0.6 * 0.5 ** (1 / 2.2) * 1.25)
    dark = lighting_for(23.0, WeatherSpec())
    out = apply_ground_shadows(rgb, ground, None, contact, dark)
    assert np.allclose(out[10, 10], 0.6 * 0.5 ** (1 / 2.2), atol=0.5 / 255)


def test_eighty_occluders_are_fast():
    import time

    rng = np.random.default_rng(0)
    occ = np.array([box([rng.uniform(20, 200), rng.uniform(-150, 150), h], [rng.uniform(1, 8), rng.uniform(1, 8), h])
                    for h in rng.uniform(1, 15, 80)])
    cam = PTZCamera(CameraSpec(base_hfov_deg=60.0, width=320, height=240))
    cam.reset(0.0, -5.0, 1.0)
    sun = lighting_for(15.0, WeatherSpec()).sun_dir
    ground_shadow_mask(occ, sun, cam, SHAPE)
    t = time.perf_counter()
    for _ in range(20):
        ground_shadow_mask(occ, sun, cam, SHAPE)
    per = (time.perf_counter() - t) / 20
    assert per < 0.01  # generous for loaded CI machines; ~1 ms on two idle cores
