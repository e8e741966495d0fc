"""The sweep engine (host_sim/walknet_sim/sweep.py) and the [controller] table
(controller.py): what runs, what a row holds, resuming, failures, and the same table from the
process pool and from a local Dask cluster."""
from __future__ import annotations

import csv
import math
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from walknet_sim import cli, scenario
from walknet_sim.simulation import run_scenario
from walknet_sim.sweep import Sweep, SweepError, expand, flatten_metrics, read_rows, run_sweep

SHORT = {"duration_s": 1.5, "output": {"video": False}}
VOLATILE = ("wall_time_s", "real_time_factor")  # the only columns that depend on the machine


def _metrics(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in VOLATILE and k != "traceback"}


def test_grid_is_the_product_in_order_and_random_is_seeded():
    runs = expand({"grid": {"speed_mps": [0.1, 0.2], "start.seed": [1, 2, 3]}})
    assert len(runs) == 6
    assert runs[0] == {"speed_mps": 0.1, "start.seed": 1} and runs[-1] == {"speed_mps": 0.2, "start.seed": 3}
    spec = {"random": {"n": 5, "seed": 7, "controller.coordination.r3_contra": {"min": 0.01, "max": 0.05},
                       "start.seed": {"min": 1, "max": 1000}}}
    a, b = expand(spec), expand(spec)
    assert a == b and len(a) == 5
    assert all(0.01 <= r["controller.coordination.r3_contra"] <= 0.05 for r in a)
    assert all(isinstance(r["start.seed"], int) for r in a)
    assert expand(dict(spec, random=dict(spec["random"], seed=8))) != a
    both = expand({"grid": {"speed_mps": [0.1, 0.2]}, **spec})
    assert len(both) == 10  # every sample at every grid point


@pytest.mark.parametrize("spec, named", [
    ({"grid": {"speed_mps": 0.1}}, "grid.speed_mps"),
    ({"grids": {}}, "grids"),
    ({"random": {"n": 0}}, "random.n"),
    ({"random": {"n": 2, "speed_mps": [0.1, 0.2]}}, "random.speed_mps"),
    ({"grid": {"terrain.kindd": ["flat"]}}, "terrain.kindd"),
    ({"grid": {"controller.coordination.r1_ipsi": [-0.05, 0.05]}}, "controller.coordination.r1_ipsi"),
    ({"grid": {"controller.geometry.hip_x": [0.1]}}, "controller.geometry.hip_x"),
    ({"base": {"speed_mps": "fast"}}, "speed_mps"),
])
def test_a_bad_sweep_is_refused_before_any_run_naming_the_key(spec, named):
    with pytest.raises(SweepError, match=named.replace(".", r"\.")):
        Sweep(spec)


def test_rows_match_walknet_sim_run_resume_and_failures(tmp_path: Path):
    # lockstep: an asynchronous run refuses a wall-clock interface before the sweep starts;
    # here the unknown interface must fail in its run, as python-can refuses to open it
    spec = {"base": dict(SHORT, timing={"mode": "lockstep"}),
            "grid": {"speed_mps": [0.1, 0.2], "bus.interface": ["walknet-sim", "no-such-interface"]}}
    sw = Sweep(spec)
    assert len(sw.runs) == 4
    rows = run_sweep(sw, tmp_path / "sweep", workers=2, progress=False)
    assert len(rows) == 4
    table = pq.read_table(tmp_path / "sweep" / "results.parquet").to_pylist()
    assert {r["run_id"] for r in table} == {rid for rid, _, _ in sw.runs}
    ok = [r for r in table if r["bus.interface"] == "walknet-sim"]
    bad = [r for r in table if r["bus.interface"] != "walknet-sim"]
    assert len(ok) == 2 and all(r["error"] is None for r in ok)
    # a failed run is a row with its error, naming the key; the sweep goes on
    assert len(bad) == 2 and all("bus.interface" in r["error"] for r in bad)
    for col in ("speed_mps", "falls", "tripod_coordination_strength", "mean_body_speed_mps",
                "gait_fractions.tripod", "steps_per_leg.R2", "wall_time_s"):
        assert col in table[0], col
    # a row's metrics are those of `walknet-sim run` with the same settings
    row = next(r for r in ok if r["speed_mps"] == 0.2)
    summary = run_scenario(scenario.from_dict(dict(spec["base"], speed_mps=0.2)), tmp_path / "single",
                           pictures=False)
    single = flatten_metrics(summary)
    for k, v in single.items():
        if k in VOLATILE:
            continue
        assert row[k] == pytest.approx(v, abs=0, rel=0) or (math.isnan(v) and math.isnan(row[k])), k
    with open(tmp_path / "sweep" / "results.csv", newline="") as f:
        assert sorted(r["run_id"] for r in csv.DictReader(f)) == sorted(r["run_id"] for r in table)
    # resume: nothing runs again; --retry-failed reruns only the failed ones
    before = {r["run_id"]: r["wall_time_s"] for r in read_rows(tmp_path / "sweep")}
    run_sweep(sw, tmp_path / "sweep", workers=2, progress=False)
    assert {r["run_id"]: r["wall_time_s"] for r in read_rows(tmp_path / "sweep")} == before
    rows = run_sweep(sw, tmp_path / "sweep", workers=1, retry_failed=True, progress=False)
    after = {r["run_id"]: r["wall_time_s"] for r in rows}
    assert all(after[r["run_id"]] == before[r["run_id"]] for r in ok)
    assert all(after[r["run_id"]] != before[r["run_id"]] for r in bad)


def test_pandas_reads_both_tables_as_the_docs_show(tmp_path: Path):
    """docs/sweeps.md's example: pandas reads results.parquet (and results.csv) with a column
    per swept key under its dotted name and the numeric metrics as numbers."""
    import pandas as pd  # pinned in requirements.txt: the table is for it
    sw = Sweep({"base": SHORT, "grid": {"speed_mps": [0.1, 0.2], "start.seed": [1, 2]}})
    run_sweep(sw, tmp_path, workers=2, progress=False)
    df = pd.read_parquet(tmp_path / "results.parquet")
    assert len(df) == 4 and {"speed_mps", "start.seed", "falls", "tripod_coordination_strength"} <= set(df.columns)
    by_speed = df.groupby("speed_mps")["mean_body_speed_mps"].mean()
    assert list(by_speed.index) == [0.1, 0.2] and by_speed[0.2] > by_speed[0.1]
    csv_df = pd.read_csv(tmp_path / "results.csv", dtype={"run_id": str})  # 16 hex digits
    assert list(csv_df["run_id"]) == list(df["run_id"])
    assert csv_df["mean_body_speed_mps"].to_numpy() == pytest.approx(df["mean_body_speed_mps"].to_numpy())


def test_a_swept_table_is_a_json_cell_in_both_tables(tmp_path: Path):
    """`terrain = [{...}, ...]` in [grid]: each row's terrain column is JSON that parses back
    to the table the run had, in results.parquet and results.csv alike."""
    import json

    terrains = [{"kind": "step", "height_m": 0.02}, {"kind": "obstacle", "height_m": 0.03, "side": "left"}]
    run_sweep(Sweep({"base": SHORT, "grid": {"terrain": terrains}}), tmp_path, workers=1, progress=False)
    assert [json.loads(r["terrain"]) for r in read_rows(tmp_path)] == terrains
    with open(tmp_path / "results.csv", newline="") as f:
        assert [json.loads(r["terrain"]) for r in csv.DictReader(f)] == terrains


def test_an_interrupted_sweep_resumes_with_the_missing_runs_only(tmp_path: Path):
    part = Sweep({"base": SHORT, "grid": {"speed_mps": [0.1]}})
    full = Sweep({"base": SHORT, "grid": {"speed_mps": [0.1, 0.15]}})
    run_sweep(part, tmp_path, workers=1, progress=False)
    first = read_rows(tmp_path)[0]
    rows = run_sweep(full, tmp_path, workers=1, progress=False)
    assert len(rows) == 2
    again = next(r for r in rows if r["run_id"] == first["run_id"])
    assert again["wall_time_s"] == first["wall_time_s"]  # kept, not rerun


@pytest.mark.parametrize("to_group", [False, True], ids=["parent-only", "process-group"])
def test_an_interrupt_stops_the_sweep_at_once_keeps_its_table_and_the_same_command_resumes(tmp_path, to_group):
    """SIGINT to the sweep's process alone (`kill -INT`, a batch system) or to its process
    group (Ctrl-C): exit 130 at once, mid-run (a run here takes several seconds: the pool's own
    shutdown would wait for it, or for ever), no worker left behind, no temporary run directory
    left; the same command then runs what is missing."""
    import os
    import signal
    import subprocess
    import sys
    import time

    spec = tmp_path / "long.toml"
    spec.write_text('[base]\nduration_s = 300.0\noutput = { video = false }\n'
                    '[grid]\n"start.seed" = [1, 2, 3, 4]\n')
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "walknet_sim.cli", "sweep", str(spec), "--out", str(out), "--workers", "2",
           "--no-progress"]
    env = dict(os.environ, TMPDIR=str(tmp))
    p = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    t0 = time.monotonic()
    while not any(tmp.glob("walknet-sweep-*")):  # a run is under way in a worker
        assert p.poll() is None and time.monotonic() - t0 < 120, p.communicate()
        time.sleep(0.05)
    time.sleep(0.3)
    t = time.monotonic()
    (os.killpg if to_group else os.kill)(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=30)
    stopped_s = time.monotonic() - t
    assert p.returncode == 130, err
    assert "interrupted" in err and "the same command runs the rest" in err, err
    assert stopped_s < 3.0  # not the rest of a 300 s run (about 7 s on the 2-core build machine)
    def session() -> list[str]:  # what still runs in the sweep's session (/proc/PID/stat field 6)
        left = []
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                fields = stat.read_text().rsplit(")", 1)[1].split()
            except OSError:  # ended meanwhile
                continue
            if int(fields[3]) == p.pid and fields[0] != "Z":
                left.append(stat.parent.name)
        return left

    while session() and time.monotonic() - t < 5.0:
        time.sleep(0.05)
    assert session() == []  # no worker left behind
    assert list(tmp.glob("walknet-sweep-*")) == []
    kept = read_rows(out) if (out / "results.parquet").exists() else []
    assert len(kept) < 4
    if to_group:  # once is enough: the table and resuming do not depend on who got the signal
        rows = run_sweep(Sweep.load(spec), out, workers=2, progress=False)
        assert sorted(r["start.seed"] for r in rows) == [1, 2, 3, 4] and not any(r.get("error") for r in rows)


def test_the_table_is_in_the_sweeps_order_whatever_finishes_first(tmp_path: Path):
    """The long first run finishes after the short second one on two workers; the table (and
    what run_sweep returns) still lists them as the sweep does, so the same sweep gives the
    same file."""
    sw = Sweep({"base": {"output": {"video": False}}, "grid": {"duration_s": [4.0, 0.5, 0.6]}})
    rows = run_sweep(sw, tmp_path, workers=2, progress=False)
    want = [rid for rid, _, _ in sw.runs]
    assert [r["run_id"] for r in rows] == want
    assert [r["run_id"] for r in read_rows(tmp_path)] == want
    with open(tmp_path / "results.csv", newline="") as f:
        assert [r["run_id"] for r in csv.DictReader(f)] == want


def test_controller_keys_reach_the_firmware(tmp_path: Path):
    """A slower return stroke (movement.swing_speed) must make longer swings: the field is
    passed through the config struct of every leg."""
    sw = Sweep({"base": dict(SHORT, duration_s=3.0, speed_mps=0.15),
                "grid": {"controller.movement.swing_speed": [0.25, 0.5]}})
    rows = {r["controller.movement.swing_speed"]: r for r in run_sweep(sw, tmp_path, workers=2, progress=False)}
    assert rows[0.25]["error"] is None and rows[0.5]["error"] is None
    assert rows[0.25]["mean_swing_duration_s"] > 1.3 * rows[0.5]["mean_swing_duration_s"]


def test_one_leg_controller_table_and_its_range_errors():
    sc = scenario.from_dict({"controller": {"R2": {"movement": {"swing_speed": 0.4}},
                                            "coordination": {"r2_contra": 0.3}}})
    assert sc.controller == {"R2": {"movement": {"swing_speed": 0.4}}, "coordination": {"r2_contra": 0.3}}
    with pytest.raises(scenario.ScenarioError, match=r"controller\.state_net"):
        scenario.from_dict({"controller": {"state_net": "chaotic"}})
    with pytest.raises(scenario.ScenarioError, match=r"controller\.R2\.mmc_iterations.*got 0; at least 1$"):
        Sweep({"base": {"controller": {"R2": {"mmc_iterations": 0}}}})
    # the legal bound is the firmware's (config.c), found through wn_config_check: rule 1 only
    # moves the PEP back, the hurry is at most 4x, a neighbour may miss 2 periods (20 ms)
    for table, bound in (({"coordination": {"r1_ipsi": 0.05}}, "at most 0"),
                         ({"movement": {"hurry_max": 5.0}}, "at most 4"),
                         ({"stale_after_ms": 5}, "at least 20"),
                         ({"coordination": {"r1_yield": 11}}, "at most 10")):
        with pytest.raises(scenario.ScenarioError) as e:
            Sweep({"base": {"controller": table}})
        assert str(e.value).endswith(bound), str(e.value)


def test_dask_local_cluster_gives_the_same_table(tmp_path: Path):
    pytest.importorskip("distributed")
    sw = Sweep({"base": SHORT, "grid": {"speed_mps": [0.1, 0.2]}})
    local = {r["run_id"]: _metrics(r) for r in run_sweep(sw, tmp_path / "local", workers=2, progress=False)}
    dask = {r["run_id"]: _metrics(r) for r in run_sweep(sw, tmp_path / "dask", workers=2, engine="dask",
                                                         progress=False)}
    assert dask == local


def test_cli_sweep_refuses_a_bad_file_by_key(tmp_path: Path, capsys):
    f = tmp_path / "s.toml"
    f.write_text('[grid]\n"start.mod" = ["random"]\n')
    assert cli.main(["sweep", str(f), "--out", str(tmp_path / "o")]) == 2
    assert "start.mod" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_a_rebuilt_firmware_is_a_new_run_and_every_row_names_its_firmware(tmp_path, monkeypatch):
    """Resuming must not reuse a row that another build of the firmware produced."""
    from walknet_sim import sweep as sweep_mod

    spec = {"base": SHORT, "grid": {"speed_mps": [0.1]}}
    first = Sweep(spec)
    (row,) = run_sweep(first, tmp_path, workers=1, progress=False)
    assert row["firmware"] == sweep_mod.firmware_id() != "no-library"
    monkeypatch.setattr(sweep_mod, "firmware_id", lambda: "another-build")
    second = Sweep(spec)
    assert second.runs[0][0] != first.runs[0][0]
