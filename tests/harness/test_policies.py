import numpy as np
import pytest

from harness.policies import PolicyError, RandomPolicy, ServoPolicy, StaticPolicy, make_policy
from scenes.camera import PTZCommand


def test_servo_centres_then_zooms():
    p = ServoPolicy()
    assert p.act(np.array([0.5, 0.1, 0.2]), {}) == PTZCommand.RIGHT
    assert p.act(np.array([-0.5, 0.1, 0.2]), {}) == PTZCommand.LEFT
    assert p.act(np.array([0.0, -0.4, 0.2]), {}) == PTZCommand.UP
    assert p.act(np.array([0.0, 0.4, 0.2]), {}) == PTZCommand.DOWN
    assert p.act(np.array([0.0, 0.0, 0.2]), {}) == PTZCommand.ZOOM_IN
    assert p.act(np.array([0.0, 0.0, 1.0]), {}) == PTZCommand.STAY
    assert p.act(np.array([0.0, 0.0, 5.0]), {}) == PTZCommand.ZOOM_OUT
    assert p.act(np.zeros(3), {}) == PTZCommand.ZOOM_OUT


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
