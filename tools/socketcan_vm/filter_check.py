"""Check 2 inside the VM: the kernel's CAN_RAW_FILTER, set by walknet-leg-node from the node's
acceptance list, keeps from the node every frame it does not need.

One L1 node runs twice, with its filter and with --no-filter (the control: the same frames do
reach a socket without the filter). While it runs, this script sends
  - needed frames: BODY_COMMAND (counter +1 each) and LEG_STATE_L2;
  - unneeded DBC frames: HEARTBEAT and DIAGNOSTICS of the other legs (the node only counts
    them as `filtered`);
  - foreign frames: an id that is not in the DBC, a 29-bit frame and a remote frame with the
    id of LEG_STATE_L2 (the node drops them as UNKNOWN_ID).
RESULTS/filter.json has what was sent and both runs' counter lines; the host asserts.
"""
from __future__ import annotations

import time

import can

from walknet_sim import protocol

import guest_common as g

TICKS = 150  # 1.5 s of node time; the frames go out within the first second


def frames(db) -> dict[str, list[can.Message]]:
    body = db.get_message_by_name("BODY_COMMAND")
    ls = db.get_message_by_name("LEG_STATE_L2")
    out: dict[str, list[can.Message]] = {"needed": [], "unneeded_dbc": [], "foreign": []}
    for i in range(20):
        out["needed"].append(can.Message(arbitration_id=body.frame_id, is_extended_id=False,
                                         data=body.encode({"WALK": 0, "SPEED": 0.0, "COUNTER": i % 16})))
        out["needed"].append(can.Message(arbitration_id=ls.frame_id, is_extended_id=False, data=ls.encode(
            {"SWING": 0, "GROUND_CONTACT": 1, "ALIVE": i % 16, "FOOT_X": 0.0, "FOOT_Z": -0.1,
             "PEP_X": -0.05, "TIME_SINCE_TOUCHDOWN": 0.0})))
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


def run(bus, batches, *extra: str) -> dict:
    before = g.receivers(table="rcvlist_all"), g.receivers(table="rcvlist_sff")
    p = g.leg_node("L1", TICKS, *extra)
    # the node's socket is up when it shows in the kernel's receive lists
    t0 = time.monotonic()
    while (g.receivers(table="rcvlist_all"), g.receivers(table="rcvlist_sff")) == before:
        if time.monotonic() - t0 > 30 or p.poll() is not None:
            raise SystemExit(f"leg node did not open its socket: {g.finish(p)}")
        time.sleep(0.01)
    sent = {k: 0 for k in batches}
    for i in range(20):  # 20 rounds, 10 ms apart, well inside the node's 1.5 s
        for kind, msgs in batches.items():
            per_round = len(msgs) // 20
            for m in msgs[i * per_round:(i + 1) * per_round]:
                bus.send(m)
                sent[kind] += 1
        time.sleep(0.01)
    return {"sent": sent, "node": g.finish(p)}


def main() -> int:
    db = protocol.load_dbc()
    t0 = time.monotonic()
    with g.open_bus() as bus:
        batches = frames(db)
        result = {"filtered_run": run(bus, batches), "unfiltered_run": run(bus, batches, "--no-filter")}
    result["check_s"] = round(time.monotonic() - t0, 3)
    g.write("filter.json", result)
    print("filter check:", result["filtered_run"]["node"]["stdout"], "|", result["unfiltered_run"]["node"]["stdout"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
