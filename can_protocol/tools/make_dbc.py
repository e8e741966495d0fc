#!/usr/bin/env python3
"""Write can_protocol/walknet.dbc, the one definition of every Walknet frame.

The DBC is the source of truth that everything else reads (the generated C codec, the
Python tools, any DBC viewer). This script exists only because the six legs carry the same
messages under six ids: it writes those repeated entries from one template so that they can
never differ. tests/protocol/test_can_dbc.py checks that the committed DBC is what this script
writes. Run: .venv/bin/python can_protocol/tools/make_dbc.py [out.dbc]

Id map (11 bit): id = FUNCTION << 4 | NODE, so the function decides arbitration first
(lower id wins) and the node id only breaks ties within a function.
"""
import re
import sys
from pathlib import Path

LEGS = ["L1", "L2", "L3", "R1", "R2", "R3"]
NODE_ID = {leg: i + 1 for i, leg in enumerate(LEGS)}
NODE_ID["BODY"] = 7
NODES = LEGS + ["BODY"]

F_EMERGENCY_STOP = 0x0
F_BODY_COMMAND = 0x1
F_LEG_STATE = 0x2
F_DIAGNOSTICS = 0x5
F_BOARD_DIAGNOSTICS = 0x6  # leg board port (firmware/port/stm32f103, docs/boards.md)
NODE_UNCONFIGURED = 0  # a board without a valid config page: names no leg
F_HEARTBEAT = 0x7

# The update protocol's ids (UDS on ISO-TP, docs/flashing.md) come from the one header that the
# bootloader and walknet-flash read too; they do not follow FUNCTION << 4 | NODE.
UDS_IDS_H = Path(__file__).resolve().parents[2] / "firmware" / "boot" / "uds_ids.h"


def uds_const(name):
    m = re.search(rf"\b{name}\s*=\s*(0x[0-9A-Fa-f]+|\d+)", UDS_IDS_H.read_text())
    if not m:
        raise SystemExit(f"make_dbc: {name} not found in {UDS_IDS_H}")
    return int(m.group(1), 0)


CYCLE_MS = {"BODY_COMMAND": 20, "LEG_STATE": 10, "HEARTBEAT": 100, "DIAGNOSTICS": 1000}


def can_id(function, node):
    return function << 4 | NODE_ID[node]


def others(node):
    return ",".join(n for n in NODES if n != node)


def num(x):
    """A DBC number: integers without a point, others as the shortest exact decimal."""
    return str(int(x)) if float(x).is_integer() else repr(float(x))


def sg(name, start, length, signed, scale, offset, lo, hi, unit, receivers):
    sign = "-" if signed else "+"
    return (f' SG_ {name} : {start}|{length}@1{sign} ({num(scale)},{num(offset)}) '
            f'[{num(lo)}|{num(hi)}] "{unit}" {receivers}')


def messages():
    """(id, name, dlc, sender, [signal lines], comment, cycle_ms or None, value tables)."""
    out = []
    for node in NODES:  # EMERGENCY_STOP: the body's is plain EMERGENCY_STOP, a leg's carries its name
        name = "EMERGENCY_STOP" if node == "BODY" else f"EMERGENCY_STOP_{node}"
        rx = others(node)
        out.append((can_id(F_EMERGENCY_STOP, node), name, 2, node, [
            sg("STOP", 0, 1, False, 1, 0, 0, 1, "", rx),
            sg("REASON", 8, 8, False, 1, 0, 0, 4, "", rx),
        ], f"Stop at once and hold the joints (STOP=1, latched); STOP=0 from BODY releases. Sent by {node}.",
            None, {"STOP": {0: "release", 1: "stop"},
                   "REASON": {0: "none", 1: "operator", 2: "node_fault", 3: "comm_loss", 4: "test"}}))
    rx = others("BODY")
    out.append((can_id(F_BODY_COMMAND, "BODY"), "BODY_COMMAND", 3, "BODY", [
        sg("WALK", 0, 1, False, 1, 0, 0, 1, "", rx),
        sg("COUNTER", 4, 4, False, 1, 0, 0, 15, "", rx),
        sg("SPEED", 8, 16, False, 0.0001, 0, 0, 2, "m/s", rx),
    ], "Central command: WALK enable and the velocity command v; COUNTER +1 per frame.",
        CYCLE_MS["BODY_COMMAND"], {"WALK": {0: "stand", 1: "walk"}}))
    for leg in LEGS:
        rx = others(leg)
        out.append((can_id(F_LEG_STATE, leg), f"LEG_STATE_{leg}", 8, leg, [
            sg("SWING", 0, 1, False, 1, 0, 0, 1, "", rx),
            sg("GROUND_CONTACT", 1, 1, False, 1, 0, 0, 1, "", rx),
            sg("ALIVE", 2, 4, False, 1, 0, 0, 15, "", rx),
            sg("FOOT_X", 6, 13, True, 0.0001, 0, -0.4, 0.4, "m", rx),
            sg("FOOT_Z", 19, 13, True, 0.0001, 0, -0.4, 0.4, "m", rx),
            sg("PEP_X", 32, 13, True, 0.0001, 0, -0.4, 0.4, "m", rx),
            sg("HELD_BACK", 45, 1, False, 1, 0, 0, 1, "", rx),
            sg("TIME_SINCE_TOUCHDOWN", 48, 16, False, 0.001, 0, 0, 65.535, "s", rx),
        ], f"State of leg {leg} every control tick (coordination input of its neighbours, Fig 5); "
           "tarsus relative to its hip, x forward, z up; HELD_BACK: its PEP at its own most "
           "posterior position; ALIVE +1 per frame.",
            CYCLE_MS["LEG_STATE"], {"SWING": {0: "stance", 1: "swing"},
                                    "HELD_BACK": {0: "free", 1: "at_most_posterior"}}))
    for leg in LEGS:
        out.append((can_id(F_DIAGNOSTICS, leg), f"DIAGNOSTICS_{leg}", 8, leg, [
            sg("DROP_DLC", 0, 8, False, 1, 0, 0, 255, "", "BODY"),
            sg("DROP_UNKNOWN_ID", 8, 8, False, 1, 0, 0, 255, "", "BODY"),
            sg("DROP_RANGE", 16, 8, False, 1, 0, 0, 255, "", "BODY"),
            sg("DROP_ALIVE", 24, 8, False, 1, 0, 0, 255, "", "BODY"),
            sg("DROP_OWN_ID", 32, 8, False, 1, 0, 0, 255, "", "BODY"),
            sg("STALE_NEIGHBOURS", 40, 6, False, 1, 0, 0, 63, "", "BODY"),
            sg("BODY_STALE", 46, 1, False, 1, 0, 0, 1, "", "BODY"),
            sg("ESTOP_LATCHED", 47, 1, False, 1, 0, 0, 1, "", "BODY"),
            sg("STEP_OVERRUNS", 48, 8, False, 1, 0, 0, 255, "", "BODY"),
            sg("TX_ERRORS", 56, 8, False, 1, 0, 0, 255, "", "BODY"),
        ], f"Health of leg {leg}: dropped frames by reason (saturating counts since boot), bit i of "
           "STALE_NEIGHBOURS = leg i (L1..R3) not valid now, step overruns, failed sends.",
            CYCLE_MS["DIAGNOSTICS"], {}))
    for node in ["UNCONFIGURED"] + LEGS:  # event: sent by a board with something to report
        mid = F_BOARD_DIAGNOSTICS << 4 | (NODE_UNCONFIGURED if node == "UNCONFIGURED" else NODE_ID[node])
        out.append((mid, f"BOARD_DIAGNOSTICS_{node}", 8, "Vector__XXX" if node == "UNCONFIGURED" else node, [
            sg("CONFIG_STATUS", 0, 4, False, 1, 0, 0, 6, "", "BODY"),
            sg("RESET_CAUSE", 4, 2, False, 1, 0, 0, 3, "", "BODY"),
            sg("SENSOR_FAULT", 6, 1, False, 1, 0, 0, 1, "", "BODY"),
            sg("SERVOS_ON", 7, 1, False, 1, 0, 0, 1, "", "BODY"),
            sg("CAN_RX_OVERRUNS", 8, 8, False, 1, 0, 0, 255, "", "BODY"),
            sg("CAN_TX_FAILURES", 16, 8, False, 1, 0, 0, 255, "", "BODY"),
            sg("CAN_ERROR_PASSIVE", 24, 8, False, 1, 0, 0, 255, "", "BODY"),
            sg("CAN_BUS_OFF", 32, 8, False, 1, 0, 0, 255, "", "BODY"),
            sg("UID", 40, 24, False, 1, 0, 0, 16777215, "", "BODY"),
        ], ("Board of no leg: its config page is missing or corrupt (CONFIG_STATUS), servos off; UID tells "
            "the boards apart." if node == "UNCONFIGURED" else f"Board health of leg {node}")
           + " Every 1000 ms while any field is non-zero; CAN counters saturate; UID = CRC32 of the chip id, "
             "low 24 bits.", None,
            {"CONFIG_STATUS": {0: "ok", 1: "missing", 2: "bad_magic", 3: "bad_version", 4: "bad_crc",
                               5: "bad_leg", 6: "bad_calibration"},
             "RESET_CAUSE": {0: "power_on", 1: "pin", 2: "watchdog", 3: "software"}}))
    for leg in LEGS:
        out.append((can_id(F_HEARTBEAT, leg), f"HEARTBEAT_{leg}", 7, leg, [
            sg("STATE", 0, 8, False, 1, 0, 0, 3, "", "BODY"),
            sg("FW_VERSION", 8, 16, False, 1, 0, 0, 65535, "", "BODY"),
            sg("UPTIME", 24, 32, False, 0.001, 0, 0, 4294967.295, "s", "BODY"),
        ], f"Node state of leg {leg}; FW_VERSION = major << 8 | minor; UPTIME since boot.",
            CYCLE_MS["HEARTBEAT"], {"STATE": {0: "boot", 1: "standby", 2: "walking", 3: "fault"}}))
    req, resp, func = uds_const("WN_UDS_REQ_BASE"), uds_const("WN_UDS_RESP_BASE"), uds_const("WN_UDS_FUNCTIONAL_ID")
    pci = {"PCI_TYPE": {0: "single_frame", 1: "first_frame", 2: "consecutive_frame", 3: "flow_control"}}
    for node in ["UNCONFIGURED"] + LEGS:  # event: ISO-TP frames of an update or a diagnostic read
        n = uds_const("WN_UDS_NODE_UNCONFIGURED") if node == "UNCONFIGURED" else NODE_ID[node]
        who = "a board without a valid config page" if node == "UNCONFIGURED" else f"leg {node}"
        rx = "Vector__XXX" if node == "UNCONFIGURED" else node
        out.append((req + n, f"UDS_REQUEST_{node}", 8, "Vector__XXX", [
            sg("PCI_TYPE", 4, 4, False, 1, 0, 0, 3, "", rx),
        ], f"UDS request (ISO 14229 on ISO-TP, ISO 15765-2) from a tester to {who}; padded to 8 bytes "
           "with 0xCC (docs/flashing.md).", None, pci))
        out.append((resp + n, f"UDS_RESPONSE_{node}", 8, rx, [
            sg("PCI_TYPE", 4, 4, False, 1, 0, 0, 3, "", "Vector__XXX"),
        ], f"UDS response (ISO-TP) of {who} to the tester; padded to 8 bytes with 0xCC.", None, pci))
    out.append((func, "UDS_FUNCTIONAL_REQUEST", 8, "Vector__XXX", [
        sg("PCI_TYPE", 4, 4, False, 1, 0, 0, 3, "", ",".join(LEGS)),
    ], "UDS request to every leg at once (functional addressing, single frames only).", None, pci))
    return out


def dbc_text():
    lines = ['VERSION "walknet 1.0"', "", "NS_ :", "\tCM_", "\tBA_DEF_", "\tBA_", "\tVAL_",
             "\tBA_DEF_DEF_", "", "BS_:", "", "BU_: " + " ".join(NODES), ""]
    msgs = sorted(messages())
    for mid, name, dlc, sender, sigs, _c, _cy, _v in msgs:
        lines.append(f"BO_ {mid} {name}: {dlc} {sender}")
        lines.extend(sigs)
        lines.append("")
    lines.append('CM_ "Walknet: decentralised six-legged walking controller (Cruse, Mueller-Wilm & '
                 'Dean). id = function << 4 | node; L1..L3 = 1..3, R1..R3 = 4..6, BODY = 7.";')
    for mid, name, _d, _s, _sg, comment, _cy, _v in msgs:
        lines.append(f'CM_ BO_ {mid} "{comment}";')
    lines.append('BA_DEF_ BO_ "GenMsgCycleTime" INT 0 65535;')
    lines.append('BA_DEF_ BO_ "GenMsgSendType" ENUM "Cyclic","Event";')
    lines.append('BA_DEF_DEF_ "GenMsgCycleTime" 0;')
    lines.append('BA_DEF_DEF_ "GenMsgSendType" "Cyclic";')
    for mid, _n, _d, _s, _sg, _c, cycle, _v in msgs:
        if cycle is None:
            lines.append(f'BA_ "GenMsgSendType" BO_ {mid} 1;')
        else:
            lines.append(f'BA_ "GenMsgCycleTime" BO_ {mid} {cycle};')
    for mid, _n, _d, _s, _sg, _c, _cy, vals in msgs:
        for sig, table in vals.items():
            body = " ".join(f'{k} "{v}"' for k, v in sorted(table.items()))
            lines.append(f"VAL_ {mid} {sig} {body} ;")
    return "\n".join(lines) + "\n"


def main(argv):
    out = Path(argv[1]) if len(argv) > 1 else Path(__file__).resolve().parents[1] / "walknet.dbc"
    out.write_text(dbc_text())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
