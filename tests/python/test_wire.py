"""runners/python/pneuma/wire.py (stdlib only): byte layouts shared with the
C++ codec's tests, round trips of every message, and a real
`pneuma mpc --reference` answering a Python commander (docs/reference-channel.md)."""
import importlib.util
import math
import os
import socket
import subprocess
import sys
import time

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
# Loaded from its file: the client needs no compiled module.
_spec = importlib.util.spec_from_file_location("wire", os.path.join(REPO, "runners", "python", "pneuma", "wire.py"))
wire = importlib.util.module_from_spec(_spec)
sys.modules["wire"] = wire  # dataclasses look their module up
_spec.loader.exec_module(wire)

KEY = bytes(range(32))


def test_hello_bytes_match_the_cpp_codec():
    # tests/hardware/protocol/wire_protocol_test.cc, HelloByteLayoutMatchesSpec
    b = wire.encode_hello(wire.Hello(wire.Header(wire.HELLO, 0x01020304, 2, 0, 0x1122334455667788), 100.0))
    assert b.hex() == ("504e4d31" "0100" "0300" "04030201" "0200" "0000" "8877665544332211" "08000000"
                       "cc0f7f0b" "0000000000005940")


def test_reference_and_ack_bytes_match_the_cpp_codec():
    # ReferenceByteLayoutMatchesSpec and ReferenceAckByteLayoutMatchesSpec
    r = wire.Reference(wire.Header(wire.REFERENCE, 7, 2, 0, 5), 1, 2, -1.0, 0.01, [3e5, 4e5, 3.5e5, 4.5e5])
    b = wire.encode_reference(r)
    assert len(b) == 84 and b[28:32] == bytes([0x23, 0x18, 0xF5, 0x81])
    a = wire.encode_reference_ack(wire.ReferenceAck(wire.Header(wire.REFERENCE_ACK, 7, 2, 0, 9), 1.5, 1.25))
    assert a[28:32] == bytes([0xE7, 0x2D, 0xC9, 0xFC]) and len(a) == 48


@pytest.mark.parametrize("key", [None, KEY])
def test_every_message_round_trips(key):
    h = lambda t, n=3: wire.Header(t, 41, n, 0, 123456789)  # noqa: E731
    msgs = [
        wire.State(h(wire.STATE), 6.2e5, 1.0e5, [1e5, 2e5, 3e5], [1e-6, 2e-6, 3e-6], [0.0, -1e-6, 1e-6],
                   [True, False, True]),
        wire.Command(h(wire.COMMAND), 777, [0.5, -1.0, 2.0]),
        wire.Hello(h(wire.HELLO), 200.0),
        wire.Fault(h(wire.FAULT), 4, "REFERENCE mode 3: expected 1 or 2"),
        wire.Reference(h(wire.REFERENCE, 2), 2, 2, 1.5, 0.01, [1.0, 3e5, -1.0, 3e5]),
        wire.ReferenceAck(h(wire.REFERENCE_ACK), -1.0, 0.0),
    ]
    enc = {wire.STATE: wire.encode_state, wire.COMMAND: wire.encode_command, wire.HELLO: wire.encode_hello,
           wire.FAULT: wire.encode_fault, wire.REFERENCE: wire.encode_reference,
           wire.REFERENCE_ACK: wire.encode_reference_ack}
    for m in msgs:
        b = enc[m.header.type](m, key)
        assert len(b) - 32 - (16 if key else 0) == int.from_bytes(b[24:28], "little")  # payload_len
        assert wire.decode(b, key) == m


def test_decode_rejects_like_the_cpp_decoder():
    b = bytearray(wire.encode_hello(wire.Hello(wire.Header(wire.HELLO, 1, 1, 0, 0), 100.0)))
    with pytest.raises(wire.WireError, match="too_short"):
        wire.decode(bytes(b[:20]))
    bad = bytearray(b)
    bad[35] ^= 1
    with pytest.raises(wire.WireError, match="bad_crc"):
        wire.decode(bytes(bad))
    with pytest.raises(wire.WireError, match="unauthenticated"):
        wire.decode(bytes(b), KEY)
    with pytest.raises(wire.WireError, match="bad_payload_length"):
        wire.decode(bytes(b) + b"\0")
    with pytest.raises(ValueError):
        wire.encode_reference(wire.Reference(wire.Header(wire.REFERENCE, 1, 64, 0, 0), 1, 127, 0.0, 0.01,
                                             [1e5] * (127 * 64)))


def _free_port():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def controller(cli, tmp_path):
    """`pneuma mpc --reference` without a driver (no run: t_plant < 0); yields (url, start(extra))."""
    procs = []

    def start(*extra):
        port = _free_port()
        err = open(tmp_path / f"mpc{len(procs)}.err", "w+")
        p = subprocess.Popen([cli, "mpc", "--listen", "udp://127.0.0.1:0", "--reference", f"udp://127.0.0.1:{port}",
                              "--rt-priority", "0", *(extra or ("--problem", "chamber-sine"))],
                             stdout=subprocess.DEVNULL, stderr=err)
        procs.append((p, err))
        for _ in range(6000):
            err.seek(0)
            if "reference channel on" in err.read():
                return f"udp://127.0.0.1:{port}"
            if p.poll() is not None:
                err.seek(0)
                pytest.fail(f"pneuma mpc exited: {err.read()}")
            time.sleep(0.01)
        pytest.fail("pneuma mpc did not bind")

    yield start
    for p, err in procs:
        p.terminate()
        assert p.wait(30) == 0
        err.close()


def test_commander_against_pneuma_mpc(controller):
    url = controller()
    with wire.Commander(url, n_act=1) as c, wire.Commander(url, n_act=1) as other:
        ack = c.send_pressure([4.5e5])
        assert ack.header.seq == 1 and ack.t_plant < 0 and ack.t_start == 0.0  # no run yet
        ramp = c.send_pressure([2e5, 3e5, 4e5], t_start=0.5, dt=0.1)
        assert ramp.header.seq == 2 and ramp.t_start == 0.5
        # Not newer: the last ACK again, nothing changed.
        again = c.send_pressure([9e5], seq=1)
        assert again.header.seq == 2 and again.t_start == 0.5
        for values, kw, reason in [([3e6], {}, "outside (0, 2e6]"), ([math.nan], {}, "not finite"),
                                   ([2e5, 3e5], {"dt": 0.0}, "dt"), ([1.0], {"mode": 9}, "mode 9")]:
            with pytest.raises(wire.CommanderError, match=reason.replace("(", r"\(").replace(")", r"\)")) as e:
                if "mode" in kw:
                    c.send(kw["mode"], values)
                else:
                    c.send_pressure(values, **kw)
            assert e.value.fault.code == wire.FAULT_PROTOCOL
        with pytest.raises(wire.CommanderError) as busy:
            other.send_pressure([3e5])
        assert busy.value.fault.code == wire.FAULT_BUSY
        # A torque REFERENCE needs an even n_act: this controller has 1.
        with pytest.raises(wire.CommanderError, match="even n_act"):
            c.send_torque([0.5, 3e5])


def test_commander_with_a_key(controller, tmp_path):
    key_file = tmp_path / "link.key"
    key_file.write_text(KEY.hex() + "\n")
    os.chmod(key_file, 0o600)
    url = controller("--problem", "chamber-sine", "--key-file", str(key_file))
    with wire.Commander(url, n_act=1, key_file=str(key_file)) as c:
        assert c.send_pressure([3e5]).header.seq == 1
    with wire.Commander(url, n_act=1, timeout=0.5) as plain:  # no tag: dropped, never answered
        with pytest.raises(TimeoutError):
            plain.send_pressure([3e5])


def test_torque_mode_on_two_muscles(controller, tmp_path):
    # Two chambers tracking pressures (hand-40 cut to 2): one joint's (tau, p_cc).
    problem = tmp_path / "hand2.yaml"
    problem.write_text("problem: hand-40\nhand: {n_act: 2, seed: 4}\n")
    url = controller("--problem", str(problem))
    with wire.Commander(url, n_act=2) as c:
        ack = c.send_torque([0.2, 3e5, -0.2, 3e5], dt=0.5)
        assert ack.header.seq == 1
        with pytest.raises(wire.CommanderError, match="torque 150 N m"):
            c.send_torque([150.0, 3e5])


def test_a_python_driver_runs_pneuma_mpc_in_lockstep(cli, tmp_path):
    """The driver half: a lab's driver written with pneuma.wire alone (HELLO,
    then a STATE per tick answered by its COMMAND) runs `pneuma mpc --sync`,
    and the commands drive a crude chamber toward the problem's reference."""
    port = _free_port()
    err = open(tmp_path / "mpc.err", "w+")
    mpc = subprocess.Popen([cli, "mpc", "--listen", f"udp://127.0.0.1:{port}", "--problem", "chamber-sine", "--sync",
                            "--rt-priority", "0", "--duration", "1"], stdout=subprocess.DEVNULL, stderr=err)
    try:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.settimeout(0.2)
        to = ("127.0.0.1", port)
        t0 = time.monotonic_ns()
        for attempt in range(100):  # until the controller is bound and answers
            s.sendto(wire.encode_hello(wire.Hello(wire.Header(wire.HELLO, attempt, 1, 0, t0), 200.0)), to)
            try:
                reply = wire.decode(s.recv(2048))
                break
            except socket.timeout:
                continue
        else:
            pytest.fail("no HELLO reply from pneuma mpc")
        assert isinstance(reply, wire.Hello) and reply.rate_hz == 200.0
        p, us = 101325.0, []
        for k in range(200):
            st = wire.State(wire.Header(wire.STATE, k, 1, 0, t0 + k * 5_000_000), 620e3, 101325.0, [p], [5e-6], [0.0],
                            [True])
            s.sendto(wire.encode_state(st), to)
            cmd = wire.decode(s.recv(2048))
            assert isinstance(cmd, wire.Command) and cmd.header.seq == k, cmd
            u = cmd.u[0]
            assert math.isfinite(u) and -10.0 <= u <= 10.0, u
            us.append(u)
            p = min(620e3, max(101325.0, p + 40e3 * u * 0.005 / 0.005 * 0.05))  # fills for u > 0, vents for u < 0
        # From room pressure the reference (a sine around 350 kPa) asks to fill first.
        assert max(us[:20]) > 0, us[:20]
        assert len(set(round(u, 6) for u in us)) > 10, "the commands do not change with the state"
    finally:
        mpc.terminate()
        mpc.wait(30)
        err.close()
