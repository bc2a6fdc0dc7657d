"""The UDP bridge: protocol, chunking, authentication, idempotence, fuzzing, and remote == local episodes.

Every socket here is on 127.0.0.1 with an ephemeral port. The server runs
in a thread of the test process and shares its SAPIEN world with the local
env; the tests never use both at once.
"""

from __future__ import annotations

import os
import random
import select
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import harness  # noqa: F401 - registers the envs
from harness.remote.client import ClientConfig, RemoteClient, RemoteError, RemoteTimeout
from harness.remote.protocol import (
    FLAG_AUTH,
    HEADER,
    MAGIC,
    MAX_REQUEST_BYTES,
    PROTOCOL_VERSION,
    TAG_SIZE,
    Message,
    MsgType,
    ProtocolError,
    Reassembler,
    decode_datagram,
    decode_value,
    encode_message,
    encode_value,
    make_key,
    pack_payload,
    unpack_payload,
)
from harness.remote.server import PTZServer, ServerConfig, check_bind_host, parse_address

TMP_WEIGHTS = Path("/tmp/yolo_runs/t/weights/best.onnx")
ACTIONS = [4, 4, 0, 1, 6, 2, 3, 5, 4, 6]


# --- fixtures -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def detector_name() -> str:
    """``yolov8n-onnx`` once its weights ship, else a throwaway smoke model (``PTZ_TEST_DETECTOR`` overrides)."""
    from detectors.registry import WEIGHTS_DIR, register

    if os.environ.get("PTZ_TEST_DETECTOR"):
        return os.environ["PTZ_TEST_DETECTOR"]
    if (WEIGHTS_DIR / "yolov8n.onnx").is_file():
        return "yolov8n-onnx"
    if TMP_WEIGHTS.is_file():
        # a low threshold so the untrained model reports boxes and the states are not all zero
        register("tmp-yolo", "detectors.onnx:OnnxDetector", weights=str(TMP_WEIGHTS), conf=0.001)
        return "tmp-yolo"
    pytest.skip("no detector weights: neither detectors/weights/yolov8n.onnx nor the smoke model")


@pytest.fixture(autouse=True)
def _no_secret_from_environment(monkeypatch):
    monkeypatch.delenv("PTZ_SECRET", raising=False)


@pytest.fixture(scope="module")
def server(detector_name):
    from detectors.registry import make_detector

    srv = PTZServer(ServerConfig(port=0, detector=detector_name, warmup=False), detector=make_detector(detector_name))
    srv.start()
    yield srv
    srv.stop()


FOG_NIGHT = dict(weather="fog", hour=21.0, route="near", seed=3)


def _episode(env, fog_steps: int = 2) -> list:
    """Episode A: reset(seed=7) and ACTIONS; episode B: a given night-fog scenario, ``fog_steps`` stays."""
    from scenes.spec import ScenarioSpec

    obs, info = env.reset(seed=7)
    out = [(obs, info)]
    for a in ACTIONS:
        out.append(env.step(a))
    spec = ScenarioSpec.with_weather(**FOG_NIGHT)
    out.append(env.reset(options={"scenario": spec}))
    for _ in range(fog_steps):
        out.append(env.step(6))
    return out


@pytest.fixture(scope="module")
def reference(detector_name):
    """The local ``PTZ-v0`` episode every remote run must reproduce, and its last frame."""
    env = gym.make("PTZ-v0", detector=detector_name)
    try:
        ep = _episode(env)
        frame = env.unwrapped.frame.rgb.copy()
    finally:
        env.close()
    return ep, frame


def assert_same(a, b, path="") -> None:
    """Equal values of equal types, arrays equal in dtype, shape and every bit."""
    if isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray), path
        assert a.dtype == b.dtype and a.shape == b.shape, path
        assert np.array_equal(a, b, equal_nan=a.dtype.kind == "f"), f"{path}: {a} != {b}"
    elif isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), f"{path}: keys {sorted(a)} != {sorted(b)}"
        for k in a:
            assert_same(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, (list, tuple)):
        assert type(a) is type(b) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]")
    else:
        assert type(a) is type(b) and a == b, f"{path}: {a!r} != {b!r}"


def _hello(detector=None, **kw) -> dict:
    return {"protocol": PROTOCOL_VERSION, "env_id": "PTZ-v0", "detector": detector, **kw}


# --- protocol -------------------------------------------------------------------------------------
def test_values_round_trip_exactly():
    info = {
        "state": np.array([0.1, -0.3333333, 33.333332], np.float32),
        "camera_xyz": np.array([0.0, 0.0, 8.0]),
        "box": None,
        "confidence": 0.123456789012345,
        "detected": True,
        "steps": 3,
        "pan": np.float64(-7.8),
        "n": np.int64(2**40),
        "t": (1, "a", np.float32(0.1)),
        "nested": {"ids": np.arange(6, dtype=np.int64).reshape(2, 3), "empty": np.zeros((0, 4), np.float32)},
        "nan": float("nan"),
    }
    back = decode_value(encode_value(info))
    assert np.isnan(back.pop("nan")) and np.isnan(info.pop("nan"))
    assert_same(info, back)
    body, blob = unpack_payload(pack_payload({"info": info}, b"\xff\xd8jpeg"))
    assert_same(body["info"], info)
    assert blob == b"\xff\xd8jpeg"
    with pytest.raises(TypeError):
        encode_value({"x": object()})
    with pytest.raises(ValueError):
        decode_value({"__nd__": ["float32", [3], [1.0]]})  # shape does not match the data
    with pytest.raises(ValueError):
        decode_value({"__nd__": ["object", [1], [1]]})


@pytest.mark.parametrize("key", [None, b"s3cret"])
@pytest.mark.parametrize("size", [512, 1400, 65507])
def test_message_round_trip(key, size):
    blob = np.random.default_rng(0).bytes(20_000)
    msg = Message(MsgType.STEP_DONE, 0xDEADBEEF12345678, 42, {"obs": np.ones(3, np.float32), "reward": 0.5}, blob)
    dgrams = encode_message(msg, size, key)
    assert all(len(d) <= size for d in dgrams)
    assert HEADER.size == 28 and dgrams[0][:3] == MAGIC + bytes([PROTOCOL_VERSION])
    assert bool(dgrams[0][4] & FLAG_AUTH) == (key is not None)
    reasm = Reassembler()
    out = [reasm.add(decode_datagram(d, key), "peer") for d in dgrams]
    assert all(m is None for m in out[:-1])
    got = out[-1]
    assert (got.type, got.session, got.request_id, got.blob) == (msg.type, msg.session, msg.request_id, blob)
    assert_same(got.body, msg.body)
    assert len(reasm) == 0 and reasm.held_bytes == 0


def test_chunks_reordered_duplicated_and_lost():
    blob = np.random.default_rng(1).bytes(10_000)
    dgrams = encode_message(Message(MsgType.RESET_DONE, 7, 3, {"x": 1}, blob), 512)
    assert len(dgrams) > 10
    chunks = [decode_datagram(d) for d in dgrams]
    rng = random.Random(0)
    order = chunks[:] + rng.sample(chunks, 5)  # every chunk once plus five duplicates
    rng.shuffle(order)
    reasm = Reassembler()
    done = [m for m in (reasm.add(c, "a") for c in order) if m is not None]
    assert len(done) == 1 and done[0].blob == blob  # complete once; late duplicates start nothing complete
    # one chunk lost: never completes, and the half message expires
    reasm = Reassembler(ttl_s=1.0)
    for c in chunks[:-1]:
        assert reasm.add(c, "b", now=100.0) is None
    assert len(reasm) == 1
    reasm.add(chunks[0], "c", now=102.0)  # any later chunk sweeps expired ones
    assert reasm.dropped == 1 and len(reasm) == 1
    # the same message from two peers is kept apart; a chunk contradicting its message drops it
    reasm = Reassembler()
    reasm.add(chunks[0], "a")
    bad = decode_datagram(encode_message(Message(MsgType.RESET_DONE, 7, 3, {"x": 1}, blob + b"!"), 512)[1])
    with pytest.raises(ProtocolError):
        reasm.add(bad, "a")
    assert len(reasm) == 0
    # bounded: beyond max_pending the oldest half message goes
    reasm = Reassembler(max_pending=2)
    for rid in range(5):
        reasm.add(decode_datagram(encode_message(Message(MsgType.RESET_DONE, 7, rid, {}, blob), 512)[0]), "a")
    assert len(reasm) == 2 and reasm.dropped == 3


def _raw(mtype=MsgType.PING, flags=0, index=0, count=1, length=None, session=1, rid=1, total=None, payload=b"{}",
         version=PROTOCOL_VERSION, magic=MAGIC) -> bytes:
    length = len(payload) if length is None else length
    total = len(payload) if total is None else total
    return HEADER.pack(magic, version, int(mtype), flags, 0, index, count, length, session, rid, total) + payload


@pytest.mark.parametrize(
    "data, reason",
    [
        (b"PZ\x01", "short"),
        (_raw(magic=b"XX"), "magic"),
        (_raw(version=2), "version"),
        (_raw() + b"x", "length"),
        (_raw(length=5), "length"),
        (_raw(mtype=0x42), "type"),
        (_raw(flags=0x80), "flags"),
        (_raw(flags=FLAG_AUTH, length=2, payload=b"{}" + b"\0" * TAG_SIZE), "auth"),  # tagged, but no secret here
        (_raw(count=0), "chunk"),
        (_raw(index=3, count=2), "chunk"),
        (_raw(total=1), "chunk"),
        (_raw(count=2, total=MAX_REQUEST_BYTES + 1), "oversize"),
    ],
)
def test_decode_rejects_malformed(data, reason):
    with pytest.raises(ProtocolError) as e:
        decode_datagram(data, None, max_total=MAX_REQUEST_BYTES)
    assert e.value.reason == reason


def test_hmac_tags_checked():
    key = make_key("s3cret")
    d = encode_message(Message(MsgType.PING, 1, 1, {}), 512, key)[0]
    assert decode_datagram(d, key).type == MsgType.PING
    with pytest.raises(ProtocolError, match="bad HMAC"):
        decode_datagram(d, make_key("other"))
    flipped = bytearray(d)
    flipped[HEADER.size] ^= 1  # one payload bit
    with pytest.raises(ProtocolError, match="bad HMAC"):
        decode_datagram(bytes(flipped), key)
    with pytest.raises(ProtocolError, match="unauthenticated"):
        decode_datagram(encode_message(Message(MsgType.PING, 1, 1, {}), 512)[0], key)
    assert make_key("") is None and make_key(None) is None


def test_addresses():
    assert parse_address("127.0.0.1:5555") == ("127.0.0.1", 5555)
    assert parse_address("localhost:0") == ("127.0.0.1", 0)
    assert parse_address("[::1]:9") == ("::1", 9)
    assert parse_address(":7") == ("127.0.0.1", 7)
    for bad in ("nonsense", "127.0.0.1", "127.0.0.1:99999", "127.0.0.1:x", "example.com:5", "::1:5", "[::1]"):
        with pytest.raises(ValueError):
            parse_address(bad)
    check_bind_host("127.0.0.1", False)
    check_bind_host("::1", False)
    with pytest.raises(ValueError, match="--allow-remote"):
        check_bind_host("0.0.0.0", False)
    check_bind_host("0.0.0.0", True)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["serve", "--udp", "nonsense"], "HOST:PORT"),
        (["serve", "--udp", "0.0.0.0:5555"], "--allow-remote"),
        (["serve", "--udp", "127.0.0.1:70000"], "0-65535"),
        (["serve", "--udp", "127.0.0.1:0", "--detector", "nope"], "unknown detector"),
    ],
)
def test_cli_rejects_bad_input(args, needle, capsys):
    from harness.cli import main

    with pytest.raises(SystemExit) as e:
        main(args)
    assert e.value.code == 2
    err = " ".join(capsys.readouterr().err.split())  # rich wraps long lines
    assert err.startswith("error:") and needle in err and "Traceback" not in err


# --- server and client -----------------------------------------------------------------------------
def test_remote_episode_equals_local(server, reference, detector_name):
    ref, ref_frame = reference
    env = gym.make("PTZRemote-v0", address=server.address_text, detector=detector_name)
    try:
        from harness.env import PTZEnv

        assert env.observation_space == PTZEnv(detector=server.detector).observation_space
        got = _episode(env)
        assert_same(ref, got)
        frame = env.render()
        assert frame.shape == ref_frame.shape and frame.dtype == np.uint8
        assert np.abs(frame.astype(int) - ref_frame).mean() < 6  # JPEG at quality 90
        assert env.unwrapped.scenario.weather_name == "fog"
    finally:
        env.close()
    assert server.session is None  # CLOSE ended it


def test_remote_env_passes_checkers(server, detector_name):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("PTZRemote-v0", address=server.address_text, detector=detector_name, config={"frames": False})
    try:
        sb3_check_env(env.unwrapped)
        # includes: the same seed gives the same first obs; last, as its close check makes a second env,
        # which takes the simulator over
        check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()


def test_detections_come_along_when_asked(server, detector_name):
    env = gym.make("PTZRemote-v0", address=server.address_text, config={"frames": False, "detections": True})
    try:
        env.reset(seed=7)
        env.step(4)
        mine, theirs = env.unwrapped.detections, server.session.env.detections
        assert len(mine) == len(theirs)
        assert_same((mine.boxes, mine.scores, mine.class_ids), (theirs.boxes, theirs.scores, theirs.class_ids))
        assert env.render() is None  # no frames asked for
    finally:
        env.close()


def _recv_messages(sock: socket.socket, n: int, timeout_s: float = 30.0) -> list[tuple[bytes, Message]]:
    out, end = [], time.monotonic() + timeout_s
    while len(out) < n and time.monotonic() < end:
        sock.settimeout(end - time.monotonic())
        try:
            d = sock.recv(70_000)
        except socket.timeout:
            break
        chunk = decode_datagram(d)
        m = Reassembler().add(chunk)
        assert m is not None, "replies here fit one datagram"
        out.append((d, m))
    return out


def test_duplicate_commands_run_once(server, detector_name):
    c = RemoteClient(server.address_text)
    try:
        c.request(MsgType.HELLO, _hello(detector_name, frames=False, max_datagram=65507))
        # a multi-chunk request, chunks reversed with a duplicate: reassembled and run once
        from scenes.spec import ScenarioSpec

        rid = c._next_id
        c._next_id += 1
        spec = ScenarioSpec(route="far", seed=5).model_dump_json()
        parts = encode_message(Message(MsgType.RESET, c.session, rid, {"seed": 1, "scenario": spec}), 512)
        assert len(parts) > 1
        for d in [parts[0], *reversed(parts)]:
            c.sock.send(d)
        (_, m), = _recv_messages(c.sock, 1)
        assert m.type == MsgType.RESET_DONE and m.request_id == rid
        env = server.session.env
        assert env.steps == 0 and env.scenario.route == "far"

        executed, dups = server.stats.executed, server.stats.duplicates
        rid = c._next_id
        c._next_id += 1
        step = encode_message(Message(MsgType.STEP, c.session, rid, {"action": 6}), 1400)
        assert len(step) == 1
        for _ in range(3):
            c.sock.send(step[0])
        replies = _recv_messages(c.sock, 3)
        assert len(replies) == 3
        assert replies[0][0] == replies[1][0] == replies[2][0]  # the cached reply, byte for byte
        assert replies[0][1].type == MsgType.STEP_DONE
        assert env.steps == 1  # ... and the command ran once
        assert server.stats.executed == executed + 1 and server.stats.duplicates == dups + 2

        # an older id is stale: answered with an error, nothing runs
        c.sock.send(encode_message(Message(MsgType.STEP, c.session, rid - 1, {"action": 6}), 1400)[0])
        (_, m), = _recv_messages(c.sock, 1)
        assert m.type == MsgType.ERROR and m.body["code"] == "stale" and env.steps == 1
        # the next id runs
        out = c.request(MsgType.STEP, {"action": 0})
        assert out.body["info"]["steps"] == 2 and env.steps == 2
        with pytest.raises(RemoteError, match="bad_action"):
            c.request(MsgType.STEP, {"action": 9})
        assert env.steps == 2
        c.request(MsgType.CLOSE, {})
    finally:
        c.close()


def test_other_versions_told_what_the_server_speaks(server):
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.connect(server.address)
    try:
        s.send(_raw(version=2, payload=b"\0" * 100))
        (_, m), = _recv_messages(s, 1, timeout_s=5)
        assert m.type == MsgType.ERROR and m.body == {"code": "version", "supported": [PROTOCOL_VERSION]}
        s.send(_raw(version=2, payload=b""))  # too small to answer without amplifying
        assert _recv_messages(s, 1, timeout_s=0.3) == []
    finally:
        s.close()


class LossyProxy:
    """A UDP relay on 127.0.0.1 that loses, duplicates and reorders datagrams in both directions."""

    def __init__(self, target: tuple[str, int], loss=0.1, dup=0.1, reorder=0.15, seed=0):
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.back.connect(target)
        self.loss, self.dup, self.reorder = loss, dup, reorder
        self.rng = random.Random(seed)
        self.client = None
        self.held: dict[str, bytes | None] = {"up": None, "down": None}
        self.counts = {"lost": 0, "duplicated": 0, "reordered": 0, "forwarded": 0}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    @property
    def address(self) -> str:
        return "127.0.0.1:%d" % self.front.getsockname()[1]

    def _out(self, way: str, data: bytes) -> None:
        self.counts["forwarded"] += 1
        if way == "up":
            self.back.send(data)
        elif self.client is not None:
            self.front.sendto(data, self.client)

    def _forward(self, way: str, data: bytes) -> None:
        r = self.rng.random()
        if r < self.loss:
            self.counts["lost"] += 1
            return
        if self.held[way] is None and self.rng.random() < self.reorder:
            self.held[way] = data  # overtaken by the next datagram this way
            self.counts["reordered"] += 1
            return
        copies = 2 if self.rng.random() < self.dup else 1
        self.counts["duplicated"] += copies - 1
        for _ in range(copies):
            self._out(way, data)
        if self.held[way] is not None:
            self._out(way, self.held[way])
            self.held[way] = None

    def _run(self) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([self.front, self.back], [], [], 0.05)
            if not ready:  # quiet: release what was held back
                for way, d in self.held.items():
                    if d is not None:
                        self._out(way, d)
                        self.held[way] = None
            for s in ready:
                try:
                    data, addr = s.recvfrom(70_000)
                except OSError:
                    continue
                if s is self.front:
                    self.client = addr
                    self._forward("up", data)
                else:
                    self._forward("down", data)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2)
        self.front.close()
        self.back.close()


def test_lossy_network_same_episode(server, reference, detector_name):
    proxy = LossyProxy(server.address)
    cfg = ClientConfig(timeout_s=0.15, max_timeout_s=0.6, deadline_s=60.0, max_datagram=2048)
    env = gym.make("PTZRemote-v0", address=proxy.address, detector=detector_name, config=cfg)
    try:
        executed = server.stats.executed
        got = _episode(env)
        assert_same(reference[0], got)
        # 2 resets + 12 steps ran exactly once each, whatever the retries and duplicates
        assert server.stats.executed - executed == len(got)
        assert server.session.env.steps == 2
        assert env.unwrapped.client.stats.retries > 0
        assert all(proxy.counts[k] > 0 for k in ("lost", "duplicated", "reordered")), proxy.counts
    finally:
        env.close()
        proxy.close()


def test_errors_are_clear(server, detector_name):
    with pytest.raises(RemoteError, match="detector"):
        gym.make("PTZRemote-v0", address=server.address_text, detector="some-other-detector")
    for bad in ({"reward": {"no_such_field": 1}}, {"reward": {"w_pos": "x"}}, {"scenarios": {"routes": ["nowhere"]}},
                {"camera": {"width": 5}}, {"env_id": "CartPole-v1"}):
        with pytest.raises(RemoteError, match="bad_config"):
            gym.make("PTZRemote-v0", address=server.address_text, **bad)
    env = gym.make("PTZRemote-v0", address=server.address_text, config={"frames": False}, disable_env_checker=True)
    try:
        with pytest.raises(RemoteError, match="reset_first"):
            env.unwrapped.step(6)
        with pytest.raises(ValueError):
            env.unwrapped.step(7)
        with pytest.raises(ValueError, match="hour"):  # pydantic names the field, before anything is sent
            env.reset(options={"scenario": {"hour": 99.0}})
        # a second client takes the simulator over; the first learns so on its next request
        other = gym.make("PTZRemote-v0", address=server.address_text, config={"frames": False})
        other.close()
        with pytest.raises(RemoteError, match="closed|unknown_session"):
            env.reset(seed=0)
    finally:
        env.close()


def test_no_server_times_out_clearly():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()  # nothing listens there now
    t = time.monotonic()
    with pytest.raises(RemoteTimeout, match="udp://127.0.0.1"):
        gym.make("PTZRemote-v0", address=f"127.0.0.1:{port}", config={"connect_deadline_s": 0.6, "timeout_s": 0.2})
    assert time.monotonic() - t < 60  # gives up rather than hangs; a generous bound for shared machines


def test_shared_secret(server, detector_name):
    srv = PTZServer(ServerConfig(port=0, secret="s3cret", warmup=False), detector=server.detector, world=server.world)
    srv.start()
    try:
        quick = {"connect_deadline_s": 0.6, "timeout_s": 0.2}
        for secret in (None, "wrong"):
            with pytest.raises(RemoteTimeout):
                gym.make("PTZRemote-v0", address=srv.address_text, secret=secret, config=quick)
        assert srv.stats.dropped["auth"] >= 2 and srv.session is None
        # a forged datagram: right layout, tag from another key
        c = RemoteClient(srv.address_text, secret="wrong")
        c.sock.send(encode_message(Message(MsgType.PING, 1, 1, {}), 512, make_key("wrong"))[0])
        c.close()
        env = gym.make("PTZRemote-v0", address=srv.address_text, secret="s3cret", config={"frames": False})
        assert srv.session is not None
        env.close()
        # the environment variable works as the secret too
        os.environ["PTZ_SECRET"] = "s3cret"
        try:
            assert RemoteClient(srv.address_text).ping()["protocol"] == PROTOCOL_VERSION
        finally:
            del os.environ["PTZ_SECRET"]
        assert srv.stats.internal_errors == 0
    finally:
        srv.stop()


# --- fuzzing ---------------------------------------------------------------------------------------
_FIELDS = [(2, "B"), (3, "B"), (4, "B"), (6, "H"), (8, "H"), (10, "H"), (12, "Q"), (20, "I"), (24, "I")]


def _fuzz_datagrams(rng: np.random.Generator, captured: list[bytes], session: int, n: int):
    import struct

    junk_bodies = [
        {"action": v} for v in (-1, 7, 1.5, "2", None, True, [1], 2**70)
    ] + [
        {"seed": v} for v in (-1, "x", 1.5, True, 2**70, [1])
    ] + [
        {"seed": 0, "scenario": v} for v in ("not json", '{"hour": 99}', "{}" * 1000, 5)
    ] + [
        {"protocol": 1, "env_id": "nope"}, {"protocol": 2}, {"protocol": 1, "max_datagram": 3},
        {"protocol": 1, "reward": {"w_pos": "x"}}, {"protocol": 1, "scenarios": {"routes": 5}},
        {"__nd__": ["float32", [2], [1.0]]}, {"__nd__": ["object", [1], [1]]}, {"__np__": ["int8", 1000]},
    ]
    types = [1, 2, 3, 4, 5, 0x81, 0x83, 0xFF, 0, 0x42]
    for i in range(n):
        k = i % 7
        if k == 0:  # noise
            yield rng.bytes(int(rng.integers(0, 1600)))
        elif k == 1:  # a plausible header over noise
            length = int(rng.integers(0, 600))
            head = HEADER.pack(MAGIC, PROTOCOL_VERSION, int(rng.choice(types)), int(rng.integers(0, 2)), 0,
                               int(rng.integers(0, 4)), int(rng.integers(0, 4)), length, session,
                               int(rng.integers(0, 2**32)), int(rng.integers(0, 2 * length + 1)))
            yield head + rng.bytes(length + int(rng.choice([0, 0, 0, 1, 32])))
        elif k == 2:  # a well-formed message with a hostile body
            body = junk_bodies[int(rng.integers(len(junk_bodies)))]
            mtype = MsgType(int(rng.choice([1, 2, 3, 4, 5])))
            sid = session if rng.random() < 0.7 else int.from_bytes(rng.bytes(8), "big")
            payload = pack_payload(body) if rng.random() < 0.8 else struct.pack(">I", 10**6) + b"{}"
            yield HEADER.pack(MAGIC, PROTOCOL_VERSION, int(mtype), 0, 0, 0, 1, len(payload), sid,
                              int(rng.integers(0, 2**32)), len(payload)) + payload
        elif k == 3:  # bit flips in a real datagram
            d = bytearray(captured[int(rng.integers(len(captured)))])
            for _ in range(int(rng.integers(1, 9))):
                j = int(rng.integers(len(d)))
                d[j] ^= 1 << int(rng.integers(8))
            yield bytes(d)
        elif k == 4:  # truncated or extended
            d = captured[int(rng.integers(len(captured)))]
            cut = int(rng.integers(0, len(d) + 1))
            yield d[:cut] if rng.random() < 0.6 else d + rng.bytes(int(rng.integers(1, 64)))
        elif k == 5:  # one header field set to anything
            d = bytearray(captured[int(rng.integers(len(captured)))])
            off, fmt = _FIELDS[int(rng.integers(len(_FIELDS)))]
            size = struct.calcsize(fmt)
            struct.pack_into(">" + fmt, d, off, int.from_bytes(rng.bytes(size), "big"))
            yield bytes(d)
        else:  # exact replays, in any order
            yield captured[int(rng.integers(len(captured)))]


def test_fuzz_then_correct_episode(server, reference, detector_name):
    """10,500 random and mutated datagrams, then the server still serves a correct episode."""
    from scenes.spec import ScenarioSpec

    # real datagrams to mutate, from a session that is then closed (so mutants cannot run the world)
    c = RemoteClient(server.address_text)
    captured: list[bytes] = []
    for mtype, body in [
        (MsgType.HELLO, _hello(detector_name, frames=False)),
        (MsgType.RESET, {"seed": 3, "scenario": ScenarioSpec(route="near").model_dump_json()}),
        (MsgType.STEP, {"action": 4}),
        (MsgType.PING, {}),
    ]:
        captured += encode_message(Message(mtype, c.session, c._next_id, body), 512)
        c.request(mtype, body, max_datagram=512)
    c.request(MsgType.CLOSE, {})
    captured += encode_message(Message(MsgType.CLOSE, c.session, c._next_id, {}), 512)
    c.close()
    assert len(captured) >= 6  # the RESET with its scenario spans several chunks

    fuzz = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    fuzz.setblocking(False)
    pinger = RemoteClient(server.address_text)
    before = server.stats.datagrams
    rng = np.random.default_rng(1234)
    n = 10_500
    try:
        for i, d in enumerate(_fuzz_datagrams(rng, captured, c.session, n)):
            try:
                fuzz.sendto(d, server.address)
            except OSError:
                pass
            if i % 100 == 99:
                # the server handles datagrams in order: once it answers, it has seen the batch
                pinger.ping(deadline_s=30.0)
                try:
                    while fuzz.recv(70_000):
                        pass
                except (BlockingIOError, OSError):
                    pass
        stats = pinger.ping(deadline_s=30.0)["stats"]
    finally:
        fuzz.close()
        pinger.close()
    assert server.running
    assert stats["internal_errors"] == 0
    assert server.stats.datagrams - before >= n  # every one reached the server
    assert sum(stats["dropped"].values()) > n / 3
    assert len(server._reasm) <= server.config.max_pending
    assert server.stats.executed < 500  # mutants of a closed session cannot run the world

    env = gym.make("PTZRemote-v0", address=server.address_text, detector=detector_name)
    try:
        got = _episode(env)
        assert_same(reference[0], got)
    finally:
        env.close()


# --- the command line and the benchmark ------------------------------------------------------------
@pytest.mark.slow
def test_serve_subprocess(detector_name):
    """``harness serve`` in its own process (own world) gives the episode the local env gives."""
    from detectors.registry import get_entry

    if detector_name == "yolov8n-onnx":
        det_args = ["--detector", "yolov8n-onnx"]
        local = {"detector": "yolov8n-onnx"}
    else:
        from detectors.registry import make_detector

        entry = get_entry(detector_name)
        det_args = ["--detector", "onnx", "--weights", str(entry.kwargs["weights"])]
        local = {"detector": make_detector("onnx", weights=str(entry.kwargs["weights"]))}
    env_vars = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    proc = subprocess.Popen(
        [sys.executable, "-c", "from harness.cli import main; main()", "serve", "--udp", "127.0.0.1:0", *det_args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env_vars,
    )
    try:
        line = ""
        while "listening on udp://" not in line:
            line = proc.stdout.readline()
            assert line or proc.poll() is None, proc.stderr.read()
        address = line.split("udp://")[1].split()[0]
        assert address.startswith("127.0.0.1:")

        def roll(env):
            out = [env.reset(seed=11)]
            out += [env.step(a) for a in (4, 0, 6)]
            return out

        remote = gym.make("PTZRemote-v0", address=address)
        try:
            got = roll(remote)
        finally:
            remote.close()
        mine = gym.make("PTZ-v0", **local)
        ref = roll(mine)
        mine.close()
        assert_same(ref, got)
    finally:
        proc.terminate()
        proc.wait(10)


def test_benchmark_runs(detector_name):
    from harness.remote.bench import BenchConfig, run_benchmark

    rows = run_benchmark(BenchConfig(steps=2, pings=5, detector=detector_name))
    names = [r[0] for r in rows]
    assert "PING round trip, median" in names and "in-process PTZ-v0: steps/s" in names
    assert all(np.isfinite(v) for _, v, _ in rows)
