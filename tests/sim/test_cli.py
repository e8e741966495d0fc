"""walknet-sim as a user types it: run, analyze, sniff, and the errors a typo gets."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from walknet_sim import cli, scenario


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "walknet_sim.cli", *args], capture_output=True,
                          text=True, timeout=300)


@pytest.fixture(scope="module")
def short_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("cli") / "run"
    p = _cli("run", "--speed", "0.2", "--duration", "4", "--start", "random", "--start-seed", "2",
             "--out", str(out), "--no-progress")
    assert p.returncode == 0, p.stderr
    assert "mean body speed" in p.stdout and str(out / "gait.png") in p.stdout
    return out


def test_run_writes_the_run_directory(short_run):
    for name in ("can.log", "trace.csv", "summary.json", "robot.json", "terrain.json",
                 "gait.png", "positions.png", "frames.png", "walk.gif"):
        assert (short_run / name).stat().st_size > 0, name
    s = json.loads((short_run / "summary.json").read_text())
    for key in ("sim_time_s", "wall_time_s", "speed_command_mps", "speed_range_mps", "body_distance_m",
                "mean_body_speed_mps", "falls", "steps_per_leg", "swing_duration_s",
                "stance_duration_s", "gait_fractions", "tripod_coordination_strength",
                "max_joint_separation_m", "frames_on_bus", "bus_load_500k"):
        assert key in s, key
    assert s["speed_command_mps"] == 0.2 and s["start"] == "random"
    assert set(s["gait_fractions"]) == {"tripod", "tetrapod", "wave", "all_down", "other"}
    header = (short_run / "trace.csv").read_text().splitlines()[0].split(",")
    assert header[:11] == ["t_s", "leg", "swing", "ground_contact", "foot_x_m", "foot_z_m", "pep_m",
                           "aep_m", "body_x_m", "body_z_m", "body_pitch_rad"]
    # 4 s at 100 Hz, six legs, and every frame of every tick on the bus
    assert len((short_run / "trace.csv").read_text().splitlines()) == 1 + 400 * 6
    assert s["frames_on_bus"] >= 400 * 6


def test_analyze_agrees_and_sniff_decodes(short_run):
    p = _cli("analyze", str(short_run))
    assert p.returncode == 0, p.stdout + p.stderr
    assert '"agree": true' in p.stdout
    p = _cli("sniff", "--log", str(short_run / "can.log"), "--count", "20")
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert len(lines) == 20
    assert any("LEG_STATE_L1" in ln and "SWING=" in ln and "FOOT_X=" in ln for ln in lines)
    assert "20 frames, 0 not decodable" in p.stderr


def test_sniff_counts_what_it_cannot_decode(tmp_path):
    log = tmp_path / "bad.log"
    log.write_text("(0.000000) vcan0 021#0228A0DD701E0000\n(0.010000) vcan0 6FF#00\n")
    p = _cli("sniff", "--log", str(log))
    assert p.returncode == 0
    assert "unknown id" in p.stdout and "2 frames, 1 not decodable" in p.stderr


def test_a_bad_flag_is_refused():
    p = _cli("run", "--sped", "0.1")
    assert p.returncode == 2 and "--sped" in p.stderr
    p = _cli("run", "--terrain", "lava")
    assert p.returncode == 2 and "lava" in p.stderr


def test_a_bad_scenario_key_is_refused_by_name(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('speed_mps = 0.1\n[terrain]\nkind = "flat"\nhieght_m = 0.02\n')
    p = _cli("run", "--scenario", str(bad), "--out", str(tmp_path / "x"))
    assert p.returncode == 2
    assert "terrain.hieght_m" in p.stderr
    assert not (tmp_path / "x").exists()


@pytest.mark.parametrize("text,key", [
    ("speed_mps = 'fast'\n", "speed_mps"),
    ("speed_mps = 3.0\n", "speed_mps"),
    ("duration_s = 0.004\n", "duration_s"),
    ("duration_s = -1\n", "duration_s"),
    ("[start]\nmode = 'sideways'\n", "start.mode"),
    ("[physics]\nhz = 333\n", "physics.hz"),
    ("[[perturbation]]\nleg = 'R4'\n", "perturbation[0].leg"),
    ("colour = 'red'\n", "colour"),
    ("speed_mps = \n", "scenario file"),
])
def test_scenario_errors_name_the_key(tmp_path, text, key):
    f = tmp_path / "s.toml"
    f.write_text(text)
    with pytest.raises(scenario.ScenarioError) as e:
        scenario.load(f)
    assert key in str(e.value)


def test_a_bad_flag_value_names_the_flag(tmp_path):
    p = _cli("run", "--speed", "3", "--out", str(tmp_path / "x"))
    assert p.returncode == 2
    assert "speed_mps" in p.stderr and "--speed" in p.stderr and "Traceback" not in p.stderr
    p = _cli("run", "--bus-interface", "nosuchbus", "--duration", "1", "--out", str(tmp_path / "y"))
    assert p.returncode == 2
    assert "bus.interface" in p.stderr and "nosuchbus" in p.stderr and "Traceback" not in p.stderr


def test_the_speed_limit_is_the_dbc_range(tmp_path):
    from walknet_sim import protocol

    sig = protocol.load_dbc().get_message_by_name("BODY_COMMAND").get_signal_by_name("SPEED")
    assert scenario.SPEED_MAX_MPS == sig.maximum


def test_flags_override_the_scenario_file(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('speed_mps = 0.05\nduration_s = 3.0\n[terrain]\nkind = "irregular"\nseed = 4\n')
    args = cli._parser().parse_args(["run", "--scenario", str(f), "--speed", "0.2", "--no-video"])
    sc = cli._scenario_from_args(args)
    assert sc.speed_mps == 0.2 and sc.duration_s == 3.0
    assert sc.terrain.kind == "irregular" and sc.terrain.seed == 4
    assert sc.output.video is False


def test_video_flag_and_key(tmp_path):
    """--video gif|mp4|both sets output.video; the key takes true (= gif, older scenarios),
    false or one of those names, and refuses anything else naming the key."""
    f = tmp_path / "s.toml"
    f.write_text('[output]\nvideo = true\n')
    for flag in ("gif", "mp4", "both"):
        args = cli._parser().parse_args(["run", "--scenario", str(f), "--video", flag])
        assert cli._scenario_from_args(args).output.video == flag
    assert cli._scenario_from_args(cli._parser().parse_args(["run", "--scenario", str(f)])).output.video is True
    with pytest.raises(SystemExit):
        cli._parser().parse_args(["run", "--video", "mp4", "--no-video"])
    with pytest.raises(scenario.ScenarioError, match="output.video"):
        scenario.from_dict({"output": {"video": "avi"}})
    with pytest.raises(scenario.ScenarioError, match="output.video"):
        scenario.from_dict({"output": {"video": 1}})


def test_can_log_reads_with_can_utils(short_run):
    """can.log is candump -L text that the can-utils converters take as it is."""
    import shutil

    if shutil.which("log2asc") is None:
        pytest.skip("can-utils (log2asc) not installed: tools/setup-debian.sh installs it")
    p = subprocess.run(["log2asc", "-I", str(short_run / "can.log"), "vcan0"], capture_output=True,
                       text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    frames = [ln for ln in p.stdout.splitlines() if " Rx " in ln]
    assert len(frames) == len((short_run / "can.log").read_text().splitlines())
    assert any(" 21 " in ln for ln in frames)  # LEG_STATE_L1 (id 0x021)


def test_the_shipped_scenarios_run(tmp_path):
    """Every file in scenarios/ (the paper's figures, README "Reproducing the paper") runs
    whole, past its perturbation or obstacle, without an error or a fall, and writes the
    pictures the README points to."""
    from walknet_sim.simulation import run_scenario

    files = sorted(f for f in (Path(__file__).resolve().parents[2] / "scenarios").glob("*.toml")
                   if not f.stem.startswith("faults_"))  # those: test_faults.py, docs/faults.md
    assert [f.stem for f in files] == ["fig7a_held_leg", "fig7b_same_x", "fig8_obstacle",
                                       "obstacle_left", "speed_sweep_slow"]
    for f in files:
        sc = scenario.load(f)
        s = run_scenario(sc, tmp_path / f.stem)
        assert s["error"] is None and s["falls"] == 0, f
        assert s["body_distance_m"] > 0.8 * sc.speed_mps * sc.duration_s, f
        for pic in ("gait.png", "positions.png", "frames.png", "walk.gif"):
            assert (tmp_path / f.stem / pic).stat().st_size > 1000, (f, pic)


def test_the_run_says_what_ground_the_feet_met(tmp_path):
    """An irregular track's amplitude is its highest point anywhere; the printout says what
    the feet met, the number summary.json holds, and says nothing of it on flat ground."""
    out = tmp_path / "irr"
    p = _cli("run", "--terrain", "irregular", "--duration", "3", "--no-pictures", "--no-progress",
             "--out", str(out))
    assert p.returncode == 0, p.stderr
    met = json.loads((out / "summary.json").read_text())["touchdown_ground_max_m"]
    assert 0.0 < met < 0.01  # the default amplitude, 0.01 m, is the track's highest point
    assert f"terrain irregular (the feet met ground up to {met:.3f} m)" in p.stdout
    flat = cli.format_summary(dict(json.loads((out / "summary.json").read_text()), terrain="flat"))
    assert "the feet met" not in flat and "terrain flat, start" in flat
