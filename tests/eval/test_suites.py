import pytest

from eval.suite import SuiteError, cell_scenario, expand_suite, list_suites, load_suite


def test_every_shipped_suite_loads():
    names = list_suites()
    for want in ("confidence", "distance", "speed", "false-target", "ablation", "paper", "cross-domain", "smoke", "premise"):
        assert want in names
    for n in names:
        load_suite(n)
    assert [s.name for s in expand_suite(load_suite("paper"))] == ["confidence", "distance", "speed", "false-target", "ablation"]


@pytest.mark.parametrize(
    "text, key",
    [
        ("name: x\ntable: smoke\ncells: [{name: a}]\nepisodez: {quick: 1}\n", "episodez: unknown key"),
        ("name: x\ntable: smoke\ncells: [{name: a}]\ndetectors: [yolo5]\n", "detectors: unknown detector 'yolo5'"),
        ("name: x\ntable: smoke\ncells: [{name: a}]\nseed: many\n", "seed"),
        ("name: x\ntable: smoke\ncells: [{name: a, scenario: {hour: 30}}]\n", "cells.a.scenario.hour"),
        ("name: x\ntable: smoke\ncells: [{name: a}]\npolicies: [dqm]\n", "did you mean 'dqn'"),
        ("name: x\ntable: chart\ncells: [{name: a}]\n", "table"),
        ("name: x\ntable: smoke\ncells: [{name: a, cycle: {weather: [fog]}}]\n", "cycle.weather: unknown key (did you mean 'cycle.weathers'?)"),
        ("name: x\ntable: smoke\ncells: [{name: a, cycle: {weathers: []}}]\n", "cycle.weathers: needs at least one value"),
        ("- not a mapping\n", "mapping"),
        ("name: x\ntable: smoke\ncells: [{name: a}]\npolicy_episodes: {'dqn*': {paper: 3}}\n", "policy_episodes.dqn*: give episodes for both"),
    ],
)
def test_bad_suite_files_name_the_key(tmp_path, text, key):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(SuiteError) as e:
        load_suite(str(p))
    assert key in str(e.value)


def test_unknown_suite_suggests():
    with pytest.raises(SuiteError, match="did you mean 'speed'"):
        load_suite("sped")


def test_cells_are_seeded_and_paired():
    s = load_suite("false-target")
    a, b = cell_scenario(s, 0, 0), cell_scenario(s, 0, 0)
    assert a == b and a.decoys[0].kind == "cutout" and a.initial_pan_deg is not None
    assert cell_scenario(s, 0, 1) != a
    lost = load_suite("ablation")
    spec = cell_scenario(lost, 4, 0)
    assert spec.initial_pan_deg is not None


def test_cycled_fields_take_each_value_in_turn():
    from eval.episode import conditions_of

    s = load_suite("premise")
    day = [c.name for c in s.cells].index("near day")
    weathers = [cell_scenario(s, day, ep).weather_name for ep in range(5)]
    assert sorted(weathers) == ["clear", "fog", "overcast", "rain", "snow"]  # every preset once in five episodes
    for ci, cell in enumerate(s.cells):
        lighting = cell.name.split()[1]  # "near day", "drive day every speed"
        assert {conditions_of(cell_scenario(s, ci, ep))["lighting"] for ep in range(3)} == {lighting}
    drive = [c.name for c in s.cells].index("drive day")
    assert len({cell_scenario(s, drive, ep).speed_level for ep in range(7)}) == 7


def test_oracle_is_a_baseline_of_every_suite_that_does_not_name_its_own():
    from eval.suite import BASELINES

    assert "oracle" in BASELINES
    for name in ("distance", "speed", "false-target", "ablation", "confidence", "cross-domain"):
        assert "oracle" in load_suite(name).baselines, name


def test_policy_patterns_expand_to_the_shipped_policies_and_may_match_none(tmp_path):
    p = tmp_path / "s.yaml"
    import fnmatch

    from harness.policies import POLICY_NAMES

    p.write_text("name: s\ntable: table4\npolicies: [dqn, 'dqn-no-*', 'dqn-seed*', 'dqn-not-shipped*']\n"
                 "cells: [{name: near, scenario: {route: near}}]\n"
                 "episodes: {quick: 2, paper: 30}\npolicy_episodes: {'dqn-no-r*': {quick: 0, paper: 5}}\n")
    s = load_suite(str(p))
    seeds = sorted(fnmatch.filter(POLICY_NAMES, "dqn-seed*"))  # whichever further seeds are shipped
    assert s.policies == ["dqn", "dqn-no-rcon", "dqn-no-rpos", "dqn-no-rthres", *seeds]  # the last pattern adds none
    assert [s.n_episodes(scale, "dqn-no-rpos") for scale in ("quick", "paper")] == [0, 5]
    assert [s.n_episodes(scale, "dqn") for scale in ("quick", "paper")] == [2, 30]
    from eval.runner import plan_jobs

    assert {j.policy for j in plan_jobs([s], "quick")} == {"dqn", *seeds, *s.baselines}  # 0 episodes: not planned at all


def test_a_cell_with_its_own_episodes_gives_them_to_every_policy(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("name: s\ntable: premise\npolicies: [oracle]\nbaselines: [static]\nepisodes: {quick: 2, paper: 10}\n"
                 "cells: [{name: a, scenario: {route: near}},\n"
                 "        {name: b, scenario: {route: near}, episodes: {quick: 0, paper: 21}}]\n")
    s = load_suite(str(p))
    from eval.runner import plan_jobs

    for scale, want in (("quick", {"a": 2}), ("paper", {"a": 10, "b": 21})):
        jobs = plan_jobs([s], scale, detectors=["yolov8n-onnx"])
        for pol in ("oracle", "static"):
            got = {c: sum(j.cell == c and j.policy == pol for j in jobs) for c in ("a", "b")}
            assert {c: n for c, n in got.items() if n} == want, (scale, pol)
    p.write_text(p.read_text().replace("{quick: 0, paper: 21}", "{paper: 21}"))
    with pytest.raises(SuiteError, match="cells.b.episodes: give episodes for both quick and paper"):
        load_suite(str(p))


def test_the_premise_samples_every_daylight_weather_at_every_speed():
    s = load_suite("premise")
    ci = next(i for i, c in enumerate(s.cells) if c.name == "drive day every speed")
    combos = {(spec.weather_name, spec.speed_level) for spec in (cell_scenario(s, ci, ep) for ep in range(21))}
    assert combos == {(w, v) for w in ("clear", "overcast", "rain") for v in range(1, 8)}


def test_a_pattern_with_options_gives_each_match_the_options(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("name: s\ntable: table4\npolicies: ['dqn-no-*@eps=0.05']\ncells: [{name: near, scenario: {route: near}}]\n")
    assert load_suite(str(p)).policies == ["dqn-no-rcon@eps=0.05", "dqn-no-rpos@eps=0.05", "dqn-no-rthres@eps=0.05"]


def test_policy_options_are_checked_when_a_suite_loads(tmp_path):
    from eval.suite import SuiteError, load_suite

    good = tmp_path / "eps.yaml"
    good.write_text("name: eps\ntable: table4\npolicies: [dqn, 'dqn@eps=0.05']\ncells: [{name: near, scenario: {route: near}}]\n")
    assert load_suite(str(good)).policies == ["dqn", "dqn@eps=0.05"]
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\ntable: table4\npolicies: ['dqn@epsilon=0.05']\ncells: [{name: near, scenario: {route: near}}]\n")
    with pytest.raises(SuiteError, match="unknown option"):
        load_suite(str(bad))


def test_a_decoy_is_judged_false_only_while_in_view():
    from eval.episode import HOLD_STEPS, judge_decoy

    looked_closer = [0.8, 0.7] + [0.1] * HOLD_STEPS  # taken for a vehicle, then not, still in view
    assert judge_decoy(looked_closer) == {"mistaken_at_start": True, "judged_false": True, "judged_false_step": 2,
                                          "decoy_in_view_at_end": True}
    looked_away = [0.8] + [None] * HOLD_STEPS  # the camera turned away: nothing was judged
    assert judge_decoy(looked_away)["judged_false"] is False and not judge_decoy(looked_away)["decoy_in_view_at_end"]
    still_fooled = [0.3] + [0.1] * HOLD_STEPS + [0.6]
    assert judge_decoy(still_fooled)["judged_false"] is False and not judge_decoy(still_fooled)["mistaken_at_start"]
