import pytest

from harness.reward import RewardConfig, area_error, comprf, completion_bonus


def test_area_error_both_sides():
    assert area_error(0.015, 0.03) == pytest.approx(-0.5)
    assert area_error(0.03, 0.03) == 0.0
    assert area_error(0.515, 0.03) == pytest.approx(0.5)


def test_hand_computed_reward():
    cfg = RewardConfig()  # G = 1 / 0.03
    # centred target at the expected area, confidence 0.8: r_pos = 1, r = 0.7 + 0.24
    t = comprf(0.0, 0.0, 1.0, 0.8, True, cfg)
    assert (t.r_pos, t.r_con) == (pytest.approx(1.0), 0.8)
    assert t.reward == pytest.approx(0.94)
    # s = (0.5, -0.5), a = 0.015 (A_e = -0.5): r_pos = 1 - (0.25 + 0.25 + 0.5) / 4 = 0.75
    t = comprf(0.5, -0.5, 0.5, 0.9, True, cfg)
    assert t.r_pos == pytest.approx(0.75)
    assert t.unclipped == pytest.approx(0.7 * 0.75 + 0.3 * 0.9)


def test_threshold_zeroes_low_rewards():
    cfg = RewardConfig(r_thres=0.6)
    # far off-centre, tiny: r_pos = 1 - (0.81 + 0 + 2 * 0.81) / 4 = 0.3925; r = 0.27475 + 0.06
    t = comprf(0.9, 0.0, 0.1, 0.2, True, cfg)
    assert t.unclipped == pytest.approx(0.7 * 0.3925 + 0.3 * 0.2)
    assert t.reward == 0.0
    no_thres = comprf(0.9, 0.0, 0.1, 0.2, True, RewardConfig(use_threshold=False))
    assert no_thres.reward == pytest.approx(t.unclipped)


def test_ablations_drop_terms():
    t = comprf(0.0, 0.0, 1.0, 0.8, True, RewardConfig(use_pos=False))
    assert t.reward == pytest.approx(0.24)  # threshold scaled to 0.6 * 0.3 = 0.18
    t = comprf(0.0, 0.0, 1.0, 0.8, True, RewardConfig(use_con=False))
    assert t.reward == pytest.approx(0.7)


def test_nothing_detected_earns_nothing():
    t = comprf(0.0, 0.0, 0.0, 0.0, False, RewardConfig(use_threshold=False))
    assert (t.r_pos, t.r_con, t.reward) == (0.0, 0.0, 0.0)


def test_completion_bonus():
    assert completion_bonus(30) == 270.0
    assert completion_bonus(255) == 45.0
    assert completion_bonus(256) == 0.0
