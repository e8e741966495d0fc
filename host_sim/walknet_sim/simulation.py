"""The run loops: plant -> leg nodes -> bus -> plant, and everything a run writes.

Two loops, chosen by the scenario's [timing] mode (timing.py, docs/timing.md).

async (the default): every node ticks on its own clock (phase, drift, jitter), the plant
steps at its own rate, the bus carries frames in microseconds (Run._run_async):
  - events in global time: the six legs' ticks, the body node's BODY_COMMAND ticks, and the
    run's 10 ms grid, on which trace.csv is sampled, the plant's whole-robot update (falls)
    runs and the faults' timers act;
  - before each event the bus runs up to its time (timing.TimedArbiter) and the physics
    runs every step that ends by then, each step with the joint targets in force at its
    start;
  - a leg's tick reads its own sensors of the physics step at or just before the tick, takes
    the frames in its receive queue, steps its firmware with its own clock's now_ms, and
    sends; its targets hold from its tick until its next one.

async with six emulated boards (firmware.backend "board", Run._run_async_board): the same
clocks, but the events are each board's SysTick ms (its control tick every 10th, up to its
jitter late), and the bit-timed wire (board/canwire.py) runs up to each of them first.

lockstep: one control tick (10 ms, the firmware's control_period_ms) at time t:
  1. the plant's sensors of time t (joint angles, ground contact) go to each leg node;
  2. each node takes the frames pending on its own python-can Bus (all sent in earlier
     ticks), steps its firmware agent and queues its frames; only when every node has
     stepped do they send, so no leg sees a frame of the same tick and the order in which
     the harness steps the legs does not matter;
  3. the body node (this harness) sends BODY_COMMAND at its DBC cycle time;
  4. the sniffer drains the channel into can.log (stamped with simulation time);
  5. the joint targets go to the servos and the physics runs the steps of one tick.
No leg gets anything else from the harness: no phase, no schedule, no neighbour data
but the frames on the bus.
"""

from __future__ import annotations

import collections
import gc
import json
import signal
import time
import traceback
from dataclasses import replace
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np

from . import analysis, canlog, controller, errors, plots, recorder, recovery, timing
from .bus import LegNetwork
from .firmware import LEGS, Firmware
from .geometry import BodyGeometry, LegGeometry, RobotGeometry
from .plant import PhysicsParams, Plant
from .scenario import Scenario, ScenarioError
from .start import start_postures
from .terrain import X_MAX, Flat, Irregular, Obstacle, Step, Terrain


TRACE_FLUSH_TICKS = 100
"""trace.csv is written in chunks of this many ticks, so a crashed run keeps its trace."""


def robot_geometry(fw: Firmware) -> tuple[RobotGeometry, dict]:
    """The Box2D robot from the firmware's own config (wn_config_default), so the numbers
    exist once. Returns the geometry and the config of L1 (movement parameters)."""
    legs = []
    cfg0 = None
    for leg in LEGS:
        cfg = fw.config(leg)
        cfg0 = cfg0 or cfg
        g = cfg["geometry"]
        legs.append(LegGeometry(hip_x=g["hip_x"], hip_z=g["hip_z"], seg_len=tuple(g["seg_len"]),
                                joint_min=tuple(g["joint_min"]), joint_max=tuple(g["joint_max"]),
                                q_rest=tuple(g["q_rest"])))
    return RobotGeometry(body=BodyGeometry(), legs=tuple(legs)), cfg0


def build_terrain(sc: Scenario) -> Terrain:
    t = sc.terrain
    if t.kind == "flat":
        feature = Flat()
    elif t.kind == "irregular":
        feature = Irregular(seed=t.seed, amplitude=t.amplitude_m)
    elif t.kind == "obstacle":
        feature = Obstacle(x=t.x_m, length=t.length_m, height=t.height_m)
    else:
        feature = Step(x=t.x_m, height=t.height_m)
    if t.kind == "irregular" and t.side == "both":
        return Terrain.sides(feature)  # the right side gets its own bumps (seed + 1)
    left = feature if t.side in ("left", "both") else Flat()
    right = feature if t.side in ("right", "both") else Flat()
    return Terrain.sides(left, right)


def _robot_json(geom: RobotGeometry, period_s: float) -> dict:
    return {
        "legs": {name: {"hip_x": leg.hip_x, "hip_z": leg.hip_z, "seg_len": list(leg.seg_len),
                        "joint_min": list(leg.joint_min), "joint_max": list(leg.joint_max)}
                 for name, leg in zip(LEGS, geom.legs)},
        "body": {"length": geom.body.length, "height": geom.body.height, "mass": geom.body.mass},
        "foot_radius": geom.foot_radius,
        "control_period_s": period_s,
    }


def _terrain_json(terrain: Terrain, x_lo: float, x_hi: float) -> dict:
    xs = np.round(np.arange(x_lo, x_hi, 0.005), 6)
    return {"tracks": {leg: {"x": xs.tolist(), "z": np.round(terrain.height(i, xs), 6).tolist()}
                       for i, leg in enumerate(LEGS)}}


class _TraceRows:
    """trace.csv's rows of one run: filled a sample at a time, written in blocks of
    TRACE_FLUSH_TICKS (so a crashed run keeps its trace) and kept in memory for the summary."""

    def __init__(self, trace: recorder.TraceWriter, out_fields: dict):
        self.trace = trace
        self.rows = np.zeros((TRACE_FLUSH_TICKS, 6, 17))
        self.rows[:, :, 1] = np.arange(6)  # the leg column: an index into LEGS
        self.n = 0
        self.blocks: list[np.ndarray] = []
        # trace columns from the seam's named fields (swing, contact; foot x, z, PEP, AEP)
        self.o_flags = [out_fields[n].start for n in ("swing", "ground_contact")]
        self.o_lengths = [out_fields[n].start for n in ("foot_x", "foot_z", "pep_x", "aep_x")]

    def add(self, t: float, out: np.ndarray, pose, q: np.ndarray, tq: np.ndarray) -> None:
        """One sample: out the six output records (wn_host_out_t words), pose the body's,
        q the joint angles read, tq the targets the servos got."""
        r = self.rows[self.n]
        r[:, 0] = t
        r[:, 2:4] = out[:, self.o_flags]
        r[:, 4:8] = out[:, self.o_lengths] / 65536.0
        r[:, 8:11] = pose
        r[:, 11:14] = q
        r[:, 14:17] = tq
        self.n += 1
        if self.n == TRACE_FLUSH_TICKS:
            self.flush()

    def flush(self) -> None:
        n = self.n
        if n:
            self.trace.write_block(self.rows[:n].reshape(n * 6, self.rows.shape[2]))
        self.blocks.append(self.rows[:n].copy())
        self.n = 0

    def all(self) -> np.ndarray:
        return np.concatenate(self.blocks)


class _AsyncServos:
    """The joint targets of an asynchronous run, shared by its loops: what each leg's latest
    tick commanded, when that takes effect (a leg's new targets count from its tick on), and
    the perturbation windows that hold a leg's servos where the leg is."""

    def __init__(self, plant: Plant, perturbations):
        self.plant = plant
        self.in_force = np.array(plant.targets)    # per leg, the command of its latest tick so far
        self.targets = self.in_force.copy()        # what the servos get (a held leg: where it is)
        self.commanded = self.in_force.copy()      # the latest command of each leg (the trace)
        self.queued: collections.deque = collections.deque()  # (from us, leg, targets), in time order
        self.windows = [(LEGS.index(p.leg), int(round(p.t_s * 1e6)), int(round((p.t_s + p.duration_s) * 1e6)))
                        for p in perturbations]
        self.held: dict[int, np.ndarray] = {}

    def command(self, t_us: int, leg: int, q) -> None:
        """leg's tick at t_us commanded q (rad): clipped, in force from t_us on."""
        cmd = self.plant.clip_targets(leg, q)
        self.commanded[leg] = cmd
        self.queued.append((t_us, leg, cmd))

    def advance(self, t_us: int) -> None:
        """Every physics step that ends at or before t_us, each with the targets in force at
        its start."""
        plant, queued, held, targets, in_force = self.plant, self.queued, self.held, self.targets, self.in_force
        step_us = plant.step_us
        while (plant.steps + 1) * step_us <= t_us:
            s_us = plant.steps * step_us
            while queued and queued[0][0] <= s_us:
                _, i, cmd = queued.popleft()
                in_force[i] = cmd
                if i not in held:
                    targets[i] = cmd
            if self.windows:
                hold = {i for i, t0, t1 in self.windows if t0 <= s_us < t1}
                for i in hold:
                    if i not in held:  # the servos hold where the leg is
                        held[i] = plant.exact_leg_angles(i)
                    targets[i] = held[i]
                for i in [i for i in held if i not in hold]:
                    del held[i]
                    targets[i] = in_force[i]
            plant.step_one(targets.ravel())

    def traced(self) -> np.ndarray:
        """The targets the trace shows: the commands, a held leg where it is held."""
        tq = self.commanded.copy()
        for i, v in self.held.items():
            tq[i] = v
        return tq


class Run:
    """One simulation of a scenario into a run directory."""

    def __init__(self, sc: Scenario, out_dir: Path, fw: Optional[Firmware] = None):
        self.sc = sc
        self.out = Path(out_dir)
        self.out.mkdir(parents=True, exist_ok=True)
        self.fw = fw or Firmware()
        self.geometry, cfg = robot_geometry(self.fw)
        mv = cfg["movement"]
        self.period_ms = int(mv["control_period_ms"])
        self.period_s = self.period_ms / 1000.0
        self.n_ticks = int(round(sc.duration_s / self.period_s))
        self.terrain = build_terrain(sc)
        q0 = start_postures(sc.start.mode, sc.start.seed, self.geometry.legs, mv["pep_x"],
                            mv["aep_x"], mv["stance_height"], mirror=sc.start.mirror)
        physics = replace(PhysicsParams(), rate_hz=sc.physics.hz, substeps=sc.physics.substeps)
        self.plant = Plant(self.geometry, self.terrain, physics=physics, q_init=q0,
                           joint_noise_rad=sc.sensors.joint_noise_rad, noise_seed=sc.sensors.seed)
        try:
            configs = controller.configs(self.fw, sc.controller)  # None: the firmware's defaults
        except ScenarioError:
            self.plant.close()
            raise
        try:
            if sc.firmware.backend == "board":  # six emulated boards (board/network.py)
                from .board.network import BoardNetwork
                net_class, configs_kw = BoardNetwork, {}
            elif sc.firmware.board_io:  # the host library with the board's I/O (board/hostio.py)
                from .board.hostio import HostBoardIO
                net_class, configs_kw = HostBoardIO, {}
            else:
                net_class, configs_kw = LegNetwork, {"configs": configs}
            self.net = net_class(self.fw, interface=sc.bus.interface, channel=sc.bus.channel,
                                  log_path=self.out / "can.log", log_channel="vcan0",
                                 keep_frames=False, **configs_kw)
        except FileNotFoundError as e:  # --firmware board without `make board leg-config`
            self.plant.close()
            raise ScenarioError(f"scenario key 'firmware.backend': {e}") from e
        except Exception as e:  # python-can raises many kinds for an interface it cannot open
            self.plant.close()
            raise ScenarioError(f"scenario key 'bus.interface': cannot open python-can interface "
                                f"{sc.bus.interface!r} on channel {sc.bus.channel!r}: {e}") from e
        from . import faults  # arbitration, bus time and the scenario's faults (lockstep bus)

        self.faults = faults.install(sc, self.net, self.fw, self.period_ms) \
            if sc.firmware.backend == "host" and not sc.firmware.board_io else None
        self.nodes = [self.net.nodes[leg].node for leg in LEGS]
        self.ticks_done = 0
        self.on_sample: Optional[Callable[[int], None]] = None  # called after each 10 ms sample
        self.clocks = timing.make_clocks(sc.timing) if sc.timing.mode == "async" else None
        if self.clocks is not None:
            for leg in LEGS:
                self.net.nodes[leg].clock = self.clocks[leg]
        # What the run is, written before it starts, so a crash cannot lose it.
        (self.out / "robot.json").write_text(json.dumps(_robot_json(self.geometry, self.period_s),
                                                        indent=2, sort_keys=True) + "\n")
        reach = min(max(1.0, 1.3 * sc.speed_mps * sc.duration_s + 0.6), X_MAX)  # where the tracks end
        (self.out / "terrain.json").write_text(json.dumps(_terrain_json(self.terrain, -0.6, reach)) + "\n")
        (self.out / "scenario.json").write_text(json.dumps(sc.to_dict(), indent=2, sort_keys=True) + "\n")

    def _perturbed(self, t: float) -> list[int]:
        return [LEGS.index(p.leg) for p in self.sc.perturbation if p.t_s <= t < p.t_s + p.duration_s]

    def _progress_bar(self, progress: bool):
        if not progress:
            return None
        try:
            from tqdm import tqdm
        except ImportError:
            return None
        return tqdm(total=self.n_ticks, unit="tick", desc="walknet-sim", leave=False)

    def run(self, progress: bool = False) -> dict[str, Any]:
        if self.clocks is not None:
            if self.sc.firmware.backend == "board":
                return self._run_async_board(progress)
            return self._run_async(progress)
        sc, plant, net = self.sc, self.plant, self.net
        held: dict[int, np.ndarray] = {}
        nodebuses = [net.nodes[leg] for leg in LEGS]
        o_targets = self.fw.out_fields["joint_target"]
        perturbations = bool(sc.perturbation)
        bar = self._progress_bar(progress)
        wall0 = time.perf_counter()
        error = None
        # The loop makes no reference cycles, so the cyclic garbage collector only costs time
        # here (a fifth of the run); reference counting still frees everything each tick.
        gc_was_enabled = gc.isenabled()
        gc.disable()
        with recorder.TraceWriter(self.out / "trace.csv") as trace:
            rows = _TraceRows(trace, self.fw.out_fields)
            try:
                for k in range(self.n_ticks):
                    t = k * self.period_s
                    now_ms = k * self.period_ms
                    q = plant.joint_angles()
                    q16 = np.rint(q * 65536.0).astype(np.int64).tolist()  # the sensors' Q16
                    net.tick_q16(now_ms, q16, plant.ground_contact().tolist(), walk=sc.walk,
                                 speed=sc.speed_mps)
                    # the output records (wn_host_out_t words, named by fw.out_fields)
                    out = np.array([nb.out for nb in nodebuses], dtype=np.float64)
                    tq = out[:, o_targets] / 65536.0
                    if perturbations:
                        # A perturbation holds a leg's servos where they are: the controller
                        # keeps commanding, the leg does not follow (Fig 7a).
                        active = self._perturbed(t)
                        for i in active:
                            held.setdefault(i, q[i].copy())
                            tq[i] = held[i]
                        for i in [i for i in held if i not in active]:
                            del held[i]
                    rows.add(t, out, plant.body_pose(), q, tq)
                    plant.set_targets(tq)
                    plant.step(self.period_s)
                    self.ticks_done = k + 1
                    if self.on_sample is not None:
                        self.on_sample(k)
                    if bar is not None:
                        bar.update(1)
            except KeyboardInterrupt:  # Ctrl-C: stop, but keep and summarise what ran
                error = "interrupted"
            except Exception as e:  # keep the logs of a crashed run, then report it
                error = f"{type(e).__name__}: {e}"
                traceback.print_exc()
            finally:
                if gc_was_enabled:
                    gc.enable()
                rows.flush()
                net.close()
                if self.faults is not None:
                    self.faults.close()
                if bar is not None:
                    bar.close()
        wall = time.perf_counter() - wall0
        return self._finish(wall, error, rows.all())

    def _run_async(self, progress: bool) -> dict[str, Any]:
        """The asynchronous loop (module docstring): one event at a time in global us."""
        sc, plant, net, clocks = self.sc, self.plant, self.net, self.clocks
        period_us = self.period_ms * 1000
        end_us = self.n_ticks * period_us
        step_us = plant.step_us
        arbiter = self.faults.arbiter if self.faults is not None else None
        hooks_tick = self.faults.on_tick if self.faults is not None and self.faults.windows else None
        nodebuses = [net.nodes[leg] for leg in LEGS]
        body = net.body
        o_targets = self.fw.out_fields["joint_target"]
        servos = _AsyncServos(plant, sc.perturbation)
        silenced = net.silenced
        events = timing.EventQueue()
        BODY_EVENT, SAMPLE = 6, 7
        for i, leg in enumerate(LEGS):
            t, ms = clocks[leg].next_tick()
            events.push(t, 0, (i, ms))
        t, ms = clocks["BODY"].next_tick()
        events.push(t, 0, (BODY_EVENT, ms))
        events.push(0, 1, (SAMPLE, 0))
        bar = self._progress_bar(progress)
        sniffer = net.sniffer
        wall0 = time.perf_counter()
        error = None
        gc_was_enabled = gc.isenabled()
        gc.disable()

        advance_plant = servos.advance

        with recorder.TraceWriter(self.out / "trace.csv") as trace:
            rows = _TraceRows(trace, self.fw.out_fields)
            try:
                while len(events):
                    t, prio, (what, ms) = events.pop()
                    if t >= end_us:
                        break
                    if arbiter is not None:
                        arbiter.now_us = t
                        if arbiter.on_wire is not None or arbiter.pending:
                            arbiter.advance(t)
                    if (plant.steps + 1) * step_us <= t:
                        advance_plant(t)
                    if what < 6:  # a leg's tick, at its own clock's now_ms
                        nb = nodebuses[what]
                        q, contact = plant.read_leg(what)
                        q0, q1, q2 = (q * 65536.0).tolist()  # the sensors' Q16, rounded as lockstep's
                        nb.step_q16(ms, round(q0), round(q1), round(q2), 1 if contact else 0)
                        servos.command(t, what, [w / 65536.0 for w in nb.out[o_targets]])
                        if what in silenced:
                            nb.pending = []
                        else:
                            nb.send_pending(ms, stamp_s=t / 1e6)
                        t2, ms2 = clocks[LEGS[what]].next_tick()
                        events.push(t2, 0, (what, ms2))
                    elif what == BODY_EVENT:
                        body.send_command(ms, getattr(sc, "walk", True), sc.speed_mps,
                                          stamp_s=t / 1e6)
                        t2, ms2 = clocks["BODY"].next_tick()
                        events.push(t2, 0, (BODY_EVENT, ms2))
                    else:  # the run's 10 ms grid: faults' timers, falls, the trace
                        k = ms
                        if hooks_tick is not None:
                            hooks_tick(k * self.period_ms, arbiter)
                        plant.sense()
                        rows.add(k * self.period_s, np.array([nb.out for nb in nodebuses], dtype=np.float64),
                                 plant.body_pose(), plant.joint_angles(), servos.traced())
                        sniffer.poll(None)
                        if self.on_sample is not None:
                            self.on_sample(k)
                        if bar is not None:
                            bar.update(1)
                        if k + 1 < self.n_ticks:
                            events.push((k + 1) * period_us, 1, (SAMPLE, k + 1))
                if arbiter is not None:
                    arbiter.now_us = end_us
                    arbiter.advance(end_us)
                advance_plant(end_us)
                plant.sense()
            except KeyboardInterrupt:
                error = "interrupted"
            except Exception as e:
                error = f"{type(e).__name__}: {e}"
                traceback.print_exc()
            finally:
                if gc_was_enabled:
                    gc.enable()
                self.ticks_done = plant.steps * step_us // period_us  # the time the physics reached
                rows.flush()
                sniffer.poll(None)
                if arbiter is not None:
                    arbiter.finish_stats()
                net.close()
                if self.faults is not None:
                    self.faults.close()
                if bar is not None:
                    bar.close()
        wall = time.perf_counter() - wall0
        return self._finish(wall, error, rows.all())

    def _run_async_board(self, progress: bool) -> dict[str, Any]:
        """The asynchronous loop with six emulated boards (module docstring, docs/boards.md):
        every board's SysTick ms at the global time its own clock gives, the wire (bit-timed,
        board/canwire.py) run up to each of them first; a board's control-tick ms (every
        period_ms-th) starts up to its clock's jitter late, reads the plant then and commands
        it from then on; the foot switch follows the plant at every ms (the board's
        debouncer samples it every ms)."""
        sc, plant, net, clocks = self.sc, self.plant, self.net, self.clocks
        period_us = self.period_ms * 1000
        tick_ms = self.period_ms
        end_us = self.n_ticks * period_us
        step_us = plant.step_us
        boards = [net.nodes[leg] for leg in LEGS]
        legclocks = [clocks[leg] for leg in LEGS]
        body = net.body
        net.start_async()
        wire_to = net.wire_to
        o_targets = self.fw.out_fields["joint_target"]
        servos = _AsyncServos(plant, sc.perturbation)
        events = timing.EventQueue()
        BODY_EVENT, SAMPLE = 6, 7
        for i, c in enumerate(legclocks):
            # The board's ms 0 is its boot (BoardLeg ran it up to its first SysTick wait): the
            # clock's tick 0 (local 0) is spent there; tick k is the board's ms k x tick_ms.
            c.next_tick()
            c.ticks = c.max_jitter_us = 0
            events.push(c.global_us_of_local(1000), i, (i, 1))
        t, ms = clocks["BODY"].next_tick()
        events.push(t, BODY_EVENT, (BODY_EVENT, ms))
        events.push(0, SAMPLE, (SAMPLE, 0))
        bar = self._progress_bar(progress)
        sniffer = net.sniffer
        wall0 = time.perf_counter()
        error = None
        gc_was_enabled = gc.isenabled()
        gc.disable()

        advance_plant = servos.advance

        with recorder.TraceWriter(self.out / "trace.csv") as trace:
            rows = _TraceRows(trace, self.fw.out_fields)
            try:
                while len(events):
                    t, _prio, (what, m) = events.pop()
                    if t >= end_us:
                        break
                    wire_to(t)
                    if (plant.steps + 1) * step_us <= t:
                        advance_plant(t)
                    if what < 6:  # one SysTick ms of a board
                        nb = boards[what]
                        if m % tick_ms == 0:  # its control tick: the sensors of now, its outputs from now
                            q, contact = plant.read_leg(what)
                            nb.set_inputs((int(round(q[0] * 65536.0)), int(round(q[1] * 65536.0)),
                                           int(round(q[2] * 65536.0))), contact)
                            nb.board.run_until(m)
                            nb.capture_tx()
                            nb.make_out()
                            servos.command(t, what, [w / 65536.0 for w in nb.out[o_targets]])
                        else:
                            nb.set_switch(plant.leg_contact(what))
                            nb.board.run_until(m)
                        m += 1
                        c = legclocks[what]
                        if m % tick_ms == 0:
                            t2, _ = c.next_tick()   # the tick's jitter: its ms starts late
                        else:
                            t2 = c.global_us_of_local(m * 1000)
                        events.push(t2 if t2 > t else t, what, (what, m))  # a ms never before the last
                    elif what == BODY_EVENT:
                        body.send_command(m, getattr(sc, "walk", True), sc.speed_mps)
                        t2, ms2 = clocks["BODY"].next_tick()
                        events.push(t2, BODY_EVENT, (BODY_EVENT, ms2))
                    else:  # the run's 10 ms grid: falls, the trace
                        k = m
                        plant.sense()
                        rows.add(k * self.period_s, np.array([nb.out for nb in boards], dtype=np.float64),
                                 plant.body_pose(), plant.joint_angles(), servos.traced())
                        sniffer.poll(None)
                        if self.on_sample is not None:
                            self.on_sample(k)
                        if bar is not None:
                            bar.update(1)
                        if k + 1 < self.n_ticks:
                            events.push((k + 1) * period_us, SAMPLE, (SAMPLE, k + 1))
                wire_to(end_us)
                advance_plant(end_us)
                plant.sense()
            except KeyboardInterrupt:
                error = "interrupted"
            except Exception as e:
                error = f"{type(e).__name__}: {e}"
                traceback.print_exc()
            finally:
                if gc_was_enabled:
                    gc.enable()
                self.ticks_done = plant.steps * step_us // period_us
                rows.flush()
                sniffer.poll(None)
                net.close()
                if bar is not None:
                    bar.close()
        wall = time.perf_counter() - wall0
        return self._finish(wall, error, rows.all())

    @staticmethod
    def _series(trace: np.ndarray) -> analysis.GaitSeries:
        """The GaitSeries of trace.csv from the rows in memory (ticks x legs x columns, in
        TRACE_COLUMNS order), rounded as the file is, without reading the file back."""
        a = np.round(trace, recorder.FLOAT_DECIMALS)
        legs = lambda c: a[:, :, c].T  # noqa: E731  (6, n)
        return analysis.GaitSeries(
            t=a[:, 0, 0], swing=legs(2) > 0.5, contact=legs(3) > 0.5, foot_x=legs(4),
            foot_z=legs(5), pep=legs(6), aep=legs(7), body_x=a[:, 0, 8], body_z=a[:, 0, 9],
            pitch=a[:, 0, 10], q=a[:, :, 11:14].transpose(1, 2, 0),
            q_target=a[:, :, 14:17].transpose(1, 2, 0))

    def _timing_report(self) -> dict[str, Any]:
        t = self.sc.timing
        rep: dict[str, Any] = {"mode": t.mode}
        if self.clocks is not None:
            rep.update(seed=t.seed, nodes={n: c.report() for n, c in self.clocks.items()})
            a = self.faults.arbiter if self.faults is not None else None
            if a is not None:
                rep["bus"] = {k: a.stats[k] for k in ("max_latency_us", "mean_latency_us", "waited")}
            wire = getattr(self.net, "wire", None)
            if wire is not None:  # the emulated boards: their SysTick clocks, the bit-timed wire
                rep["clocks_of"] = "boards"
                rep["bus"] = {"frames": wire.frames, "bits": wire.bits}
        return rep

    def _finish(self, wall_s: float, error: Optional[str], trace: np.ndarray) -> dict[str, Any]:
        sc = self.sc
        try:
            series = self._series(trace)
            settle = sc.output.settle_s
            m = analysis.metrics_from_series(series.window(series.t[0] + settle, None) if settle > 0 else series)
            m.update(recovery.summary_measures(series, sc.perturbation))  # the whole run
        except Exception as e:  # an empty or cut trace: the summary still says what happened
            m = {}
            error = error or f"analysis failed: {type(e).__name__}: {e}"
        rep = self.plant.report()
        sim_s = self.ticks_done * self.period_s
        sniffer = self.net.sniffer
        summary = {
            "sim_time_s": sim_s,
            "wall_time_s": wall_s,
            "real_time_factor": sim_s / wall_s if wall_s > 0 else None,
            "speed_command_mps": sc.speed_mps,
            "speed_range_mps": [round(v, 6) for v in self.fw.speed_range()],
            "terrain": sc.terrain.kind,
            "start": sc.start.mode + (" (mirrored)" if sc.start.mirror else ""),
            # the [controller] preset, and how many of its fields the scenario set over it
            "controller": controller.preset_of(sc.controller),
            "controller_fields": sum(1 for k in controller.flatten(sc.controller) if k != "preset"),
            "body_distance_m": m.get("body_distance_m"),
            "mean_body_speed_mps": m.get("mean_body_speed_mps"),
            "falls": rep["falls"],
            "first_fall_time_s": rep["first_fall_time_s"],
            "first_fall_cause": rep["first_fall_cause"],   # "body" or "hip <leg>" (plant.py)
            # what the feet met: highest ground under a foot at a touchdown (plant.py)
            "touchdown_ground_max_m": rep["touchdown_ground_max_m"],
            "steps_per_leg": m.get("steps_per_leg"),
            "swing_duration_s": m.get("swing_duration_s"),
            "stance_duration_s": m.get("stance_duration_s"),
            "mean_swing_duration_s": m.get("mean_swing_duration_s"),
            "mean_stance_duration_s": m.get("mean_stance_duration_s"),
            "mean_period_s": m.get("mean_period_s"),
            "mean_duty_factor": m.get("mean_duty_factor"),
            "duty_factor": m.get("duty_factor"),
            "gait_fractions": m.get("gait_fractions"),
            "tripod_coordination_strength": m.get("tripod_coordination_strength"),
            "phase_ipsilateral": m.get("phase_ipsilateral"),
            "phase_contralateral": m.get("phase_contralateral"),
            # recovery.py: since when the walk is regular, hanging legs, recovery from holds
            "regular_from_s": m.get("regular_from_s"),
            "steps_to_regular": m.get("steps_to_regular"),
            "neighbour_overlap_s": m.get("neighbour_overlap_s"),
            "hanging_swing_s": m.get("hanging_swing_s"),
            "max_recovery_steps": m.get("max_recovery_steps"),
            "recovery": m.get("recovery"),
            "max_joint_separation_m": rep["max_joint_separation_m"],
            "frames_on_bus": sniffer.count,
            # kernel bus (socketcan) only: frames that missed their tick (kernelbus.py)
            "bus_late_frames": sum(getattr(b, "late", 0) for b in
                                   [nb.bus for nb in self.net.nodes.values()] + [sniffer.bus]),
            "bus_load_500k": sniffer.bits / sim_s / 500_000 if sim_s > 0 else 0.0,
            "node_counters": {leg: n.counters() for leg, n in zip(LEGS, self.nodes)},
            # faults.py: the faults applied, what each node counted, what the bus carried
            "faults": self.faults.report() if self.faults is not None else None,
            # the nodes' clocks (timing.py): each node's phase, drift, period and jitter
            "timing": self._timing_report(),
            "error": error,
        }
        recorder.write_summary(self.out / "summary.json", summary)
        return summary


RUN_FILES = ("summary.json", "trace.csv", "can.log", "robot.json", "terrain.json", "scenario.json",
             "gait.png", "positions.png", "frames.png", "walk.gif", "walk.mp4")
"""Every file a run writes into its directory (and removes first, so a directory holds one run)."""
INTERRUPTED = "interrupted"
"""The error of a run stopped by Ctrl-C (Run.run)."""
TERMINATED = "terminated (SIGTERM)"
"""The error of a run stopped by SIGTERM."""
SPEED_TOLERANCE_MPS = 5e-5
"""Half of BODY_COMMAND's SPEED step (0.1 mm/s): closer than that, a command is at the edge
of the range (the firmware's Q16 limits are a little inside 0.03 and 0.25), not out of it."""


def command_warnings(sc: Scenario, speed_range: tuple[float, float]) -> list[str]:
    """What the legs will do other than what the scenario commands: a walking speed outside
    the range the gait is made for (the firmware clips it to that range, Firmware.speed_range),
    a walk longer than the terrain."""
    if not sc.walk:
        return []
    lo, hi = speed_range
    out = []
    v = sc.speed_mps
    if v < lo - SPEED_TOLERANCE_MPS or v > hi + SPEED_TOLERANCE_MPS:
        clipped = lo if v < lo else hi
        out.append(f"speed_mps {v:g} is {'below' if v < lo else 'above'} the range the gait is made for "
                   f"({lo:.2f}..{hi:.2f} m/s): the legs walk at {clipped:.2f} m/s"
                   + (" (walk = false or --stand: stand still)" if v < lo else ""))
        v = clipped
    if v * sc.duration_s > X_MAX:
        out.append(f"the terrain ends at x = {X_MAX:g} m: at {v:.2f} m/s the walk reaches it after about "
                   f"{X_MAX / v:.0f} s of the {sc.duration_s:g} s run")
    return out


def clear_run_dir(out_dir: Path) -> None:
    """Remove what an earlier run left in out_dir (RUN_FILES; nothing else), so that the
    directory never shows an old run's picture as this run's."""
    for name in RUN_FILES:
        try:
            (Path(out_dir) / name).unlink()
        except FileNotFoundError:
            pass


def _picture_bar(n_ticks: int):
    """The run's progress bar goes on over the pictures and the animation (plots.make_all
    adds their steps to its total)."""
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=n_ticks, initial=n_ticks, unit="step", desc="walknet-sim pictures", leave=False)


def run_scenario(sc: Scenario, out_dir: Path, progress: bool = False, pictures: bool = True,
                 notify: Optional[Callable[[str], None]] = None) -> dict:
    """Run a scenario into out_dir (the files of an earlier run there removed first) and
    draw its pictures; returns the summary (summary.json). notify(message) hears the warnings
    (summary["warnings"]) as they arise and what happens after an interrupt."""
    out_dir = Path(out_dir)
    say = notify or (lambda _m: None)
    clear_run_dir(out_dir)
    r = Run(sc, out_dir)
    warnings = command_warnings(sc, r.fw.speed_range())
    for w in warnings:
        say(f"warning: {w}")
    try:
        summary = r.run(progress=progress)
    finally:
        r.plant.close()
    if summary["error"] == INTERRUPTED and errors.stopped_by() == signal.SIGTERM:
        summary["error"] = TERMINATED
    summary["walk"] = sc.walk
    summary["warnings"] = warnings
    recorder.write_summary(out_dir / "summary.json", summary)
    if pictures and summary["sim_time_s"] >= 0.02:  # two ticks: something to draw
        w = sc.output.frames_window_s
        window = (w[0], w[1]) if w[1] > w[0] else None
        skipped = None
        if summary["error"] == TERMINATED:  # a batch system's stop: be done before its kill
            skipped = "pictures not drawn: the run was terminated (SIGTERM)"
        else:
            if summary["error"] == INTERRUPTED:
                say(f"interrupted at {summary['sim_time_s']:.2f} s; the data are written; drawing the pictures "
                    "of what ran (Ctrl-C again skips them)")
            bar = _picture_bar(r.n_ticks) if progress else None
            try:
                plots.make_all(out_dir, video=sc.output.video, frames_window=window,
                               progress=plots.tqdm_progress(bar) if bar is not None else None)
            except KeyboardInterrupt:
                skipped = ("pictures " + ("terminated (SIGTERM)" if errors.stopped_by() == signal.SIGTERM
                                          else "interrupted") + " while they were drawn: only those in the "
                           "run directory were finished")
            except Exception as e:  # the data are written; a picture that fails must not hide them
                skipped = f"pictures failed: {type(e).__name__}: {' '.join(str(e).split())}"
            finally:
                if bar is not None:
                    bar.close()
        if skipped:
            warnings.append(skipped)
            say(f"warning: {skipped}")
            recorder.write_summary(out_dir / "summary.json", summary)
    return summary


def analyze_run(run_dir: Path) -> dict:
    report = canlog.analyze_run(run_dir)
    print(canlog.format_report(report))
    run_error = None
    try:  # a run that failed or was stopped: its logs end early, and the verdict says so
        run_error = json.loads((Path(run_dir) / "summary.json").read_text()).get("error")
    except (OSError, ValueError, AttributeError):
        pass
    return {"agree": report["agree"], "lag_ticks": report.get("lag_ticks"), "run_error": run_error,
            "common_ticks": report.get("common_ticks"),
            "disagreements": [k for k, v in (report.get("comparison") or {}).get("metrics", {}).items()
                              if isinstance(v, dict) and not v.get("agree", True)]}
