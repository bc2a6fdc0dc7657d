"""The smoke suite end to end, and resume after a killed run."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from eval.runner import RunError, read_results, run_suite
from eval.tables import build_tables


def test_smoke_suite_end_to_end(tmp_path):
    from harness.cli import main

    out = tmp_path / "smoke"
    main(["run", "smoke", "--out", str(out)])
    res = read_results(out)
    assert sorted(r["policy"] for r in res) == ["dqn", "servo", "static"]
    assert all(r["steps"] >= 1 and 0 <= r["final_conf"] <= 1 for r in res)
    assert all(len(r["action_trace"]) == r["steps"] and set(r["action_trace"]) <= set("0123456") for r in res)
    static = next(r for r in res if r["policy"] == "static")
    assert set(static["action_trace"]) == {"6"}  # stay, every step
    assert all(0 <= r[k] <= 1 for r in res for k in ("r_pos_mean", "r_con_mean", "clipped_frac", "detected_frac"))
    assert (out / "tables" / "tables.md").is_file() and (out / "tables" / "smoke.md").is_file()
    assert (out / "tables" / "behaviour.md").is_file()
    assert list((out / "episodes").glob("*.mcap")) and list((out / "episodes").glob("*.rrd"))
    with pytest.raises(RunError, match="--resume"):
        run_suite("smoke", out=out)
    # a resume with nothing left to run refreshes the tables where --tables says: here the run folder itself,
    # the layout of a committed results folder
    main(["run", "smoke", "--out", str(out), "--resume", "--tables", str(out)])
    assert len(read_results(out)) == len(res)
    assert (out / "tables.md").read_text() == (out / "tables" / "tables.md").read_text()
    assert "Regenerate with" in (out / "README.md").read_text()


def test_resume_after_kill_gives_the_same_tables(tmp_path):
    suite = tmp_path / "mini.yaml"
    suite.write_text(
        "name: distance\ntable: table2-distance\ndetectors: [yolov8n-onnx]\npolicies: [servo]\nbaselines: [static]\n"
        "cells: [{name: near, scenario: {route: near, hour: 12.0}, distribution: {weathers: [clear]}}]\n"
        "episodes: {quick: 3, paper: 3}\nmax_steps: 25\nseed: 3\n"
    )
    full = tmp_path / "full"
    run_suite(str(suite), out=full, log_episodes=False)
    killed = tmp_path / "killed"
    code = f"from eval.runner import run_suite; run_suite({str(suite)!r}, out={str(killed)!r}, log_episodes=False)"
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=Path(__file__).resolve().parents[2])
    deadline = time.time() + 300
    while time.time() < deadline and len(read_results(killed)) < 2:
        time.sleep(0.2)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    partial = len(read_results(killed))
    assert 2 <= partial < 6
    run_suite(str(suite), out=killed, resume=True, log_episodes=False)
    a = [t.markdown() for t in build_tables(read_results(full))]
    b = [t.markdown() for t in build_tables(read_results(killed))]
    assert a == b and len(read_results(killed)) == 6


def test_a_stopped_run_still_writes_its_timing_and_manifest(tmp_path):
    """SIGTERM stops a run as Ctrl-C does: the episodes running finish and are kept, and timing.json and
    manifest.json say how much ran and that it was stopped."""
    suite = _static_suite(tmp_path, episodes=12, max_steps=3)
    out = tmp_path / "stopped"
    code = f"from eval.runner import run_suite; run_suite({suite!r}, out={str(out)!r}, log_episodes=False, workers=2)"
    proc = subprocess.Popen([sys.executable, "-c", code], cwd=Path(__file__).resolve().parents[2],
                            stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 300
    while time.time() < deadline and len(read_results(out)) < 2:
        time.sleep(0.1)
    proc.send_signal(signal.SIGTERM)
    at_stop = len(read_results(out))
    _, err = proc.communicate(timeout=300)
    assert proc.returncode != 0 and "KeyboardInterrupt" in err
    timing = json.loads((out / "timing.json").read_text())
    finished = len(read_results(out))
    assert finished >= at_stop  # nothing finished is lost; the episodes running at the stop are added
    assert timing["stopped"] == "KeyboardInterrupt" and timing["episodes_run"] == finished
    assert 2 <= finished < 12 and timing["episodes_left"] == 12 - finished
    assert json.loads((out / "manifest.json").read_text())["timings"]["stopped"] == "KeyboardInterrupt"
    run_suite(suite, out=out, resume=True, log_episodes=False)  # the rest, and a timing without "stopped"
    timing = json.loads((out / "timing.json").read_text())
    assert "stopped" not in timing and timing["episodes_run"] == 12 - finished and len(read_results(out)) == 12


def test_a_failing_episode_cancels_the_queue_and_keeps_finished_results(tmp_path):
    """With workers, one bad episode stops the run without running (and discarding) every queued one."""
    from dataclasses import replace

    from eval.runner import _local_pool, plan_jobs
    from eval.suite import expand_suite, load_suite

    logs = tmp_path / "episodes"  # every episode that runs leaves its log here
    jobs = plan_jobs(expand_suite(load_suite("smoke")), "quick", None, None, log_dir=logs)
    bad = replace(jobs[0], id="bad", scenario_json="{not json")
    queue = [bad] + [replace(j, id=f"{j.id}/{k}") for k in range(4) for j in jobs]  # 1 bad + 12 good
    got = []
    with pytest.raises(Exception):
        for result in _local_pool(queue, workers=2):
            got.append(result["id"])
    ran = {p.name.split(".")[0] for p in logs.rglob("*.mcap")} if logs.exists() else set()
    assert len(ran) < 6, ran  # the queue was cancelled: at most the episodes already running finished
    assert len(got) == len(ran)  # and those were handed on, not thrown away


def test_log_sample_logs_only_the_first_episodes_of_each_cell(tmp_path):
    from eval.runner import plan_jobs
    from eval.suite import expand_suite, load_suite

    suites = expand_suite(load_suite("distance"))
    jobs = plan_jobs(suites, "paper", None, None, log_dir=tmp_path, log_sample=2)
    logged = [j for j in jobs if j.log_dir]
    assert {j.episode for j in logged} == {0, 1}
    assert len(logged) == 2 * len({(j.cell, j.policy, j.detector) for j in jobs})
    assert all(j.log_dir for j in plan_jobs(suites, "quick", None, None, log_dir=tmp_path))  # default: every episode


def _distance_suite(tmp_path, policies: list[str], episodes: int, max_steps: int):
    """A one-cell distance suite (near road, noon, clear) of ``policies`` and ``static``, written to tmp_path."""
    suite = tmp_path / "mini.yaml"
    suite.write_text(
        f"name: distance\ntable: table2-distance\ndetectors: [yolov8n-onnx]\npolicies: {policies!r}\nbaselines: [static]\n"
        "cells: [{name: near, scenario: {route: near, hour: 12.0}, distribution: {weathers: [clear]}}]\n"
        f"episodes: {{quick: {episodes}, paper: {episodes}}}\nmax_steps: {max_steps}\nseed: 3\n")
    return suite


def test_resume_reruns_the_episodes_of_a_retrained_policy(tmp_path):
    import shutil

    from harness.policies import POLICIES_DIR, policy_version

    weights = tmp_path / "policy.zip"
    shutil.copy(POLICIES_DIR / "dqn" / "policy.zip", weights)
    suite = _distance_suite(tmp_path, [f"dqn:{weights}"], episodes=2, max_steps=5)
    out = tmp_path / "run"
    run_suite(str(suite), out=out, log_episodes=False)
    first = {r["id"]: r for r in read_results(out)}
    old = policy_version(f"dqn:{weights}")
    assert {r["policy_version"] for r in first.values()} == {old, ""}
    run_suite(str(suite), out=out, resume=True, log_episodes=False)  # nothing changed: nothing runs
    assert len((out / "results.jsonl").read_text().splitlines()) == 4
    shutil.copy(POLICIES_DIR / "dqn_no_rpos" / "policy.zip", weights)  # retrained
    run_suite(str(suite), out=out, resume=True, log_episodes=False)
    # the 2 learned episodes ran again, not the baseline's, and their old lines are gone once the run ends
    assert len((out / "results.jsonl").read_text().splitlines()) == 4
    latest = {r["id"]: r for r in read_results(out)}
    assert latest.keys() == first.keys()
    assert {r["policy_version"] for r in latest.values() if r["policy"] != "static"} == {policy_version(f"dqn:{weights}")} != {old}


def test_resume_reruns_the_episodes_of_a_changed_baseline(tmp_path, monkeypatch):
    from harness.policies import StaticPolicy, policy_version

    suite = _distance_suite(tmp_path, [], episodes=2, max_steps=3)
    out = tmp_path / "run"
    run_suite(str(suite), out=out, log_episodes=False)
    assert {r["policy_version"] for r in read_results(out)} == {""}  # revision 0
    monkeypatch.setattr(StaticPolicy, "revision", 1)  # its behaviour changed
    assert policy_version("static") == "rev1"
    run_suite(str(suite), out=out, resume=True, log_episodes=False)
    assert len((out / "results.jsonl").read_text().splitlines()) == 2  # rerun, and the superseded lines are gone
    assert {r["policy_version"] for r in read_results(out)} == {"rev1"}


def test_dry_run_says_what_is_left_and_writes_nothing(tmp_path, monkeypatch, capsys):
    from eval.runner import plan_run, remaining
    from harness.cli import main
    from harness.policies import StaticPolicy

    suite = _distance_suite(tmp_path, [], episodes=2, max_steps=3)
    out = tmp_path / "run"
    run_suite(str(suite), out=out, log_episodes=False)
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    rows, seconds = remaining(plan_run(str(suite), out=out, resume=True, log_episodes=False))
    assert rows == [] and seconds == 0.0  # nothing left
    monkeypatch.setattr(StaticPolicy, "revision", 1)
    rows, seconds = remaining(plan_run(str(suite), out=out, resume=True, log_episodes=False), workers=2)
    assert rows == [{"suite": "distance", "policy": "static", "detector": "yolov8n-onnx", "to_run": 2, "again": 2, "planned": 2}]
    recorded = [r["wall_s"] for r in read_results(out)]
    assert seconds == pytest.approx(sum(recorded) / 2)
    main(["run", str(suite), "--out", str(out), "--resume", "--no-logs", "--dry-run", "--workers", "2"])
    text = capsys.readouterr().out
    assert "2 of 2 episodes to run" in text and "static" in text and "time: about" in text
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before  # nothing written


def test_tables_follow_the_suite_not_the_order_episodes_were_rerun_in(tmp_path):
    from eval.report import write_report
    from harness.policies import POLICIES_DIR

    first, second = f"dqn:{POLICIES_DIR / 'dqn'}", f"dqn:{POLICIES_DIR / 'dqn_seed1'}"
    suite = _distance_suite(tmp_path, [first, second], episodes=1, max_steps=3)
    out = tmp_path / "run"
    run_suite(str(suite), out=out, log_episodes=False)
    lines = (out / "results.jsonl").read_text().splitlines()
    rerun = next(line for line in lines if json.loads(line)["policy"] == first)
    (out / "results.jsonl").write_text("\n".join([*lines, rerun]) + "\n")  # as a resume after retraining writes it
    assert read_results(out)[-1]["policy"] == first
    header = next(line for line in write_report(out, tmp_path / "t").joinpath("table2_distance.md").read_text().splitlines()
                  if line.startswith("| scene"))
    assert header.index(f"{first}: R_total") < header.index(f"{second}: R_total") < header.index("static: R_total")


NEAR = "{name: near, scenario: {route: near, hour: 12.0}}"


def test_skip_stale_leaves_a_stale_policy_for_a_later_resume(tmp_path, monkeypatch):
    import harness.policies
    from eval.report import write_report

    suite = tmp_path / "mini.yaml"
    suite.write_text(
        "name: distance\ntable: table2-distance\ndetectors: [yolov8n-onnx]\npolicies: [servo]\nbaselines: [static]\n"
        f"cells: [{NEAR}]\nepisodes: {{quick: 1, paper: 1}}\nmax_steps: 3\nseed: 3\n")
    out = tmp_path / "run"
    monkeypatch.setattr(harness.policies, "stale_policy", lambda p: "servo was trained against old weights" if p == "servo" else None)
    run_suite(str(suite), out=out, log_episodes=False, skip_stale=True)
    assert {r["policy"] for r in read_results(out)} == {"static"}
    assert json.loads((out / "plan.json").read_text())["skipped_stale"] == ["servo"]
    assert json.loads((out / "timing.json").read_text())["episodes_skipped_stale"] == 1
    write_report(out, out / "tables")
    readme = (out / "tables" / "README.md").read_text()
    assert "servo was trained against old weights" in readme and "left out (`--skip-stale`)" in readme
    monkeypatch.setattr(harness.policies, "stale_policy", lambda p: None)  # retrained since
    write_report(out, out / "tables")  # before the resume: the plan still names servo stale
    readme = (out / "tables" / "README.md").read_text()
    assert "retrain it" not in readme and "old weights" not in readme
    assert "**Retrained since this run was planned:** servo" in readme and "--resume --out" in readme
    run_suite(str(suite), out=out, resume=True, log_episodes=False, skip_stale=True)
    assert sorted(r["policy"] for r in read_results(out)) == ["servo", "static"]
    assert json.loads((out / "plan.json").read_text())["skipped_stale"] == []


def _static_suite(tmp_path, detectors="yolov8n-onnx", cells=NEAR, episodes=1, max_steps=3) -> str:
    """A one-baseline (``static``) suite file: episodes of a few steps, for the runner's bookkeeping."""
    suite = tmp_path / "mini.yaml"
    suite.write_text(
        f"name: distance\ntable: table2-distance\ndetectors: [{detectors}]\npolicies: []\nbaselines: [static]\n"
        f"cells: [{cells}]\nepisodes: {{quick: {episodes}, paper: {episodes}}}\nmax_steps: {max_steps}\nseed: 3\n")
    return str(suite)


def test_resume_reruns_the_episodes_of_a_retrained_detector(tmp_path):
    import shutil

    import onnx

    from detectors.registry import WEIGHTS_DIR, _REGISTRY, detector_version, register

    weights = tmp_path / "det.onnx"
    shutil.copy(WEIGHTS_DIR / "yolov8n.onnx", weights)
    register("test-retrained", "detectors.onnx:OnnxDetector", weights=str(weights))
    try:
        suite = _static_suite(tmp_path, detectors="test-retrained, yolov8n-onnx")
        out = tmp_path / "run"
        run_suite(suite, out=out, log_episodes=False)
        old = detector_version("test-retrained")
        assert {r["detector_version"] for r in read_results(out)} == {old, detector_version("yolov8n-onnx")}
        run_suite(suite, out=out, resume=True, log_episodes=False)  # nothing changed: nothing runs
        assert len((out / "results.jsonl").read_text().splitlines()) == 2
        model = onnx.load(str(weights))
        model.doc_string = "retrained"  # other bytes, same graph
        onnx.save(model, str(weights))
        assert detector_version("test-retrained") != old
        run_suite(suite, out=out, resume=True, log_episodes=False)
        lines = (out / "results.jsonl").read_text().splitlines()
        # only its episode again, appended, and its old line dropped at the run's end
        assert len(lines) == 2 and json.loads(lines[-1])["detector"] == "test-retrained"
        assert {r["detector_version"] for r in read_results(out) if r["detector"] == "test-retrained"} == {
            detector_version("test-retrained")}
    finally:
        _REGISTRY.pop("test-retrained", None)


def test_results_written_before_detector_fingerprints_still_count_as_done(tmp_path):
    suite = _static_suite(tmp_path)
    out = tmp_path / "run"
    run_suite(suite, out=out, log_episodes=False)
    path = out / "results.jsonl"
    records = [json.loads(line) for line in path.read_text().splitlines()]
    for r in records:
        del r["detector_version"]
    path.write_text("".join(json.dumps(r) + "\n" for r in records))
    run_suite(suite, out=out, resume=True, log_episodes=False)
    assert len(path.read_text().splitlines()) == 1


@pytest.mark.parametrize("torn", ["half", "no_newline"])
def test_resume_mends_a_torn_last_line_without_losing_a_result(tmp_path, torn):
    suite = _static_suite(tmp_path, cells=NEAR + ", {name: far, scenario: {route: far, hour: 12.0}}", max_steps=2)
    out = tmp_path / "run"
    run_suite(suite, out=out, log_episodes=False)
    path = out / "results.jsonl"
    lines = path.read_text().splitlines(keepends=True)
    # the writer killed in the middle of the last line, or just before its newline
    path.write_text(lines[0] + (lines[1][: len(lines[1]) // 2] if torn == "half" else lines[1].rstrip("\n")))
    run_suite(suite, out=out, resume=True, log_episodes=False)
    text = path.read_text()
    assert text.endswith("\n") and all(json.loads(line) for line in text.splitlines())
    assert sorted(r["id"] for r in read_results(out)) == sorted(json.loads(line)["id"] for line in lines)
    assert len(text.splitlines()) == 2


def test_resume_drops_the_lines_of_superseded_episodes(tmp_path):
    """An episode run again leaves its old line behind; the next resume keeps only the newest, in its place."""
    suite = _static_suite(tmp_path, cells=NEAR + ", {name: far, scenario: {route: far, hour: 12.0}}", max_steps=2)
    out = tmp_path / "run"
    run_suite(suite, out=out, log_episodes=False)
    path = out / "results.jsonl"
    first, second = path.read_text().splitlines()
    rerun = json.loads(first) | {"wall_s": 123.0}  # the first episode again, appended after the second
    path.write_text(f"{first}\n{second}\n{json.dumps(rerun)}\n")
    expected = read_results(out)
    run_suite(suite, out=out, resume=True, log_episodes=False)  # nothing to run: only the rewrite
    assert path.read_text().splitlines() == [second, json.dumps(rerun)]
    assert read_results(out) == expected
    assert not (out / "results.jsonl.tmp").exists()
    # a line that is not a record: nothing is rewritten
    path.write_text(f"{first}\nnot json\n{second}\n{json.dumps(rerun)}\n")
    before = path.read_text()
    run_suite(suite, out=out, resume=True, log_episodes=False)
    assert path.read_text() == before


def test_the_report_of_a_partial_run_says_how_much_is_missing(tmp_path):
    from eval.report import write_report

    suite = _static_suite(tmp_path, cells=NEAR + ", {name: far, scenario: {route: far, hour: 12.0}}", max_steps=2)
    out = tmp_path / "run"
    run_suite(suite, out=out, log_episodes=False)
    write_report(out, tmp_path / "full")
    assert "A partial run" not in (tmp_path / "full" / "README.md").read_text()
    path = out / "results.jsonl"
    path.write_text(path.read_text().splitlines(keepends=True)[0])  # as if stopped after one episode
    readme = (write_report(out, tmp_path / "half") / "README.md").read_text()
    assert "**A partial run: 1 of its 2 planned episodes.**" in readme and "--resume" in readme
    assert "Partial: `distance` 1 of 2." in readme and "Complete:" not in readme  # names the unfinished suite


def test_the_report_leaves_out_superseded_and_unplanned_lines(tmp_path):
    """A resumed run stopped before it ran an episode again must not table that episode's old line."""
    from eval.report import write_report

    suite = _static_suite(tmp_path, cells=NEAR + ", {name: far, scenario: {route: far, hour: 12.0}}", max_steps=2)
    out = tmp_path / "run"
    run_suite(suite, out=out, log_episodes=False)
    path = out / "results.jsonl"
    near, far = (json.loads(line) for line in path.read_text().splitlines())
    old = far | {"detector_version": "0ldweights000", "R_total": -999.0}  # of weights retrained since
    gone = near | {"id": near["id"].replace("static", "dqn-old"), "policy": "dqn-old"}  # a policy the suite dropped
    path.write_text("".join(json.dumps(r) + "\n" for r in (near, old, gone)))
    report = write_report(out, tmp_path / "tables")
    readme = (report / "README.md").read_text()
    assert "**A partial run: 1 of its 2 planned episodes.**" in readme
    assert "**1 superseded episodes left out:**" in readme and "no longer has" in readme
    copied = [json.loads(line) for line in (report / "results.jsonl").read_text().splitlines()]
    assert len(copied) == 3  # the results file travels whole; only the tables leave lines out
    table = (report / "table2_distance.md").read_text()
    assert "-999" not in table and "dqn-old" not in table
    path.write_text(json.dumps(old) + "\n")  # nothing current: a clear error, nothing written
    with pytest.raises(FileNotFoundError, match="1 superseded"):
        write_report(out, tmp_path / "none")
    assert not (tmp_path / "none").exists()


def test_a_run_goes_episode_by_episode_across_cells(tmp_path):
    suite = _static_suite(tmp_path, cells=NEAR + ", {name: far, scenario: {route: far, hour: 12.0}}", episodes=2, max_steps=2)
    out = tmp_path / "run"
    run_suite(suite, out=out, log_episodes=False)
    order = [json.loads(line)["id"] for line in (out / "results.jsonl").read_text().splitlines()]
    assert order == ["distance/near/yolov8n-onnx/static/0", "distance/far/yolov8n-onnx/static/0",
                     "distance/near/yolov8n-onnx/static/1", "distance/far/yolov8n-onnx/static/1"]
