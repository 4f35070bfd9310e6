"""The limited gear taken run by run (workbench.identification.heading.gear_limits.limited_lag) against
the rule taken step by step.

Truths: the per-sample recursion the simulator's stepping follows (kept here, :func:`_stepwise`) on
commands that enter and leave the rate and angle limits often — a hard-over zigzag with changes
between samples, a continuous command through both limits, noisy random levels — to 1e-9 rad; and the
analytic rate-limited ramp δ(t) = δ0 + δ'_max·t of a step command far beyond the lag's band.
"""

import math

import numpy as np
import pytest

from workbench.identification.heading.gear_limits import GearLimits, _part, limited_lag

T_M, H = 2.5, 0.05


def _stepwise(cmd, T_m, h, hold, limits, start, switches=None):
    """δ step by step: ramp at the rate limit beyond the lag's band, else the exact lag step."""
    c = np.clip(np.asarray(cmd, dtype=float), -limits.max_angle, limits.max_angle)
    clipped = c != np.asarray(cmd, dtype=float)
    rate, a = limits.max_rate, math.exp(-h / T_m)
    beta = 1.0 - T_m * (1.0 - a) / h
    switches = switches or {}
    out, d = np.empty(c.size), float(start)
    for k in range(c.size):
        out[k] = d
        if k + 1 == c.size:
            break
        ck = c[k]
        if k + 1 in switches:
            s = switches[k + 1]
            d = _part(_part(d, ck, s * h, T_m, rate), c[k + 1], (1.0 - s) * h, T_m, rate)
        elif not -rate <= (ck - d) / T_m <= rate:
            d1 = d + (rate if ck > d else -rate) * h
            d = ck if (d1 - ck) * (d - ck) < 0 else d1
        elif hold == "foh" and not clipped[k]:
            d_new = a * d + beta * c[k + 1] + (1.0 - a - beta) * ck
            d = d_new if not clipped[k + 1] and abs(c[k + 1] - d_new) <= rate * T_m else ck + (d - ck) * a
        else:
            d = ck + (d - ck) * a
    return out


def _zigzag_command(n, rng):
    """±35° held, switching every 200–600 samples, each switch at a fraction of its step."""
    cmd, switches, k, sign = np.empty(n), {}, 0, 1.0
    while k < n:
        run = int(rng.integers(200, 600))
        cmd[k:k + run] = sign * math.radians(35.0)
        if k > 0:
            switches[k] = float(rng.uniform())
        k, sign = k + run, -sign
    return cmd, switches


LIMITS = GearLimits(math.radians(30.0), math.radians(4.0))


@pytest.mark.parametrize("case", ["zigzag", "continuous", "noisy-foh", "noisy-zoh"])
def test_runs_equal_the_step_by_step_rule(case):
    rng = np.random.default_rng(7)
    n = 6000
    t = np.arange(n) * H
    switches, hold = None, "foh"
    if case == "zigzag":
        cmd, switches = _zigzag_command(n, rng)
        hold = "zoh"
    elif case == "continuous":  # through the angle limit, in and out of the rate limit
        cmd = math.radians(40.0) * np.sin(2 * math.pi * t / 30.0) + math.radians(8.0) * np.sin(2 * math.pi * t / 4.0)
    else:
        # random levels up to ±45° held 1–5 s, with sensor noise on top (changes at every sample)
        levels = rng.uniform(-45.0, 45.0, n // 20)[np.cumsum(rng.integers(0, 2, n) * (rng.uniform(size=n) < 0.05))]
        cmd = np.radians(levels[:n] + rng.normal(0.0, 0.3, n))
        hold = "foh" if case == "noisy-foh" else "zoh"
    expected = _stepwise(cmd, T_M, H, hold, LIMITS, 0.01, switches)
    got = limited_lag(cmd, T_M, H, hold, LIMITS, 0.01, switches)
    limited = np.abs(np.diff(expected)) >= LIMITS.max_rate * H * (1 - 1e-9)
    assert limited.mean() > 0.02  # the case does exercise the rate limit
    np.testing.assert_allclose(got, expected, rtol=0.0, atol=1e-9)


def test_a_step_far_beyond_the_band_is_the_analytic_ramp_then_the_lag():
    step = math.radians(20.0)
    n = 2000
    cmd = np.full(n, step)
    got = limited_lag(cmd, T_M, H, "zoh", LIMITS, 0.0)
    t = np.arange(n) * H
    # the ramp lasts until the gap to the command is within T_m·δ'_max (at a step's start)
    k_end = int(math.ceil((step - T_M * LIMITS.max_rate) / (LIMITS.max_rate * H)))
    np.testing.assert_allclose(got[:k_end + 1], LIMITS.max_rate * t[:k_end + 1], rtol=0.0, atol=1e-12)
    # then the exact lag from where the ramp ended
    lag = step + (got[k_end] - step) * np.exp(-(t[k_end:] - t[k_end]) / T_M)
    np.testing.assert_allclose(got[k_end:], lag, rtol=0.0, atol=1e-12)
