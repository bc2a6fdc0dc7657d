import math

import pytest
from pydantic import ValidationError

from scenes.camera import PTZCamera, PTZCommand
from scenes.spec import CameraSpec, ScenarioSpec, WeatherSpec, random_scenario
import numpy as np


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"hour": 25}, "hour"),
        ({"speed_level": 8}, "speed_level"),
        ({"vehicle_type": "tank"}, "vehicle_type"),
        ({"camera": {"zoom_min": 1.0, "zoom_max": 1.0}}, "zoom range"),
        ({"camera": {"zoom_min": 0.0}}, "zoom_min"),
        ({"route": "waypoints"}, "waypoints"),
        ({"vehicle_color": (2.0, 0.0, 0.0)}, "vehicle_color"),
        ({"colour": (1, 1, 1)}, "colour"),
    ],
)
def test_invalid_specs_name_the_field(kwargs, field):
    with pytest.raises(ValidationError) as e:
        ScenarioSpec(**kwargs)
    assert field in str(e.value)


def test_unknown_weather_preset_suggests():
    with pytest.raises(ValueError, match="did you mean 'fog'"):
        WeatherSpec.preset("fgo")


def test_spec_roundtrips_through_json():
    spec = random_scenario(np.random.default_rng(3), decoy_prob=1.0)
    assert ScenarioSpec.model_validate_json(spec.model_dump_json()) == spec


def test_random_scenario_is_seeded():
    a = random_scenario(np.random.default_rng(7))
    b = random_scenario(np.random.default_rng(7))
    c = random_scenario(np.random.default_rng(8))
    assert a == b and a != c


def test_action_duration_and_limits():
    cam = PTZCamera(CameraSpec(t_base_s=2.0, pan_speed_dps=10.0, pan_limits_deg=(-20.0, 20.0)))
    cam.reset(0.0, 0.0, 4.0)
    assert cam.action_duration() == pytest.approx(0.5)
    cam.apply(PTZCommand.LEFT, cam.action_duration())
    assert cam.state.pan_deg == pytest.approx(5.0)
    for _ in range(20):
        cam.apply(PTZCommand.RIGHT, 1.0)
    assert cam.state.pan_deg == pytest.approx(-20.0)
    for _ in range(100):
        cam.apply(PTZCommand.ZOOM_IN, 1.0)
    assert cam.state.zoom == cam.spec.zoom_max


def test_field_of_view_shrinks_with_zoom():
    cam = PTZCamera(CameraSpec(base_hfov_deg=60.0))
    cam.reset(0, 0, 1.0)
    f1 = cam.hfov_rad()
    cam.reset(0, 0, 4.0)
    assert np.tan(cam.hfov_rad() / 2) == pytest.approx(np.tan(f1 / 2) / 4)
    assert math.radians(cam.spec.hfov_deg(4.0)) == pytest.approx(cam.hfov_rad())
    assert cam.spec.hfov_deg() == pytest.approx(60.0)


def test_one_action_moves_the_view_by_the_same_fraction_at_every_zoom():
    """T_action = T_base / Z: a pan or tilt step is a fixed share of the frame, at most a quarter of it."""
    cam = CameraSpec()
    fx, fy = cam.step_fractions()
    assert 0.05 <= fx <= 0.25 and 0.05 <= fy <= 0.25
    for zoom in (1.0, 2.5, 8.0):
        ptz = PTZCamera(cam)
        ptz.reset(0.0, -10.0, zoom)
        hfov, vfov = math.degrees(ptz.hfov_rad()), math.degrees(ptz.vfov_rad())
        ptz.apply(PTZCommand.LEFT, ptz.action_duration())
        ptz.apply(PTZCommand.UP, ptz.action_duration())
        assert ptz.state.pan_deg / hfov == pytest.approx(fx, rel=0.02)
        assert (ptz.state.tilt_deg + 10.0) / vfov == pytest.approx(fy, rel=0.02)


def test_zoom_area_factor_matches_one_zoom_in():
    cam = CameraSpec()
    for zoom in (1.0, 2.0, 4.0, 9.9):
        ptz = PTZCamera(cam)
        ptz.reset(0.0, 0.0, zoom)
        ptz.apply(PTZCommand.ZOOM_IN, ptz.action_duration())
        assert cam.zoom_area_factor(zoom) == pytest.approx((ptz.state.zoom / zoom) ** 2)
    assert cam.zoom_area_factor(1.0) > cam.zoom_area_factor(4.0) > 1.0


def test_car_paint_is_one_of_the_car_colours():
    from scenes.spec import CAR_PAINTS, car_paint

    rng = np.random.default_rng(0)
    colours = [np.array(car_paint(rng)) for _ in range(200)]
    nearest = [min(range(len(CAR_PAINTS)), key=lambda i: np.abs(c - CAR_PAINTS[i]).max()) for c in colours]
    assert all(np.abs(c - CAR_PAINTS[i]).max() < 0.2 for c, i in zip(colours, nearest))
    assert len(set(nearest)) == len(CAR_PAINTS)  # every colour comes up
