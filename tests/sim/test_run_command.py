"""What `walknet-sim run` says and leaves: one run per directory, warnings that are not
failures, a speed outside the gait's range said aloud, and a robot that can be told to stand."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from walknet_sim import cli, plots, scenario, simulation


def _run(capsys, *args: str) -> tuple[int, str, str]:
    rc = cli.main(["run", "--no-progress", *args])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_a_directory_holds_one_run(tmp_path, capsys):
    out = tmp_path / "run"
    rc, stdout, _ = _run(capsys, "--duration", "1", "--no-video", "--out", str(out))
    assert rc == 0 and (out / "gait.png").exists() and str(out / "gait.png") in stdout
    (out / "walk.gif").write_bytes(b"an old film")  # left by some earlier run
    (out / "notes.txt").write_text("mine")           # not a run's file: kept
    rc, stdout, _ = _run(capsys, "--duration", "1", "--no-pictures", "--out", str(out))
    assert rc == 0
    for pic in ("gait.png", "positions.png", "frames.png", "walk.gif"):
        assert not (out / pic).exists() and pic not in stdout, pic
    assert (out / "notes.txt").read_text() == "mine"
    assert json.loads((out / "summary.json").read_text())["sim_time_s"] == pytest.approx(1.0)


def test_a_picture_that_cannot_be_drawn_is_a_warning(tmp_path, capsys, monkeypatch):
    def broken(*_a, **_k):
        raise ValueError("no ink")

    monkeypatch.setattr(plots, "make_all", broken)
    out = tmp_path / "run"
    rc, stdout, err = _run(capsys, "--duration", "1", "--out", str(out))
    assert rc == 0, err
    assert "FAILED" not in stdout
    assert err.strip().splitlines() == ["walknet-sim run: warning: pictures failed: ValueError: no ink"]
    s = json.loads((out / "summary.json").read_text())
    assert s["error"] is None and s["warnings"] == ["pictures failed: ValueError: no ink"]


@pytest.mark.parametrize("speed,says", [("1.5", "above the range the gait is made for (0.03..0.25 m/s): "
                                                 "the legs walk at 0.25 m/s"),
                                        ("0", "below the range the gait is made for (0.03..0.25 m/s): "
                                              "the legs walk at 0.03 m/s")])
def test_a_speed_outside_the_gaits_range_is_said(tmp_path, capsys, speed, says):
    out = tmp_path / "run"
    rc, stdout, err = _run(capsys, "--speed", speed, "--duration", "1", "--no-pictures", "--out", str(out))
    assert rc == 0
    lines = err.strip().splitlines()
    assert len(lines) == 1 and says in lines[0] and lines[0].startswith("walknet-sim run: warning: speed_mps")
    s = json.loads((out / "summary.json").read_text())
    assert len(s["warnings"]) == 1 and says in s["warnings"][0]


def test_a_speed_inside_the_range_says_nothing(tmp_path, capsys):
    for speed in ("0.03", "0.25"):  # the edges are inside
        rc, _, err = _run(capsys, "--speed", speed, "--duration", "0.5", "--no-pictures", "--out", str(tmp_path / speed))
        assert rc == 0 and err == "", err
        assert json.loads((tmp_path / speed / "summary.json").read_text())["warnings"] == []


def test_a_walk_past_the_terrain_is_said():
    sc = scenario.from_dict({"speed_mps": 0.25, "duration_s": 200.0})
    (w,) = simulation.command_warnings(sc, (0.03, 0.25))
    assert "terrain ends at x = 30 m" in w and "after about 120 s" in w


def test_a_robot_told_to_stand_stands(tmp_path, capsys):
    out = tmp_path / "stand"
    rc, stdout, err = _run(capsys, "--stand", "--duration", "3", "--no-pictures", "--out", str(out))
    assert rc == 0 and err == ""
    s = json.loads((out / "summary.json").read_text())
    assert s["walk"] is False and s["warnings"] == []
    assert set(s["steps_per_leg"].values()) == {0} and s["falls"] == 0
    assert abs(s["body_distance_m"]) < 0.005
    assert "standing (walk = false" in stdout
    # the same from a scenario file; and a speed with walk = false is not a walking speed to warn of
    f = tmp_path / "stand.toml"
    f.write_text("walk = false\nspeed_mps = 0.0\nduration_s = 1.0\n")
    rc, _, err = _run(capsys, "--scenario", str(f), "--no-pictures", "--out", str(tmp_path / "f"))
    assert rc == 0 and err == ""
    s = json.loads((tmp_path / "f" / "summary.json").read_text())
    assert s["walk"] is False and set(s["steps_per_leg"].values()) == {0}
    # and the bus says so: BODY_COMMAND with WALK=0 all along
    from walknet_sim import canlog

    data = canlog.load_log(tmp_path / "f" / "can.log")
    assert data.walk.size and not data.walk[:, 1].any()


def test_stand_and_speed_are_exclusive(capsys):
    with pytest.raises(SystemExit) as e:
        cli.main(["run", "--stand", "--speed", "0.1"])
    assert e.value.code == 2


@pytest.mark.parametrize("data,key", [
    ({"duration_s": 5.0, "output": {"frames_window_s": [3.0, 1.0]}}, "output.frames_window_s"),
    ({"duration_s": 5.0, "output": {"frames_window_s": [2.0, 2.0]}}, "output.frames_window_s"),
    ({"duration_s": 5.0, "output": {"frames_window_s": [-1.0, 2.0]}}, "output.frames_window_s"),
    ({"duration_s": 5.0, "output": {"frames_window_s": [4.0, 5.5]}}, "output.frames_window_s"),
    ({"duration_s": 5.0, "perturbation": [{"leg": "R2", "t_s": 5.0}]}, "perturbation[0].t_s"),
    ({"duration_s": float("inf")}, "duration_s"),
    ({"terrain": {"amplitude_m": float("nan")}}, "terrain.amplitude_m"),
    ({"sensors": {"seed": -1}}, "sensors.seed"),
    ({"fault_seed": -2}, "fault_seed"),
    ({"walk": "no"}, "walk"),
])
def test_a_scenario_that_cannot_run_as_written_is_refused_by_key(data, key):
    with pytest.raises(scenario.ScenarioError) as e:
        scenario.from_dict(data)
    assert f"'{key}'" in str(e.value)


def test_windows_and_perturbations_inside_the_run_are_taken():
    sc = scenario.from_dict({"duration_s": 5.0, "output": {"frames_window_s": [4.0, 5.0]},
                             "perturbation": [{"leg": "R2", "t_s": 4.9, "duration_s": 1.0}]})
    assert sc.output.frames_window_s == [4.0, 5.0]
    assert scenario.from_dict(sc.to_dict()) == sc
    assert scenario.from_dict({"walk": False}).walk is False


def test_a_scenario_json_of_an_earlier_version_runs_again(tmp_path, capsys):
    """Earlier versions wrote every key of a [[fault]], the ones its kind does not take as null."""
    old = scenario.from_dict({"duration_s": 1.0, "fault": [{"kind": "loss", "p": 0.1}]}).to_dict()
    old["fault"] = [{"kind": "loss", "p": 0.1, "leg": None, "t_s": 0.0, "duration_s": None, "ticks": None,
                     "rate_hz": None}]
    del old["walk"]  # nor did they have walk
    f = tmp_path / "scenario.json"
    f.write_text(json.dumps(old))
    rc, _, err = _run(capsys, "--scenario", str(f), "--no-pictures", "--out", str(tmp_path / "again"))
    assert rc == 0, err
    again = json.loads((tmp_path / "again" / "scenario.json").read_text())
    assert again["fault"] == [{"kind": "loss", "p": 0.1, "t_s": 0.0}] and again["walk"] is True
