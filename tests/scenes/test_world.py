import numpy as np
import pytest

from scenes.routes import route_for
from scenes.spec import DECOY_TYPES, VEHICLE_TYPES, DecoySpec, ScenarioSpec, WeatherSpec
from scenes.camera import look_at_angles


def centred(**kw):
    return ScenarioSpec(aim_offset_frac=0.0, **kw)


def test_same_seed_same_frame(world):
    spec = ScenarioSpec.with_weather("rain", seed=11, route="medium", hour=15.0)
    a = world.initialize(spec).rgb
    world.step(0)
    b = world.initialize(spec).rgb
    assert np.array_equal(a, b)
    other = world.initialize(spec.model_copy(update={"seed": 12})).rgb
    assert not np.array_equal(a, other)


def test_zoom_4x_grows_box_about_16_fold(world):
    areas = {}
    for z in (1.0, 4.0):
        f = world.initialize(centred(route="far", vehicle_type="suv", initial_zoom=z))
        x0, y0, x1, y1 = f.target.box
        areas[z] = (x1 - x0) * (y1 - y0)
    ratio = areas[4.0] / areas[1.0]
    assert 16 * 0.75 <= ratio <= 16 * 1.25, ratio


def test_night_darker_than_noon(world):
    noon = world.initialize(centred(hour=12.0)).rgb.mean()
    night = world.initialize(centred(hour=23.0)).rgb.mean()
    assert night < 0.5 * noon


def _contrast(frame, box):
    x0, y0, x1, y1 = (int(v) for v in box)
    patch = frame.rgb[y0:y1, x0:x1].astype(float).mean(axis=2)
    return patch.std()


def test_fog_lowers_far_contrast_more_than_near(world):
    ratios = {}
    for route, zoom in (("near", 1.0), ("far", 3.5)):  # similar pixel size, different distance
        clear = world.initialize(centred(route=route, initial_zoom=zoom, vehicle_color=(0.9, 0.9, 0.9)))
        fog = world.initialize(centred(route=route, initial_zoom=zoom, vehicle_color=(0.9, 0.9, 0.9),
                                       weather=WeatherSpec.preset("fog"), weather_name="fog"))
        ratios[route] = _contrast(fog, clear.target.box) / _contrast(clear, clear.target.box)
    assert ratios["far"] < ratios["near"] < 1.0, ratios


@pytest.mark.parametrize("name", VEHICLE_TYPES)
def test_every_vehicle_type_has_a_box(world, name):
    f = world.initialize(centred(route="near", vehicle_type=name, initial_zoom=1.0))
    t = f.target
    assert t is not None and t.cls == "vehicle" and t.name == name
    assert t.box[2] > t.box[0] and t.box[3] > t.box[1] and t.pixels > 50
    assert t.visible_fraction > 0.9  # in full view: its silhouette, not its convex outline, is the whole


@pytest.mark.parametrize("kind", DECOY_TYPES)
def test_every_decoy_has_a_box(world, kind):
    spec = ScenarioSpec(route="near", along_m=80.0, decoys=[DecoySpec(kind=kind, route="near", along_m=0.0)])
    pan, tilt = look_at_angles(world.ptz.position(), [41.8, 0.0, 0.9])
    f = world.initialize(spec.model_copy(update={"initial_pan_deg": pan, "initial_tilt_deg": tilt, "initial_zoom": 3.0}))
    decoys = [o for o in f.objects if o.cls == "decoy"]
    assert len(decoys) == 1 and decoys[0].name == kind and decoys[0].pixels > 50


def test_visible_fraction_counts_the_frame_edge(world):
    spec = centred(route="near", vehicle_type="sedan", initial_zoom=2.0)
    t = world.initialize(spec).target
    assert t.visible_fraction > 0.9
    pan, tilt = look_at_angles(world.ptz.position(), [*route_for(spec).pose(0.0)[:2], 0.8])
    half_fov = np.degrees(world.ptz.hfov_rad()) / 2
    cut = world.initialize(spec.model_copy(update={"initial_pan_deg": pan + half_fov, "initial_tilt_deg": tilt})).target
    assert 0.3 < cut.visible_fraction < 0.7, cut.visible_fraction  # about half of it past the edge


def test_visible_fraction_counts_what_a_tree_hides(world):
    """A car on the far road seen past the rim of a tree's canopy: in the frame, but partly hidden."""
    eye = world.ptz.position()
    hidden = []
    for along in np.arange(-150.0, 150.0, 1.0):
        spec = centred(route="far", along_m=float(along), initial_zoom=2.0)
        x, y, _ = route_for(spec).pose(0.0)
        sight = np.array([x, y, 0.8]) - eye
        length = np.linalg.norm(sight)
        for cx, cy, cz, r in world._static.canopies:
            t = (np.array([cx, cy, cz]) - eye) @ sight / length
            miss = np.linalg.norm(eye + t * sight / length - [cx, cy, cz])
            if 0 < t < length - 5 and 0.6 * r < miss < 0.9 * r:  # the line of sight grazes the canopy
                hidden.append(spec)
    seen = [world.initialize(spec).target for spec in hidden[:6]]
    partly = [t for t in seen if t is not None and 0.02 < t.visible_fraction < 0.8]
    assert partly, [None if t is None else t.visible_fraction for t in seen]
    for t in partly:  # the frame edge cuts nothing: what is missing, the tree hides
        assert 0 < t.box[0] and t.box[2] < world.ptz.spec.width and 0 < t.box[1] and t.box[3] < world.ptz.spec.height


def test_side_fill_of_a_box_and_a_pickup():
    from scenes.vehicles import build_model
    from scenes.world import side_fill

    square = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 1], [0, 0, 1]], float)
    box = {"side": (square, None, None, np.array([[0, 1, 2], [0, 2, 3]]))}
    assert side_fill(box) == pytest.approx(1.0, abs=0.03)
    # a pickup's open bed leaves a notch in its outline
    assert 0.6 < side_fill(build_model("pickup").meshes()) < side_fill(build_model("van").meshes()) < 1.0


def test_vehicles_move_in_simulated_time(world):
    spec = centred(route="drive", speed_level=7)
    world.initialize(spec)
    y0 = world._active[0][0].pose_xyyaw[1]
    dt = sum(world.step(6) for _ in range(3))
    y1 = world._active[0][0].pose_xyyaw[1]
    assert dt == pytest.approx(3 * spec.camera.t_base_s)  # 3 stays of T_base / 1 at zoom 1
    assert y1 - y0 == pytest.approx(12.5 * dt)


def test_time_flow_runs_into_night(world):
    spec = centred(hour=17.5, time_flow=3600.0)  # an hour of sky per simulated second
    first = world.initialize(spec).rgb.mean()
    for _ in range(8):
        world.step(6)
    assert world.hour == pytest.approx(17.5 + 8 * spec.camera.t_base_s)
    assert world.render().rgb.mean() < first


def test_waypoint_route_follows_points():
    spec = ScenarioSpec(route="waypoints", waypoints=[(50.0, -10.0), (50.0, 10.0)], waypoint_speed_mps=4.0)
    r = route_for(spec)
    assert r.pose(0.0)[:2] == (50.0, -10.0)
    assert r.pose(2.5)[:2] == pytest.approx((50.0, 0.0))
    assert r.pose(100.0)[:2] == pytest.approx((50.0, 10.0))


def test_quality_high_uses_a_shadow_map_and_agrees_with_fast(world):
    """``fast`` draws sun shadows in image space, ``high`` has the renderer's shadow map: similar frames."""
    from scenes.world import World, render_device_summary

    with pytest.raises(ValueError, match="quality"):
        World(quality="ultra")
    spec = centred(route="near", hour=15.0, vehicle_type="suv")
    high = World(quality="high").build()
    try:
        a = world.initialize(spec).rgb.astype(float)
        b = high.initialize(spec).rgb.astype(float)
    finally:
        high.close()
    # auto: the cheap shadows on lavapipe, the shadow map on a GPU
    assert world.quality == ("fast" if "llvmpipe" in render_device_summary().lower() else "high")
    assert abs(a.mean() - b.mean()) < 4.0 and np.abs(a - b).mean() < 12.0
