"""The paper's controller on one switch: [controller] preset = "paper" (wn_config_paper) and
`--controller paper`, checked from the outside: the preset reaches every leg, it changes the
walk, and it differs from the defaults in the additions of docs/firmware.md section 3 alone
(the paper's preset with each addition set back to its default walks byte for byte as the
defaults do)."""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from walknet_sim import cli, controller, scenario
from walknet_sim.firmware import LEGS, Firmware
from walknet_sim.simulation import run_scenario

BASE = {"duration_s": 3.0, "speed_mps": 0.15, "output": {"video": False},
        "timing": {"mode": "lockstep"}, "start": {"mode": "random", "seed": 3}}

# The switches of the additions (config.h); the paper preset sets each to its "off" value.
ADDITIONS = ("movement.hurry_max", "movement.max_lead", "movement.min_swing_ms",
             "movement.blocked_swing_ms", "movement.blocked_back", "movement.held_gives_way",
             "movement.ground_missed_ends", "movement.touchdown_needs_lift",
             "movement.anchor_until_lift", "coordination.r1_rostral", "coordination.r1_contra",
             "coordination.r1_yield", "coordination.r3_contra_min", "coordination.r2_ipsi")


def test_the_preset_differs_from_the_defaults_in_the_additions_alone():
    fw = Firmware()
    for leg in LEGS:
        d, p = controller.flatten(fw.config(leg)), controller.flatten(fw.config(leg, "paper"))
        differ = {k for k in d if d[k] != p[k]}
        # r2_ipsi differs at the front legs only (1.5 there, 1.0 everywhere in the paper preset)
        want = set(ADDITIONS) - ({"coordination.r2_ipsi"} if leg[1] != "1" else set())
        assert differ == want, leg


def test_paper_plus_every_addition_walks_as_the_defaults(tmp_path: Path):
    fw = Firmware()
    table: dict = {"preset": "paper"}
    for leg in LEGS:
        d = controller.flatten(fw.config(leg))
        leg_table = table.setdefault(leg, {})
        for key in ADDITIONS:
            group, name = key.split(".")
            leg_table.setdefault(group, {})[name] = d[key]
    runs = {}
    for name, ctl in (("defaults", {}), ("paper+additions", table), ("paper", {"preset": "paper"})):
        out = tmp_path / name
        run_scenario(scenario.from_dict(dict(BASE, controller=ctl)), out, pictures=False)
        runs[name] = (out / "can.log").read_bytes()
    assert runs["paper+additions"] == runs["defaults"]
    assert runs["paper"] != runs["defaults"]  # the additions act in this walk


def test_a_field_over_the_preset_and_a_bad_preset():
    fw = Firmware()
    cfgs = controller.configs(fw, {"preset": "paper", "coordination": {"r1_contra": -0.02}})
    assert all(cfgs[leg].coordination.r1_contra == -1311 for leg in LEGS)   # the field, Q16
    assert all(cfgs[leg].coordination.r1_yield == 0 for leg in LEGS)        # the preset
    assert controller.configs(fw, {"preset": "defaults"}) is None           # the firmware's own
    with pytest.raises(scenario.ScenarioError, match=r"^scenario key 'controller\.preset': one of defaults, paper"):
        scenario.from_dict({"controller": {"preset": "Paper"}})
    # a range error names the bound from the preset's value
    with pytest.raises(scenario.ScenarioError, match=r"controller\.coordination\.r1_yield.*at most 10$"):
        controller.configs(fw, {"preset": "paper", "coordination": {"r1_yield": 11}})


def test_cli_controller_flag_sets_the_preset(tmp_path: Path, capsys):
    out = tmp_path / "run"
    assert cli.main(["run", "--controller", "paper", "--duration", "1", "--no-pictures", "--no-progress",
                     "--out", str(out)]) == 0
    assert json.loads((out / "scenario.json").read_text())["controller"] == {"preset": "paper"}
    f = tmp_path / "s.toml"
    f.write_text('[controller.coordination]\nr2_contra = 0.3\n')
    sc = cli._scenario_from_args(cli._parser().parse_args(
        ["run", "--scenario", str(f), "--controller", "paper"]))
    assert sc.controller == {"preset": "paper", "coordination": {"r2_contra": 0.3}}
