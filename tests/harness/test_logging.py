"""Episode logging (MCAP, Rerun), run manifests and ``harness view``: synthetic episodes, no SAPIEN, no detector.

Files are checked by readers that are not ours: mcap's Python reader in
strict mode (CRCs, index against data), Rerun's own chunk reader and
``rerun rrd verify``, and (optional) the TypeScript ``@mcap/core`` reader.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from harness.logging import EpisodeLogger, LogConfig, episode_paths, parse_formats
from harness.logging.bench import synthetic_steps

REPO = Path(__file__).resolve().parents[2]
STEPS = 12  # actions after the reset frame: 13 logged steps
RUN, EPISODE = "run-test", "ep-0003"


def _rerun_cli() -> list[str]:
    from harness.logging.commands import _rerun_executable

    return _rerun_executable()


def _log_episode(out_dir: Path, formats=("mcap", "rrd"), steps: int = STEPS, **kwargs) -> tuple[EpisodeLogger, list[tuple]]:
    data = list(synthetic_steps(steps, seed=1))
    scenario = {"seed": 7, "route": "far", "camera": {"base_hfov_deg": 50.0, "width": 320, "height": 240}}
    log = EpisodeLogger(out_dir, RUN, EPISODE, formats=formats, config={"suite": "unit", "lr": 1e-3, "nested": {"k": [1, 2]}},
                        scenario_json=json.dumps(scenario), **kwargs)
    for step, frame, dets, info, action, reward in data:
        log.log_step(step, frame, dets, info, action, reward)
    return log, data


@pytest.fixture(scope="module")
def episode(tmp_path_factory):
    """One 13-step episode written to both formats, and the data it was written from."""
    out = tmp_path_factory.mktemp("episode")
    log, data = _log_episode(out)
    paths = log.close({"return": 12.5, "steps": STEPS, "end_reason": "truncated"})
    return out, paths, data


# --- files and names ----------------------------------------------------------------------
def test_files_get_final_names_on_close(episode):
    out, paths, _ = episode
    assert paths == {"mcap": out / f"{EPISODE}.mcap", "rrd": out / f"{EPISODE}.rrd"}
    assert all(p.is_file() and p.stat().st_size > 10_000 for p in paths.values())
    assert not list(out.glob("*.partial.*"))
    assert (out / "ptz-harness.rbl").is_file()  # the folder's Rerun layout


def test_formats_flag_and_config():
    assert parse_formats("mcap,rrd") == ("mcap", "rrd")
    assert parse_formats("rrd") == ("rrd",)
    assert parse_formats(["mcap", "mcap"]) == ("mcap",)
    assert parse_formats("all") == ("mcap", "rrd")
    assert parse_formats("none") == () == parse_formats("")
    with pytest.raises(ValueError, match="known: mcap, rrd"):
        parse_formats("mp4")
    assert LogConfig(formats="rrd").formats == ("rrd",)
    with pytest.raises(ValueError):
        LogConfig(jpeg_quality=0)


def test_one_format_and_none(tmp_path):
    log, _ = _log_episode(tmp_path / "a", formats=("rrd",), steps=2)
    assert set(log.close()) == {"rrd"}
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == [f"{EPISODE}.rrd", "ptz-harness.rbl"]
    off = EpisodeLogger(tmp_path / "b", RUN, EPISODE, formats=())
    off.log_step(0, None, None, {})
    assert off.close() == {} and not (tmp_path / "b").exists()


def test_log_env_and_config(tmp_path):
    """``log_env`` takes the frame and detections from the (unwrapped) env, as after reset and step."""
    from types import SimpleNamespace

    from harness.logging import read_rrd

    log = EpisodeLogger.from_config(LogConfig(formats="rrd", flush_every=2), tmp_path, RUN, "ep-env",
                                    scenario_json={"camera": {"base_hfov_deg": 40.0}})
    for step, frame, dets, info, action, reward in synthetic_steps(3):
        env = SimpleNamespace(unwrapped=SimpleNamespace(frame=SimpleNamespace(rgb=frame), detections=dets))
        log.log_env(env, info, action, reward)
    log.close()
    r = read_rrd(tmp_path / "ep-env.rrd")
    assert sorted(r.boxes["camera/image/detections"]) == [0, 1, 2, 3]
    assert r.texts["agent/action"][0].startswith("reset")


def test_bad_episode_id(tmp_path):
    with pytest.raises(ValueError, match="plain file stem"):
        EpisodeLogger(tmp_path, RUN, "../x")


# --- MCAP ----------------------------------------------------------------------------------
def test_mcap_round_trip(episode):
    import cv2

    from harness.logging import read_mcap

    _, paths, data = episode
    c = read_mcap(paths["mcap"])  # strict: chunk CRCs, data-section CRC, index against data
    n = len(data)
    assert c.complete
    for topic in ("/camera/image", "/camera/calibration", "/camera/detections", "/camera/ground_truth", "/world/scene",
                  "/agent/step", "/agent/log"):
        assert c.count(topic) == n, topic
    assert c.count("/tf") == 2 * n
    assert c.schemas["/camera/image"] == "foxglove.CompressedImage"
    assert c.schemas["/camera/detections"] == "foxglove.ImageAnnotations"
    assert c.schemas["/tf"] == "foxglove.FrameTransform"
    assert c.schemas["/agent/step"] == "ptz_harness.Step"

    times = [t for t, _ in c.messages["/agent/step"]]
    assert times == sorted(times) and len(set(times)) == n

    for (step, frame, dets, info, action, reward), img, ann, gt, st in zip(
            data, c.decoded("/camera/image"), c.decoded("/camera/detections"), c.decoded("/camera/ground_truth"),
            c.decoded("/agent/step")):
        # the frame: a JPEG of the right size, close to the original
        assert img.format == "jpeg" and img.frame_id == "camera_optical"
        decoded = cv2.cvtColor(cv2.imdecode(np.frombuffer(img.data, np.uint8), cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
        assert decoded.shape == frame.shape
        assert np.abs(decoded.astype(int) - frame).mean() < 6
        # detections: one LINE_LOOP and one "class score" text per box, corners at the box
        assert len(ann.points) == len(ann.texts) == len(dets)
        for pts, text, box, name, score in zip(ann.points, ann.texts, dets.boxes, dets.class_names, dets.scores):
            assert pts.type == pts.LINE_LOOP and len(pts.points) == 4
            xy = np.array([(p.x, p.y) for p in pts.points])
            np.testing.assert_allclose(xy.min(0), box[:2], atol=1e-3)
            np.testing.assert_allclose(xy.max(0), box[2:], atol=1e-3)
            assert text.text == f"{name} {score:.2f}"
        n_gt = (info["gt_box"] is not None) + (step % 2)  # the target, and a decoy on odd steps
        assert len(gt.points) == len(gt.texts) == n_gt
        if n_gt:
            assert gt.texts[-1].text == ("gt decoy" if step % 2 else "gt 80%")
        # the step's numbers
        assert st.step == step
        assert st.confidence == pytest.approx(info["confidence"])
        assert st.zoom == pytest.approx(info["zoom"]) and st.pan_deg == pytest.approx(info["pan"])
        np.testing.assert_allclose([st.s_x, st.s_y, st.s_a], info["state"], rtol=1e-6)
        assert st.num_detections == len(dets) and st.detected == info["detected"]
        if step == 0:
            assert st.action == -1 and st.action_name == "reset" and math.isnan(st.reward) and math.isnan(st.r_pos)
        else:
            assert st.action == action and st.reward == pytest.approx(reward)
            assert st.r_pos == pytest.approx(info["r_pos"]) and st.r_con == pytest.approx(info["r_con"])
            assert st.total_reward == pytest.approx(info["total_reward"])
    assert c.decoded("/agent/step")[-1].end_reason == "truncated"
    assert "episode ends: truncated" in c.decoded("/agent/log")[-1].message

    # the PTZ pose and the camera model follow the scenario's camera
    tf = c.decoded("/tf")
    assert {(m.parent_frame_id, m.child_frame_id) for m in tf} == {("world", "camera"), ("camera", "camera_optical")}
    cal = c.decoded("/camera/calibration")[0]
    f = 160 / math.tan(math.radians(50.0) / 2) * data[0][3]["zoom"]
    assert (cal.width, cal.height) == (320, 240) and cal.K[0] == pytest.approx(f)

    # metadata: run config, scenario, episode ids, summary
    assert c.json("config") == {"suite": "unit", "lr": 1e-3, "nested": {"k": [1, 2]}}
    assert c.metadata["config"]["nested.k"] == "[1, 2]"
    assert c.json("scenario")["route"] == "far"
    assert c.json("episode")["run_id"] == RUN and c.json("episode")["episode_id"] == EPISODE
    summary = c.json("summary")
    assert summary["return"] == 12.5 and summary["steps_logged"] == len(data)


def test_camera_pose_matches_the_world_model():
    from scipy.spatial.transform import Rotation

    from harness.logging.record import OPTICAL_FROM_BODY_XYZW, camera_quaternion_xyzw

    for pan, tilt in ((0.0, 0.0), (30.0, -10.0), (-120.0, 15.0)):
        want = Rotation.from_euler("ZY", [pan, -tilt], degrees=True)
        got = Rotation.from_quat(camera_quaternion_xyzw(pan, tilt))
        assert (want.inv() * got).magnitude() < 1e-9
    # optical frame: z forward (= body x), x right (= body -y), y down (= body -z)
    opt = Rotation.from_quat(OPTICAL_FROM_BODY_XYZW).as_matrix()
    np.testing.assert_allclose(opt, [[0, 0, 1], [-1, 0, 0], [0, -1, 0]], atol=1e-12)


# --- Rerun ---------------------------------------------------------------------------------
def test_rrd_round_trip(episode):
    from harness.logging import read_rrd

    _, paths, data = episode
    r = read_rrd(paths["rrd"])
    n = len(data)
    assert r.application_id == "ptz-harness" and r.recording_id == f"{RUN}/{EPISODE}"
    assert r.rows["camera/image"] == n
    assert r.rows["camera/image/detections"] == n and r.rows["camera/image/ground_truth"] == n
    assert r.rows["agent/action"] == n
    for step, frame, dets, info, action, reward in data:
        assert r.boxes["camera/image/detections"][step] == len(dets)
        assert r.labels["camera/image/detections"][step] == [f"{c} {s:.2f}" for c, s in zip(dets.class_names, dets.scores)]
        want = (["gt 80%"] if info["gt_box"] is not None else []) + (["gt decoy"] if step % 2 else [])
        assert r.labels["camera/image/ground_truth"][step] == want
        assert r.scalars["metrics/confidence"][step] == pytest.approx(info["confidence"])
        assert r.scalars["ptz/zoom"][step] == pytest.approx(info["zoom"])
        assert r.scalars["ptz/pan"][step] == pytest.approx(info["pan"])
        assert r.scalars["state"][step] == pytest.approx([float(v) for v in info["state"]], rel=1e-6)
        if step > 0:
            assert r.scalars["metrics/reward"][step] == pytest.approx(reward)
            assert r.scalars["metrics/r_pos"][step] == pytest.approx(info["r_pos"])
            assert r.scalars["metrics/r_con"][step] == pytest.approx(info["r_con"])
    assert 0 not in r.scalars["metrics/reward"]  # the reset frame has no reward: a gap, not a zero
    assert r.texts["agent/action"][0].startswith("reset")
    assert "episode ends: truncated" in r.texts["agent/action"][n - 1]
    assert {"world/camera", "world/camera/image", "world/target"} <= set(r.rows)  # the 3-D view
    assert {"episode/config", "episode/scenario"} <= r.static
    assert r.rows["episode/summary"] == 1


def test_rrd_verify(episode):
    out, paths, _ = episode
    for f in (paths["rrd"], out / "ptz-harness.rbl"):
        res = subprocess.run([*_rerun_cli(), "rrd", "verify", str(f)], capture_output=True, text=True, timeout=60)
        assert res.returncode == 0, res.stderr[-2000:]


def test_blueprint_file_lays_out_the_episode(episode):
    from rerun.chunk import RrdReader

    out, _, _ = episode
    stores = RrdReader(out / "ptz-harness.rbl").blueprints()
    assert len(stores) == 1 and stores[0].application_id == "ptz-harness"


# --- a killed writer ---------------------------------------------------------------------------
_CHILD = """
import sys, time
from harness.logging import EpisodeLogger
from harness.logging.bench import synthetic_steps
# A 60 s batcher tick: only the logger's own flushes put steps on disk (every 5 steps, then one
# blocking flush, so what is on disk does not depend on how fast the SDK's writer thread is).
log = EpisodeLogger(sys.argv[1], "run-kill", "ep-0", flush_every=5, rrd_flush_tick_s=60.0)
for step, frame, dets, info, action, reward in synthetic_steps(11):
    log.log_step(step, frame, dets, info, action, reward)
log.flush()
print("logged", log.steps, flush=True)
time.sleep(60)  # alive until the test kills it
"""


def test_killed_writer_keeps_its_flushed_steps(tmp_path):
    from harness.logging import read_mcap, read_rrd, recover_mcap
    from mcap.exceptions import McapError

    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen([sys.executable, "-c", _CHILD, str(tmp_path)], stdout=subprocess.PIPE, text=True, env=env, cwd=REPO)
    try:
        line = proc.stdout.readline()
        assert line.strip() == "logged 12", line
    finally:
        os.kill(proc.pid, signal.SIGKILL)  # mid-episode: close() never runs
        proc.wait(timeout=30)
    partial = episode_paths(tmp_path, "ep-0", partial=True)
    assert partial["mcap"].is_file() and partial["rrd"].is_file()
    assert not episode_paths(tmp_path, "ep-0")["mcap"].exists()

    # MCAP: refused by the strict reader as unfinished, readable up to the last flush (step 10 of 12 at least)
    with pytest.raises(McapError, match="no MCAP footer"):
        read_mcap(partial["mcap"])
    c = read_mcap(partial["mcap"], allow_truncated=True)
    steps = [m.step for m in c.decoded("/agent/step")]
    assert not c.complete and steps == list(range(len(steps))) and 10 <= len(steps) <= 12
    assert c.count("/camera/image") >= len(steps)
    assert c.json("episode")["run_id"] == "run-kill"
    fixed = tmp_path / "recovered.mcap"
    assert recover_mcap(partial["mcap"], fixed) >= 9 * len(steps)
    assert [m.step for m in read_mcap(fixed).decoded("/agent/step")] == steps  # strict read of the repaired file

    # Rerun: no footer, but every flushed step is there and Rerun's verifier accepts the data
    r = read_rrd(partial["rrd"])
    assert r.recording_id == "run-kill/ep-0"
    assert 10 <= r.rows["camera/image"] <= 12
    assert sorted(r.scalars["metrics/confidence"]) == list(range(r.rows["camera/image"]))
    res = subprocess.run([*_rerun_cli(), "rrd", "verify", "--check-footers", "false", str(partial["rrd"])],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr[-2000:]


def test_exception_leaves_valid_partial_files(tmp_path):
    from harness.logging import read_mcap, read_rrd

    with pytest.raises(RuntimeError):
        with EpisodeLogger(tmp_path, RUN, "ep-x") as log:
            for step, frame, dets, info, action, reward in synthetic_steps(3):
                log.log_step(step, frame, dets, info, action, reward)
            raise RuntimeError("env crashed")
    partial = episode_paths(tmp_path, "ep-x", partial=True)
    assert not episode_paths(tmp_path, "ep-x")["mcap"].exists()
    c = read_mcap(partial["mcap"])  # finished (strict read passes), just not called complete
    assert c.count("/agent/step") == 4 and c.json("summary")["aborted"] is True
    assert "env crashed" in c.json("summary")["reason"]
    assert read_rrd(partial["rrd"]).rows["camera/image"] == 4


# --- the TypeScript MCAP reader (optional) ------------------------------------------------------
_JS = r"""
const fs = require("fs");
const { McapIndexedReader, McapStreamReader } = require("@mcap/core");
const { loadDecompressHandlers, protobufFromBinaryDescriptor } = require("@mcap/support");
(async () => {
  const buf = fs.readFileSync(process.argv[2]);
  const decompressHandlers = await loadDecompressHandlers();
  const readable = { size: async () => BigInt(buf.length),
    read: async (off, size) => new Uint8Array(buf.buffer, buf.byteOffset + Number(off), Number(size)) };
  const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
  const counts = {}, types = {}, confidences = [];
  for await (const msg of reader.readMessages()) {
    const ch = reader.channelsById.get(msg.channelId), schema = reader.schemasById.get(ch.schemaId);
    counts[ch.topic] = (counts[ch.topic] || 0) + 1;
    types[schema.name] = types[schema.name] || protobufFromBinaryDescriptor(schema.data).lookupType(schema.name);
    const m = types[schema.name].decode(msg.data);
    if (ch.topic === "/agent/step") confidences.push(m.confidence);
  }
  const metadata = [];
  for await (const m of reader.readMetadata()) metadata.push(m.name);
  const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
  stream.append(new Uint8Array(buf.buffer, buf.byteOffset, buf.length));
  let streamed = 0, rec;
  while ((rec = stream.nextRecord())) if (rec.type === "Message") streamed++;
  console.log(JSON.stringify({ counts, confidences, metadata, streamed, done: stream.done() }));
})().catch((e) => { console.error(e); process.exit(1); });
"""


def _node_modules() -> Path | None:
    """Where ``@mcap/core`` and ``@mcap/support`` are installed, if anywhere.

    Install once with ``npm install --prefix ~/.cache/ptz-harness/node @mcap/core @mcap/support``
    (or point ``PTZ_NODE_MODULES`` at a ``node_modules`` folder); the test never downloads.
    """
    candidates = [os.environ.get("PTZ_NODE_MODULES"), str(Path.home() / ".cache/ptz-harness/node/node_modules"),
                  str(REPO / "node_modules")]
    for c in candidates:
        if c and (Path(c) / "@mcap/core").is_dir() and (Path(c) / "@mcap/support").is_dir():
            return Path(c)
    return None


def test_mcap_reads_with_the_typescript_library(episode, tmp_path):
    node, modules = shutil.which("node"), _node_modules()
    if node is None or modules is None:
        pytest.skip("node or @mcap/core + @mcap/support not installed (see _node_modules)")
    _, paths, data = episode
    script = tmp_path / "read.js"
    script.write_text(_JS)
    res = subprocess.run([node, str(script), str(paths["mcap"])], capture_output=True, text=True, timeout=60,
                         env={**os.environ, "NODE_PATH": str(modules)})
    assert res.returncode == 0, res.stderr[-2000:]
    out = json.loads(res.stdout)
    n = len(data)
    assert out["counts"]["/camera/image"] == n and out["counts"]["/tf"] == 2 * n
    assert out["confidences"] == pytest.approx([d[3]["confidence"] for d in data])
    assert set(out["metadata"]) == {"episode", "config", "scenario", "summary"}
    assert out["streamed"] == sum(out["counts"].values()) and out["done"]


# --- manifest --------------------------------------------------------------------------------
def test_manifest_contents(tmp_path):
    import rerun

    from harness.manifest import read_manifest, write_manifest

    cfg = {"suite": "distance", "episodes": np.int64(3), "lr": np.float32(0.5), "out": Path("runs/x")}
    path = write_manifest(tmp_path / "run", cfg, seeds=[0, 1, np.int64(2)], timings={"total_s": 12.5, "episodes_s": [4.0, 8.5]})
    assert path == tmp_path / "run" / "manifest.json"
    assert [p.name for p in path.parent.iterdir()] == ["manifest.json"]  # no temporary file left
    m = read_manifest(path.parent)
    assert m["config"] == {"suite": "distance", "episodes": 3, "lr": 0.5, "out": "runs/x"}
    assert m["seeds"] == [0, 1, 2]
    assert m["timings"] == {"total_s": 12.5, "episodes_s": [4.0, 8.5]}
    assert m["packages"]["key"]["rerun-sdk"] == rerun.__version__
    assert m["packages"]["key"]["numpy"] == np.__version__ and "numpy" in m["packages"]["all"]
    assert m["machine"]["cpu_count"] == os.cpu_count() and m["machine"]["python"] == sys.version.split()[0]
    assert len(m["config_sha256"]) == 64
    if shutil.which("git") and (REPO / ".git").exists():
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout.strip()
        assert m["git"]["revision"] == head and isinstance(m["git"]["dirty"], bool)
    # the same config gives the same digest; rewriting replaces the file
    again = read_manifest(write_manifest(tmp_path / "run", cfg, seeds=[0], timings={}, all_packages=False))
    assert again["config_sha256"] == m["config_sha256"] and again["seeds"] == [0] and "all" not in again["packages"]


# --- harness view and the benchmark ------------------------------------------------------------
def test_view_finds_recordings_and_refuses_bad_input(episode, tmp_path):
    from harness.cli import UserError
    from harness.logging.commands import find_blueprint, find_recordings, view_command

    out, paths, _ = episode
    assert find_recordings(paths["rrd"]) == [paths["rrd"]]
    run = tmp_path / "run"
    (run / "a").mkdir(parents=True)
    for name in ("a/ep-1.rrd", "ep-0.rrd"):
        shutil.copy(paths["rrd"], run / name)
    assert find_recordings(run) == [run / "a/ep-1.rrd", run / "ep-0.rrd"]
    with pytest.raises(UserError, match="does not exist"):
        find_recordings(tmp_path / "missing")
    with pytest.raises(UserError, match="Foxglove"):
        find_recordings(paths["mcap"])
    (tmp_path / "fake.rrd").write_text("not a recording")
    with pytest.raises(UserError, match="not a Rerun recording"):
        find_recordings(tmp_path / "fake.rrd")
    (tmp_path / "empty").mkdir()
    with pytest.raises(UserError, match="no .rrd"):
        find_recordings(tmp_path / "empty")
    assert find_blueprint(paths["rrd"]) == out / "ptz-harness.rbl" and find_blueprint(run) is None
    cmd = view_command([paths["rrd"]], web=True, web_port=9099)
    assert cmd[-1] == str(paths["rrd"]) and "--web-viewer" in cmd
    assert cmd[cmd.index("--bind") + 1] == "127.0.0.1" and cmd[cmd.index("--web-viewer-port") + 1] == "9099"
    assert "--bind" not in view_command([paths["rrd"]])


def test_view_command_line(episode, tmp_path, capsys):
    from harness.cli import main

    _, paths, _ = episode
    with pytest.raises(SystemExit) as e:
        main(["view", str(tmp_path / "missing.rrd")])
    assert e.value.code == 2 and "does not exist" in " ".join(capsys.readouterr().err.split())  # rich wraps lines
    main(["view", str(paths["rrd"]), "--web", "--print"])
    printed = " ".join(capsys.readouterr().out.split())
    assert "--bind 127.0.0.1" in printed and str(paths["rrd"].name) in printed and printed.endswith("ptz-harness.rbl")


def test_screenshot_of_an_episode_from_the_headless_viewer(episode, tmp_path):
    from PIL import Image

    from harness.cli import main

    _, paths, _ = episode
    png = tmp_path / "shot.png"
    main(["view", str(paths["rrd"]), "--screenshot", str(png), "--step", "6"])
    img = np.asarray(Image.open(png).convert("RGB"), np.float32)
    assert img.shape == (1080, 1920, 3)
    assert img.std() > 10  # the viewer drew panels, not a blank window


def test_logging_overhead_runs():
    from harness.logging import logging_overhead

    figures = logging_overhead(steps=4, verbose=False)
    assert set(figures) == {"both", "both_cpu", "mcap", "rrd", "jpeg", "close_ms"} and all(v > 0 for v in figures.values())


def test_import_stays_light():
    code = textwrap.dedent("""
        import sys, harness, harness.logging, harness.manifest, harness.logging.commands
        heavy = [m for m in ("rerun", "mcap", "mcap_protobuf", "foxglove_schemas_protobuf", "google.protobuf", "cv2")
                 if m in sys.modules]
        print(heavy)
    """)
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env={**os.environ, "PYTHONPATH": str(REPO)},
                         timeout=60)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"
