"""The state net's weights in the firmware are the ones the Delta rule learns.

Retrains (seeded, a fraction of a second) with the paper's set-up and checks that the
Q16 tables in firmware/core/state_net.c equal the learned weights after Q16 rounding;
also checks the training itself against what the paper reports where it can."""

import re
from pathlib import Path

import pytest

from walknet_sim.reference import state_net as sn

ROOT = Path(__file__).resolve().parents[2]
STATE_NET_C = ROOT / "firmware" / "core" / "state_net.c"


def c_tables():
    """Parse `static const wn_q16_t W_<KIND>[..][..] = {...};` and BIAS_<KIND> from the C file."""
    text = STATE_NET_C.read_text()
    tables = {}
    for m in re.finditer(r"static const wn_q16_t (W|BIAS)_([A-Z]+)\[[^=]*=\s*\{(.*?)\};", text, re.S):
        body = re.sub(r"/\*.*?\*/", "", m.group(3), flags=re.S)
        nums = [int(v) for v in re.findall(r"-?\d+", body)]
        tables[(m.group(1), m.group(2).lower())] = nums
    return tables


@pytest.mark.parametrize("kind", sn.KINDS)
def test_firmware_weights_are_the_learned_ones(kind):
    w, b = sn.firmware_weights(kind)  # retrains for the trained kinds
    tables = c_tables()
    assert tables[("W", kind)] == [v for row in w for v in row], f"{kind}: rerun --emit-c"
    assert tables[("BIAS", kind)] == b


def test_excitatory_training_gives_fig3a():
    res = sn.train(sn.CODING["excitatory"])
    w = res.weights
    # Fig 3a: self-excitation 1, AEP -1 to RS and +1 to PS, PEP the opposite, no RS<->PS.
    expected = [[1, 0, 1, -1], [0, 1, -1, 1]]
    for i in (0, 1):
        for j in range(4):
            assert w[i][j] == pytest.approx(expected[i][j], abs=1e-9)
    assert res.epochs_to_goal is not None and res.epochs_to_goal < 500
    assert res.residual < 1e-12
    # the error falls (the Delta rule converges) rather than being zero from the start
    assert res.history[0] > 1.0 and res.history[-1] < res.history[0]


def test_mixed_training_solves_motor_patterns_but_not_sensory():
    res = sn.train(sn.CODING["mixed"])
    assert res.residual < 1e-12  # the motor units' four patterns have an exact solution
    w = res.weights
    # The sensory weights are forced: +-1; the RS/PS weights are exact only up to a
    # direction that the patterns never excite (w_self - w_cross = 1).
    assert w[sn.RS][sn.PEP] == pytest.approx(1.0) and w[sn.RS][sn.AEP] == pytest.approx(-1.0)
    assert w[sn.RS][sn.RS] - w[sn.RS][sn.PS] == pytest.approx(1.0)
    assert w[sn.PS][sn.PS] - w[sn.PS][sn.RS] == pytest.approx(1.0)
    # Training the sensory units too cannot succeed with +-0.5 coding: the two
    # heteroassociative inputs are negatives of each other but want the same output.
    full = sn.train(sn.CODING["mixed"], train_sensory=True)
    assert full.epochs_to_goal is None
    assert full.residual == pytest.approx(1.0, abs=0.05)


def test_training_is_seeded_and_start_dependent():
    a = sn.train(sn.CODING["mixed"], seed=1)
    b = sn.train(sn.CODING["mixed"], seed=1)
    c = sn.train(sn.CODING["mixed"], seed=2)
    assert a.weights == b.weights
    assert a.weights != c.weights


@pytest.mark.parametrize("kind", sn.KINDS)
def test_reference_net_oscillates(kind):
    _, pos = sn.run_oscillator(kind, 300)
    assert sn.count_steps(pos, 10.0) >= 12
