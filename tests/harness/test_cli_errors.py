"""Every error a user can cause ends with one message and exit code 2, through the CLI."""

import pytest

from harness.cli import main


def _fails_with(capsys, argv, *words):
    with pytest.raises(SystemExit) as e:
        main(argv)
    out = capsys.readouterr()
    text = " ".join((out.out + out.err).split())
    assert e.value.code == 2, text
    assert "Traceback" not in text
    for w in words:
        assert w in text, text
    return text


def test_data_set_commands_check_their_inputs(capsys, tmp_path):
    _fails_with(capsys, ["detectors", "dataset", "--out", str(tmp_path / "ds"), "--hard-negatives-of", "frcnn-onx"],
                "unknown detector", "did you mean 'frcnn-onnx'")
    _fails_with(capsys, ["detectors", "evaluate", "--data", str(tmp_path / "none")], "no val split", "none")
    _fails_with(capsys, ["detectors", "evaluate", "--data", str(tmp_path), "--split", "test"], "--split must be val or train")
    _fails_with(capsys, ["detectors", "evaluate", "--data", str(tmp_path), "--weights", str(tmp_path / "w.onnx")],
                "exactly one --detector")
    assert not (tmp_path / "ds").exists()


def test_unknown_detector(capsys, tmp_path):
    _fails_with(capsys, ["run", "smoke", "--detectors", "yolo9000", "--out", str(tmp_path / "r")], "unknown detector", "yolo9000")
    _fails_with(capsys, ["train", "detector=yolo9000", f"out={tmp_path / 't'}"], "unknown detector")


def test_false_positive_count_checks_its_detectors_and_weights(capsys, tmp_path):
    out = ["--out", str(tmp_path / "fp")]
    _fails_with(capsys, ["detectors", "false-positives", "--detector", "frcnn-onxx", *out], "unknown detector", "did you mean 'frcnn-onnx'")
    _fails_with(capsys, ["detectors", "false-positives", "--weights", str(tmp_path / "w.pt"), *out], "exactly one --detector", "got 4")
    _fails_with(capsys, ["detectors", "false-positives", "--detector", "frcnn", "--weights", str(tmp_path / "w.pt"), *out],
                "no such file", "w.pt")
    assert not (tmp_path / "fp").exists()  # nothing rendered or written


def test_unknown_policy_and_suite(capsys, tmp_path):
    _fails_with(capsys, ["run", "smoke", "--policy", "dqm", "--out", str(tmp_path / "r")], "unknown policy", "did you mean")
    _fails_with(capsys, ["run", "smokee", "--out", str(tmp_path / "r")], "unknown suite", "did you mean 'smoke'")


def test_unknown_command_and_option(capsys):
    _fails_with(capsys, ["suitez"], "No such command", "suitez")
    _fails_with(capsys, ["run", "smoke", "--episodez", "3"], "No such option", "--episodez")


def test_existing_run_folder_is_kept(capsys, tmp_path):
    run = tmp_path / "r"
    run.mkdir()
    (run / "results.jsonl").write_text('{"kept": true}\n')
    _fails_with(capsys, ["run", "smoke", "--out", str(run)], "already holds a run", "--resume")
    assert (run / "results.jsonl").read_text() == '{"kept": true}\n'


def test_bad_config_names_the_key(capsys, tmp_path):
    cfg = tmp_path / "bad.yaml"
    cfg.write_text("total_timestep: 10\n")
    _fails_with(capsys, ["train", "-c", str(cfg)], "total_timestep")


def test_unreadable_policy_checkpoint(capsys, tmp_path):
    bad = tmp_path / "policy.zip"
    bad.write_bytes(b"not a zip")
    _fails_with(capsys, ["run", "smoke", "--policy", f"dqn:{bad}", "--out", str(tmp_path / "r")], "could not load policy")


def test_no_render_device(capsys, monkeypatch):
    import sapien

    def no_device(*args, **kwargs):
        raise RuntimeError("failed to find a rendering device")

    monkeypatch.setattr(sapien, "Scene", no_device)
    _fails_with(capsys, ["scenes", "bench", "--frames", "1"], "could not start a renderer", "lavapipe")


def test_nested_training_overrides_are_checked_on_load(capsys, tmp_path):
    _fails_with(capsys, ["train", "reward.use_poss=false", f"out={tmp_path / 't'}"], "reward.use_poss", "unknown key", "use_pos")
    _fails_with(capsys, ["train", "scenarios.decoy_prob=lots", f"out={tmp_path / 't'}"], "scenarios.decoy_prob")


def test_suite_cell_distribution_is_checked_on_load(capsys, tmp_path):
    suite = tmp_path / "bad.yaml"
    suite.write_text("name: bad\ntable: smoke\ncells:\n  - {name: c, distribution: {weather: [clear]}}\n")
    _fails_with(capsys, ["run", str(suite), "--out", str(tmp_path / "r")], "distribution.weather", "did you mean")


def test_unreadable_detector_weights_and_training_checkpoint(capsys, tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"not a checkpoint" * 10_000)  # big enough to be tried, not a model
    _fails_with(capsys, ["detectors", "export", "frcnn", "--weights", str(bad), "--out", str(tmp_path / "x.onnx")],
                "could not load", "bad.pt")
    bad.write_bytes(b"x" * 16)
    _fails_with(capsys, ["detectors", "export", "frcnn", "--weights", str(bad), "--out", str(tmp_path / "x.onnx")],
                "too small to be a model")
    run = tmp_path / "train"
    (run / "checkpoints").mkdir(parents=True)
    (run / "checkpoints" / "dqn_100_steps.zip").write_bytes(b"not a zip")
    _fails_with(capsys, ["train", "--resume", f"out={run}", "total_timesteps=200"], "could not load checkpoint")


def test_learning_curve_of_a_folder_without_episodes(capsys, tmp_path):
    _fails_with(capsys, ["learning-curve", str(tmp_path)], "no monitor files")
    (tmp_path / "monitor").mkdir()
    (tmp_path / "monitor" / "env0-from0000000.monitor.csv").write_text('#{"t_start": 1.0}\nr,l,t,end_reason\n')
    _fails_with(capsys, ["learning-curve", str(tmp_path)], "no finished episodes")


def test_policy_map_needs_a_learned_policy(capsys, tmp_path):
    _fails_with(capsys, ["policy-map", "servo", "--out", str(tmp_path / "m.png")], "baseline", "learned policy")
    _fails_with(capsys, ["policy-map", "dqm"], "unknown policy", "did you mean")


def test_training_scenes_names_a_bad_grouping_or_folder(capsys, tmp_path):
    _fails_with(capsys, ["training-scenes", str(tmp_path), "--by", "weather,wether"], "unknown grouping wether", "lighting")
    _fails_with(capsys, ["training-scenes", str(tmp_path)], "no training config", "--config")
    _fails_with(capsys, ["training-scenes", "harness/shipped_policies/dqn", "--from-step", "10000000"], "no episode ended after")


def test_surrogate_commands_name_what_is_wrong(capsys, tmp_path):
    _fails_with(capsys, ["surrogate-eval", "servo", "--suite", "confidence", "--config", "harness/configs/dqn.yaml"], "not both")
    _fails_with(capsys, ["surrogate-eval", "servo", "--suite", "confidense"], "unknown suite", "did you mean 'confidence'")
    _fails_with(capsys, ["surrogate-eval", "servo", "--config", str(tmp_path / "none.yaml")], "none.yaml")
    _fails_with(capsys, ["surrogate-eval", "servo", "--cell", "far"], "--cell", "--suite")
    _fails_with(capsys, ["surrogate-eval", "servo", "--suite", "attempts", "--cell", "target los"], "no such cell", "did you mean 'target lost'")
    _fails_with(capsys, ["surrogate-eval", "servo", "--suite", "attempts", "--cell", "drive"], "'drive'", "fixes or cycles")
    _fails_with(capsys, ["surrogate-eval", "servo", "--suite", "false-target"], "decoy")
    _fails_with(capsys, ["surrogate-eval", "servo", "--detector", "ssdlite-onnx", "--episodes", "1"],
                "harness detectors response --detector ssdlite-onnx")
    out = tmp_path / "table.json"
    _fails_with(capsys, ["detectors", "response", "--detector", "yolov8m-onnx", "--out", str(out)], "unknown detector", "did you mean")
    assert not out.exists()


def test_first_frames_checks_its_candidate_weights(capsys, tmp_path):
    weights = tmp_path / "w.onnx"
    _fails_with(capsys, ["first-frames", "false-target", "--weights", str(weights)], "exactly one detector", "suite default")
    _fails_with(capsys, ["first-frames", "false-target", "--detectors", "yolov8n-onnx,frcnn-onnx", "--weights", str(weights)],
                "exactly one detector", "yolov8n-onnx, frcnn-onnx")
    _fails_with(capsys, ["first-frames", "false-target", "--detectors", "frcnn-onnx", "--weights", str(weights)], "no such file", "w.onnx")
    weights.write_bytes(b"")
    _fails_with(capsys, ["first-frames", "false-targte", "--detectors", "frcnn-onnx", "--weights", str(weights)],
                "unknown suite", "did you mean 'false-target'")
