"""The SocketCAN leg node program (firmware/port/socketcan). It builds everywhere; running it
on a bus needs a kernel with AF_CAN and a vcan/can interface, else those tests skip here.
make test-socketcan runs this file again inside its VM (docs/socketcan.md), where they run."""
import errno
import os
import signal
import socket
import subprocess
import time

import pytest

from walknet_sim import paths, protocol

BIN = paths.BUILD / "socketcan" / "walknet-leg-node"
IFACE = os.environ.get("WALKNET_CAN_IFACE", "vcan0")


def af_can_error():
    try:
        s = socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    except (OSError, AttributeError) as e:
        return e
    s.close()
    return None


needs_binary = pytest.mark.skipif(not BIN.exists(), reason=f"{BIN} not built (make test builds it)")


@needs_binary
def test_usage_without_arguments():
    r = subprocess.run([str(BIN)], capture_output=True, text=True)
    assert r.returncode == 1 and "usage" in r.stderr


@needs_binary
def test_without_af_can_it_says_so():
    err = af_can_error()
    if err is None:
        pytest.skip("this kernel has AF_CAN: the failure path is not reachable")
    r = subprocess.run([str(BIN), IFACE, "L1", "5"], capture_output=True, text=True, timeout=10)
    assert r.returncode == 2 and "AF_CAN" in r.stderr


@needs_binary
def test_leg_node_on_vcan():
    err = af_can_error()
    if err is not None:
        pytest.skip(f"no AF_CAN on this kernel ({err}; errno {getattr(err, 'errno', '?')} = "
                    f"{errno.errorcode.get(getattr(err, 'errno', 0), '?')}): SocketCAN cannot run here")
    if not os.path.exists(f"/sys/class/net/{IFACE}"):
        pytest.skip(f"no interface {IFACE} (modprobe vcan; ip link add {IFACE} type vcan; ip link set up {IFACE})")
    import can
    db = protocol.load_dbc()
    with can.Bus(interface="socketcan", channel=IFACE) as bus:
        p = subprocess.Popen([str(BIN), IFACE, "L2", "50"], stdout=subprocess.PIPE, text=True)
        seen = []
        # until the node has exited and its 50 LEG_STATE are read (a loaded VM delivers late:
        # waited for, up to a generous bound), then what else is still coming
        t_end = None
        while True:
            m = bus.recv(0.05)
            if m is not None:
                seen.append(m)
            if p.poll() is None:
                continue
            t_end = t_end or time.monotonic()
            n = sum(x.arbitration_id == protocol.leg_state_id("L2") for x in seen)
            if m is None and (n >= 50 or time.monotonic() - t_end > 60):
                break
        out, _ = p.communicate(timeout=10)
    assert p.returncode == 0, out
    states = [m for m in seen if m.arbitration_id == protocol.leg_state_id("L2")]
    assert len(states) == 50  # one per tick: the socket was bound before the first step
    alive = [db.decode_message(m.arbitration_id, m.data)["ALIVE"] for m in states]
    assert all((b - a) % 16 == 1 for a, b in zip(alive, alive[1:]))
    for m in seen:
        msg = db.get_message_by_frame_id(m.arbitration_id)
        assert m.dlc == msg.length
        msg.decode(bytes(m.data))
    assert "ticks" in out and "tx errors 0" in out


@needs_binary
def test_leg_node_stopped_by_sigterm_reads_what_it_was_sent():
    """Without TICKS the node runs until SIGTERM; then it reads what its socket still holds
    before it prints its counters: every frame that was on the bus before the signal counts."""
    err = af_can_error()
    if err is not None:
        pytest.skip(f"no AF_CAN on this kernel ({err})")
    if not os.path.exists(f"/sys/class/net/{IFACE}"):
        pytest.skip(f"no interface {IFACE}")
    import can
    db = protocol.load_dbc()
    hb = db.get_message_by_name("HEARTBEAT_L2")  # not needed by L1: counted as filtered
    with can.Bus(interface="socketcan", channel=IFACE) as bus, \
            can.Bus(interface="socketcan", channel=IFACE) as listener:
        p = subprocess.Popen([str(BIN), IFACE, "L1", "--no-filter"], stdout=subprocess.PIPE, text=True)
        t0 = time.monotonic()
        while not ((m := listener.recv(0.1)) is not None and m.arbitration_id == protocol.leg_state_id("L1")):
            assert p.poll() is None and time.monotonic() - t0 < 60, "the node did not start"
        for _ in range(30):
            bus.send(can.Message(arbitration_id=hb.frame_id, is_extended_id=False, data=bytes(hb.length)))
        got = 0
        while got < 30:  # every one of them on the bus (the node's socket had them too)
            m = listener.recv(0.1)
            got += m is not None and m.arbitration_id == hb.frame_id
            assert time.monotonic() - t0 < 120, f"{got} of 30 frames on the bus"
        p.send_signal(signal.SIGTERM)
        out, _ = p.communicate(timeout=30)
    assert p.returncode == 0, out
    assert "filtered 30," in out and "drops 0/0/0/0/0" in out, out


@needs_binary
def test_bad_leg_and_extra_arguments_are_refused():
    for args in (["vcan0", "L7"], ["vcan0", "L1", "5", "6"], ["vcan0", "L1", "5", "--filter"]):
        r = subprocess.run([str(BIN), *args], capture_output=True, text=True, timeout=10)
        assert r.returncode == 1 and "usage" in r.stderr, args
