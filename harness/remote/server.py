"""The PTZ simulation server: a :class:`~harness.env.PTZEnv` behind the UDP protocol.

The server owns the env (world, detector and COMPRF reward) and the client
only forwards ``reset``/``step``, so a remote episode equals a local one
for the same seed by construction: the same code computes the same
observation and reward from the same frame, and only the answers travel.

One server is one simulator: one SAPIEN world and one session at a time.
A new ``HELLO`` ends the previous session (its client gets
``unknown_session`` next time), the way a restarted training script takes
the simulator back. Run several servers on several ports for vectorised envs.

The server is single-threaded and never raises out of
:meth:`PTZServer.handle_datagram`: every datagram is checked (size, magic,
version, HMAC, chunk fields), malformed ones are counted and dropped
silently, and a request id runs at most once (its reply is cached and
re-sent to duplicates; older ids get ``stale``).
"""

from __future__ import annotations

import ipaddress
import logging
import socket
import threading
import time
from collections import Counter, OrderedDict
from dataclasses import asdict, dataclass, field
from typing import Any, Optional

import numpy as np

from .protocol import (
    DEFAULT_DATAGRAM,
    MAX_DATAGRAM,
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
)

__all__ = ["ServerConfig", "ServerStats", "PTZServer", "parse_address", "check_bind_host", "encode_jpeg"]

log = logging.getLogger("harness.remote")

#: The env classes a client may ask for by id.
_ENV_CLASSES = {"PTZ-v0": "PTZEnv", "PTZExtended-v0": "PTZExtendedEnv"}
_MAX_CLOSED = 1024  # closed session ids remembered, so a replayed HELLO cannot reopen one


def parse_address(text: str, default_host: str = "127.0.0.1") -> tuple[str, int]:
    """``HOST:PORT``, ``[V6]:PORT`` or ``:PORT`` to ``(host, port)``.

    The host must be an IP literal or ``localhost``: resolving names would
    send DNS traffic, and a name could resolve to a non-loopback address
    behind the user's back.

    :raises ValueError: with a message that says what is wrong.
    """
    text = text.strip()
    if text.startswith("["):
        host, sep, port_s = text[1:].partition("]:")
        if not sep:
            raise ValueError(f"bad address {text!r}: expected [IPV6]:PORT")
    else:
        host, sep, port_s = text.rpartition(":")
        if not sep:
            raise ValueError(f"bad address {text!r}: expected HOST:PORT, e.g. 127.0.0.1:5555")
        if ":" in host:
            raise ValueError(f"bad address {text!r}: write IPv6 hosts in brackets, e.g. [::1]:5555")
    host = host or default_host
    if host == "localhost":
        host = "127.0.0.1"
    try:
        ipaddress.ip_address(host)
    except ValueError:
        raise ValueError(f"bad address {text!r}: host {host!r} is not an IP address (or 'localhost')") from None
    if not port_s.isdigit() or not 0 <= int(port_s) <= 65535:
        raise ValueError(f"bad address {text!r}: port {port_s!r} is not a number in 0-65535")
    return host, int(port_s)


def check_bind_host(host: str, allow_remote: bool) -> None:
    """Refuse any non-loopback bind address unless ``allow_remote`` says so.

    :raises ValueError: naming the flag to pass.
    """
    if not ipaddress.ip_address(host).is_loopback and not allow_remote:
        raise ValueError(
            f"refusing to listen on {host}, which other machines can reach: pass --allow-remote "
            "(and --secret) to serve beyond this machine"
        )


def encode_jpeg(rgb: np.ndarray, quality: int) -> bytes:
    """JPEG bytes of an RGB uint8 frame."""
    import cv2

    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(rgb[..., ::-1]), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    return buf.tobytes()


@dataclass
class ServerConfig:
    """How the server listens and what it simulates.

    :param host: IP address to bind; loopback unless ``allow_remote``.
    :param port: UDP port; 0 picks a free one (see :attr:`PTZServer.address`).
    :param detector: registry name of the detector the env runs.
    :param secret: shared secret; when set every datagram must carry a valid HMAC-SHA256 tag.
    :param allow_remote: permit a non-loopback ``host``.
    :param max_datagram: the largest datagram the server sends (a client may ask for less).
    :param reassembly_ttl_s: how long a half-received multi-chunk request is kept.
    :param max_pending: half-received requests kept at once.
    :param warmup: reset the env once before serving, so the first frame's shader compilation
        (seconds) does not land on a client's first request.
    :param recv_buffer_bytes: socket receive buffer asked for (the kernel may cap it).
    """

    host: str = "127.0.0.1"
    port: int = 5555
    detector: str = "yolov8n-onnx"
    secret: Optional[str] = None
    allow_remote: bool = False
    max_datagram: int = MAX_DATAGRAM
    reassembly_ttl_s: float = 5.0
    max_pending: int = 16
    warmup: bool = True
    recv_buffer_bytes: int = 4 * 1024 * 1024


@dataclass
class ServerStats:
    """Counters, sent back in ``PONG`` replies."""

    datagrams: int = 0
    messages: int = 0
    executed: int = 0
    """requests that ran (HELLO, RESET, STEP, CLOSE); a duplicate never counts twice"""
    duplicates: int = 0
    stale: int = 0
    errors: int = 0
    """ERROR replies sent"""
    sessions: int = 0
    internal_errors: int = 0
    dropped: Counter = field(default_factory=Counter)
    """dropped datagrams by reason: short, magic, version, length, auth, flags, type, chunk, oversize, payload, direction"""

    def to_dict(self) -> dict:
        d = asdict(self)
        d["dropped"] = dict(self.dropped)
        return d


@dataclass
class _Session:
    id: int
    addr: Any
    env: Any
    env_id: str
    max_datagram: int
    frames: bool
    jpeg_quality: int
    detections: bool
    last_request: int = 0
    last_reply: list[bytes] = field(default_factory=list)
    reset_done: bool = False
    last_seen: float = 0.0


class _RequestError(Exception):
    """A well-formed request the server cannot honour; becomes an ERROR reply."""

    def __init__(self, code: str, message: str):
        super().__init__(message)
        self.code = code


class PTZServer:
    """Serve a PTZ simulation over UDP.

    :param config: :class:`ServerConfig`.
    :param detector: a ready :class:`~detectors.base.Detector` to use instead of building ``config.detector``.
    :param world: the SAPIEN world (default: the process's :func:`harness.env.shared_world`).
    """

    def __init__(self, config: ServerConfig | None = None, detector: Any = None, world: Any = None):
        self.config = config or ServerConfig()
        if self.config.host == "localhost":
            self.config.host = "127.0.0.1"
        check_bind_host(self.config.host, self.config.allow_remote)
        if not MIN_DATAGRAM <= self.config.max_datagram <= MAX_DATAGRAM:
            raise ValueError(f"max_datagram must be in {MIN_DATAGRAM}..{MAX_DATAGRAM}")
        self._key = make_key(self.config.secret)
        self._detector = detector
        self._world = world
        self.stats = ServerStats()
        self.session: _Session | None = None
        self._closed: OrderedDict[int, None] = OrderedDict()
        self._reasm = Reassembler(max_pending=self.config.max_pending, max_bytes=4 * MAX_REQUEST_BYTES,
                                  ttl_s=self.config.reassembly_ttl_s)
        self.sock: socket.socket | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._last_report = 0.0
        self._reported_drops = 0

    # --- lifecycle ----------------------------------------------------------------------------
    @property
    def address(self) -> tuple[str, int]:
        """The bound ``(host, port)``; the real port when ``config.port`` was 0."""
        if self.sock is None:
            raise RuntimeError("the server is not bound yet: call bind()")
        return self.sock.getsockname()[:2]

    @property
    def address_text(self) -> str:
        host, port = self.address
        return f"[{host}]:{port}" if ":" in host else f"{host}:{port}"

    @property
    def detector(self):
        if self._detector is None:
            from detectors.registry import make_detector

            self._detector = make_detector(self.config.detector)
        return self._detector

    @detector.setter
    def detector(self, det) -> None:
        if self.session is not None:
            raise RuntimeError("cannot change the detector while a session is open")
        self._detector = det

    @property
    def world(self):
        if self._world is None:
            from harness.env import shared_world

            self._world = shared_world()
        return self._world

    def bind(self) -> "PTZServer":
        """Open the socket (before warm-up, so datagrams sent meanwhile wait in the kernel)."""
        if self.sock is None:
            family = socket.AF_INET6 if ":" in self.config.host else socket.AF_INET
            sock = socket.socket(family, socket.SOCK_DGRAM)
            try:
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, self.config.recv_buffer_bytes)
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, self.config.recv_buffer_bytes)
            except OSError:
                pass  # a smaller buffer only means more retries under load
            try:
                sock.bind((self.config.host, self.config.port))
            except OSError:
                sock.close()
                raise
            self.sock = sock
        return self

    def warm_up(self) -> None:
        """Build the detector and world and render one frame (seconds the first time in a process)."""
        env = self._make_env("PTZ-v0", {})
        env.reset(seed=0)

    def serve_forever(self, poll_s: float = 0.2) -> None:
        """Handle datagrams until :meth:`stop`."""
        self.bind()
        assert self.sock is not None
        self.sock.settimeout(poll_s)
        while not self._stop.is_set():
            try:
                data, addr = self.sock.recvfrom(MAX_DATAGRAM + 1)
            except socket.timeout:
                continue
            except OSError as e:  # e.g. a late ICMP error surfacing here; never fatal
                if self._stop.is_set() or self.sock.fileno() < 0:
                    break
                log.debug("recvfrom: %s", e)
                continue
            self.handle_datagram(data, addr)
            self._report_drops()

    def start(self) -> "PTZServer":
        """Bind, warm up (if configured) and serve in a daemon thread."""
        self.bind()
        if self.config.warmup:
            self.warm_up()
        self._stop.clear()
        self._thread = threading.Thread(target=self.serve_forever, name="ptz-udp-server", daemon=True)
        self._thread.start()
        return self

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def stop(self, timeout_s: float = 5.0) -> None:
        """Stop serving and close the socket."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
            self._thread = None
        if self.sock is not None:
            self.sock.close()
            self.sock = None

    def __enter__(self) -> "PTZServer":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    def _report_drops(self) -> None:
        # a line every 10 s at most, so a flood cannot flood the log too
        now = time.monotonic()
        total = sum(self.stats.dropped.values())
        if total > self._reported_drops and now - self._last_report > 10.0:
            log.warning("dropped %d bad datagrams so far: %s", total, dict(self.stats.dropped))
            self._reported_drops, self._last_report = total, now

    # --- datagrams ------------------------------------------------------------------------------
    def handle_datagram(self, data: bytes, addr: Any) -> None:
        """Process one datagram from ``addr``; never raises."""
        self.stats.datagrams += 1
        try:
            try:
                chunk = decode_datagram(data, self._key, max_total=MAX_REQUEST_BYTES)
            except ProtocolError as e:
                self.stats.dropped[e.reason] += 1
                if e.reason == "version" and self._key is None:
                    # tell a newer client what this server speaks, never in more bytes than it sent
                    # (so a spoofed source cannot use the server as an amplifier)
                    reply = encode_message(Message(MsgType.ERROR, 0, 0, {"code": "version", "supported": [PROTOCOL_VERSION]}))
                    if len(reply) == 1 and len(reply[0]) <= len(data):
                        self.stats.errors += 1
                        self._send_raw(addr, reply)
                return
            if chunk.type not in (MsgType.HELLO, MsgType.RESET, MsgType.STEP, MsgType.CLOSE, MsgType.PING):
                self.stats.dropped["direction"] += 1  # a reply type: reflected or forged
                return
            try:
                msg = self._reasm.add(chunk, addr)
            except ProtocolError as e:
                self.stats.dropped[e.reason] += 1
                return
            if msg is None:
                return
            self.stats.messages += 1
            self._dispatch(msg, addr)
        except Exception:  # noqa: BLE001 - the server must outlive any datagram
            self.stats.internal_errors += 1
            log.exception("internal error handling a datagram from %s", addr)

    def _send(self, addr: Any, msg: Message, max_datagram: int) -> list[bytes]:
        dgrams = encode_message(msg, max_datagram, self._key)
        self._send_raw(addr, dgrams)
        return dgrams

    def _send_raw(self, addr: Any, dgrams: list[bytes]) -> None:
        if self.sock is None:
            return
        for d in dgrams:
            try:
                self.sock.sendto(d, addr)
            except OSError as e:  # a full buffer or unreachable peer: the client retries
                log.debug("sendto %s: %s", addr, e)
                return

    def _error(self, session: int, request_id: int, code: str, message: str, **extra: Any) -> Message:
        self.stats.errors += 1
        return Message(MsgType.ERROR, session, request_id, {"code": code, "message": message[:500], **extra})

    # --- requests ---------------------------------------------------------------------------------
    def _dispatch(self, msg: Message, addr: Any) -> None:
        if msg.type == MsgType.PING:
            reply = Message(MsgType.PONG, msg.session, msg.request_id,
                            {"protocol": PROTOCOL_VERSION, "stats": self.stats.to_dict(),
                             "session": None if self.session is None else self.session.id})
            self._send(addr, reply, DEFAULT_DATAGRAM)
            return
        s = self.session
        mine = s is not None and s.id == msg.session and s.addr == addr
        if msg.type == MsgType.HELLO and not mine:
            self._hello(msg, addr)
            return
        if not mine:
            if msg.session in self._closed and msg.type == MsgType.CLOSE:
                # the CLOSED reply was lost and the client asks again: still closed
                self._send(addr, Message(MsgType.CLOSED, msg.session, msg.request_id, {}), DEFAULT_DATAGRAM)
                return
            code = "closed" if msg.session in self._closed else "unknown_session"
            self._send(addr, self._error(msg.session, msg.request_id, code,
                                         "no such session on this server (closed, or another client connected): "
                                         "create the env again"), DEFAULT_DATAGRAM)
            return
        assert s is not None
        s.last_seen = time.monotonic()
        if msg.request_id == s.last_request:
            self.stats.duplicates += 1
            self._send_raw(addr, s.last_reply)  # the same bytes: a client may merge chunks of both copies
            return
        if msg.request_id < s.last_request:
            self.stats.stale += 1
            self._send(addr, self._error(s.id, msg.request_id, "stale",
                                         f"request {msg.request_id} is older than {s.last_request}"), s.max_datagram)
            return
        s.last_request = msg.request_id
        self.stats.executed += 1
        try:
            if msg.type == MsgType.RESET:
                reply = self._reset(s, msg)
            elif msg.type == MsgType.STEP:
                reply = self._step(s, msg)
            elif msg.type == MsgType.CLOSE:
                reply = Message(MsgType.CLOSED, s.id, msg.request_id, {})
                self._close_session()
            else:
                raise _RequestError("bad_request", "HELLO on an open session")
        except _RequestError as e:
            reply = self._error(s.id, msg.request_id, e.code, str(e))
        except Exception as e:  # noqa: BLE001 - env failures become ERROR replies, cached like any other
            log.exception("request %d failed", msg.request_id)
            reply = self._error(s.id, msg.request_id, "env_error", f"{type(e).__name__}: {e}")
        try:
            dgrams = encode_message(reply, s.max_datagram, self._key)
        except (TypeError, ValueError) as e:  # e.g. an info value that cannot travel: still answer this id
            dgrams = encode_message(self._error(s.id, msg.request_id, "env_error", f"reply not encodable: {e}"),
                                    s.max_datagram, self._key)
        s.last_reply = dgrams
        self._send_raw(addr, dgrams)

    def _close_session(self) -> None:
        if self.session is not None:
            self._closed[self.session.id] = None
            while len(self._closed) > _MAX_CLOSED:
                self._closed.popitem(last=False)
            try:
                self.session.env.close()
            except Exception:  # noqa: BLE001
                pass
            self.session = None

    def _make_env(self, env_id: str, kwargs: dict):
        import harness.env as henv

        cls = getattr(henv, _ENV_CLASSES[env_id])
        return cls(detector=self.detector, world=self.world, **kwargs)

    def _hello(self, msg: Message, addr: Any) -> None:
        b = msg.body
        small = DEFAULT_DATAGRAM
        if msg.session == 0:
            self._send(addr, self._error(0, msg.request_id, "bad_request", "session id 0 is reserved"), small)
            return
        if msg.session in self._closed:
            self._send(addr, self._error(msg.session, msg.request_id, "closed", "session already closed"), small)
            return
        if self.session is not None and self.session.id == msg.session:
            self._send(addr, self._error(msg.session, msg.request_id, "bad_request",
                                         "this session id is in use from another address"), small)
            return
        try:
            env_id, kwargs, opts = self._hello_options(b)
            env = self._make_env(env_id, kwargs)
            # configuration mistakes show now, not as an env_error at the first reset
            env.scenarios.sample(np.random.default_rng(0), env.camera)
        except _RequestError as e:
            self._send(addr, self._error(msg.session, msg.request_id, e.code, str(e)), small)
            return
        except (TypeError, ValueError, KeyError, IndexError) as e:  # bad env configuration, named in the message
            self._send(addr, self._error(msg.session, msg.request_id, "bad_config", f"{type(e).__name__}: {e}"), small)
            return
        if self.session is not None:
            log.info("session %x replaced by %x from %s", self.session.id, msg.session, addr)
        self._close_session()
        self.stats.executed += 1
        self.stats.sessions += 1
        s = _Session(msg.session, addr, env, env_id, last_request=msg.request_id, last_seen=time.monotonic(), **opts)
        self.session = s
        space = env.observation_space
        reply = Message(MsgType.WELCOME, s.id, msg.request_id, {
            "protocol": PROTOCOL_VERSION,
            "server": "ptz-harness",
            "env_id": env_id,
            "detector": getattr(self.detector, "name", self.config.detector),
            "observation_space": {"low": space.low, "high": space.high, "dtype": str(space.dtype)},
            "action_n": int(env.action_space.n),
            "max_datagram": s.max_datagram,
            "frames": s.frames,
            "detections": s.detections,
        })
        s.last_reply = self._send(addr, reply, small)

    def _hello_options(self, b: dict) -> tuple[str, dict, dict]:
        if b.get("protocol") != PROTOCOL_VERSION:
            raise _RequestError("version", f"client speaks protocol {b.get('protocol')!r}, server {PROTOCOL_VERSION}")
        env_id = b.get("env_id", "PTZ-v0")
        if env_id not in _ENV_CLASSES:
            raise _RequestError("bad_config", f"env_id {env_id!r} not served; known: {', '.join(_ENV_CLASSES)}")
        want = b.get("detector")
        have = getattr(self.detector, "name", self.config.detector)
        if want is not None and want != have:
            raise _RequestError("detector", f"the server runs detector {have!r}, the client asked for {want!r}")
        kwargs: dict = {}
        for name in ("reward", "camera", "scenarios"):
            v = b.get(name)
            if v is None:
                continue
            if not isinstance(v, dict):
                raise _RequestError("bad_config", f"{name} must be an object")
            if name == "scenarios":  # a dataclass of tuples; JSON brought lists
                v = {k: tuple(x) if isinstance(x, list) else x for k, x in v.items()}
            if name == "reward":  # a plain dataclass: nothing else checks its types
                bad = [k for k, x in v.items() if x is not None and not isinstance(x, (int, float))]
                if bad:
                    raise _RequestError("bad_config", f"reward.{bad[0]} must be a number or boolean")
            kwargs[name] = v
        dg = b.get("max_datagram", DEFAULT_DATAGRAM)
        q = b.get("jpeg_quality", 90)
        if not isinstance(dg, int) or isinstance(dg, bool) or not MIN_DATAGRAM <= dg <= MAX_DATAGRAM:
            raise _RequestError("bad_config", f"max_datagram must be an integer in {MIN_DATAGRAM}..{MAX_DATAGRAM}")
        if not isinstance(q, int) or isinstance(q, bool) or not 1 <= q <= 100:
            raise _RequestError("bad_config", "jpeg_quality must be an integer in 1..100")
        opts = {"max_datagram": min(dg, self.config.max_datagram), "frames": bool(b.get("frames", True)),
                "jpeg_quality": q, "detections": bool(b.get("detections", False))}
        return env_id, kwargs, opts

    def _answer(self, s: _Session, mtype: MsgType, request_id: int, body: dict) -> Message:
        env = s.env
        if s.detections and env.detections is not None:
            d = env.detections
            body["detections"] = {"boxes": d.boxes, "scores": d.scores, "class_ids": d.class_ids}
        blob = b""
        if s.frames and env.frame is not None:
            blob = encode_jpeg(env.frame.rgb, s.jpeg_quality)
            body["frame"] = {"format": "jpeg", "width": int(env.frame.rgb.shape[1]), "height": int(env.frame.rgb.shape[0])}
        body["time_s"] = float(env.frame.time_s) if env.frame is not None else 0.0
        return Message(mtype, s.id, request_id, body, blob)

    def _reset(self, s: _Session, msg: Message) -> Message:
        from scenes.spec import ScenarioSpec

        seed = msg.body.get("seed")
        if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed < 2**64):
            raise _RequestError("bad_request", "seed must be null or an integer in 0..2**64-1")
        text = msg.body.get("scenario")
        options = {}
        if text is not None:
            if not isinstance(text, str):
                raise _RequestError("bad_request", "scenario must be a ScenarioSpec JSON string")
            try:
                options["scenario"] = ScenarioSpec.model_validate_json(text)
            except ValueError as e:  # pydantic's ValidationError names the field
                raise _RequestError("bad_scenario", str(e).replace("\n", " ")) from None
        t = time.perf_counter()
        obs, info = s.env.reset(seed=seed, options=options)
        s.reset_done = True
        body = {"obs": np.asarray(obs), "info": _jsonable(info), "scenario": s.env.scenario.model_dump_json(),
                "env_ms": (time.perf_counter() - t) * 1e3}
        return self._answer(s, MsgType.RESET_DONE, msg.request_id, body)

    def _step(self, s: _Session, msg: Message) -> Message:
        if not s.reset_done:
            raise _RequestError("reset_first", "call reset() before step()")
        a = msg.body.get("action")
        if not isinstance(a, int) or isinstance(a, bool) or not s.env.action_space.contains(a):
            raise _RequestError("bad_action", f"action {a!r} is not in {s.env.action_space}")
        t = time.perf_counter()
        obs, reward, terminated, truncated, info = s.env.step(a)
        body = {"obs": np.asarray(obs), "reward": float(reward), "terminated": bool(terminated),
                "truncated": bool(truncated), "info": _jsonable(info), "env_ms": (time.perf_counter() - t) * 1e3}
        return self._answer(s, MsgType.STEP_DONE, msg.request_id, body)


def _jsonable(v: Any) -> Any:
    """Info values :func:`~harness.remote.protocol.encode_value` can send; anything else as its repr."""
    from .protocol import encode_value

    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    try:
        encode_value(v)
        return v
    except (TypeError, ValueError):
        return repr(v)
