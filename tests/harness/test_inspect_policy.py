import numpy as np
import pytest

from harness.inspect_policy import greedy_actions, plot_action_map
from harness.policies import make_policy


def test_greedy_actions_follow_the_q_network():
    model = make_policy("dqn").model
    states = np.array([[0.5, 0.0, 1.0], [-0.5, 0.0, 1.0], [0.0, 0.0, 0.0]], np.float32)
    actions, gaps = greedy_actions(model, states)
    for s, a in zip(states, actions):
        assert a == model.predict(s, deterministic=True)[0]  # the same choice SB3 makes when it acts
    assert (gaps >= 0).all()


def test_action_map_png_and_shares(tmp_path):
    info = plot_action_map(make_policy("dqn").model, tmp_path / "map.png", title="dqn", n=21)
    assert (tmp_path / "map.png").stat().st_size > 10_000
    for key in ("s_x by s_a (s_y = 0)", "s_x by s_y (s_a = 1)"):
        assert sum(info[key].values()) == pytest.approx(1.0, abs=0.01)
    assert info["nothing detected"] in ("right", "left", "up", "down", "zoom_in", "zoom_out", "stay")
