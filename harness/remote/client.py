"""The client side: a request/reply transport and ``PTZRemote-v0``, a gymnasium env that forwards to a server.

:class:`PTZRemoteEnv` behaves like ``PTZ-v0``: the server runs that very
env and sends back its observation, reward, flags and info, so for the same
seed and actions a remote episode gives the same numbers bit for bit. The
frame comes along as a JPEG for :meth:`PTZRemoteEnv.render` (lossy; it
feeds nothing the agent is scored on).

The wait for a reply follows the paper's CamSim loop: send the command,
wait for the completion signal. Lost, duplicated and reordered datagrams
are handled here: a request is re-sent with the same id after a timeout
(doubling up to a cap) until a deadline, chunks from several copies of the
reply are merged, and replies to other ids are ignored.
"""

from __future__ import annotations

import dataclasses
import os
import secrets
import socket
import time
from dataclasses import dataclass, field
from typing import Any, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from .protocol import (
    DEFAULT_DATAGRAM,
    HEADER,
    MAX_DATAGRAM,
    MAX_REPLY_BYTES,
    MAX_REQUEST_BYTES,
    MIN_DATAGRAM,
    PROTOCOL_VERSION,
    Message,
    MsgType,
    ProtocolError,
    Reassembler,
    decode_datagram,
    encode_message,
    make_key,
    reply_type,
)

__all__ = ["ClientConfig", "ClientStats", "RemoteClient", "RemoteError", "RemoteTimeout", "RemoteFrame", "PTZRemoteEnv"]


class RemoteError(RuntimeError):
    """The server answered with an ERROR: ``code`` says which (see docs/protocol.md)."""

    def __init__(self, code: str, message: str):
        super().__init__(f"{code}: {message}")
        self.code = code


class RemoteTimeout(TimeoutError):
    """No valid reply before the deadline."""


@dataclass
class ClientConfig:
    """Timeouts, retries and what the server sends.

    :param timeout_s: how long the first try waits for a reply before the request is re-sent.
    :param backoff: each further try waits this many times longer ...
    :param max_timeout_s: ... up to this.
    :param deadline_s: a request fails with :class:`RemoteTimeout` after this long.
    :param connect_deadline_s: the same for ``HELLO``, which may wait for a server still warming up.
    :param max_datagram: the largest datagram the server should send (1400 fits any Ethernet path
        without IP fragmentation; loopback takes up to 65507).
    :param frames: have the server send the JPEG frame with every reply.
    :param jpeg_quality: 1-100.
    :param detections: have the server send the detector's boxes (``env.detections``).
    """

    timeout_s: float = 0.5
    backoff: float = 2.0
    max_timeout_s: float = 4.0
    deadline_s: float = 60.0
    connect_deadline_s: float = 120.0
    max_datagram: int = DEFAULT_DATAGRAM
    frames: bool = True
    jpeg_quality: int = 90
    detections: bool = False

    def __post_init__(self):
        if not MIN_DATAGRAM <= self.max_datagram <= MAX_DATAGRAM:
            raise ValueError(f"max_datagram must be in {MIN_DATAGRAM}..{MAX_DATAGRAM}, got {self.max_datagram}")
        if not 1 <= self.jpeg_quality <= 100:
            raise ValueError(f"jpeg_quality must be in 1..100, got {self.jpeg_quality}")
        if self.timeout_s <= 0 or self.deadline_s <= 0 or self.backoff < 1.0:
            raise ValueError("timeout_s and deadline_s must be positive, backoff at least 1")


@dataclass
class ClientStats:
    requests: int = 0
    retries: int = 0
    """requests re-sent after a timeout"""
    ignored: int = 0
    """datagrams that failed checks or answered another request"""


class RemoteClient:
    """Request/reply over UDP to one server, one session.

    :param address: ``"HOST:PORT"`` or ``(host, port)``.
    :param secret: shared secret (default: the ``PTZ_SECRET`` environment variable, if set).
    :param config: :class:`ClientConfig`.
    """

    def __init__(self, address: str | tuple[str, int], secret: str | bytes | None = None, config: ClientConfig | None = None):
        from .server import parse_address

        self.address = parse_address(address) if isinstance(address, str) else (str(address[0]), int(address[1]))
        self.config = config or ClientConfig()
        self._key = make_key(os.environ.get("PTZ_SECRET") if secret is None else secret)
        self.session = secrets.randbits(64) or 1  # 0 is reserved; random so a restarted client never collides
        self._next_id = 1
        self.stats = ClientStats()
        family = socket.AF_INET6 if ":" in self.address[0] else socket.AF_INET
        self.sock = socket.socket(family, socket.SOCK_DGRAM)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 * 1024 * 1024)
        except OSError:
            pass
        # connect(): the kernel then drops datagrams from anyone but the server
        self.sock.connect(self.address)

    @property
    def address_text(self) -> str:
        host, port = self.address
        return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"

    def close(self) -> None:
        self.sock.close()

    def request(self, mtype: MsgType, body: dict, deadline_s: Optional[float] = None, max_datagram: int = DEFAULT_DATAGRAM) -> Message:
        """Send a request and wait for its reply, re-sending it (same id) after each timeout.

        :raises RemoteError: the server answered with an ERROR.
        :raises RemoteTimeout: no reply before the deadline.
        """
        cfg = self.config
        rid = self._next_id
        self._next_id += 1
        self.stats.requests += 1
        dgrams = encode_message(Message(mtype, self.session, rid, body), max_datagram, self._key)
        total = HEADER.unpack_from(dgrams[0])[-1]
        if total > MAX_REQUEST_BYTES:  # the server would drop it: fail now, not after the deadline
            raise ValueError(f"{mtype.name} request of {total} bytes exceeds the protocol's {MAX_REQUEST_BYTES}")
        want = reply_type(mtype)
        # one reassembler per request: chunks of every copy of the reply merge, nothing else is kept
        reasm = Reassembler(max_pending=2, max_bytes=MAX_REPLY_BYTES, ttl_s=3600.0)
        start = time.monotonic()
        deadline = start + (cfg.deadline_s if deadline_s is None else deadline_s)
        wait, tries, refused = cfg.timeout_s, 0, False
        while True:
            tries += 1
            for d in dgrams:
                try:
                    self.sock.send(d)
                except ConnectionRefusedError:
                    refused = True
                except OSError:
                    break  # buffer full: the next try sends again
            try_end = min(time.monotonic() + wait, deadline)
            while (left := try_end - time.monotonic()) > 0:
                self.sock.settimeout(left)
                try:
                    data = self.sock.recv(MAX_DATAGRAM + 1)
                except socket.timeout:
                    break
                except ConnectionRefusedError:  # ICMP port unreachable: nobody listens (yet)
                    refused = True
                    time.sleep(min(left, 0.05))
                    continue
                try:
                    chunk = decode_datagram(data, self._key, MAX_REPLY_BYTES)
                except ProtocolError:
                    self.stats.ignored += 1
                    continue
                if chunk.session != self.session or chunk.request_id != rid or chunk.type not in (want, MsgType.ERROR):
                    self.stats.ignored += 1  # a late copy of an earlier reply, or not ours
                    continue
                try:
                    msg = reasm.add(chunk, None)
                except ProtocolError:
                    self.stats.ignored += 1
                    continue
                if msg is None:
                    continue
                if msg.type == MsgType.ERROR:
                    raise RemoteError(str(msg.body.get("code", "error")), str(msg.body.get("message", "")))
                return msg
            if time.monotonic() >= deadline:
                why = "the port is closed (nothing listens there)" if refused else \
                    "is `harness serve` running there, with the same secret?"
                raise RemoteTimeout(f"no reply from udp://{self.address_text} to {mtype.name} after {tries} tries "
                                    f"in {time.monotonic() - start:.1f} s: {why}")
            self.stats.retries += 1
            wait = min(wait * cfg.backoff, cfg.max_timeout_s)

    def ping(self, deadline_s: float = 5.0) -> dict:
        """Round trip to the server; returns its counters."""
        return self.request(MsgType.PING, {}, deadline_s=deadline_s).body


@dataclass
class RemoteFrame:
    """The frame that came with a reply: JPEG bytes, decoded on first use."""

    jpeg: bytes
    time_s: float = 0.0
    _rgb: Optional[np.ndarray] = field(default=None, repr=False)

    @property
    def rgb(self) -> np.ndarray:
        if self._rgb is None:
            import cv2

            bgr = cv2.imdecode(np.frombuffer(self.jpeg, np.uint8), cv2.IMREAD_COLOR)
            if bgr is None:
                raise ValueError("the server's frame is not a decodable JPEG")
            self._rgb = np.ascontiguousarray(bgr[..., ::-1])
        return self._rgb


def _as_dict(v: Any) -> dict | None:
    if v is None:
        return None
    if dataclasses.is_dataclass(v) and not isinstance(v, type):
        return dataclasses.asdict(v)
    if hasattr(v, "model_dump"):  # pydantic (CameraSpec)
        return v.model_dump(mode="json")
    if isinstance(v, dict):
        return dict(v)
    raise TypeError(f"expected a dict or config object, got {type(v).__name__}")


class PTZRemoteEnv(gym.Env):
    """``PTZ-v0`` (or ``PTZExtended-v0``) run by a remote ``harness serve``.

    Same observation and action spaces, rewards, termination and info as
    the local env for the same seed: the server runs the local env. Create
    it with ``gym.make("PTZRemote-v0", address="127.0.0.1:5555")``; it
    connects (``HELLO``) in the constructor so configuration errors show at once.

    :param address: the server, ``"HOST:PORT"``.
    :param secret: shared secret (default: ``PTZ_SECRET`` from the environment).
    :param detector: the detector name this env expects; the server refuses a mismatch. None: the server's.
    :param reward: :class:`~harness.reward.RewardConfig` or its fields, for the server's env.
    :param camera: :class:`~scenes.spec.CameraSpec` or its fields.
    :param scenarios: :class:`~harness.env.ScenarioDistribution` or its fields.
    :param render_mode: ``"rgb_array"`` or None; :meth:`render` returns the last JPEG frame decoded.
    :param env_id: which env the server runs: ``"PTZ-v0"`` or ``"PTZExtended-v0"``.
    :param config: :class:`ClientConfig` or its fields (timeouts, datagram size, frames, detections).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        address: str | tuple[str, int] = "127.0.0.1:5555",
        secret: str | bytes | None = None,
        detector: Optional[str] = None,
        reward: Any = None,
        camera: Any = None,
        scenarios: Any = None,
        render_mode: Optional[str] = None,
        env_id: str = "PTZ-v0",
        config: ClientConfig | dict | None = None,
    ):
        self.config = config if isinstance(config, ClientConfig) else ClientConfig(**(config or {}))
        self.render_mode = render_mode
        self.client = RemoteClient(address, secret, self.config)
        self.scenario = None
        self.frame: RemoteFrame | None = None
        self.detections = None
        self.env_ms = float("nan")
        """how long the server's env took for the last reset/step (the rest of a call's time is transport)"""
        self._closed = False
        hello = {
            "protocol": PROTOCOL_VERSION, "env_id": env_id, "detector": detector,
            "reward": _as_dict(reward), "camera": _as_dict(camera), "scenarios": _as_dict(scenarios),
            "max_datagram": self.config.max_datagram, "frames": self.config.frames,
            "jpeg_quality": self.config.jpeg_quality, "detections": self.config.detections,
        }
        try:
            w = self.client.request(MsgType.HELLO, hello, deadline_s=self.config.connect_deadline_s).body
        except BaseException:
            self.client.close()
            raise
        self.server_info = w
        self.detector_name = w.get("detector")
        space = w["observation_space"]
        self.observation_space = spaces.Box(low=np.asarray(space["low"], np.float32), high=np.asarray(space["high"], np.float32),
                                            dtype=np.dtype(space.get("dtype", "float32")))
        self.action_space = spaces.Discrete(int(w["action_n"]))

    # --- gymnasium API --------------------------------------------------------------------------
    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        spec = (options or {}).get("scenario")
        text = None
        if spec is not None:
            if isinstance(spec, dict):
                from scenes.spec import ScenarioSpec

                spec = ScenarioSpec(**spec)  # fail here, with the field named, not on the server
            text = spec.model_dump_json()
        msg = self._call(MsgType.RESET, {"seed": seed, "scenario": text})
        from scenes.spec import ScenarioSpec

        self.scenario = ScenarioSpec.model_validate_json(msg.body["scenario"])
        self._take_extras(msg)
        return self._obs(msg.body["obs"]), msg.body["info"]

    def step(self, action):
        action = int(action)
        if not self.action_space.contains(action):
            raise ValueError(f"action {action!r} is not in Discrete({self.action_space.n})")
        msg = self._call(MsgType.STEP, {"action": action})
        b = msg.body
        self._take_extras(msg)
        return self._obs(b["obs"]), float(b["reward"]), bool(b["terminated"]), bool(b["truncated"]), b["info"]

    def render(self):
        return None if self.frame is None else self.frame.rgb

    def close(self):
        """End the session (best effort: a lost CLOSE only leaves the server waiting for the next HELLO)."""
        if self._closed:
            return
        self._closed = True
        try:
            self.client.request(MsgType.CLOSE, {}, deadline_s=min(2.0, self.config.deadline_s))
        except (RemoteError, RemoteTimeout, OSError):
            pass
        finally:
            self.client.close()
        super().close()

    # --- internals ------------------------------------------------------------------------------
    def _call(self, mtype: MsgType, body: dict) -> Message:
        if self._closed:
            raise RuntimeError("the env is closed")
        return self.client.request(mtype, body, max_datagram=self.config.max_datagram)

    def _take_extras(self, msg: Message) -> None:
        b = msg.body
        self.env_ms = float(b.get("env_ms", float("nan")))
        self.frame = RemoteFrame(msg.blob, float(b.get("time_s", 0.0))) if msg.blob else None
        d = b.get("detections")
        if d is not None:
            from detectors.base import Detections

            self.detections = Detections(d["boxes"], d["scores"], d["class_ids"])

    def _obs(self, obs: Any) -> np.ndarray:
        return np.asarray(obs, dtype=self.observation_space.dtype)
