"""The PTZ UDP protocol, version 1: datagram layout, chunking, reassembly, authentication, values.

Pure functions and small classes with no sockets, so both ends and the
tests share one definition. ``docs/protocol.md`` is the written spec; keep
the two in step.

A *message* (type, session id, request id, a JSON body and an optional
binary blob such as a JPEG frame) is split into *chunks*, one per
datagram, each small enough for the negotiated datagram size::

    offset size  field
    0      2     magic b"PZ"
    2      1     protocol version (1)
    3      1     message type (:class:`MsgType`)
    4      1     flags (bit 0: an HMAC-SHA256 tag ends the datagram)
    5      1     reserved, 0
    6      2     chunk index (0 .. count-1)
    8      2     chunk count (1 .. 65535)
    10     2     length of this chunk's payload in bytes
    12     8     session id
    20     4     request id
    24     4     total length of the message payload
    28     n     this chunk's slice of the message payload
    28+n   32    HMAC-SHA256 over bytes 0 .. 28+n (only with flag bit 0)

All integers are unsigned big-endian. The message payload is
``u32 json_length | UTF-8 JSON object | blob``.
"""

from __future__ import annotations

import hashlib
import hmac
import json
import math
import struct
import time
from collections import OrderedDict
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any, Hashable, Optional

import numpy as np

__all__ = [
    "PROTOCOL_VERSION",
    "MAGIC",
    "HEADER",
    "TAG_SIZE",
    "FLAG_AUTH",
    "MIN_DATAGRAM",
    "MAX_DATAGRAM",
    "DEFAULT_DATAGRAM",
    "MAX_REQUEST_BYTES",
    "MAX_REPLY_BYTES",
    "MsgType",
    "REQUEST_TYPES",
    "reply_type",
    "ProtocolError",
    "Chunk",
    "Message",
    "make_key",
    "pack_payload",
    "unpack_payload",
    "encode_message",
    "decode_datagram",
    "Reassembler",
    "encode_value",
    "decode_value",
]

PROTOCOL_VERSION = 1
MAGIC = b"PZ"
#: magic, version, type, flags, reserved, chunk index, chunk count, chunk length, session, request, total length
HEADER = struct.Struct(">2sBBBBHHHQII")
TAG_SIZE = 32
FLAG_AUTH = 0x01
#: The smallest datagram size a peer may ask for: room for the header, a tag and useful payload.
MIN_DATAGRAM = 512
#: The largest UDP payload over IPv4.
MAX_DATAGRAM = 65507
#: Fits a 1500-byte Ethernet MTU with IPv4/IPv6 and UDP headers, so nothing is IP-fragmented.
DEFAULT_DATAGRAM = 1400
#: Requests are small (a scenario is ~1.5 KB); anything larger is hostile or broken.
MAX_REQUEST_BYTES = 64 * 1024
#: Replies carry a JPEG frame; a 4096x4096 frame at quality 100 stays under this.
MAX_REPLY_BYTES = 32 * 1024 * 1024
_MAX_CHUNKS = 0xFFFF
_MAX_JSON_DEPTH = 32


class MsgType(IntEnum):
    """Message types; a reply's type is its request's type with bit 7 set, or ``ERROR``."""

    HELLO = 0x01
    """open a session: env configuration, datagram size, frame options"""
    RESET = 0x02
    """``env.reset(seed, options={"scenario": ...})``"""
    STEP = 0x03
    """``env.step(action)``"""
    CLOSE = 0x04
    """end the session"""
    PING = 0x05
    """liveness and server counters; needs no session"""
    WELCOME = 0x81
    RESET_DONE = 0x82
    STEP_DONE = 0x83
    CLOSED = 0x84
    PONG = 0x85
    ERROR = 0xFF


REQUEST_TYPES = frozenset({MsgType.HELLO, MsgType.RESET, MsgType.STEP, MsgType.CLOSE, MsgType.PING})
_TYPES = frozenset(int(t) for t in MsgType)


def reply_type(request: MsgType) -> MsgType:
    """The type of a successful reply to ``request``."""
    return MsgType(int(request) | 0x80)


class ProtocolError(ValueError):
    """A datagram or message that breaks the protocol; ``reason`` is a short counter name."""

    def __init__(self, reason: str, message: str = ""):
        super().__init__(message or reason)
        self.reason = reason


@dataclass(frozen=True)
class Chunk:
    """One decoded datagram."""

    type: MsgType
    flags: int
    index: int
    count: int
    session: int
    request_id: int
    total: int
    payload: bytes


@dataclass
class Message:
    """A whole message: what one request or reply says."""

    type: MsgType
    session: int
    request_id: int
    body: dict = field(default_factory=dict)
    blob: bytes = b""


def make_key(secret: str | bytes | None) -> bytes | None:
    """The HMAC key of a shared secret (its UTF-8 bytes); ``None`` or empty means no authentication."""
    if secret is None or len(secret) == 0:
        return None
    return secret.encode("utf-8") if isinstance(secret, str) else bytes(secret)


def _tag(key: bytes, data: bytes | memoryview) -> bytes:
    return hmac.new(key, data, hashlib.sha256).digest()


# --- message payload ---------------------------------------------------------------------
def pack_payload(body: dict, blob: bytes = b"") -> bytes:
    """``u32 json_length | JSON | blob``; numpy values in ``body`` are tagged (:func:`encode_value`)."""
    text = json.dumps(encode_value(body), separators=(",", ":"), allow_nan=True).encode("utf-8")
    return struct.pack(">I", len(text)) + text + bytes(blob)


def unpack_payload(data: bytes) -> tuple[dict, bytes]:
    """Inverse of :func:`pack_payload`; raises :class:`ProtocolError` on anything malformed."""
    if len(data) < 4:
        raise ProtocolError("payload", "payload shorter than its length prefix")
    (n,) = struct.unpack_from(">I", data)
    if n > len(data) - 4:
        raise ProtocolError("payload", "JSON length runs past the payload")
    try:
        body = json.loads(data[4 : 4 + n].decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError) as e:
        raise ProtocolError("payload", f"body is not JSON: {e}") from None
    if not isinstance(body, dict):
        raise ProtocolError("payload", "body is not a JSON object")
    try:
        body = decode_value(body)
    except (TypeError, ValueError, KeyError, OverflowError, RecursionError) as e:
        raise ProtocolError("payload", f"bad tagged value: {e}") from None
    return body, bytes(data[4 + n :])


# --- datagrams -------------------------------------------------------------------------------
def encode_message(msg: Message, max_datagram: int = DEFAULT_DATAGRAM, key: bytes | None = None) -> list[bytes]:
    """Split a message into datagrams of at most ``max_datagram`` bytes, tagged when ``key`` is given.

    :param msg: what to send.
    :param max_datagram: the negotiated datagram size, ``MIN_DATAGRAM .. MAX_DATAGRAM``.
    :param key: HMAC key (:func:`make_key`) or None.
    """
    if not MIN_DATAGRAM <= max_datagram <= MAX_DATAGRAM:
        raise ValueError(f"max_datagram must be in {MIN_DATAGRAM}..{MAX_DATAGRAM}, got {max_datagram}")
    payload = pack_payload(msg.body, msg.blob)
    room = max_datagram - HEADER.size - (TAG_SIZE if key else 0)
    count = max(1, math.ceil(len(payload) / room))
    if count > _MAX_CHUNKS or len(payload) > 0xFFFFFFFF:
        raise ValueError(f"message of {len(payload)} bytes needs {count} chunks, more than {_MAX_CHUNKS}")
    flags = FLAG_AUTH if key else 0
    out = []
    for i in range(count):
        part = payload[i * room : (i + 1) * room]
        head = HEADER.pack(MAGIC, PROTOCOL_VERSION, int(msg.type), flags, 0, i, count, len(part),
                           msg.session, msg.request_id, len(payload))
        dgram = head + part
        out.append(dgram + _tag(key, dgram) if key else dgram)
    return out


def decode_datagram(data: bytes, key: bytes | None = None, max_total: int = MAX_REPLY_BYTES) -> Chunk:
    """Check and decode one datagram; raises :class:`ProtocolError` naming why it is dropped.

    With ``key`` the datagram must carry a valid tag; without, it must carry none
    (both sides must agree on the secret, and an unauthenticated server
    cannot check a tag).

    :param max_total: the largest message this end accepts (``MAX_REQUEST_BYTES`` on the server).
    """
    if len(data) < HEADER.size:
        raise ProtocolError("short", f"{len(data)} bytes, fewer than the {HEADER.size}-byte header")
    if len(data) > MAX_DATAGRAM:
        raise ProtocolError("oversize", f"{len(data)} bytes")
    magic, version, mtype, flags, _, index, count, length, session, request_id, total = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise ProtocolError("magic")
    if version != PROTOCOL_VERSION:
        raise ProtocolError("version", f"protocol version {version}, this end speaks {PROTOCOL_VERSION}")
    authed = bool(flags & FLAG_AUTH)
    expected = HEADER.size + length + (TAG_SIZE if authed else 0)
    if len(data) != expected:
        raise ProtocolError("length", f"datagram is {len(data)} bytes, its header says {expected}")
    # authenticate before trusting any other field
    if key is not None:
        if not authed:
            raise ProtocolError("auth", "unauthenticated datagram")
        if not hmac.compare_digest(_tag(key, memoryview(data)[: expected - TAG_SIZE]), data[expected - TAG_SIZE :]):
            raise ProtocolError("auth", "bad HMAC tag")
    elif authed:
        raise ProtocolError("auth", "tagged datagram but this end has no secret")
    if flags & ~FLAG_AUTH:
        raise ProtocolError("flags", f"unknown flags {flags:#x}")
    if mtype not in _TYPES:
        raise ProtocolError("type", f"unknown message type {mtype:#x}")
    if count == 0 or index >= count:
        raise ProtocolError("chunk", f"chunk {index} of {count}")
    if total > max_total:
        raise ProtocolError("oversize", f"message of {total} bytes, more than {max_total}")
    if length > total or (count == 1 and length != total) or total > count * MAX_DATAGRAM:
        raise ProtocolError("chunk", f"chunk of {length} bytes in a {count}-chunk message of {total}")
    payload = bytes(data[HEADER.size : HEADER.size + length])
    return Chunk(MsgType(mtype), flags, index, count, session, request_id, total, payload)


@dataclass
class _Pending:
    count: int
    total: int
    created: float
    parts: dict[int, bytes] = field(default_factory=dict)
    size: int = 0


class Reassembler:
    """Collects chunks into messages, in any order, dropping duplicates; bounded in count, bytes and age.

    :param max_pending: messages being assembled at once (the oldest is dropped beyond this).
    :param max_bytes: bytes held across all of them.
    :param ttl_s: a message not complete after this long is dropped.
    """

    def __init__(self, max_pending: int = 32, max_bytes: int = 4 * MAX_REPLY_BYTES, ttl_s: float = 10.0):
        self.max_pending = max_pending
        self.max_bytes = max_bytes
        self.ttl_s = ttl_s
        self._pending: OrderedDict[Hashable, _Pending] = OrderedDict()
        self._bytes = 0
        self.dropped = 0
        """incomplete messages given up (expired, evicted or inconsistent)"""

    def __len__(self) -> int:
        return len(self._pending)

    @property
    def held_bytes(self) -> int:
        return self._bytes

    def clear(self) -> None:
        self._pending.clear()
        self._bytes = 0

    def _drop(self, key: Hashable) -> None:
        p = self._pending.pop(key)
        self._bytes -= p.size
        self.dropped += 1

    def add(self, chunk: Chunk, source: Hashable = None, now: Optional[float] = None) -> Message | None:
        """Add a chunk; returns the message it completes, else None.

        :raises ProtocolError: a complete message whose payload does not decode,
            or a chunk that contradicts earlier chunks of its message.
        """
        if chunk.count == 1:  # the common case: no state at all
            body, blob = unpack_payload(chunk.payload)
            return Message(chunk.type, chunk.session, chunk.request_id, body, blob)
        now = time.monotonic() if now is None else now
        while self._pending:  # oldest first
            k, p = next(iter(self._pending.items()))
            if now - p.created <= self.ttl_s:
                break
            self._drop(k)
        key = (source, chunk.session, chunk.request_id, int(chunk.type))
        p = self._pending.get(key)
        if p is None:
            while len(self._pending) >= self.max_pending or (self._pending and self._bytes + len(chunk.payload) > self.max_bytes):
                self._drop(next(iter(self._pending)))
            p = self._pending[key] = _Pending(chunk.count, chunk.total, now)
        elif (p.count, p.total) != (chunk.count, chunk.total):
            self._drop(key)
            raise ProtocolError("chunk", "chunk disagrees with earlier chunks of its message")
        if chunk.index in p.parts:
            return None  # a duplicate: the first copy stays
        if p.size + len(chunk.payload) > p.total or self._bytes + len(chunk.payload) > self.max_bytes:
            self._drop(key)
            raise ProtocolError("chunk", "chunks add up to more than the message length")
        p.parts[chunk.index] = chunk.payload
        p.size += len(chunk.payload)
        self._bytes += len(chunk.payload)
        if len(p.parts) < p.count:
            return None
        del self._pending[key]
        self._bytes -= p.size
        if p.size != p.total:
            self.dropped += 1
            raise ProtocolError("chunk", f"chunks add up to {p.size} bytes, the message has {p.total}")
        body, blob = unpack_payload(b"".join(p.parts[i] for i in range(p.count)))
        return Message(chunk.type, chunk.session, chunk.request_id, body, blob)


# --- values -----------------------------------------------------------------------------------
_DTYPES = frozenset({"bool", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32", "uint64",
                     "float16", "float32", "float64"})


def encode_value(v: Any, _depth: int = 0) -> Any:
    """Make ``v`` JSON-able without losing numpy types: arrays, numpy scalars and tuples are tagged.

    ``{"__nd__": [dtype, shape, flat list]}``, ``{"__np__": [dtype, value]}``
    and ``{"__tuple__": [...]}``. Floats keep every bit: a float32 widened to
    a Python float prints exactly and narrows back to the same float32.
    """
    if _depth > _MAX_JSON_DEPTH:
        raise ValueError("value nested too deeply")
    if v is None or isinstance(v, (bool, str)):
        return v
    if isinstance(v, np.ndarray):
        if v.dtype.name not in _DTYPES:
            raise TypeError(f"arrays of dtype {v.dtype} are not sent")
        return {"__nd__": [v.dtype.name, list(v.shape), v.reshape(-1).tolist()]}
    if isinstance(v, np.generic):  # before float: np.float64 is a float subclass
        if v.dtype.name not in _DTYPES:
            raise TypeError(f"numpy scalars of dtype {v.dtype} are not sent")
        return {"__np__": [v.dtype.name, v.item()]}
    if isinstance(v, (int, float)):
        return v
    if isinstance(v, dict):
        out = {}
        for k, x in v.items():
            if not isinstance(k, str):
                raise TypeError(f"dict keys must be strings, got {type(k).__name__}")
            out[k] = encode_value(x, _depth + 1)
        return out
    if isinstance(v, tuple):
        return {"__tuple__": [encode_value(x, _depth + 1) for x in v]}
    if isinstance(v, list):
        return [encode_value(x, _depth + 1) for x in v]
    raise TypeError(f"cannot send a {type(v).__name__}")


def decode_value(v: Any, _depth: int = 0) -> Any:
    """Inverse of :func:`encode_value`; rejects unknown dtypes and shapes that do not match the data."""
    if _depth > _MAX_JSON_DEPTH:
        raise ValueError("value nested too deeply")
    if isinstance(v, list):
        return [decode_value(x, _depth + 1) for x in v]
    if not isinstance(v, dict):
        return v
    if len(v) == 1:
        (tag, x), = v.items()
        if tag == "__nd__":
            dtype, shape, data = x
            if dtype not in _DTYPES or not isinstance(shape, list) or not all(isinstance(s, int) and s >= 0 for s in shape):
                raise ValueError(f"bad array header {dtype!r} {shape!r}")
            if not isinstance(data, list) or math.prod(shape) != len(data) or any(isinstance(d, (list, dict)) for d in data):
                raise ValueError("array data does not match its shape")
            return np.array(data, dtype=dtype).reshape(shape)
        if tag == "__np__":
            dtype, value = x
            if dtype not in _DTYPES or isinstance(value, (list, dict)):
                raise ValueError(f"bad scalar {dtype!r}")
            return np.dtype(dtype).type(value)
        if tag == "__tuple__":
            if not isinstance(x, list):
                raise ValueError("bad tuple")
            return tuple(decode_value(i, _depth + 1) for i in x)
    return {k: decode_value(x, _depth + 1) for k, x in v.items()}
