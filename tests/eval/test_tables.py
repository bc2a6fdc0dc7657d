import json
from pathlib import Path

import numpy as np
import pytest

from eval.tables import build_tables, stat, write_tables


def _rec(suite, cell, policy, ep, **kw):
    base = {"id": f"{suite}/{cell}/yolov8n-onnx/{policy}/{ep}", "suite": suite, "cell": cell, "detector": "yolov8n-onnx",
            "policy": policy, "episode": ep, "seed": ep, "steps": 30, "success": True, "R_total": 290.0,
            "first_conf": 0.5, "final_conf": 0.95, "conf_trace": [0.5, 0.95], "zoom_trace": [1, 2]}
    base.update(kw)
    return base


@pytest.fixture
def results():
    rs = []
    for ep, (first, final) in enumerate([(0.4, 0.96), (0.6, 0.98), (0.5, 0.94)]):
        rs.append(_rec("confidence", "random", "dqn", ep, first_conf=first, final_conf=final))
        rs.append(_rec("confidence", "random", "static", ep, first_conf=first, final_conf=first))
    for ep, R in enumerate([291.0, 289.0]):
        rs.append(_rec("distance", "far", "dqn", ep, R_total=R))
        rs.append(_rec("distance", "far", "servo", ep, R_total=100.0, success=False))
    rs.append(_rec("false-target", "cutout", "dqn", 0, judged_false=True, judged_false_step=12, mistaken_at_start=True, decoy_trace=[0.7, 0.1]))
    rs.append(_rec("false-target", "block", "dqn", 0, judged_false=False, judged_false_step=None, mistaken_at_start=True, decoy_trace=[0.7, 0.8]))
    for ep, ok in enumerate([True, True, False, True]):
        rs.append(_rec("ablation", "near", "dqn", ep, success=ok))
    return rs


def test_stat_bootstrap_interval():
    s = stat([1.0, 2.0, 3.0, 4.0])
    assert s.mean == 2.5 and s.n == 4 and s.std == pytest.approx(np.std([1, 2, 3, 4], ddof=1))
    assert 1.0 <= s.lo < 2.5 < s.hi <= 4.0
    assert stat([]).n == 0 and stat([0.5]).lo == 0.5


def test_table_cells_from_a_fixed_results_file(results):
    tables = {t.key: t for t in build_tables(results)}
    t1 = tables["table1"]
    row = t1.rows[0]
    assert row[0] == "yolov8n-onnx"
    assert row[1].startswith("0.500 ± 0.100") and "(n=3)" in row[1]  # alone: first frames
    assert row[2].startswith("0.960 ± 0.020")  # + dqn
    assert row[-3] == "+92.0%" and row[-1] == "0.985 ± 0.019"  # gain, paper YOLOv8 reference
    assert "Met." in t1.notes[-1]
    t2 = tables["table2_distance"]
    assert t2.rows[0][1].startswith("290.0 ± 1.4") and t2.rows[0][-1] == "291.056 ± 1.516"
    t3 = tables["table3"]
    assert t3.rows[0][1] == "No (0/1)" and t3.rows[1][1] == "Yes (1/1)"  # cells sorted: block, cutout
    assert "Falls short" in t3.notes[-1] and "block" in t3.notes[-1]
    t4 = tables["table4"]
    assert t4.rows[0][1].startswith("75% ± 50%") and "Falls short" in t4.notes[0]


def test_written_formats(results, tmp_path):
    paths = write_tables(results, tmp_path)
    names = {p.name for p in paths}
    assert {"table1.md", "table1.csv", "table1.tex", "tables.md"} <= names
    assert "\\begin{tabular}" in (tmp_path / "table1.tex").read_text()
    assert (tmp_path / "table1.csv").read_text().splitlines()[0].startswith("detector,")


def test_goals_are_checked_on_the_policy_that_was_run(results):
    """With ``--policy dqn:PATH`` the learned row has that name: bad numbers must not read "Met."."""
    bad = []
    for r in results:
        r = dict(r)
        if r["policy"] == "dqn":
            r.update(policy="dqn:/tmp/p.zip", final_conf=0.35, R_total=10.0, success=False)
        bad.append(r)
    tables = {t.key: t for t in build_tables(bad)}
    for key in ("table1", "table2_distance", "table4"):
        assert "Met." not in " ".join(tables[key].notes), (key, tables[key].notes)
        assert "Falls short" in " ".join(tables[key].notes)
    assert "dqn:/tmp/p.zip" in tables["table1"].notes[-1]
    only_baselines = [r for r in results if r["policy"] not in ("dqn",)]
    tables = {t.key: t for t in build_tables(only_baselines)}
    assert "not evaluated" in tables["table1"].notes[-1] and "Met." not in tables["table1"].notes[-1]
    assert "not evaluated" in tables["table2_distance"].notes[0]


def test_run_with_a_policy_path_keys_its_goals_on_it(tmp_path):
    """Through the CLI: a smoke-sized distance run with ``--policy dqn:PATH``."""
    from harness.cli import main
    from harness.policies import POLICIES_DIR

    suite = tmp_path / "far-only.yaml"
    suite.write_text(
        "name: far-only\ntable: table2-distance\ndetectors: [yolov8n-onnx]\npolicies: [dqn]\nbaselines: [static]\n"
        "cells:\n  - {name: far, scenario: {route: far, hour: 12.0}, distribution: {weathers: [clear]}}\n"
        "episodes: {quick: 1, paper: 1}\nmax_steps: 5\nseed: 3\n"
    )
    out = tmp_path / "run"
    main(["run", str(suite), "--policy", f"dqn:{POLICIES_DIR / 'dqn' / 'policy.zip'}", "--out", str(out), "--no-logs"])
    written = list(out.rglob("table2_distance.md"))
    assert written
    notes = written[0].read_text()
    # five steps cannot earn the success bonus: R_total is far below 285, and the note must say so
    assert "Falls short" in notes and "Met." not in notes


def test_tables_follow_the_suites_table_key(results):
    """A suite of any name gets the table its ``table:`` key names; an unknown suite gets none."""
    renamed = [dict(r, suite="my-distance") if r["suite"] == "distance" else r for r in results]
    keys = [t.key for t in build_tables(renamed)]
    assert "table2_distance" not in keys and "table1" in keys  # no table: key known for 'my-distance'
    tables = {t.key: t for t in build_tables(renamed, {"my-distance": "table2-distance"})}
    assert tables["table2_distance"].rows[0][0] == "far" and "Met." in tables["table2_distance"].notes[0]
    both = renamed + [r for r in results if r["suite"] == "distance"]
    keys = [t.key for t in build_tables(both, {"my-distance": "table2-distance"})]
    assert "table2_distance" in keys and "table2_distance_my-distance" in keys  # both kept


def test_goal_policy_named_by_the_suite(results):
    tables = {t.key: t for t in build_tables(results, primary={"ablation": "dqn-no-rpos", "distance": "dqn"})}
    assert "not evaluated" in tables["table4"].notes[0]  # named but never run
    assert "Met." in tables["table2_distance"].notes[0]


def _premise(policy, det, lighting, weather, route, ep, held, success, steps=40):
    return _rec("premise", f"{route} {lighting}", policy, ep, detector=det, id=f"premise/{route} {lighting}/{det}/{policy}/{ep}",
                final_conf=held, success=success, steps=steps, first_conf=0.6,
                conditions={"lighting": lighting, "weather": weather, "route": route, "hour": 12.0})


def test_premise_table_checks_the_oracle_in_daylight():
    from eval.tables import premise_group

    rs = []
    for ep, weather in enumerate(["clear", "overcast", "rain", "clear"]):
        rs.append(_premise("oracle", "yolov8n-onnx", "day", weather, "near", ep, 0.97, True))
        rs.append(_premise("oracle", "yolov8n-onnx", "day", weather, "drive", ep, 0.96, ep != 0))  # 3/4 driving
        rs.append(_premise("servo", "yolov8n-onnx", "day", weather, "near", ep, 0.85, False, steps=128))
    rs.append(_premise("oracle", "yolov8n-onnx", "night", "fog", "far", 0, 0.30, False, steps=128))
    assert premise_group({"lighting": "day", "weather": "rain"}) == "daylight: clear, overcast, rain"
    assert premise_group({"lighting": "day", "weather": "fog"}) == "day, fog"
    assert premise_group({"lighting": "night", "weather": "fog"}) == "night, any weather"
    t = {t.key: t for t in build_tables(rs, {"premise": "premise"}, {"premise": "oracle"})}["premise"]
    assert t.header[4:7] == ["oracle: held confidence (median)", "oracle: success", "oracle: actions to success (median)"]
    rows = {(r[1], r[2]): r for r in t.rows}
    assert rows[("daylight: clear, overcast, rain", "static")][5].startswith("100% [") and "(4/4)" in rows[("daylight: clear, overcast, rain", "static")][5]
    assert "(3/4)" in rows[("daylight: clear, overcast, rain", "driving")][5]
    assert rows[("daylight: clear, overcast, rain", "static")][8].startswith("0% [")  # servo never succeeded
    assert ("night, any weather", "static") in rows
    from eval.tables import premise_summary

    summary = premise_summary(rs)["yolov8n-onnx"]
    assert summary["daylight: clear, overcast, rain, driving"] == {"held_confidence_median": 0.96, "successes": 3, "episodes": 4}
    note = t.notes[0]
    assert "Falls short" in note and "driving success 75% < 85%" in note and "static" not in note.split("Falls short")[1]


def test_premise_figure_is_written(tmp_path):
    from eval.plots import write_plots

    rs = [_premise(p, "yolov8n-onnx", light, w, "near", 0, 0.9, True) for p in ("oracle", "servo")
          for light in ("day", "night") for w in ("clear", "fog")]
    paths = write_plots(rs, tmp_path)
    assert [p.name for p in paths] == ["premise.png"] and paths[0].stat().st_size > 10_000


def test_seed_groups_and_across_seed_interval():
    from eval.tables import seed_groups, seed_of, stat_across_seeds

    assert seed_of("dqn-seed2") == ("dqn", 2) and seed_of("dqn") == ("dqn", 0) and seed_of("dqn-no-rpos") == ("dqn-no-rpos", 0)
    assert seed_groups(["dqn", "dqn-no-rpos", "dqn-seed2", "dqn-seed1", "servo"]) == {"dqn (3 seeds)": ["dqn", "dqn-seed1", "dqn-seed2"]}
    assert seed_groups(["dqn", "servo"]) == {}
    s = stat_across_seeds([[1.0, 1.0, 1.0], [2.0, 2.0], [3.0]])
    assert s.mean == pytest.approx(2.0) and s.seeds == 3 and s.n == 6 and s.std == pytest.approx(1.0)
    assert 1.0 <= s.lo < 2.0 < s.hi <= 3.0  # seed-to-seed spread is in the interval although each seed has none


def test_difference_interval_is_paired_by_episode():
    from eval.tables import diff_ci

    # the same scenarios: each episode 0.1 better, whatever the scenario's difficulty
    a, b = {0: 0.9, 1: 0.5, 2: 0.7, 3: 0.3}, {0: 0.8, 1: 0.4, 2: 0.6, 3: 0.2}
    assert diff_ci(a, b) == "+0.100 [+0.100, +0.100]* (paired, n=4/4)"
    unpaired = diff_ci(a, {9: 0.8, 8: 0.4})
    assert unpaired.startswith("+0.000") and "*" not in unpaired and "unpaired" in unpaired
    assert diff_ci({}, b) == "–"
    # one pair, or one episode on a side: the difference, never an interval or a star
    assert diff_ci({0: 0.9}, {0: 0.8}) == "+0.100 (no interval: n=1/1)"
    assert diff_ci(a, {9: 0.8}) == "-0.200 (no interval: n=4/1)"


def test_a_single_episode_has_no_interval():
    from eval.tables import stat

    assert stat([0.97]).fmt() == "0.970 (n=1)"
    assert stat([0.5, 0.7]).fmt().startswith("0.600 ± 0.141 [")


def test_tables_pool_seeds_and_compare_with_the_baselines():
    rs = []
    for ep in range(4):
        for pol, R, ok in (("dqn", 280.0 + ep, True), ("dqn-seed1", 270.0 + ep, True), ("servo", 100.0 + ep, False),
                           ("oracle", 299.0, True)):
            rs.append(_rec("distance", "far", pol, ep, R_total=R, success=ok))
            rs.append(_rec("ablation", "far", pol, ep, success=ok))
    tables = {t.key: t for t in build_tables(rs)}
    t2 = tables["table2_distance"]
    assert t2.header[1:6] == ["dqn: R_total", "dqn-seed1: R_total", "dqn (2 seeds): R_total", "oracle: R_total", "servo: R_total"]
    row = t2.rows[0]
    assert row[3].startswith("276.5 ± 7.1") and "(n=8)" in row[3]  # mean of the seed means, their std
    versus = dict(zip(t2.header, row))
    assert versus["R_total: dqn (2 seeds) − servo [95% CI]"].startswith("+175.0 [+175.0, +175.0]*")
    assert versus["R_total: dqn (2 seeds) − oracle [95% CI]"].startswith("-22.5")
    assert "Goal: dqn (2 seeds) R_total at least 285" in t2.notes[0] and "far 276.5" in t2.notes[0]
    t4 = {r[0]: r[1:] for r in tables["table4"].rows}
    assert t4["dqn (2 seeds) − servo [95% CI]"][0].startswith("+100 pp [+100, +100]*")


def test_behaviour_table_counts_actions_and_idle_episodes():
    # episode 0: stay, then zoom_out at the widest zoom (the zoom does not change): idle throughout
    # episode 1: two zoom_ins that zoom, then two stays: idle half the time
    rs = [_rec("distance", "far", "dqn", 0, action_trace="6656", zoom_trace=[1.0] * 5, r_pos_mean=0.5, r_con_mean=0.8,
               clipped_frac=1.0, detected_frac=1.0),
          _rec("distance", "far", "dqn", 1, action_trace="4466", zoom_trace=[1.0, 1.5, 2.25, 2.25, 2.25], r_pos_mean=0.7,
               r_con_mean=0.9, clipped_frac=0.0, detected_frac=0.5),
          _rec("distance", "far", "servo", 0)]  # an older result without the fields: left out
    t = {t.key: t for t in build_tables(rs)}["behaviour"]
    assert len(t.rows) == 1
    row = dict(zip(t.header, t.rows[0]))
    assert row["policy"] == "dqn" and row["episodes"] == "2"
    assert row["stay share"] == "62%" and row["zoom_in share"] == "25%" and row["zoom_out share"] == "12%"
    assert row["right share"] == "0%"
    assert row["idle share"] == "75%" and row["idle throughout"] == "1/2"
    assert row["r_pos (mean)"] == "0.600" and row["steps clipped to 0 by r_thres"] == "50%"


def test_attempts_table_compares_each_variant_with_the_primary_policy():
    rs = []
    for cell, gain in (("far", 100.0), ("near", 0.0)):
        for ep in range(4):
            rs.append(_rec("attempts", cell, "dqn", ep, R_total=150.0 + ep, success=False))
            rs.append(_rec("attempts", cell, "dqn-rthres075", ep, R_total=150.0 + ep + gain, success=gain > 0))
            rs.append(_rec("attempts", cell, "servo", ep, R_total=200.0))
    t = {t.key: t for t in build_tables(rs, {"attempts": "attempts"}, {"attempts": "dqn"})}["attempts"]
    assert t.header[1:4] == ["dqn: R_total (success)", "dqn-rthres075: R_total (success)", "servo: R_total (success)"]
    far, near, pooled = t.rows
    assert far[0] == "far" and far[1].endswith("(0%)") and far[2].endswith("(100%)")
    assert far[4].startswith("+100.0 [+100.0, +100.0]*") and "paired, n=4/4" in far[4]
    assert near[4].startswith("+0.0 [+0.0, +0.0] ")  # no effect: no star
    assert pooled[0] == "all scenes" and "n=8/8" in pooled[4] and pooled[4].startswith("+50.0")
    assert pooled[5].startswith("+48.5") and pooled[5].split(" (")[0].endswith("*")  # servo − dqn over both scenes


def test_cross_domain_table_compares_the_daylight_policy_with_the_all_conditions_one():
    rs = []
    for cell, day_ok in (("day", [True, True, True]), ("fog", [False, False, True])):
        for ep, ok in enumerate(day_ok):
            rs.append(_rec("cross-domain", cell, "dqn-day", ep, success=ok, final_conf=0.95 if ok else 0.40))
            rs.append(_rec("cross-domain", cell, "dqn", ep, success=True, final_conf=0.95))
            rs.append(_rec("cross-domain", cell, "servo", ep, success=False, final_conf=0.5))
    t = {t.key: t for t in build_tables(rs)}["cross_domain"]
    assert t.header[-2:] == ["final confidence: dqn-day − dqn [95% CI]", "success: dqn-day − dqn [95% CI]"]
    day, fog = {r[0]: r for r in t.rows}["day"], {r[0]: r for r in t.rows}["fog"]
    assert day[-2] == "+0.000 [+0.000, +0.000] (paired, n=3/3)" and day[-1].startswith("+0 pp")
    assert fog[-2].startswith("-0.367 [") and fog[-1].startswith("-67 pp [")
    assert "minus dqn" in t.notes[-1]


def test_plots_pool_dqn_seeds_and_sample_a_few_decoy_episodes():
    from eval.plots import bar_policies, false_target_sample

    res = [_rec("distance", "far", p, 0) for p in ("dqn", "dqn-seed1", "dqn-no-rpos", "servo")]
    assert bar_policies(res) == {"dqn": ["dqn", "dqn-seed1"], "servo": ["servo"]}
    runs = [_rec("false-target", cell, "dqn", ep, decoy_trace=[0.8]) for ep in (10, 2, 0, 1) for cell in ("block", "cutout")]
    runs.append(_rec("false-target", "block", "servo", 0, decoy_trace=[0.8]))
    assert [(r["cell"], r["episode"]) for r in false_target_sample(runs)] == [
        ("block", 0), ("block", 1), ("block", 2), ("cutout", 0), ("cutout", 1), ("cutout", 2)]
