"""No input ends in a traceback: every command refuses what it cannot take with one line on
stderr and exit 2; an unexpected exception is one line and a traceback file (exit 3);
signals stop a command as Ctrl-C does (130, SIGTERM 143)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from walknet_sim import cli, errors, sniff


def _cli(*args: str, cwd: Path, timeout: float = 120) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    env.pop("WALKNET_DEBUG", None)
    return subprocess.run([sys.executable, "-m", "walknet_sim.cli", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=cwd, env=env)


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> Path:
    """A directory of broken inputs, one of each kind."""
    d = tmp_path_factory.mktemp("inputs")
    (d / "empty").mkdir()
    (d / "empty" / "can.log").write_text("")
    (d / "garbage").mkdir()
    (d / "garbage" / "can.log").write_bytes(bytes(range(256)) * 8)
    (d / "nolegs").mkdir()
    (d / "nolegs" / "can.log").write_text("(0.000000) vcan0 017#0100000000000000\n")
    (d / "a_file").write_text("not a directory\n")
    # a killed run: the log ends in the middle of a line
    (d / "cut.log").write_text("(0.000000) vcan0 021#0228A0DD701E0000\n(0.010000) vcan0 02")
    (d / "junk.blf").write_bytes(b"LOGG" + b"\x00" * 10)
    (d / "frames.xyz").write_text("(0.000000) vcan0 021#0228A0DD701E0000\n")
    (d / "reversed.toml").write_text("duration_s = 5.0\n[output]\nframes_window_s = [3.0, 1.0]\n")
    (d / "outside.toml").write_text("duration_s = 5.0\n[output]\nframes_window_s = [4.0, 6.0]\n")
    (d / "late.toml").write_text('duration_s = 5.0\n[[perturbation]]\nleg = "R2"\nt_s = 6.0\n')
    sw = d / "sweep"
    sw.mkdir()
    (d / "sweep.toml").write_text("[base]\nduration_s = 0.5\n")
    (sw / "results.parquet").write_bytes(b"PAR1 this is not a table")
    (sw / "results.csv").write_text("run_id,error\nabc,\n")
    return d


CASES = {
    # command line -> a piece of the one line it must print
    "analyze-empty-log": (["analyze", "empty"], "empty"),
    "analyze-garbage-log": (["analyze", "garbage"], "none of its"),
    "analyze-no-leg-state": (["analyze", "nolegs"], "no LEG_STATE"),
    "analyze-a-file": (["analyze", "a_file"], "not a run directory"),
    "analyze-missing": (["analyze", "no_such_dir"], "no such run directory"),
    "sniff-cut-log": (["sniff", "--log", "cut.log"], "line 2"),
    "sniff-junk-blf": (["sniff", "--log", "junk.blf"], "junk.blf"),
    "sniff-unknown-extension": (["sniff", "--log", "frames.xyz"], "unknown log format"),
    "sniff-a-directory": (["sniff", "--log", "empty"], "is a directory"),
    "sniff-missing-log": (["sniff", "--log", "no_such.log"], "no such log file"),
    # no AF_CAN on this kernel, and no such device on one that has it
    "sniff-socketcan": (["sniff", "--interface", "socketcan", "--channel", "nosuchcan0"], "socketcan"),
    "sniff-no-source": (["sniff"], "--log FILE or --interface"),
    "sniff-in-process-bus": (["sniff", "--interface", "virtual"], "inside one process"),
    "sniff-negative-count": (["sniff", "--log", "cut.log", "--count", "-3"], "--count"),
    "sniff-negative-timeout": (["sniff", "--log", "cut.log", "--timeout", "-1"], "--timeout"),
    "run-infinite-duration": (["run", "--duration", "inf"], "duration_s"),
    "run-nan-speed": (["run", "--speed", "nan"], "speed_mps"),
    "run-negative-terrain-seed": (["run", "--terrain", "irregular", "--terrain-seed", "-1"], "terrain.seed"),
    "run-negative-start-seed": (["run", "--start-seed", "-5"], "start.seed"),
    "run-out-is-a-file": (["run", "--duration", "0.5", "--out", "a_file"], "--out"),
    "run-out-under-a-file": (["run", "--duration", "0.5", "--out", "a_file/run"], "--out"),
    "run-reversed-frames-window": (["run", "--scenario", "reversed.toml"], "output.frames_window_s"),
    "run-frames-window-outside": (["run", "--scenario", "outside.toml"], "output.frames_window_s"),
    "run-perturbation-after-the-end": (["run", "--scenario", "late.toml"], "perturbation[0].t_s"),
    "run-scenario-is-a-directory": (["run", "--scenario", "empty"], "scenario file"),
    "sweep-corrupt-parquet": (["sweep", "sweep.toml", "--out", "sweep", "--workers", "1"], "results.csv is intact"),
    "sweep-unreachable-scheduler": (["sweep", "sweep.toml", "--out", "dask", "--engine", "dask", "--scheduler",
                                     "tcp://127.0.0.1:9", "--scheduler-timeout", "1"], "no Dask scheduler answered"),
    "sweep-out-is-a-file": (["sweep", "sweep.toml", "--out", "a_file"], "--out"),
}


@pytest.mark.parametrize("args,says", list(CASES.values()), ids=list(CASES))
def test_a_bad_input_is_one_line_and_exit_2(inputs, args, says):
    p = _cli(*args, cwd=inputs)
    assert "Traceback" not in p.stderr, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert lines[0].startswith(f"walknet-sim {args[0]}: ") and says in lines[0], lines[0]


def test_the_corrupt_table_is_left_alone(inputs):
    assert (inputs / "sweep" / "results.parquet").read_bytes() == b"PAR1 this is not a table"
    assert (inputs / "sweep" / "results.csv").read_text() == "run_id,error\nabc,\n"
    assert not (inputs / "a_file").is_dir()


def test_a_cut_log_prints_the_frames_before_the_cut(inputs):
    p = _cli("sniff", "--log", "cut.log", cwd=inputs)
    assert p.returncode == 2 and "LEG_STATE_L1" in p.stdout and "1 frames before it" in p.stderr


def test_an_unexpected_exception_is_one_line_and_a_traceback_file(monkeypatch, capsys, tmp_path):
    def broken(_args):
        raise RuntimeError("something\nno one expected")

    monkeypatch.setitem(cli.COMMANDS, "analyze", broken)
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    monkeypatch.delenv("WALKNET_DEBUG", raising=False)
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    assert cli.main(["analyze", "x"]) == cli.EXIT_INTERNAL
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert "internal error: RuntimeError: something no one expected" in err
    tb = list(tmp_path.glob("walknet-sim-analyze-*.traceback"))
    assert len(tb) == 1 and str(tb[0]) in err and "Traceback" in tb[0].read_text()
    monkeypatch.setenv("WALKNET_DEBUG", "1")
    assert cli.main(["analyze", "x"]) == cli.EXIT_INTERNAL
    err = capsys.readouterr().err
    assert "Traceback" in err and err.strip().splitlines()[-1].startswith("walknet-sim analyze: internal error")


def test_analyze_tells_a_crash_from_a_disagreement(monkeypatch, capsys, tmp_path):
    from walknet_sim import canlog, simulation

    out = tmp_path / "run"
    sc = cli.scenario_mod.from_dict({"duration_s": 2.0})
    simulation.run_scenario(sc, out, pictures=False)
    assert cli.main(["analyze", str(out)]) == 0
    # a trace that says otherwise than the log: they disagree (exit 1)
    lines = (out / "trace.csv").read_text().splitlines()
    head, rows = lines[0].split(","), [r.split(",") for r in lines[1:]]
    col = head.index("swing")
    for r in rows[600:660]:
        r[col] = "1" if r[col] == "0" else "0"
    (out / "trace.csv").write_text("\n".join([lines[0], *(",".join(r) for r in rows)]) + "\n")
    capsys.readouterr()
    assert cli.main(["analyze", str(out)]) == 1
    assert '"agree": false' in capsys.readouterr().out

    # analyze itself failing is neither (exit 3)
    def crash(*_a, **_k):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(canlog, "analyze_run", crash)
    assert cli.main(["analyze", str(out)]) == cli.EXIT_INTERNAL
    assert "ZeroDivisionError" in capsys.readouterr().err


def test_sniff_timeout_counts_from_the_start_and_idle_from_the_last_frame():
    """--timeout ends a sniff that keeps hearing frames; --idle one that hears none."""
    import can

    stop = threading.Event()
    sender = can.Bus(interface="virtual", channel="sniff-timeout")

    def send():
        while not stop.is_set():
            sender.send(can.Message(arbitration_id=0x21, data=bytes(8), is_extended_id=False))
            time.sleep(0.02)

    th = threading.Thread(target=send, daemon=True)
    th.start()
    try:
        t0 = time.monotonic()
        n = sum(1 for _ in sniff._bus_frames("virtual", "sniff-timeout", timeout=0.8, idle=0.3))
        assert 0.75 <= time.monotonic() - t0 < 2.0 and n > 5  # frames all along: the timeout ended it
    finally:
        stop.set()
        th.join()
    try:
        t0 = time.monotonic()
        assert sum(1 for _ in sniff._bus_frames("virtual", "sniff-timeout", timeout=0.0, idle=0.3)) == 0
        assert 0.25 <= time.monotonic() - t0 < 1.5
    finally:
        sender.shutdown()


def _wait_for(path: Path, proc: subprocess.Popen, timeout_s: float = 120.0) -> None:
    end = time.monotonic() + timeout_s
    while not path.exists():
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < end, f"no {path}"
        time.sleep(0.02)


def _run_proc(tmp_path: Path, *args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "walknet_sim.cli", "run", "--duration", "120", "--no-progress",
                             "--out", str(tmp_path / "run"), *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def test_sigterm_stops_a_run_as_ctrl_c_does_and_leaves_its_summary(tmp_path):
    p = _run_proc(tmp_path)
    _wait_for(tmp_path / "run" / "trace.csv", p)
    time.sleep(1.5)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 143, err
    assert "Traceback" not in err
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["error"] == "terminated (SIGTERM)" and 0 < s["sim_time_s"] < 120
    assert any("pictures" in w for w in s["warnings"]) and not (tmp_path / "run" / "gait.png").exists()
    assert "THE RUN WAS STOPPED" in out


def test_ctrl_c_twice_stops_the_run_then_its_pictures(tmp_path):
    p = _run_proc(tmp_path)
    _wait_for(tmp_path / "run" / "trace.csv", p)
    time.sleep(1.5)
    p.send_signal(signal.SIGINT)
    _wait_for(tmp_path / "run" / "summary.json", p)  # the loop is done: the pictures are being drawn
    time.sleep(0.3)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    assert "Traceback" not in err and "Ctrl-C again skips them" in err
    s = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert s["error"] == "interrupted"
    assert any("interrupted while they were drawn" in w for w in s["warnings"]), s["warnings"]


def test_stop_signals_restore_the_handlers():
    before = signal.getsignal(signal.SIGTERM)
    with errors.StopSignals():
        assert signal.getsignal(signal.SIGTERM) is not before
        with pytest.raises(errors.Stopped):
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(1)
        assert errors.was_stopped() and errors.exit_code() == 143
    assert signal.getsignal(signal.SIGTERM) is before
