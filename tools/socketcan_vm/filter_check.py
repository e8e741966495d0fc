"""Check 2 inside the VM: the kernel's CAN_RAW_FILTER, set by walknet-leg-node from the node's
acceptance list, keeps from the node every frame it does not need.

One L1 node runs twice, with its filter and with --no-filter (the control: the same frames do
reach a socket without the filter). While it runs, this script sends
  - needed frames: BODY_COMMAND (counter +1 each) and LEG_STATE_L2;
  - unneeded DBC frames: HEARTBEAT and DIAGNOSTICS of the other legs (the node only counts
    them as `filtered`);
  - foreign frames: an id that is not in the DBC, a 29-bit frame and a remote frame with the
    id of LEG_STATE_L2 (the node drops them as UNKNOWN_ID).
The node runs until it has had every frame, not for a fixed time: a loaded host runs this
script's sends late while the node's ticks, on absolute deadlines, catch up back to back (a
fixed 150-tick run once ended after 163 of the 200 unneeded frames). So the script waits until
a listener socket on vcan0 has received every frame it sent (the kernel hands a frame to all
the sockets of the interface in one pass, the node's too), then for two more LEG_STATE_L1 of
the node, and stops it with SIGTERM; the node reads what its socket still holds before it
prints its counters. Each wait is bounded (WAIT_S), and a node that ends by itself first (after
MAX_TICKS) fails the check with what it had.
RESULTS/filter.json has what was sent, both runs' counter lines and how long each waited; the
host asserts.
"""
from __future__ import annotations

import signal
import time

import can

from walknet_sim import protocol

import guest_common as g

MAX_TICKS = 12000  # 120 s of node time: only a bound, the script stops the node long before
WAIT_S = 120.0     # for the frames to reach the bus, and for the node's next ticks
OWN = {protocol.can_id(fn, "L1") for fn in (protocol.FN_LEG_STATE, protocol.FN_HEARTBEAT, protocol.FN_DIAGNOSTICS)}


def frames(db) -> dict[str, list[can.Message]]:
    body = db.get_message_by_name("BODY_COMMAND")
    ls = db.get_message_by_name("LEG_STATE_L2")
    out: dict[str, list[can.Message]] = {"needed": [], "unneeded_dbc": [], "foreign": []}
    for i in range(20):
        out["needed"].append(can.Message(arbitration_id=body.frame_id, is_extended_id=False,
                                         data=body.encode({"WALK": 0, "SPEED": 0.0, "COUNTER": i % 16})))
        out["needed"].append(can.Message(arbitration_id=ls.frame_id, is_extended_id=False, data=ls.encode(
            {"SWING": 0, "GROUND_CONTACT": 1, "ALIVE": i % 16, "FOOT_X": 0.0, "FOOT_Z": -0.1,
             "PEP_X": -0.05, "HELD_BACK": 0, "TIME_SINCE_TOUCHDOWN": 0.0})))
        for leg in ("L2", "L3", "R1", "R2", "R3"):
            for kind in ("HEARTBEAT", "DIAGNOSTICS"):
                m = db.get_message_by_name(f"{kind}_{leg}")
                out["unneeded_dbc"].append(can.Message(arbitration_id=m.frame_id, is_extended_id=False,
                                                       data=bytes(m.length)))
        out["foreign"] += [can.Message(arbitration_id=0x123, is_extended_id=False, data=bytes(8)),
                           can.Message(arbitration_id=ls.frame_id, is_extended_id=True, data=bytes(8)),
                           can.Message(arbitration_id=ls.frame_id, is_extended_id=False,
                                       is_remote_frame=True, dlc=8)]
    return out


def ours(m: can.Message) -> bool:
    """A frame this script sent (the node sends only its own L1 data frames)."""
    return m.is_extended_id or m.is_remote_frame or m.arbitration_id not in OWN


def wait_on_bus(listener, p, sent: int) -> tuple[float, float]:
    """Until the listener has every frame sent, then two more LEG_STATE_L1 (the node ticked
    after its socket had them all); returns how long each part took, s."""
    t0 = time.monotonic()
    got = ticks = 0
    t_frames = None
    while ticks < 2:
        if time.monotonic() - t0 > WAIT_S:
            raise SystemExit(f"after {WAIT_S} s: {got} of {sent} frames on the bus, {ticks} ticks of the node after them")
        if p.poll() is not None:
            raise SystemExit(f"the leg node ended by itself ({MAX_TICKS} ticks) before it had every frame: {g.finish(p)}")
        m = listener.recv(timeout=0.1)
        if m is None:
            continue
        if got < sent:
            got += ours(m)
            if got == sent:
                t_frames = time.monotonic() - t0
        elif m.arbitration_id == protocol.leg_state_id("L1") and not ours(m):
            ticks += 1
    return t_frames, time.monotonic() - t0


def run(bus, listener, batches, *extra: str) -> dict:
    before = g.receivers(table="rcvlist_all"), g.receivers(table="rcvlist_sff")
    p = g.leg_node("L1", MAX_TICKS, *extra)
    # the node's socket is up when it shows in the kernel's receive lists
    t0 = time.monotonic()
    while (g.receivers(table="rcvlist_all"), g.receivers(table="rcvlist_sff")) == before:
        if time.monotonic() - t0 > 30 or p.poll() is not None:
            raise SystemExit(f"leg node did not open its socket: {g.finish(p)}")
        time.sleep(0.01)
    sent = {k: 0 for k in batches}
    t_send = time.monotonic()
    for i in range(20):  # 20 rounds, 10 ms apart
        for kind, msgs in batches.items():
            per_round = len(msgs) // 20
            for m in msgs[i * per_round:(i + 1) * per_round]:
                bus.send(m)
                sent[kind] += 1
        time.sleep(0.01)
    send_s = time.monotonic() - t_send
    frames_s, ticks_s = wait_on_bus(listener, p, sum(sent.values()))
    p.send_signal(signal.SIGTERM)
    return {"sent": sent, "node": g.finish(p), "send_s": round(send_s, 3),
            "frames_on_bus_after_s": round(frames_s, 3), "stopped_after_s": round(ticks_s, 3)}


def main() -> int:
    db = protocol.load_dbc()
    t0 = time.monotonic()
    with g.open_bus() as bus, g.open_bus() as listener:
        batches = frames(db)
        result = {"filtered_run": run(bus, listener, batches),
                  "unfiltered_run": run(bus, listener, batches, "--no-filter")}
    result["check_s"] = round(time.monotonic() - t0, 3)
    g.write("filter.json", result)
    print("filter check:", result["filtered_run"]["node"]["stdout"], "|", result["unfiltered_run"]["node"]["stdout"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
