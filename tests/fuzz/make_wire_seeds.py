#!/usr/bin/python3
"""Writes the wire-protocol seed corpus (tests/fuzz/corpus/wire/): valid
datagrams of every type as the encoder writes them (docs/wire-protocol.md;
hardware/wire_protocol.cc), so the fuzzer starts from accepted framing.
Run from anywhere: python3 tests/fuzz/make_wire_seeds.py"""
import hashlib
import hmac
import os
import struct
import zlib

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus", "wire")


def datagram(mtype, seq, n_act, flags, t_ns, payload):
    header = struct.pack("<IHHIHHQII", 0x314D4E50, 1, mtype, seq, n_act, flags, t_ns, len(payload), 0)
    crc = zlib.crc32(header + payload) & 0xFFFFFFFF
    return header[:28] + struct.pack("<I", crc) + payload


def state(seq, n_act, flags, valid):
    body = struct.pack("<dd", 620e3, 101325.0)
    for i in range(n_act):
        body += struct.pack("<dddB", 350e3 + 1e3 * i, 5e-6, 0.0, 1 if valid[i % len(valid)] else 0)
    return datagram(1, seq, n_act, flags, 1000000 * seq, body)


def command(seq, n_act, flags, u):
    body = struct.pack("<Q", 2500000) + b"".join(struct.pack("<d", u[i % len(u)]) for i in range(n_act))
    return datagram(2, seq, n_act, flags, 1000000 * seq, body)


def hello(n_act, rate):
    return datagram(3, 0, n_act, 0, 0, struct.pack("<d", rate))


def fault(code, reason):
    r = reason.encode("utf-8")
    return datagram(4, 7, 1, 0, 5000000, struct.pack("<IH", code, len(r)) + r)


def reference(seq, n_act, mode, t_start, dt, values):
    n_points = len(values) // n_act
    return datagram(5, seq, n_act, 0, 1000000 * seq,
                    struct.pack("<HHdd", mode, n_points, t_start, dt) + struct.pack(f"<{len(values)}d", *values))


def reference_ack(seq, n_act, t_plant, t_start):
    return datagram(6, seq, n_act, 0, 1000000 * seq, struct.pack("<dd", t_plant, t_start))


FUZZ_KEY = bytes(range(32))  # tests/fuzz/fuzz_wire.cc FuzzKey()


def authenticated(d):
    """Flag bit 2 set, CRC resealed, then the 16-byte HMAC-SHA-256 tag."""
    b = bytearray(d)
    struct.pack_into("<H", b, 14, struct.unpack_from("<H", b, 14)[0] | 4)
    struct.pack_into("<I", b, 28, 0)
    struct.pack_into("<I", b, 28, zlib.crc32(bytes(b)) & 0xFFFFFFFF)
    return bytes(b) + hmac.new(FUZZ_KEY, bytes(b), hashlib.sha256).digest()[:16]


seeds = {
    "state_1act": state(1, 1, 0, [True]),
    "state_4act_invalid_sensor": state(42, 4, 2, [True, False]),
    "state_64act_safe_mode": state(0xFFFFFFFF, 64, 1, [True]),
    "command_1act": command(1, 1, 0, [0.5]),
    "command_3act_safe": command(9, 3, 3, [-1.0, 2.0, 0.0]),
    "hello_1act_200hz": hello(1, 200.0),
    "hello_40act_100hz": hello(40, 100.0),
    "fault_watchdog": fault(3, "watchdog: no COMMAND for 3 ticks"),
    "fault_utf8_reason": fault(1, "sensor 3: p = NaN \u00b0"),
    "fault_empty_reason": fault(99, ""),
    "state_2act_auth": authenticated(state(5, 2, 0, [True])),
    "hello_4act_auth": authenticated(hello(4, 200.0)),
    "fault_busy_auth": authenticated(fault(5, "busy: another driver's run is live")),
    "fault_shutdown": fault(6, "shutdown: the controller's duration ended"),
    "reference_1act_now": reference(1, 1, 1, -1.0, 0.01, [4.5e5]),
    "reference_2act_ramp": reference(2, 2, 1, 1.5, 0.1, [2e5, 3e5, 2.5e5, 3.5e5, 3e5, 4e5]),
    "reference_2act_torque": reference(3, 2, 2, -1.0, 0.01, [0.5, 3e5, -0.5, 3e5]),
    "reference_ack": reference_ack(3, 2, 1.25, 1.25),
    "reference_1act_auth": authenticated(reference(4, 1, 1, 0.0, 0.02, [2e5, 3e5])),
}
os.makedirs(OUT, exist_ok=True)
for name, data in seeds.items():
    with open(os.path.join(OUT, name + ".bin"), "wb") as f:
        f.write(data)
print(f"wrote {len(seeds)} seeds to {OUT}")
