"""The SocketCAN leg node program (firmware/port/socketcan). It builds everywhere; running it
on a bus needs a kernel with AF_CAN and a vcan/can interface, else those tests skip here.
make test-socketcan runs this file again inside its VM (docs/socketcan.md), where they run."""
import errno
import os
import socket
import subprocess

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
        # until the node has exited and its last frames are read (each frame kept once)
        while (m := bus.recv(0.05)) is not None or p.poll() is None:
            if m is not None:
                seen.append(m)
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
def test_bad_leg_and_extra_arguments_are_refused():
    for args in (["vcan0", "L7"], ["vcan0", "L1", "5", "6"], ["vcan0", "L1", "5", "--filter"]):
        r = subprocess.run([str(BIN), *args], capture_output=True, text=True, timeout=10)
        assert r.returncode == 1 and "usage" in r.stderr, args
