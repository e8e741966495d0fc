"""Scenario files: everything a run needs that is not a command-line flag.

A scenario is a TOML file (or a dict) with these tables; every key is optional and
falls back to the default below. Unknown keys and wrong types are refused with the
offending key named (ScenarioError), so a typo never silently runs the default.

    speed_mps = 0.12          # central velocity command v, m/s
    duration_s = 20.0         # simulated time, s
    walk = true               # BODY_COMMAND WALK: false = stand (the speed is not used)
    [terrain]
    kind = "flat"             # flat | irregular | obstacle | step
    seed = 1                  # irregular: bump placement
    amplitude_m = 0.01        # irregular: highest point of the whole 32 m track, m (what
                              #   the feet met: summary.json touchdown_ground_max_m)
    height_m = 0.03           # obstacle / step height, m
    x_m = 0.5                 # obstacle / step start, world x, m
    length_m = 0.15           # obstacle length along x, m
    side = "both"             # left | right | both: which tracks carry the feature
    [start]
    mode = "random"           # random | tripod | same-x (start.py); random is the default
    seed = 1                  # random: start positions
    mirror = false            # the mirror image of that stand: left and right legs swapped
    [physics]
    hz = 500                  # physics steps per second (a multiple of 100)
    substeps = 8              # Box2D sub-steps per physics step (a 4 kHz solver)
    [sensors]
    joint_noise_rad = 0.0005  # seeded Gaussian noise of the joint sensors, rad (0 = exact)
    seed = 1                  # noise generator
    [bus]
    interface = "walknet-sim" # any python-can interface: walknet-sim (lockstep, fast), virtual, ...
    channel = "walknet"       # channel name (socketcan: vcan0, can0; docs/socketcan.md)
    [timing]                  # the nodes' clocks (timing.py, docs/timing.md)
    mode = "async"            # async (each node on its own clock) | lockstep (one tick for all)
    seed = 1                  # phases, drifts and jitter
    phase_ms = "random"       # or seven values, ms: L1, L2, L3, R1, R2, R3, BODY
    drift_ppm = 50.0          # a bound (each node drawn within +-bound) or seven values
    jitter_us = 200.0         # each tick starts up to this much late (drawn per tick)
    [firmware]
    backend = "host"          # host (the host library) | board (six emulated STM32F103 boards
                              # running build/stm32f103/walknet-leg.elf, docs/boards.md)
    board_io = false          # host with the boards' sensor/servo quantisation: can.log as a board run
    [[perturbation]]          # hold one leg's joints (its servos ignore the controller)
    leg = "R2"
    t_s = 6.0
    duration_s = 0.4
    [[fault]]                 # a fault on the bus or in a board (faults.py, docs/faults.md);
                              # its seed: the top-level key fault_seed = 1 (before any table)
    kind = "loss"             # loss | burst | delay | reset | silent | deaf | babble | rogue | bus_off
    p = 0.1
    [output]
    video = true              # walk.gif (true = "gif"), "mp4", "both" or false (plots.py)
    frames_window_s = [4.0, 7.0]   # time window of frames.png
    settle_s = 0.0            # gait measures (not falls, regularity, recovery) skip this start, s
    [controller.coordination] # the firmware's config fields, for every leg or one (controller.py)
    r2_contra = 0.3
"""

from __future__ import annotations

import copy
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import timing as timing_mod
from .errors import InputError
from .geometry import LEG_NAMES as LEGS

SPEED_MAX_MPS = 2.0
"""The largest speed command BODY_COMMAND carries (SPEED in can_protocol/walknet.dbc)."""
CONTROL_PERIOD_S = 0.01
"""The firmware's control period (wn_config_t.movement.control_period_ms): the shortest run."""

FLAGS = {"speed_mps": "--speed", "duration_s": "--duration", "walk": "--stand", "terrain.kind": "--terrain",
         "terrain.seed": "--terrain-seed", "start.mode": "--start", "start.seed": "--start-seed",
         "bus.interface": "--bus-interface", "firmware.backend": "--firmware", "bus.channel": "--bus-channel",
         "timing.mode": "--timing", "timing.seed": "--timing-seed", "timing.drift_ppm": "--drift-ppm",
         "timing.jitter_us": "--jitter-us"}
"""The command-line flag that sets each scenario key, so that an error can name both."""
TERRAIN_KINDS = ("flat", "irregular", "obstacle", "step")
START_MODES = ("random", "tripod", "same-x")
"""The default start is a seeded random stand, one that does not contain the answer (the
tripod stand of earlier versions puts the legs where a tripod gait has them)."""
SIDES = ("left", "right", "both")


class ScenarioError(InputError, ValueError):
    """A scenario that cannot be run; the message names the offending key."""


@dataclass
class Terrain:
    kind: str = "flat"
    seed: int = 1
    amplitude_m: float = 0.01
    height_m: float = 0.03
    x_m: float = 0.5
    length_m: float = 0.15
    side: str = "both"


@dataclass
class Start:
    mode: str = "random"
    seed: int = 1
    mirror: bool = False


@dataclass
class Physics:
    hz: int = 500
    substeps: int = 8


@dataclass
class Sensors:
    joint_noise_rad: float = 0.0005
    seed: int = 1


@dataclass
class Bus:
    interface: str = "walknet-sim"
    channel: str = "walknet"


FIRMWARE_BACKENDS = ("host", "board")
ASYNC_INTERFACES = ("walknet-sim", "virtual")
"""The buses an asynchronous run can use: walknet-sim (arbitration and bus time in us,
timing.TimedArbiter) and python-can's virtual bus (a frame arrives as it is sent)."""


@dataclass
class FirmwareBackend:
    backend: str = "host"
    board_io: bool = False  # host: the board's ADC/servo quantisation and frame order (docs/boards.md)


@dataclass
class Perturbation:
    leg: str = "R2"
    t_s: float = 0.0
    duration_s: float = 0.3


VIDEO_CHOICES = ("gif", "mp4", "both")
"""output.video besides true (= "gif", what older scenarios say) and false."""


@dataclass
class Output:
    video: bool | str = True
    frames_window_s: list[float] = field(default_factory=lambda: [0.0, 0.0])
    settle_s: float = 0.0  # the gait measures leave out the first settle_s (the start transient)


@dataclass
class Scenario:
    speed_mps: float = 0.12
    duration_s: float = 20.0
    walk: bool = True  # BODY_COMMAND's WALK: False = stand
    terrain: Terrain = field(default_factory=Terrain)
    start: Start = field(default_factory=Start)
    physics: Physics = field(default_factory=Physics)
    sensors: Sensors = field(default_factory=Sensors)
    bus: Bus = field(default_factory=Bus)
    firmware: FirmwareBackend = field(default_factory=FirmwareBackend)
    timing: timing_mod.Timing = field(default_factory=timing_mod.Timing)
    perturbation: list[Perturbation] = field(default_factory=list)
    output: Output = field(default_factory=Output)
    fault_seed: int = 1                                  # faults.py: every random draw of the faults
    fault: list[Any] = field(default_factory=list)       # faults.Fault, from [[fault]] tables
    controller: dict[str, Any] = field(default_factory=dict)  # controller.py: wn_config_t fields

    def to_dict(self) -> dict[str, Any]:
        """Every key with its value, defaults filled in, as from_dict() takes it back: the
        same Scenario (scenario.json of a run directory; a [[fault]] lists only the keys its
        kind takes)."""
        from dataclasses import asdict

        from . import faults

        d = asdict(self)
        d["fault"] = faults.to_tables(self.fault)
        return d


_TABLES = {"terrain": Terrain, "start": Start, "physics": Physics, "sensors": Sensors, "bus": Bus,
           "output": Output, "firmware": FirmwareBackend}


def _check_type(key: str, value: Any, expected: Any) -> Any:
    """Coerce ints to floats where a float is wanted; refuse everything else that does not fit."""
    if expected is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ScenarioError(f"scenario key '{key}': expected a number, got {value!r}")
        if not math.isfinite(value):
            raise ScenarioError(f"scenario key '{key}': expected a finite number, got {value!r}")
        return float(value)
    if expected is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ScenarioError(f"scenario key '{key}': expected an integer, got {value!r}")
        return value
    if expected is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"scenario key '{key}': expected true or false, got {value!r}")
        return value
    if expected is str:
        if not isinstance(value, str):
            raise ScenarioError(f"scenario key '{key}': expected a string, got {value!r}")
        return value
    if expected == "video":
        if value is True or value is False or value in VIDEO_CHOICES:
            return value
        raise ScenarioError(f"scenario key '{key}': true, false, \"gif\", \"mp4\" or \"both\", got {value!r}")
    if expected == list[float]:
        if not isinstance(value, list) or len(value) != 2:
            raise ScenarioError(f"scenario key '{key}': expected a list of two numbers, got {value!r}")
        return [_check_type(f"{key}[{i}]", v, float) for i, v in enumerate(value)]
    raise AssertionError(f"unhandled type for {key}")


def _fill(obj: Any, data: dict[str, Any], prefix: str) -> None:
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario key '{prefix.rstrip('.')}': expected a table")
    fields = obj.__dataclass_fields__
    for key, value in data.items():
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise ScenarioError(f"unknown scenario key '{prefix}{key}' (known here: {known})")
        ftype = fields[key].type
        ftype = {"float": float, "int": int, "str": str, "bool": bool, "list[float]": list[float],
                 "bool | str": "video"}.get(ftype, ftype)
        setattr(obj, key, _check_type(prefix + key, value, ftype))


def from_dict(data: dict[str, Any]) -> Scenario:
    """Build and validate a Scenario from a dict (as parsed from TOML)."""
    data = copy.deepcopy(data)
    sc = Scenario()
    for key, value in data.items():
        if key in _TABLES:
            _fill(getattr(sc, key), value, key + ".")
        elif key == "perturbation":
            if not isinstance(value, list):
                raise ScenarioError("scenario key 'perturbation': expected an array of tables ([[perturbation]])")
            for i, item in enumerate(value):
                p = Perturbation()
                _fill(p, item, f"perturbation[{i}].")
                sc.perturbation.append(p)
        elif key == "fault":  # [[fault]] tables: faults.py validates them
            from . import faults

            sc.fault = faults.parse_tables(value)
        elif key == "timing":
            try:
                sc.timing = timing_mod.parse(value)
            except timing_mod.TimingError as e:
                raise ScenarioError(str(e)) from None
        elif key == "fault_seed":
            sc.fault_seed = _check_type(key, value, int)
        elif key in ("speed_mps", "duration_s"):
            setattr(sc, key, _check_type(key, value, float))
        elif key == "walk":
            sc.walk = _check_type(key, value, bool)
        elif key == "controller":
            from . import controller  # imports the firmware binding only when a table is given

            sc.controller = controller.normalise(value)
        else:
            known = ", ".join(sorted(["speed_mps", "duration_s", "walk", "perturbation", "controller", "fault",
                                      "fault_seed", "timing", *_TABLES]))
            raise ScenarioError(f"unknown scenario key '{key}' (known: {known})")
    validate(sc)
    return sc


def read_toml(path: str | Path, what: str = "scenario", error: type = ScenarioError) -> dict[str, Any]:
    """A TOML file as a dict; a missing file or a syntax error raises `error` saying so."""
    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise error(f"{what} file not found: {path}") from None
    except tomllib.TOMLDecodeError as e:
        raise error(f"{what} file {path}: {e}") from None
    except UnicodeDecodeError:
        raise error(f"{what} file {path}: not a text file") from None
    except OSError as e:  # a directory, no permission, ...
        raise error(f"{what} file {path}: {e.strerror or e}") from None


def read_file(path: str | Path) -> dict[str, Any]:
    """A scenario file as a dict: TOML, or JSON for a name ending in .json (the scenario.json
    of a run directory, which runs the same scenario again)."""
    path = Path(path)
    if path.suffix.lower() != ".json":
        return read_toml(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(f"scenario file not found: {path}") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"scenario file {path}: not a text file") from None
    except OSError as e:
        raise ScenarioError(f"scenario file {path}: {e.strerror or e}") from None
    except json.JSONDecodeError as e:
        raise ScenarioError(f"scenario file {path}: {e}") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario file {path}: expected a JSON object of scenario keys")
    return data


def load(path: str | Path) -> Scenario:
    """Read a scenario file (TOML, or JSON: read_file); a syntax error or a bad key raises
    ScenarioError."""
    return from_dict(read_file(path))


def validate(sc: Scenario) -> None:
    """Refuse values that cannot be simulated, naming the key."""
    if sc.firmware.backend not in FIRMWARE_BACKENDS:
        raise ScenarioError(f"scenario key 'firmware.backend': one of {', '.join(FIRMWARE_BACKENDS)}, "
                            f"got {sc.firmware.backend!r}")
    if (sc.firmware.backend == "board" or sc.firmware.board_io) and (sc.fault or sc.controller):
        raise ScenarioError("scenario key 'firmware.backend': the emulated boards run the flashed image "
                            "with its own config; [[fault]] and [controller] need the host backend")
    try:
        timing_mod.check(sc.timing)
    except timing_mod.TimingError as e:
        raise ScenarioError(str(e)) from None
    if sc.timing.mode == "async":
        if sc.bus.interface not in ASYNC_INTERFACES:
            raise ScenarioError(f"scenario key 'bus.interface': an asynchronous run (timing.mode 'async', "
                                f"the default) needs an in-process bus ({', '.join(ASYNC_INTERFACES)}), not "
                                f"{sc.bus.interface!r}, whose delivery times are the wall clock's; "
                                f"use --timing lockstep there")
        if sc.firmware.board_io:
            raise ScenarioError("scenario key 'timing.mode': firmware.board_io runs in lockstep only; "
                                "use --timing lockstep")
    if not 0.0 <= sc.speed_mps <= SPEED_MAX_MPS:
        raise ScenarioError(f"scenario key 'speed_mps': from 0 to {SPEED_MAX_MPS} m/s (what BODY_COMMAND "
                            f"carries; the gait is tuned for 0.03..0.25), got {sc.speed_mps}")
    if not sc.duration_s >= CONTROL_PERIOD_S:
        raise ScenarioError(f"scenario key 'duration_s': at least one control tick ({CONTROL_PERIOD_S} s), "
                            f"got {sc.duration_s}")
    if sc.terrain.kind not in TERRAIN_KINDS:
        raise ScenarioError(f"scenario key 'terrain.kind': one of {', '.join(TERRAIN_KINDS)}, got {sc.terrain.kind!r}")
    if sc.terrain.side not in SIDES:
        raise ScenarioError(f"scenario key 'terrain.side': one of {', '.join(SIDES)}, got {sc.terrain.side!r}")
    for key in ("amplitude_m", "height_m", "length_m"):
        if getattr(sc.terrain, key) < 0.0:
            raise ScenarioError(f"scenario key 'terrain.{key}': must be >= 0")
    if sc.start.mode not in START_MODES:
        raise ScenarioError(f"scenario key 'start.mode': one of {', '.join(START_MODES)}, got {sc.start.mode!r}")
    if not 100 <= sc.physics.hz <= 10000 or sc.physics.hz % 100:
        raise ScenarioError("scenario key 'physics.hz': a multiple of 100 from 100 to 10000 (the control rate is 100 Hz)")
    if not 0.0 <= sc.sensors.joint_noise_rad <= 0.05:
        raise ScenarioError("scenario key 'sensors.joint_noise_rad': from 0 to 0.05 rad")
    if not 0.0 <= sc.output.settle_s < sc.duration_s:
        raise ScenarioError("scenario key 'output.settle_s': from 0 to less than duration_s")
    if not 1 <= sc.physics.substeps <= 16:
        raise ScenarioError("scenario key 'physics.substeps': from 1 to 16")
    for key, seed in (("terrain.seed", sc.terrain.seed), ("start.seed", sc.start.seed),
                      ("sensors.seed", sc.sensors.seed), ("fault_seed", sc.fault_seed)):
        if seed < 0:
            raise ScenarioError(f"scenario key '{key}': a seed is 0 or more, got {seed}")
    w0, w1 = sc.output.frames_window_s
    if (w0, w1) != (0.0, 0.0) and not 0.0 <= w0 < w1 <= sc.duration_s:
        raise ScenarioError(f"scenario key 'output.frames_window_s': [start, end] with 0 <= start < end <= "
                            f"duration_s ({sc.duration_s:g} s), or [0, 0] for the automatic window, got [{w0:g}, {w1:g}]")
    for i, p in enumerate(sc.perturbation):
        if p.leg not in LEGS:
            raise ScenarioError(f"scenario key 'perturbation[{i}].leg': one of {', '.join(LEGS)}, got {p.leg!r}")
        if p.duration_s <= 0.0 or p.t_s < 0.0:
            raise ScenarioError(f"scenario key 'perturbation[{i}]': t_s >= 0 and duration_s > 0")
        if p.t_s >= sc.duration_s:
            raise ScenarioError(f"scenario key 'perturbation[{i}].t_s': {p.t_s:g} s is not inside the run "
                                f"({sc.duration_s:g} s)")
    if sc.fault:
        from . import faults

        faults.check_run(sc.fault, sc.duration_s, sc.bus.interface)
