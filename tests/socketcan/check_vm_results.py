"""What the SocketCAN VM wrote, asserted on the host (docs/socketcan.md).

Not collected by the default `pytest tests` (the name does not start with test_): `make
test-socketcan` boots the VM (tools/socketcan_vm/run_vm.sh) and then runs this file by path,
with SOCKETCAN_RESULTS naming the results folder. Without results every test fails: this file
is only run after the VM, and a missing result is a broken VM run, never a reason to skip.
"""
from __future__ import annotations

import json
import os
import re
from pathlib import Path

import can
import numpy as np
import pytest

from walknet_sim import paths, protocol
from walknet_sim.bus import LegNetwork
from walknet_sim.firmware import LEGS, Firmware
from walknet_sim.sniff import format_frame

RESULTS = Path(os.environ.get("SOCKETCAN_RESULTS", paths.BUILD / "socketcan" / "vm"))
NODE_LINE = re.compile(r"walknet-leg-node (\w+): (\d+) ticks, rx ok (\d+), filtered (\d+), "
                       r"drops (\d+)/(\d+)/(\d+)/(\d+)/(\d+), tx errors (\d+), overruns (\d+), "
                       r"stale events (\d+)")
DROP_NAMES = ("dlc", "unknown_id", "range", "alive", "own_id")  # wn_drop_reason_t order


def load(name: str) -> dict:
    p = RESULTS / name
    if not p.exists():
        pytest.fail(f"{p} missing: the VM did not run this check (see {RESULTS}/guest.log)")
    return json.loads(p.read_text())


def node_counters(line: str) -> dict:
    m = NODE_LINE.fullmatch(line)
    assert m, f"unexpected leg node output: {line!r}"
    v = [int(x) for x in m.groups()[1:]]
    return {"leg": m.group(1), "ticks": v[0], "rx_ok": v[1], "filtered": v[2],
            "drops": dict(zip(DROP_NAMES, v[3:8])), "tx_errors": v[8], "overruns": v[9], "stale_events": v[10]}


@pytest.fixture(scope="module")
def db():
    return protocol.load_dbc()


@pytest.fixture(scope="module")
def walk():
    return load("walk.json")


@pytest.fixture(scope="module")
def frames():
    p = RESULTS / "candump.log"
    if not p.exists():
        pytest.fail(f"{p} missing: check 1 did not run")
    out = list(can.LogReader(str(p)))
    assert out, "candump.log is empty"
    return out


def swing_series(frames, db, leg):
    fid = protocol.leg_state_id(leg)
    return [db.decode_message(fid, m.data, decode_choices=False)["SWING"] for m in frames
            if m.arbitration_id == fid]


def onsets(swing) -> int:
    return sum(1 for a, b in zip(swing, swing[1:]) if not a and b)


# --- the run itself -------------------------------------------------------------------------

def test_vm_reported_success():
    assert (RESULTS / "status").read_text().strip() == "ok"
    host = load("host.json")
    assert host["accel"] in ("kvm", "tcg") and host["kernel"].startswith("vmlinuz-6.1.0-")
    vcan = (RESULTS / "vcan0.txt").read_text()
    assert "vcan0" in vcan and "type 280" in vcan  # ARPHRD_CAN: a CAN interface


# --- check 1: six leg nodes and a body node on vcan0 ----------------------------------------

def test_every_frame_decodes_within_its_signal_ranges(frames, db):
    senders = set()
    for m in frames:
        assert not m.is_extended_id and not m.is_remote_frame and not m.is_error_frame, m
        msg = db.get_message_by_frame_id(m.arbitration_id)  # KeyError: a frame the DBC lacks
        assert m.dlc == msg.length, f"{msg.name}: DLC {m.dlc}, DBC {msg.length}"
        values = msg.decode(bytes(m.data), decode_choices=False, scaling=True)
        for sig in msg.signals:
            v = values[sig.name]
            lo = sig.minimum if sig.minimum is not None else -np.inf
            hi = sig.maximum if sig.maximum is not None else np.inf
            assert lo - 1e-9 <= v <= hi + 1e-9, f"{msg.name}.{sig.name} = {v} outside [{lo}, {hi}]"
        senders.add(protocol.node_of_id(m.arbitration_id))
    assert senders == set(range(1, 8))  # six legs and the body


STARVED = 1.25
"""The VM kept time if the nodes' ticks took at most this much longer than ticks x period."""


def require_vm_kept_time(walk, db):
    """The timing-dependent assertions need a VM that got its CPU: six nodes at 100 Hz under
    emulation need about one host core. If the host could not give it (other load), the ticks
    come late and bunched, BODY_COMMAND goes stale and the legs stand: that is the host's
    doing, not the protocol's, so these assertions are skipped then, with the figures."""
    cycle_s = db.get_message_by_name("LEG_STATE_L1").cycle_time / 1000.0
    want = walk["ticks"] * cycle_s
    if walk["legs_run_s"] > STARVED * want:
        pytest.skip(f"VM starved by the host: {walk['ticks']} ticks took {walk['legs_run_s']:.2f} s, "
                    f"not {want:.2f} s (see docs/socketcan.md, timing under emulation)")


LATE_SHARE = 0.10
"""The VM kept its ticks if at most this share of the six nodes' ticks came late (measured
2026-12-25: idle 51 of 1800, 2.8 %; beside two busy processes 258-300 of 1800, 14-17 %)."""


def late_ticks(walk) -> int:
    """Ticks that came more than 1.5 periods after the one before, over the six nodes (their
    `overruns`, node_step.c), if more than LATE_SHARE of them did; else 0. A node starved so
    reads its socket late and the listeners theirs, and beside two busy processes a frame was
    then missing from a sender's ALIVE sequence as the listeners saw it (L1 also counted one gap)
    although every tick was sent (300 ticks in 3.61 s, 48-51 overruns a node, the kernel's
    backlog dropping none)."""
    late = sum(node_counters(walk["nodes"][leg]["stdout"])["overruns"] for leg in LEGS)
    return late if late > LATE_SHARE * len(LEGS) * walk["ticks"] else 0


def kernel_said(walk) -> str:
    """What the guest kernel said about lost frames, for a failure message (the callers add the
    sender's own counter line: a failed write is a tx error there)."""
    return f"(kernel backlog over the legs' run: {walk['softnet']})"


def test_every_leg_state_of_every_tick(frames, db, walk):
    for leg in LEGS:
        fid = protocol.leg_state_id(leg)
        mine = [m for m in frames if m.arbitration_id == fid]
        sender = walk["nodes"][leg]["stdout"]
        assert len(mine) == walk["ticks"], \
            f"{leg}: {len(mine)} LEG_STATE frames for {walk['ticks']} ticks {kernel_said(walk)}; {sender}"
        alive = [db.decode_message(fid, m.data)["ALIVE"] for m in mine]
        if late_ticks(walk):  # checked below with the figures, not failed: the host's doing
            continue
        assert all((b - a) % 16 == 1 for a, b in zip(alive, alive[1:])), \
            f"{leg}: a LEG_STATE was lost {kernel_said(walk)}; {sender}"
    if late_ticks(walk):
        pytest.skip(f"VM starved by the host: {late_ticks(walk)} late ticks (overruns) over the six nodes; "
                    "every LEG_STATE counted, their ALIVE sequence not asserted")


def test_the_kernel_dropped_no_frame(walk):
    """The guest's receive backlog has room for every frame of the check (init: 100,000; one
    check sends about 2200), so a slow VM delivers frames late but never drops them: a frame
    lost here would be the kernel's, and the checks above would blame the protocol."""
    assert walk["softnet"]["dropped"] == 0, walk["softnet"]
    assert walk["softnet"]["processed"] > 0, walk["softnet"]  # the counters were read at all


def test_leg_state_at_its_cycle_time(frames, db, walk):
    require_vm_kept_time(walk, db)
    cycle_ms = db.get_message_by_name("LEG_STATE_L1").cycle_time
    for leg in LEGS:
        fid = protocol.leg_state_id(leg)
        dt_ms = np.diff([m.timestamp for m in frames if m.arbitration_id == fid]) * 1000.0
        # The nodes sleep to absolute 10 ms deadlines, so a tick delayed by the emulated
        # machine is followed by a quick one: the median is the cycle, within a quarter of it.
        med = float(np.median(dt_ms))
        assert abs(med - cycle_ms) <= cycle_ms / 4, f"{leg}: median LEG_STATE interval {med:.2f} ms"


def test_every_node_reports_zero_drops(frames, db, walk):
    for leg in LEGS:
        r = walk["nodes"][leg]
        assert r["rc"] == 0 and r["stderr"] == "", r
        c = node_counters(r["stdout"])
        assert c["leg"] == leg and c["ticks"] == walk["ticks"]
        # an ALIVE gap that a starved node saw is the host's doing (late_ticks); every other drop
        # is the protocol's
        allowed = {"alive"} if late_ticks(walk) else set()
        assert {k: v for k, v in c["drops"].items() if k not in allowed} == \
            dict.fromkeys(set(DROP_NAMES) - allowed, 0), f"{leg}: {c['drops']} ({late_ticks(walk)} late ticks)"
        assert c["tx_errors"] == 0
        assert c["filtered"] == 0  # the kernel's filter kept the other legs' HEARTBEAT/DIAGNOSTICS away
        assert c["rx_ok"] > 0
    # and what the nodes said on the bus about themselves (DIAGNOSTICS every second)
    seen = set()
    for m in frames:
        name = db.get_message_by_frame_id(m.arbitration_id).name
        if name.startswith("DIAGNOSTICS_"):
            sig = db.decode_message(m.arbitration_id, m.data)
            assert all(sig[f"DROP_{k.upper()}"] == 0 for k in DROP_NAMES if k not in allowed), (name, sig)
            assert sig["TX_ERRORS"] == 0, (name, sig)
            seen.add(name)
    assert seen == {f"DIAGNOSTICS_{leg}" for leg in LEGS}


def ideal_servo_steps(ticks: int, speed: float) -> dict[str, int]:
    """What the speed predicts: the same six firmware nodes in lockstep on the simulator's
    bus with the same ideal-servo sensors as walknet-leg-node, for the same number of ticks."""
    fw = Firmware()
    q = {leg: list(fw.config(leg)["geometry"]["q_rest"]) for leg in LEGS}
    gc = dict.fromkeys(LEGS, True)
    swing = {leg: [] for leg in LEGS}
    with LegNetwork(fw, interface="walknet-sim", channel="socketcan-reference") as net:
        for k in range(ticks):
            targets = net.tick(10 * k, {leg: (q[leg], gc[leg]) for leg in LEGS}, walk=True, speed=speed)
            for leg in LEGS:
                s = net.nodes[leg].node.own_state()["swing"]
                swing[leg].append(s)
                q[leg], gc[leg] = targets[leg], not s
    return {leg: onsets(swing[leg]) for leg in LEGS}


STALE_SHARE = 0.10
"""The stance speed is asserted if the legs went without a fresh BODY_COMMAND for at most this
share of the body node's run."""


def body_timeout_s() -> float:
    """WN_NODE_BODY_TIMEOUT_MS of firmware/include/walknet/node.h: a leg that has not heard
    BODY_COMMAND for this long stands (walk = 0)."""
    m = re.search(r"#define WN_NODE_BODY_TIMEOUT_MS (\d+)u?", (paths.ROOT / "firmware" / "include" / "walknet" /
                                                              "node.h").read_text())
    assert m, "WN_NODE_BODY_TIMEOUT_MS not found in node.h"
    return int(m.group(1)) / 1000.0


def require_body_command_on_time(frames):
    """The stance speed is the commanded one only while the legs hear BODY_COMMAND: a leg that
    has not heard it for 100 ms stands, and walks on when it comes again. The body node is
    Python: a starved VM runs it late (measured at a load average of 11 to 13: 125 commands in
    20 s instead of 1000, no fresh one for 35 % of the time, and a stance speed of 0.110 m/s for
    0.12 commanded). So the speed is asserted only if the legs were without a fresh command for
    at most STALE_SHARE of the body's run; otherwise skipped with the figure."""
    t = np.array([m.timestamp for m in frames if m.arbitration_id == protocol.can_id(protocol.FN_BODY_COMMAND, "BODY")])
    if len(t) < 2:
        pytest.fail(f"{len(t)} BODY_COMMAND frames in candump.log")
    share = float(np.sum(np.maximum(0.0, np.diff(t) - body_timeout_s())) / (t[-1] - t[0]))
    if share > STALE_SHARE:
        pytest.skip(f"VM starved by the host: no fresh BODY_COMMAND for {100 * share:.0f} % of the body's run "
                    f"({len(t)} commands in {t[-1] - t[0]:.1f} s; see docs/socketcan.md)")


def test_the_legs_walk_at_the_commanded_speed(frames, db, walk):
    """SWING toggles, and in stance each foot moves back by the commanded speed per control
    tick (ideal servo: FOOT_X of consecutive frames), which holds however the legs' own ticks
    were scheduled, if the body node's commands came on time (require_body_command_on_time)."""
    cycle_s = db.get_message_by_name("LEG_STATE_L1").cycle_time / 1000.0
    speeds = {}
    for leg in LEGS:
        fid = protocol.leg_state_id(leg)
        sig = [db.decode_message(fid, m.data, decode_choices=False) for m in frames if m.arbitration_id == fid]
        n = onsets([s["SWING"] for s in sig])
        assert n >= 2, f"{leg}: SWING toggled {n} times"
        v = [(a["FOOT_X"] - b["FOOT_X"]) / cycle_s for a, b in zip(sig, sig[1:])
             if not a["SWING"] and not b["SWING"] and a["GROUND_CONTACT"] and b["GROUND_CONTACT"]]
        assert len(v) > walk["ticks"] // 3, f"{leg}: {len(v)} stance ticks"
        speeds[leg] = float(np.median(v))
    require_body_command_on_time(frames)
    for leg, v in speeds.items():
        # FOOT_X has 0.1 mm resolution: 0.01 m/s per tick; the median must be the command
        assert abs(v - walk["speed_mps"]) <= 0.005, f"{leg}: stance speed {v:.4f}"


def test_steps_per_leg_as_in_lockstep(frames, db, walk):
    require_vm_kept_time(walk, db)
    predicted = ideal_servo_steps(walk["ticks"], walk["speed_mps"])
    # The nodes start a few ms apart and hear BODY_COMMAND at their own phase, and under TCG a
    # node's LEG_STATE comes more than 20 ms late 15-18 times in 3 s even when the VM keeps
    # time: each late frame is a stale neighbour for a tick (stale_after_ms = 20), which
    # shifts that leg's PEP. Measured: per leg 3-4 steps on vcan0 where lockstep makes 4-5
    # (one leg 3 against 5), all six 22-23 against 28. So per leg within 3 of lockstep, and all
    # six together at least 70 % of lockstep's steps and at most 2 more per leg.
    counts = {leg: onsets(swing_series(frames, db, leg)) for leg in LEGS}
    for leg in LEGS:
        n = counts[leg]
        assert n >= 2 and abs(n - predicted[leg]) <= 3, f"{leg}: {n} steps on vcan0, {predicted[leg]} in lockstep"
    total, want = sum(counts.values()), sum(predicted.values())
    assert 0.7 * want <= total <= want + 2 * len(LEGS), f"{total} steps on vcan0, {want} in lockstep: {counts}"
    states = {}
    for m in frames:
        name = db.get_message_by_frame_id(m.arbitration_id).name
        if name.startswith("HEARTBEAT_"):
            states[name] = db.decode_message(m.arbitration_id, m.data, decode_choices=False)["STATE"]
    assert states == {f"HEARTBEAT_{leg}": 2 for leg in LEGS}  # the last heartbeat of each: walking


def test_each_node_tick_clock_is_measured(frames, db, walk):
    """Each node's tick period, phase after L1, jitter and drift from candump.log's kernel
    stamps (walknet_sim.tickclock), as walk.json keeps them; the same figures again here from
    the same log; and the simulator's [timing] table of those clocks. If the VM kept time,
    every leg's period is its 10 ms within the quarter that require_vm_kept_time allows."""
    from walknet_sim import tickclock

    kept = walk.get("tick_clocks")
    assert kept and kept["reference"] == "L1", "walk.json has no tick clocks"
    here = tickclock.tick_clocks(frames, reference="L1", db=db)
    assert set(kept["nodes"]) == set(tickclock.NODES) == set(here)
    for node, c in here.items():
        k = kept["nodes"][node]
        assert (k["frames"], k["ticks"], k["missing"]) == (c.frames, c.ticks, c.missing), node
        for f in ("period_us", "phase_us", "jitter_sd_us", "drift_ppm"):
            assert k[f] == pytest.approx(getattr(c, f), abs=1e-3), (node, f)
    for leg in LEGS:  # every LEG_STATE of every tick is there (asserted above): no holes
        c = here[leg]
        assert (c.frames, c.ticks, c.missing, c.duplicates, c.indexed_by) == (walk["ticks"], walk["ticks"], 0, 0, "counter")
    print("\n".join(tickclock.format_clocks(here, "L1")))
    t = walk["timing"]
    assert "error" not in t, t
    assert t == tickclock.timing_table(here, seed=t["seed"])
    assert t["mode"] == "async" and len(t["phase_ms"]) == len(t["drift_ppm"]) == 7 and t["jitter_us"] >= 0
    for node, ph in zip(tickclock.NODES, t["phase_ms"]):
        assert 0.0 <= ph < here[node].nominal_us / 1000.0, (node, ph)
    print(tickclock.timing_toml(t))
    require_vm_kept_time(walk, db)
    for leg in LEGS:
        assert abs(here[leg].period_us - here[leg].nominal_us) <= (STARVED - 1) * here[leg].nominal_us, \
            f"{leg}: tick period {here[leg].period_us:.1f} us"


# --- check 2: CAN_RAW_FILTER from the acceptance list ---------------------------------------

def test_kernel_filter_keeps_unneeded_frames_from_the_node():
    r = load("filter.json")
    f, u = r["filtered_run"], r["unfiltered_run"]
    assert f["sent"] == u["sent"] and all(v > 0 for v in f["sent"].values())
    fc, uc = node_counters(f["node"]["stdout"]), node_counters(u["node"]["stdout"])
    # control: without the filter the node gets every frame and sorts them out itself
    assert uc["filtered"] == u["sent"]["unneeded_dbc"]
    assert uc["drops"]["unknown_id"] == u["sent"]["foreign"]
    # with the kernel filter none of them reaches it, and every needed frame still does
    assert fc["filtered"] == 0 and fc["drops"] == dict.fromkeys(DROP_NAMES, 0)
    assert fc["rx_ok"] == f["sent"]["needed"] == uc["rx_ok"]


# --- check 3: walknet-sim run on the kernel bus vs the lockstep bus -------------------------

def test_simulator_on_vcan_logs_what_the_lockstep_bus_logs():
    runs = {k: RESULTS / f"sim_{k}" for k in ("socketcan", "lockstep")}
    summaries = {k: json.loads((d / "summary.json").read_text()) for k, d in runs.items()}
    for k, s in summaries.items():
        assert s["error"] is None, (k, s["error"])
        assert s["sim_time_s"] >= 1.0 and s["frames_on_bus"] > 0
    assert json.loads((runs["socketcan"] / "scenario.json").read_text())["bus"] == \
        {"interface": "socketcan", "channel": "vcan1"}
    assert summaries["socketcan"]["bus_late_frames"] == 0
    a = (runs["socketcan"] / "can.log").read_bytes()
    b = (runs["lockstep"] / "can.log").read_bytes()
    if a != b:
        la, lb = a.decode().splitlines(), b.decode().splitlines()
        first = next((i for i, (x, y) in enumerate(zip(la, lb)) if x != y), min(len(la), len(lb)))
        pytest.fail(f"can.log differs at line {first + 1} ({len(la)} vs {len(lb)} lines): "
                    f"{la[first:first + 1]} vs {lb[first:first + 1]}")
    # the same frames give the same walk: every gait measure agrees, and every other figure
    gait = {"steps_per_leg", "swing_duration_s", "stance_duration_s", "duty_factor", "gait_fractions",
            "tripod_coordination_strength", "phase_ipsilateral", "phase_contralateral",
            "body_distance_m", "mean_body_speed_mps", "falls", "frames_on_bus", "node_counters"}
    sk, lk = summaries["socketcan"], summaries["lockstep"]
    # the fault layer (docs/faults.md) is the simulated bus's: none on the kernel bus, and the
    # lockstep run injected nothing
    assert sk.get("faults") is None and not (lk.get("faults") or {}).get("applied")
    common = (set(sk) & set(lk)) - {"wall_time_s", "real_time_factor", "faults"}
    assert gait <= common, gait - common
    assert set(sk) ^ set(lk) <= {"faults"}, set(sk) ^ set(lk)
    for key in sorted(common):
        assert sk[key] == lk[key], key


# --- check 4: walknet-sim sniff on the live traffic of check 1 -----------------------------

def test_sniff_decoded_the_live_traffic(frames, db):
    lines = (RESULTS / "sniff.txt").read_text().splitlines()
    assert (RESULTS / "sniff.err").read_text().strip().endswith(f"{len(frames)} frames, 0 not decodable")
    assert len(lines) == len(frames)
    # both listeners were stopped once they had what the kernel handed their sockets
    walk = load("walk.json")
    assert walk["delivered_per_listener"] == len(frames), walk["listener_lines"]
    # The same frames, each decoded as the DBC says. Matched by text and kernel timestamp (the
    # two print it rounded differently: within 2 us), not by position: with two CPUs the kernel
    # can hand two frames sent within microseconds on different CPUs to two sockets in
    # different orders (measured: 4 of 2180 lines), which a real bus's wire would serialise, and
    # two frames can carry the same microsecond, so that a sort by time alone pairs them crosswise
    # (a busy host: BODY_COMMAND and LEG_STATE_L3 at one stamp).
    sniffed: dict[str, list[float]] = {}
    for ln in lines:
        sniffed.setdefault(ln.split(") ", 1)[1], []).append(float(ln[1:ln.index(")")]))
    for m in frames:
        expect, ok = format_frame(db, m)
        assert ok, expect
        stamps = sniffed.get(expect.split(") ", 1)[1], [])
        near = [t for t in stamps if abs(t - m.timestamp) < 2e-6]
        assert near, (expect, sorted(stamps, key=lambda t: abs(t - m.timestamp))[:1])
        stamps.remove(near[0])


# --- the project's SocketCAN pytest file, run inside the VM ---------------------------------

def test_socketcan_pytest_file_ran_in_the_vm_without_skips():
    import xml.etree.ElementTree as ET

    p = RESULTS / "test_can_socketcan.xml"
    if not p.exists():
        pytest.fail(f"{p} missing: tests/protocol/test_can_socketcan.py did not run in the VM")
    suite = ET.parse(p).getroot()
    suite = suite if suite.tag == "testsuite" else suite.find("testsuite")
    cases = {c.get("name"): c for c in suite.iter("testcase")}
    assert int(suite.get("failures")) == 0 and int(suite.get("errors")) == 0, (RESULTS / "pytest_socketcan.out").read_text()
    assert "test_leg_node_on_vcan" in cases and cases["test_leg_node_on_vcan"].find("skipped") is None
    # the one that needs a kernel *without* AF_CAN is the only one allowed to skip there
    skipped = {n for n, c in cases.items() if c.find("skipped") is not None}
    assert skipped <= {"test_without_af_can_it_says_so"}, skipped


# --- check 5: walknet-flash over the kernel bus (vcan2) -----------------------------------------

def test_walknet_flash_updates_six_host_legs_over_socketcan():
    """walknet-flash --interface socketcan: exit 0, every leg's application region equals the
    image with state VALID, every config page unchanged, every leg running its application."""
    r = load("flash.json")
    assert r["exit"] == 0, r["output"]
    assert set(r["legs"]) == set(protocol.LEGS)
    for leg, v in r["legs"].items():
        assert v["region_ok"], (leg, r["output"])
        assert v["config_ok"], leg
        assert v["mode"] == "application", (leg, v)
    assert all(f"{leg}: updated to 1.1.0" in r["output"] for leg in protocol.LEGS), r["output"]
