"""Float reference model of the filter units (firmware/core/filters.c).

Low-pass (section 2: smooths the state output before it becomes the velocity
reference, and the building block of the band-pass):
    y <- y + (x - y) * k,   k = min(1, dt / tau)
i.e. the forward-Euler form of tau dy/dt = x - y. A first-order filter is two linear
units: a difference unit d = input - state and a recurrent unit state <- state + k d.
The low-pass output is the recurrent unit, the high-pass output is the difference unit.

Band-pass of Fig 6 (coordination mechanism 2): low-pass (tau_low = 1/x_L), low-pass
(tau_low), high-pass (tau_high = 1/x_H) in cascade within one tick; six linear units:
    unit 0  d1 = x  - y1         difference unit of low-pass 1
    unit 1  y1 <- y1 + k_L d1    recurrent unit of low-pass 1
    unit 2  d2 = y1 - y2         difference unit of low-pass 2
    unit 3  y2 <- y2 + k_L d2    recurrent unit of low-pass 2
    unit 4  s  <- s + k_H h      recurrent unit of the high-pass (its own low-pass)
    unit 5  h  = y2 - s          difference unit = high-pass = band-pass output
Time constants and dt in ms.
"""

from __future__ import annotations

import math


def gain(tau_ms, dt_ms):
    """k = dt / tau, at most 1 (a time constant shorter than a tick follows at once)."""
    if tau_ms <= 0 or dt_ms >= tau_ms:
        return 1.0
    return dt_ms / tau_ms


class LowPass:
    def __init__(self, y0=0.0):
        self.y = y0

    def step(self, x, tau_ms, dt_ms):
        self.y += (x - self.y) * gain(tau_ms, dt_ms)
        return self.y


class BandPass:
    def __init__(self):
        self.unit = [0.0] * 6

    def step(self, x, tau_low_ms, tau_high_ms, dt_ms):
        u = self.unit
        kl, kh = gain(tau_low_ms, dt_ms), gain(tau_high_ms, dt_ms)
        u[0] = x - u[1]
        u[1] += kl * u[0]
        u[2] = u[1] - u[3]
        u[3] += kl * u[2]
        u[5] = u[3] - u[4]
        u[4] += kh * u[5]
        return u[5]


def touchdown_signal(ticks, dt_ms, step_length, speed, touchdown_tick=0):
    """The input of rule 2 for one stance: GC * (foot_x - pep_default). Zero before
    touchdown (swing: GC = 0); at touchdown the foot is at the AEP, step_length in
    front of the PEP; then it moves back at `speed` (m/s) until it reaches the PEP."""
    out = []
    for k in range(ticks):
        if k < touchdown_tick:
            out.append(0.0)
        else:
            t_s = (k - touchdown_tick) * dt_ms / 1000.0
            out.append(max(0.0, step_length - speed * t_s))
    return out


def run_bandpass(xs, tau_low_ms, tau_high_ms, dt_ms):
    f = BandPass()
    return [f.step(x, tau_low_ms, tau_high_ms, dt_ms) for x in xs]


def peak(ys):
    """(index, value) of the largest output."""
    i = max(range(len(ys)), key=lambda k: ys[k])
    return i, ys[i]


def continuous_step_peak_ms(tau_low_ms, tau_high_ms):
    """Peak time of the continuous band-pass H(s) = tH s / (1 + tH s) / (1 + tL s)^2
    for a unit step, found numerically (for comparison with the discrete filter)."""
    tl, th = tau_low_ms, tau_high_ms

    def resp(t):
        # Step response by partial fractions: G(s) = tH / ((1 + tH s)(1 + tL s)^2).
        a = 1.0 / th
        b = 1.0 / tl
        # g(t) = impulse response of tH * a * b^2 / ((s + a)(s + b)^2)
        c = th * a * b * b
        if abs(a - b) < 1e-12:
            return c * t * t / 2.0 * math.exp(-b * t)
        A = 1.0 / (b - a) ** 2
        B = -1.0 / (b - a) ** 2
        C = 1.0 / (a - b)
        return c * (A * math.exp(-a * t) + B * math.exp(-b * t) + C * t * math.exp(-b * t))

    best_t, best = 0.0, -1.0
    t = 0.0
    while t < 10.0 * (tl + th):
        v = resp(t)
        if v > best:
            best, best_t = v, t
        t += 0.05
    return best_t, best
