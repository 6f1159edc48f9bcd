"""The Pneuma wire protocol (version 1) in pure Python: stdlib only.

Encode and decode every datagram (STATE, COMMAND, HELLO, FAULT, and the
reference channel's REFERENCE and REFERENCE_ACK), with the optional
authentication tag, and a ``Commander`` that streams targets to
``pneuma mpc --reference`` (docs/reference-channel.md, docs/wire-protocol.md).

    from pneuma import wire
    with wire.Commander("udp://127.0.0.1:9001", n_act=1) as c:
        ack = c.send_pressure([4.5e5])          # hold 450 kPa from "now"
        ack.t_start, ack.t_plant                # the run's clock
"""
from __future__ import annotations

import hmac
import hashlib
import math
import os
import socket
import stat
import struct
import time
import zlib
from dataclasses import dataclass, field
from typing import List, Optional, Sequence, Tuple, Union

MAGIC = 0x314D4E50  # bytes "PNM1"
VERSION = 1
HEADER = struct.Struct("<IHHIHHQII")  # magic version type seq n_act flags t_ns payload_len crc32
HEADER_SIZE = HEADER.size  # 32
TAG_SIZE = 16
MAX_ACTUATORS = 64
MAX_REASON = 200
MAX_REFERENCE_PAYLOAD = 65000
MAX_REFERENCE_POINTS = 4096

STATE, COMMAND, HELLO, FAULT, REFERENCE, REFERENCE_ACK = 1, 2, 3, 4, 5, 6
FLAG_SAFE = 1 << 0          # STATE: driver safe mode; COMMAND: some actuator at its safe value
FLAG_STALE = 1 << 1         # STATE: a sensor did not refresh; COMMAND: past the horizon
FLAG_AUTHENTICATED = 1 << 2  # set by the encoder when a key is used

MODE_PRESSURE, MODE_TORQUE = 1, 2
FAULT_BAD_SENSOR, FAULT_PLANNER, FAULT_WATCHDOG, FAULT_PROTOCOL, FAULT_BUSY, FAULT_SHUTDOWN = 1, 2, 3, 4, 5, 6


class WireError(ValueError):
    """A datagram that does not decode; ``reason`` is the C++ DecodeResult name."""

    def __init__(self, reason: str, detail: str = ""):
        super().__init__(f"{reason}: {detail}" if detail else reason)
        self.reason = reason


@dataclass
class Header:
    type: int = STATE
    seq: int = 0
    n_act: int = 1
    flags: int = 0
    t_ns: int = 0


@dataclass
class State:
    header: Header
    p_c: float
    p_r: float
    p: List[float]
    v: List[float]
    v_dot: List[float]
    valid: List[bool]


@dataclass
class Command:
    header: Header
    policy_age_ns: int
    u: List[float]


@dataclass
class Hello:
    header: Header
    rate_hz: float


@dataclass
class Fault:
    header: Header
    code: int
    reason: str


@dataclass
class Reference:
    header: Header
    mode: int
    n_points: int
    t_start: float
    dt: float
    values: List[float] = field(default_factory=list)  # point-major, n_points * n_act


@dataclass
class ReferenceAck:
    header: Header
    t_plant: float
    t_start: float


Message = Union[State, Command, Hello, Fault, Reference, ReferenceAck]


def load_key_file(path: str) -> bytes:
    """The secret of a key file as ``--key-file`` reads it: mode 600, 32..512
    raw bytes or hex text of 64+ digits (hardware/protocol/key_file.h)."""
    st = os.stat(path)
    if not stat.S_ISREG(st.st_mode):
        raise ValueError(f"key file '{path}': not a regular file")
    if st.st_mode & 0o077:
        raise ValueError(f"key file '{path}' is accessible by group or others; run chmod 600 '{path}'")
    with open(path, "rb") as f:
        data = f.read(4097)
    text = data.strip(b" \t\r\n")
    if text and all(c in b"0123456789abcdefABCDEF" for c in text):
        if len(text) < 64 or len(text) % 2:
            raise ValueError(f"key file '{path}': a hex key needs an even count of at least 64 digits")
        return bytes.fromhex(text.decode())
    if not 32 <= len(data) <= 512:
        raise ValueError(f"key file '{path}': {len(data)} bytes of raw secret; expected 32..512")
    return data


def _tag(key: bytes, body: bytes) -> bytes:
    return hmac.new(key, body, hashlib.sha256).digest()[:TAG_SIZE]


def _seal(msg_type: int, h: Header, payload: bytes, key: Optional[bytes]) -> bytes:
    if not 1 <= h.n_act <= MAX_ACTUATORS:
        raise ValueError(f"n_act {h.n_act}: expected 1..64")
    flags = h.flags | (FLAG_AUTHENTICATED if key else 0)
    head = HEADER.pack(MAGIC, VERSION, msg_type, h.seq & 0xFFFFFFFF, h.n_act, flags, h.t_ns & (2**64 - 1),
                       len(payload), 0)
    crc = zlib.crc32(head + payload) & 0xFFFFFFFF  # CRC-32 with the crc field 0
    body = head[:28] + struct.pack("<I", crc) + payload
    return body + _tag(key, body) if key else body


def encode_state(m: State, key: Optional[bytes] = None) -> bytes:
    n = m.header.n_act
    payload = struct.pack("<dd", m.p_c, m.p_r) + b"".join(
        struct.pack("<dddB", m.p[i], m.v[i], m.v_dot[i], 1 if m.valid[i] else 0) for i in range(n))
    return _seal(STATE, m.header, payload, key)


def encode_command(m: Command, key: Optional[bytes] = None) -> bytes:
    if not all(math.isfinite(u) for u in m.u[:m.header.n_act]):
        raise ValueError("COMMAND: every u must be finite")
    payload = struct.pack("<Q", m.policy_age_ns) + struct.pack(f"<{m.header.n_act}d", *m.u[:m.header.n_act])
    return _seal(COMMAND, m.header, payload, key)


def encode_hello(m: Hello, key: Optional[bytes] = None) -> bytes:
    return _seal(HELLO, m.header, struct.pack("<d", m.rate_hz), key)


def encode_fault(m: Fault, key: Optional[bytes] = None) -> bytes:
    reason = m.reason.encode("utf-8")[:MAX_REASON]
    return _seal(FAULT, m.header, struct.pack("<IH", m.code, len(reason)) + reason, key)


def encode_reference(m: Reference, key: Optional[bytes] = None) -> bytes:
    """Framing only (like the C++ encoder): the controller judges mode and values."""
    count = m.n_points * m.header.n_act
    if len(m.values) != count:
        raise ValueError(f"REFERENCE: {len(m.values)} values, expected n_points * n_act = {count}")
    payload = struct.pack("<HHdd", m.mode, m.n_points, m.t_start, m.dt) + struct.pack(f"<{count}d", *m.values)
    if len(payload) > MAX_REFERENCE_PAYLOAD:
        raise ValueError(f"REFERENCE payload {len(payload)} bytes: at most 65000")
    return _seal(REFERENCE, m.header, payload, key)


def encode_reference_ack(m: ReferenceAck, key: Optional[bytes] = None) -> bytes:
    return _seal(REFERENCE_ACK, m.header, struct.pack("<dd", m.t_plant, m.t_start), key)


def _payload_length_ok(msg_type: int, n_act: int, payload: bytes) -> bool:
    n = len(payload)
    if msg_type == STATE:
        return n == 16 + 25 * n_act
    if msg_type == COMMAND:
        return n == 8 + 8 * n_act
    if msg_type == HELLO:
        return n == 8
    if msg_type == FAULT:
        return n >= 6 and n == 6 + struct.unpack_from("<H", payload, 4)[0]
    if msg_type == REFERENCE:
        return 20 <= n <= MAX_REFERENCE_PAYLOAD and n == 20 + 8 * struct.unpack_from("<H", payload, 2)[0] * n_act
    if msg_type == REFERENCE_ACK:
        return n == 16
    return False


def decode(data: bytes, key: Optional[bytes] = None) -> Message:
    """Any message, checked in the C++ decoder's order (framing, CRC, tag,
    type, n_act, flags, length); raises WireError naming the first failure."""
    if len(data) < HEADER_SIZE:
        raise WireError("too_short")
    magic, version, msg_type, seq, n_act, flags, t_ns, payload_len, crc = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise WireError("bad_magic")
    if version != VERSION:
        raise WireError("bad_version")
    body = HEADER_SIZE + payload_len
    tagged = key is not None and len(data) == body + TAG_SIZE
    if len(data) != body and not tagged:
        raise WireError("bad_payload_length", f"{len(data)} bytes for payload_len {payload_len}")
    if zlib.crc32(data[:28] + b"\0\0\0\0" + data[HEADER_SIZE:body]) & 0xFFFFFFFF != crc:
        raise WireError("bad_crc")
    if key is not None:
        if not tagged or not flags & FLAG_AUTHENTICATED or not hmac.compare_digest(_tag(key, data[:body]),
                                                                                    data[body:]):
            raise WireError("unauthenticated")
    if not 1 <= msg_type <= 6:
        raise WireError("bad_type", str(msg_type))
    if not 1 <= n_act <= MAX_ACTUATORS:
        raise WireError("bad_n_act", str(n_act))
    if flags & (0xFFF8 if key is not None else 0xFFFC):
        raise WireError("reserved_flags")
    payload = data[HEADER_SIZE:body]
    if not _payload_length_ok(msg_type, n_act, payload):
        raise WireError("bad_reason_length" if msg_type == FAULT else "bad_payload_length")
    h = Header(msg_type, seq, n_act, flags & ~FLAG_AUTHENTICATED, t_ns)
    if msg_type == STATE:
        p_c, p_r = struct.unpack_from("<dd", payload)
        rows = [struct.unpack_from("<dddB", payload, 16 + 25 * i) for i in range(n_act)]
        if any(r[3] > 1 for r in rows):
            raise WireError("bad_valid")
        return State(h, p_c, p_r, [r[0] for r in rows], [r[1] for r in rows], [r[2] for r in rows],
                     [r[3] == 1 for r in rows])
    if msg_type == COMMAND:
        (age,) = struct.unpack_from("<Q", payload)
        u = list(struct.unpack_from(f"<{n_act}d", payload, 8))
        if not all(math.isfinite(x) for x in u):
            raise WireError("non_finite_command")
        return Command(h, age, u)
    if msg_type == HELLO:
        return Hello(h, struct.unpack_from("<d", payload)[0])
    if msg_type == FAULT:
        code, n = struct.unpack_from("<IH", payload)
        if n > MAX_REASON:
            raise WireError("bad_reason_length")
        return Fault(h, code, payload[6:6 + n].decode("utf-8", errors="replace"))
    if msg_type == REFERENCE:
        mode, n_points, t_start, dt = struct.unpack_from("<HHdd", payload)
        return Reference(h, mode, n_points, t_start, dt, list(struct.unpack_from(f"<{n_points * n_act}d", payload, 20)))
    t_plant, t_start = struct.unpack_from("<dd", payload)
    return ReferenceAck(h, t_plant, t_start)


def parse_udp_url(url: str) -> Tuple[str, int]:
    """("HOST", PORT) of "udp://HOST:PORT" (empty HOST: 127.0.0.1)."""
    if not url.startswith("udp://") or ":" not in url[6:]:
        raise ValueError(f"expected udp://HOST:PORT, got '{url}'")
    host, port = url[6:].rsplit(":", 1)
    return (host or "127.0.0.1"), int(port)


class CommanderError(RuntimeError):
    """A FAULT the controller answered a REFERENCE with (``fault`` holds it)."""

    def __init__(self, fault: Fault):
        super().__init__(f"FAULT {fault.code}: {fault.reason}")
        self.fault = fault


class Commander:
    """A commander for ``pneuma mpc --reference URL``: sends REFERENCEs
    (seq +1 each) and waits for their ACK; a FAULT raises CommanderError.

    n_act: the controller's actuators. key_file: the controller's
    ``--key-file`` (authenticated link). The clock of the run comes back in
    every ACK (``t_plant``, ``t_start`` with "now" resolved).
    """

    def __init__(self, url: str, n_act: int, key_file: Optional[str] = None, timeout: float = 2.0,
                 bind: Tuple[str, int] = ("127.0.0.1", 0)):
        self.address = parse_udp_url(url)
        self.n_act = n_act
        self.key = load_key_file(key_file) if key_file else None
        self.timeout = timeout
        self.seq = 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(bind)

    def __enter__(self) -> "Commander":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self.sock.close()

    def send(self, mode: int, values: Sequence[float], n_points: int = 1, t_start: float = -1.0,
             dt: float = 0.01, seq: Optional[int] = None) -> ReferenceAck:
        """One REFERENCE (values point-major); its ACK. seq: default the next."""
        if seq is None:
            self.seq += 1
            seq = self.seq
        m = Reference(Header(REFERENCE, seq, self.n_act, 0, time.monotonic_ns()), mode, n_points, t_start, dt,
                      list(values))
        return self.exchange(encode_reference(m, self.key), seq)

    def send_pressure(self, values: Sequence[float], **kw) -> ReferenceAck:
        """Pressures [Pa]: one point per n_act values (n_points inferred)."""
        return self.send(MODE_PRESSURE, values, n_points=len(values) // self.n_act, **kw)

    def send_torque(self, values: Sequence[float], **kw) -> ReferenceAck:
        """Per joint (tau N m, p_cc Pa) pairs, point-major."""
        return self.send(MODE_TORQUE, values, n_points=len(values) // self.n_act, **kw)

    def exchange(self, datagram: bytes, seq: int) -> ReferenceAck:
        """Sends raw bytes and returns the ACK for seq (FAULT: CommanderError)."""
        self.sock.sendto(datagram, self.address)
        deadline = time.monotonic() + self.timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no reply from {self.address[0]}:{self.address[1]} within {self.timeout} s")
            self.sock.settimeout(left)
            data, _ = self.sock.recvfrom(70000)
            try:
                reply = decode(data, self.key)
            except WireError:
                continue
            if isinstance(reply, Fault):
                raise CommanderError(reply)
            if isinstance(reply, ReferenceAck):
                return reply
