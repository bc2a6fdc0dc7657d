import numpy as np
import pytest

from harness.policies import PolicyError, RandomPolicy, ServoPolicy, StaticPolicy, make_policy
from scenes.camera import PTZCommand
from scenes.spec import CameraSpec


def test_servo_centres_then_zooms():
    p = ServoPolicy()
    assert p.act(np.array([0.5, 0.1, 0.2]), {}) == PTZCommand.RIGHT
    assert p.act(np.array([-0.5, 0.1, 0.2]), {}) == PTZCommand.LEFT
    assert p.act(np.array([0.0, -0.4, 0.2]), {}) == PTZCommand.UP
    assert p.act(np.array([0.0, 0.4, 0.2]), {}) == PTZCommand.DOWN
    assert p.act(np.array([0.0, 0.0, 0.2]), {}) == PTZCommand.ZOOM_IN
    assert p.act(np.array([0.0, 0.0, 1.0]), {"zoom": 2.0}) == PTZCommand.STAY
    assert p.act(np.array([0.0, 0.0, 5.0]), {"zoom": 3.0}) == PTZCommand.ZOOM_OUT
    assert p.act(np.array([0.0, 0.0, 5.0]), {"zoom": 1.0}) == PTZCommand.STAY  # already at the widest
    assert p.act(np.zeros(3), {}) == PTZCommand.ZOOM_OUT


def test_servo_dead_zone_follows_the_camera_step():
    """Centred to within half a step, the servo holds; a camera with bigger steps gets a wider dead zone."""
    cam = CameraSpec()
    step_x = 2 * cam.step_fractions()[0]  # one pan action in s_x units
    p = ServoPolicy(cam)
    assert p.act(np.array([0.5 * step_x, 0.0, 1.0]), {"zoom": 2.0}) == PTZCommand.STAY
    # after one corrective step a target just outside the dead zone lands inside it, never beyond
    s_x = p.dead_zone[0] * 1.01
    assert p.act(np.array([s_x, 0.0, 1.0]), {"zoom": 2.0}) == PTZCommand.RIGHT
    assert abs(s_x - step_x) < p.dead_zone[0]
    fast = ServoPolicy(CameraSpec(pan_speed_dps=2 * cam.pan_speed_dps))
    assert fast.dead_zone[0] == pytest.approx(2 * p.dead_zone[0])


def test_servo_zooms_only_while_it_gets_closer_to_a_e():
    cam = CameraSpec()
    p = ServoPolicy(cam)
    for zoom in (1.0, 2.0, 4.0):
        f = cam.zoom_area_factor(zoom)
        assert f > 1.0
        # just below a_e but within the margin of one zoom step: zooming would overshoot further
        a = p.a_e / f**0.55
        assert p.act(np.array([0.0, 0.0, a * p.G]), {"zoom": zoom}) == PTZCommand.STAY
        a = p.a_e / f**0.7
        assert p.act(np.array([0.0, 0.0, a * p.G]), {"zoom": zoom}) == PTZCommand.ZOOM_IN


def test_static_and_random():
    assert StaticPolicy().act(np.zeros(3), {}) == PTZCommand.STAY
    a = [RandomPolicy(3).act(None, {}) for _ in range(1)]
    r = RandomPolicy(3)
    seq = [r.act(None, {}) for _ in range(20)]
    r.reset(3)
    assert seq == [r.act(None, {}) for _ in range(20)] and len(set(seq)) > 3 and a[0] == seq[0]


def test_unknown_policy_and_bad_checkpoint(tmp_path):
    with pytest.raises(PolicyError, match="did you mean 'servo'"):
        make_policy("servoo")
    with pytest.raises(PolicyError, match="not found"):
        make_policy(f"dqn:{tmp_path / 'missing.zip'}")
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"not a zip file at all" * 100)
    with pytest.raises(PolicyError, match="could not load"):
        make_policy(f"dqn:{bad}")
