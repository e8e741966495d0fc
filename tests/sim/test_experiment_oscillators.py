"""Experiment 1 (tools/experiments/oscillators.py): the paper's state-net analysis.

Asserts the properties the experiment's conclusions rest on, on small runs: the Delta rule
reaches the paper's goal where it can and cannot where the patterns forbid it, Table 1 as
printed does not oscillate, a change of coding is an affine change of variables (it cannot
move a noise threshold), threshold units cannot be disrupted below the worst-case bound
derived from the weights (0.25 for the inhibitory net: the paper's value), and under that
reading the inhibitory net lands on the paper's value while the excitatory net is the least,
not the most, robust. Numbers compared are the paper's or derived from the weights, never
taken from a run of ours."""
from __future__ import annotations

import importlib.util
import json
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from walknet_sim.reference import state_net as sn

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location("oscillators", ROOT / "tools" / "experiments" / "oscillators.py")
osc = importlib.util.module_from_spec(_spec)
sys.modules["oscillators"] = osc  # dataclasses look their module up by name
_spec.loader.exec_module(osc)

BASE = osc.Reading()
THRESHOLD = replace(BASE, act="threshold")


@pytest.mark.parametrize("kind", ["excitatory", "mixed"])
def test_motor_units_train_below_the_goal_and_batch_error_is_monotone(kind):
    coding = sn.CODING[kind]
    x, _ = osc.patterns(coding)
    # batch gradient descent on a quadratic falls monotonically when lr * lambda_max < 2
    assert sn.LEARNING_RATE * np.linalg.eigvalsh(x.T @ x).max() < 2.0
    for seed in range(4):
        hist, _ = osc.train_batch(coding, seed, 300)
        assert np.all(np.diff(hist) <= 1e-12), "batch Delta rule error must not rise"
        assert osc.epochs_to(hist) is not None
        per = sn.train(coding, seed=seed, epochs=300).history
        assert osc.epochs_to(per) is not None and per[-1] < per[0]


def test_mixed_net_with_sensory_units_cannot_reach_the_goal():
    # The two heteroassociative inputs are negatives of each other in +-0.5 coding but
    # want the same sensory outputs (-0.5, -0.5): the least-squares floor is 4 * 0.25 = 1.
    hist, _ = osc.train_batch(sn.CODING["mixed"], 0, 400, train_sensory=True)
    assert hist[-1] >= 1.0 - 1e-9 and osc.epochs_to(hist) is None
    # with 0/1 coding the same training solves everything
    hist, _ = osc.train_batch(sn.CODING["excitatory"], 0, 400, train_sensory=True)
    assert osc.epochs_to(hist) is not None


def test_table1_as_printed_neither_fits_the_patterns_nor_oscillates():
    assert osc.pattern_sse(osc.TABLE1, sn.CODING["mixed"]) > osc.PAPER_MIXED_ERROR
    amps = [0.0]
    for act in ("clip", "threshold", "linear"):
        r = replace(BASE, act=act, ticks=300)
        printed, learned = osc.noise_tests(["mixed", "mixed"], r, amps, 1, 1,
                                           readings=[replace(r, table1=True), r])
        assert not printed["oscillates"], act
        assert learned["oscillates"] or act == "linear"


@pytest.mark.parametrize("reading", [BASE, THRESHOLD], ids=["clip", "threshold"])
def test_recoding_is_an_affine_change_that_leaves_the_noise_test_unchanged(reading):
    amps = np.array([0.0, 0.05, 0.15, 0.3])
    r = replace(reading, ticks=300)
    for kind in osc.KINDS:
        a = osc.simulate([osc.net(kind, r)], r, amps, 6, seed=3)
        b = osc.simulate([osc.net(kind, replace(r, coding="recoded"))], r, amps, 6, seed=3)
        assert osc.net(kind, r)[2] != osc.net(kind, replace(r, coding="recoded"))[2]
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=f"{kind} {key}")


def test_threshold_units_are_never_disrupted_below_the_worst_case_bound():
    bounds = {k: osc.worst_case_bound(k, THRESHOLD) for k in osc.KINDS}
    # Brown half centre: margin 0.5 over two noisy lines of weight 1 -> exactly the paper's 0.25
    assert bounds["inhibitory"] == pytest.approx(osc.PAPER_NOISE["inhibitory"], abs=1e-12)
    r = replace(THRESHOLD, criterion="sequence", ticks=600)
    for kind, bound in bounds.items():
        sim = osc.simulate([osc.net(kind, r)], r, [0.0, 0.999 * bound], 20, seed=1)
        assert not sim["wrong"].any(), kind
        assert sim["steps"][0, 0, 0] >= 20, kind      # and it oscillates meanwhile


def test_threshold_reading_reproduces_the_inhibitory_value_but_not_the_order():
    amps = np.round(np.arange(0.0, 0.6001, 0.02), 6)
    res = dict(zip(osc.KINDS, osc.noise_tests(list(osc.KINDS), replace(THRESHOLD, ticks=600), amps, 3, 6)))
    inh = res["inhibitory"]["summary"]
    assert inh["n_none"] == 0
    bound = osc.worst_case_bound("inhibitory", THRESHOLD)
    assert bound <= inh["min"] and inh["max"] <= osc.PAPER_NOISE["inhibitory"] + 0.06
    # the excitatory net (self-excitation 1 holds a wrong state) is less robust than the
    # inhibitory one, the reverse of the paper; the mixed net is more robust than both
    assert res["excitatory"]["summary"]["max"] < inh["min"]
    assert res["mixed"]["summary"]["min"] > inh["max"]
    # today's tool reading (clipped linear units) is far below the paper for every net
    base = dict(zip(osc.KINDS, osc.noise_tests(list(osc.KINDS), replace(BASE, ticks=600), amps, 3, 6)))
    for kind in osc.KINDS:
        assert base[kind]["summary"]["max"] < osc.PAPER_NOISE[kind] / 2, kind


def test_quick_run_writes_the_outputs(tmp_path):
    res = osc.run(tmp_path, quick=True)
    for name in ("results.json", "table.md", "training.png", "noise.png"):
        assert (tmp_path / name).stat().st_size > 500, name
    saved = json.loads((tmp_path / "results.json").read_text())
    assert saved["noise"]["paper"] == osc.PAPER_NOISE
    readings = [r["reading"] for r in saved["noise"]["rows"]]
    assert len(readings) == len(set(readings)) == len(osc.variants()[1])
    assert saved["noise"]["closest"] in readings
    table = (tmp_path / "table.md").read_text()
    assert "**0.25**" in table and "180" in table and "4.2" in table
    assert res["training"]["readings"][0]["excitatory"]["share_reaching_goal"] == 1.0


def test_self_excitation_holds_a_wrong_state_and_cross_inhibition_ends_it():
    # The mechanism behind the excitatory net's low threshold: with threshold units, a flip
    # leaves both motor units on (or off), the leg stops, and self-excitation keeps it so.
    r = replace(THRESHOLD, ticks=400)
    clean = {k: osc.stalled_share(k, r, 0.0, 4) for k in osc.KINDS}
    assert clean["excitatory"] == 0.0 and clean["mixed"] == 0.0 and clean["inhibitory"] > 0.0
    noisy = {k: osc.stalled_share(k, r, osc.TRAP_AMP, 30) for k in osc.KINDS}
    assert noisy["excitatory"] > 5 * noisy["mixed"]
    assert noisy["excitatory"] > 2 * clean["inhibitory"]   # the half centre's own both-off iteration


def test_rectified_reading_orders_the_nets_by_running_the_excitatory_net_off_its_code():
    # The family of readings --factorial finds in the paper's order (rectified units, late
    # fed-back sensory units, the leg stopping at its end points) gets it because the
    # excitatory net's unbounded self-excitation integrates a held sensor: noise-free it
    # already steps much faster than the inhibitory net, unlike the paper's "nearly the same".
    rect = replace(BASE, act="rect", sensors="fed", leg_stops=True, ticks=300)
    clip = replace(rect, act="clip")
    p_rect = {k: r["period"] for k, r in zip(osc.KINDS, osc.noise_tests(list(osc.KINDS), rect, [0.0], 1, 1))}
    p_clip = {k: r["period"] for k, r in zip(osc.KINDS, osc.noise_tests(list(osc.KINDS), clip, [0.0], 1, 1))}
    assert p_rect["excitatory"] < 0.75 * p_rect["inhibitory"]
    assert p_clip["excitatory"] > 0.75 * p_clip["inhibitory"]   # within the code: nearly the same
