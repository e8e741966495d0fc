"""The scripts of examples/ (docs/python-api.md) run as a user runs them, and print and draw
what they say they do."""
import re
import subprocess
import sys

import pandas as pd
import pytest
from PIL import Image

from walknet_sim import paths

EXAMPLES = paths.ROOT / "examples"


def run(script, *args, timeout=120):
    r = subprocess.run([sys.executable, str(EXAMPLES / script), *map(str, args)],
                       capture_output=True, text=True, timeout=timeout, cwd=paths.ROOT)
    assert r.returncode == 0, r.stderr
    return r.stdout


def number(text, label):
    m = re.search(rf"{label}: ([-0-9.]+)", text)
    assert m, (label, text)
    return float(m.group(1))


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    out = tmp_path_factory.mktemp("example") / "run"
    return out, run("run_from_dict.py", "--speed", "0.15", "--duration", "6", "--out", out)


def test_run_from_dict_prints_the_gait_measures(walk):
    out, text = walk
    assert (out / "trace.csv").exists() and (out / "summary.json").exists()
    assert not (out / "gait.png").exists()                       # pictures=False
    assert 0.55 < number(text, "mean duty factor") < 0.8
    assert number(text, "mean body speed") == pytest.approx(0.15, rel=0.1)
    assert number(text, "falls") == 0
    assert "gait fractions: tripod" in text
    assert re.search(r"steps per leg: L1:\d+ L2:\d+ L3:\d+ R1:\d+ R2:\d+ R3:\d+", text)


def test_plot_foot_x_reads_the_trace_with_pandas(walk, tmp_path):
    out, _ = walk
    png = tmp_path / "foot.png"
    text = run("plot_foot_x.py", out, "--leg", "L1", "--out", png)
    m = re.search(r"L1 over the whole run: (\d+) ticks, (\d+) lift-offs, foot x from "
                  r"([-0-9.]+) to ([-0-9.]+) mm", text)
    assert m, text
    ticks, lift_offs, lo, hi = int(m[1]), int(m[2]), float(m[3]), float(m[4])
    assert ticks == 600 and 6 <= lift_offs <= 12
    trace = pd.read_csv(out / "trace.csv")
    l1 = trace[trace["leg"] == "L1"]
    assert lo == pytest.approx(1000 * l1["foot_x_m"].min(), abs=0.05)
    assert hi == pytest.approx(1000 * l1["foot_x_m"].max(), abs=0.05)
    img = Image.open(png)
    assert img.size[0] >= 600 and png.stat().st_size > 10_000


def test_speed_sweep_duty_factor_falls_with_speed(tmp_path):
    text = run("speed_sweep.py", "--out", tmp_path, "--workers", "2")
    df = pd.read_parquet(tmp_path / "results.parquet").sort_values("speed_mps")
    assert list(df["speed_mps"]) == [0.05, 0.10, 0.15, 0.20]
    duty = list(df["mean_duty_factor"])
    assert all(a > b for a, b in zip(duty, duty[1:])), duty     # stance shortens with speed
    assert 0.75 < duty[0] < 0.95 and 0.5 < duty[-1] < 0.7
    for v, d in zip(df["speed_mps"], duty):                      # the table the script printed
        assert re.search(rf"{v:.3f}\s+\S+\s+{d:.3f}", text), (v, d, text)
    assert (tmp_path / "duty_factor.png").stat().st_size > 10_000
