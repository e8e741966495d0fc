"""Float reference model of the state network (paper section 2, Figs 2, 3, Table 1).

Four units RS, PS (motor) and PEP, AEP (sensory) form a fully connected recurrent
net: the output vector of one iteration is the input vector of the next (Fig 2b).
The sensory units are not computed by the net: each iteration they take the value
that the sense organs report in that tick, so only the motor units' incoming
weights exist (and are trained). Motor units are piecewise linear: linear inside the
coding range and clamped at its ends (0..1 for 0/1 coding, -0.5..0.5 for +-0.5
coding), so that a sensor held on for many ticks cannot drive them off scale.

This module holds
  * the Delta rule of the paper (train), used by tools/train_state_net.py and by the
    test that checks the firmware's weights (tests/sim/test_training.py);
  * the hand-wired inhibitory net of Fig 2a (never obtained by training, paper);
  * the net itself (StateNet), the integrator plant of Figs 2c/3b and the
    noise-stability experiment of the paper.

Weights are w[receiver][sender] with the unit order RS, PS, PEP, AEP, as in the C
table of firmware/core/state_net.c.
"""

from __future__ import annotations

import functools
import random
from dataclasses import dataclass, field

RS, PS, PEP, AEP = 0, 1, 2, 3
UNITS = ("RS", "PS", "PEP", "AEP")
KINDS = ("excitatory", "inhibitory", "mixed")  # order of wn_state_net_kind_t

# Coding range (off, on) of each net.
CODING = {
    "excitatory": (0.0, 1.0),
    "inhibitory": (0.0, 1.0),
    "mixed": (-0.5, 0.5),
}

# The paper's training set: (input vector, desired output vector) in 0/1 notation,
# unit order RS PS PEP AEP. Two autoassociative and two heteroassociative tasks.
PATTERNS = (
    ((0, 1, 0, 0), (0, 1, 0, 0)),  # power stroke stays power stroke
    ((1, 0, 0, 0), (1, 0, 0, 0)),  # return stroke stays return stroke
    ((1, 0, 0, 1), (0, 1, 0, 0)),  # return stroke + AEP reached -> power stroke
    ((0, 1, 1, 0), (1, 0, 0, 0)),  # power stroke + PEP reached -> return stroke
)

LEARNING_RATE = 0.1
SEED = 1993
MAX_EPOCHS = 3000
ERROR_GOAL = 0.01


def code(bits, coding):
    off, on = coding
    return [on if b else off for b in bits]


@dataclass
class TrainResult:
    coding: tuple
    weights: list            # 4x4, w[receiver][sender]
    start_weights: list
    epochs_to_goal: int | None  # first epoch whose summed squared error < ERROR_GOAL
    residual: float          # summed squared error of the final weights over the 4 patterns
    history: list = field(default_factory=list)  # summed squared error of each epoch


def train(coding=(0.0, 1.0), seed=SEED, lr=LEARNING_RATE, epochs=MAX_EPOCHS,
          train_sensory=False, start_range=1.0):
    """The Delta rule (Widrow-Hoff, as used by Levin 1990 for recurrent nets).

    Per-pattern (online) updates in the fixed order of PATTERNS, w += lr * (t - y) x.
    The error of an epoch is the sum over the four patterns and over the trained
    units of (t - y)^2, measured while presenting them (before each update).
    Only the motor units RS, PS are trained unless train_sensory: the sensory units
    are set by the sense organs, so their incoming weights are never used.
    Start weights: uniform in [-start_range, start_range] from random.Random(seed).
    """
    rng = random.Random(seed)
    trained = [RS, PS, PEP, AEP] if train_sensory else [RS, PS]
    w = [[0.0] * 4 for _ in range(4)]
    for i in trained:
        for j in range(4):
            w[i][j] = rng.uniform(-start_range, start_range)
    start = [row[:] for row in w]
    data = [(code(x, coding), code(t, coding)) for x, t in PATTERNS]
    history = []
    to_goal = None
    for epoch in range(1, epochs + 1):
        err = 0.0
        for x, t in data:
            for i in trained:
                y = sum(w[i][j] * x[j] for j in range(4))
                e = t[i] - y
                err += e * e
                for j in range(4):
                    w[i][j] += lr * e * x[j]
        history.append(err)
        if to_goal is None and err < ERROR_GOAL:
            to_goal = epoch
    residual = 0.0
    for x, t in data:
        for i in trained:
            y = sum(w[i][j] * x[j] for j in range(4))
            residual += (t[i] - y) ** 2
    return TrainResult(coding, w, start, to_goal, residual, history)


# Fig 2a as a recurrent net (Fig 2b): Brown half centre. RS and PS inhibit each
# other (-1) and both get a tonic excitation of +1 (the "on" signal from higher
# centres); AEP reached inhibits RS, PEP reached inhibits PS. No self-excitation,
# so a state is only held by the tonic input and the inhibition of the other unit.
# A sensor switches in two iterations: it turns its unit off (both off, the starred
# intermediate vectors of Fig 2c), then the released other unit comes on.
INHIBITORY_WEIGHTS = [
    [0.0, -1.0, 0.0, -1.0],  # RS <- RS, PS, PEP, AEP
    [-1.0, 0.0, -1.0, 0.0],  # PS
    [0.0, 0.0, 0.0, 0.0],    # PEP: set by the sense organ
    [0.0, 0.0, 0.0, 0.0],    # AEP: set by the sense organ
]
INHIBITORY_BIAS = [1.0, 1.0, 0.0, 0.0]


def trained_weights(kind, seed=SEED):
    """The weight matrix and tonic bias of a net in float, as learned (or hand-wired)."""
    if kind == "inhibitory":
        return [r[:] for r in INHIBITORY_WEIGHTS], INHIBITORY_BIAS[:]
    res = train(CODING[kind], seed=seed)
    w = [r[:] for r in res.weights]
    # Sensory units are set by the sense organs: no incoming weights in the net.
    w[PEP] = [0.0] * 4
    w[AEP] = [0.0] * 4
    return w, [0.0] * 4


@functools.lru_cache(maxsize=None)
def _firmware_weights(kind, seed):
    w, b = trained_weights(kind, seed)
    return tuple(tuple(q16(v) for v in row) for row in w), tuple(q16(v) for v in b)


def firmware_weights(kind, seed=SEED):
    """The Q16 integers that firmware/core/state_net.c must hold: (w[4][4], bias[4]).
    Trained once per (kind, seed) and cached: every StateNet is built from these."""
    w, b = _firmware_weights(kind, seed)
    return [list(row) for row in w], list(b)


def firmware_weights_float(kind, seed=SEED):
    """The firmware's Q16 weights as floats: what the reference net runs with, so
    that C and float differ only by the arithmetic, not by the weights."""
    w, b = firmware_weights(kind, seed)
    return [[v / 65536.0 for v in row] for row in w], [v / 65536.0 for v in b]


def q16(v):
    """Round to Q16 as the C table does (nearest, ties away from zero)."""
    s = v * 65536.0
    return int(s + 0.5) if s >= 0 else -int(-s + 0.5)


class StateNet:
    """The net of one leg; mirrors firmware/core/state_net.c in floating point."""

    def __init__(self, kind="excitatory", start_in_return_stroke=False, weights=None):
        self.kind = kind
        self.off, self.on = CODING[kind]
        self.w, self.bias = weights if weights is not None else firmware_weights_float(kind)
        if start_in_return_stroke:
            self.act = [self.on, self.off, self.off, self.off]
        else:
            self.act = [self.off, self.on, self.off, self.off]

    def step(self, pep_reached, aep_reached, ext=(0.0, 0.0), noise=None):
        """One iteration. ext: external input to RS, PS (e.g. a switch-on impulse).
        noise: optional 4 values added to the feedback lines (the input vector)."""
        x = self.act[:]
        x[PEP] = self.on if pep_reached else self.off
        x[AEP] = self.on if aep_reached else self.off
        if noise is not None:
            x = [a + n for a, n in zip(x, noise)]
        out = []
        for i in (RS, PS):
            s = self.bias[i] + ext[i] + sum(self.w[i][j] * x[j] for j in range(4))
            out.append(min(self.on, max(self.off, s)))
        self.act = [out[0], out[1],
                    self.on if pep_reached else self.off,
                    self.on if aep_reached else self.off]
        return self.act

    def rs01(self):
        return (self.act[RS] - self.off) / (self.on - self.off)

    def ps01(self):
        return (self.act[PS] - self.off) / (self.on - self.off)

    def in_return_stroke(self):
        # RS wins over PS; a tie (both off) counts as power stroke, the safe state
        # for a leg on the ground.
        return self.act[RS] > self.act[PS]


class IntegratorPlant:
    """The mechanical periphery of Figs 2a/2c/3b: leg position integrates RS - PS
    (mapped to 0..1) each tick; PEP is reached at pos <= 0, AEP at pos >= length."""

    def __init__(self, length=10.0, pos=None):
        self.length = length
        self.pos = length if pos is None else pos

    def sensors(self):
        eps = 1e-9  # the position is a sum of ticks: do not let rounding skip a threshold
        return self.pos <= eps, self.pos >= self.length - eps

    def move(self, net):
        self.pos += net.rs01() - net.ps01()


def run_oscillator(kind, ticks, length=10.0, noise_amp=0.0, seed=0, weights=None):
    """Drive a net with the integrator plant. Returns (swing flags, positions)."""
    rng = random.Random(seed)
    net = StateNet(kind, weights=weights)
    plant = IntegratorPlant(length)
    swing, pos = [], []
    for _ in range(ticks):
        pep, aep = plant.sensors()
        noise = None
        if noise_amp > 0.0:
            noise = [rng.uniform(-noise_amp, noise_amp) for _ in range(4)]
        net.step(pep, aep, noise=noise)
        plant.move(net)
        swing.append(net.in_return_stroke())
        pos.append(plant.pos)
    return swing, pos


def step_times(pos, length):
    """Ticks at which a step completes: the leg reaches the AEP after the PEP."""
    times, last = [], None
    for k, p in enumerate(pos):
        if p <= 1e-9 and last != "pep":
            last = "pep"
        elif p >= length - 1e-9 and last == "pep":
            last = "aep"
            times.append(k)
    return times


def count_steps(pos, length):
    return len(step_times(pos, length))


def stalls(pos, length, max_gap):
    """True when the leg goes max_gap ticks without completing a step (the
    oscillation has vanished: the leg got stuck or dithers without reaching AEP/PEP)."""
    times = [0] + step_times(pos, length) + [len(pos)]
    return max(b - a for a, b in zip(times, times[1:])) > max_gap


def noise_threshold(kind, amps, ticks=2000, length=10.0, seeds=10, gap_periods=4.0,
                    weights=None):
    """The paper's noise test: uniform noise in [-a, a] added to all four feedback
    lines (the input vector of each iteration; the plant moves with the clean
    outputs). A run counts as disrupted when the leg goes more than gap_periods
    noise-free step periods without completing a step. The threshold is the smallest
    amplitude at which at least half of the seeded runs are disrupted.
    Returns (threshold or None, [(a, share disrupted, mean steps)], noise-free period)."""
    _, pos0 = run_oscillator(kind, ticks, length, weights=weights)
    t0 = step_times(pos0, length)
    period = (t0[-1] - t0[0]) / (len(t0) - 1)
    curve = []
    threshold = None
    for a in amps:
        runs = [run_oscillator(kind, ticks, length, a, s, weights)[1] for s in range(seeds)]
        broken = sum(stalls(p, length, gap_periods * period) for p in runs) / seeds
        curve.append((a, broken, sum(count_steps(p, length) for p in runs) / seeds))
        if threshold is None and broken >= 0.5:
            threshold = a
    return threshold, curve, period
