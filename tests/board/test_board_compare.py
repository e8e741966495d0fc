"""A host run with the boards' I/O ([firmware] board_io = true: the same ADC counts, the
port's calib.c compiled for the host, the servo-off rule, the wire's frame order) and a run
of six emulated boards of the same scenario give the same can.log byte for byte, but for
the board-only BOARD_DIAGNOSTICS frames (0x060..0x066), which the host has no source for."""
import pytest

from walknet_sim import paths, scenario
from walknet_sim.simulation import run_scenario

BOARD = paths.BUILD / "stm32f103"
pytestmark = pytest.mark.skipif(not (BOARD / "walknet-leg.elf").exists() or not (BOARD / "config-R3.bin").exists(),
                                reason=f"`make BUILD={paths.BUILD} board leg-config` first (make test builds them)")


def log_lines(run_dir):
    lines = (run_dir / "can.log").read_text().splitlines()
    return [ln for ln in lines if not (0x060 <= int(ln.split()[2].split("#")[0], 16) <= 0x066)]


def test_host_with_board_io_and_boards_agree_on_can_log(tmp_path):
    base = {"duration_s": 2.0, "output": {"video": False}, "timing": {"mode": "lockstep"}}  # bit for bit: one tick for all
    host = run_scenario(scenario.from_dict({**base, "firmware": {"board_io": True}}), tmp_path / "host",
                        pictures=False)
    board = run_scenario(scenario.from_dict({**base, "firmware": {"backend": "board"}}), tmp_path / "board",
                         pictures=False)
    assert host["error"] is None and board["error"] is None
    a, b = log_lines(tmp_path / "host"), log_lines(tmp_path / "board")
    assert len(a) > 1000
    first = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), None)
    assert first is None, f"can.log differs from line {first}: host {a[first]!r}, board {b[first]!r}"
    assert len(a) == len(b)
    # the same frames from the same plant: the same walk, to the last digit
    for key in ("steps_per_leg", "mean_swing_duration_s", "mean_stance_duration_s", "body_distance_m",
                "duty_factor", "gait_fractions"):
        assert host[key] == board[key], key


def test_board_io_is_a_different_run_from_the_plain_host(tmp_path):
    """The quantisation is real: the plain host run differs from the board_io run."""
    base = {"duration_s": 1.0, "output": {"video": False}, "timing": {"mode": "lockstep"}}  # bit for bit: one tick for all
    plain = run_scenario(scenario.from_dict(base), tmp_path / "plain", pictures=False)
    io = run_scenario(scenario.from_dict({**base, "firmware": {"board_io": True}}), tmp_path / "io", pictures=False)
    assert plain["error"] is None and io["error"] is None
    assert log_lines(tmp_path / "plain") != log_lines(tmp_path / "io")
