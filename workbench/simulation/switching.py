"""Zigzag reversals at the instant the heading crosses its threshold (IMO MSC.137(76) executes).

The per-sample loop of :mod:`workbench.simulation.stepping` holds the rudder
command over each step, so a reversal decided at the samples is 0–Δt late and
the lateness accumulates over the executes. Instead, when the step from t_k to
t_k+1 carries the heading change through ±ψz, the crossing instant t* is found
on the cubic Hermite interpolant of ψ (ψ and r = ψ' at both samples: error
O(Δt⁴)), and the step is taken again in two parts: the old command from t_k
to t*, the reversed one from t* to t_k+1. Each part is solved exactly like a
step of the loop (Eq. 1 and 3 with the command held, or the rudder ramp at the
rate limit while the gear is rate-limited at the part's start), by matrix
exponentials for its own duration — a few per reversal, none elsewhere.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from workbench.ship import model
from workbench.ship.vessels import NomotoParams
from workbench.simulation.discrete import foh


def crossing_fraction(y0: float, dy0: float, y1: float, dy1: float, h: float, level: float) -> float:
    """First s in (0, 1] where the cubic Hermite interpolant through (y0, y0') and (y1, y1') over a step h
    reaches ``level``, given y0 < level ≤ y1 (bisection; the linear interpolant's root when the cubic has none)."""
    def at(s):
        s2, s3 = s * s, s * s * s
        return ((2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * h * dy0 + (-2 * s3 + 3 * s2) * y1
                + (s3 - s2) * h * dy1 - level)
    if not (at(0.0) < 0.0 <= at(1.0)):
        return min(max((level - y0) / (y1 - y0), 0.0), 1.0)
    lo, hi = 0.0, 1.0
    # The first root: scan a few sub-intervals, then bisect the first that brackets one.
    grid = np.linspace(0.0, 1.0, 9)
    values = [at(s) for s in grid]
    for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:]):
        if fa < 0.0 <= fb:
            lo, hi = float(a), float(b)
            break
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if at(mid) < 0.0:
            lo = mid
        else:
            hi = mid
    return hi


def part_step(p: NomotoParams, x, command: float, forcing: float, duration: float, max_rate: float):
    """[ψ, r, r', δ] after ``duration`` s from ``x`` with the command held and the rudder-equivalent
    ``forcing`` (disturbance and cubic residual) constant: the loop's step for any duration."""
    psi, r, rd, d = (float(v) for v in x)
    if duration <= 0.0:
        return psi, r, rd, d
    rate = (command - d) / p.T_m
    if -max_rate <= rate <= max_rate:
        a, b_cmd, b_bias = model.plant_matrices(p)
        big = np.zeros((6, 6))
        big[:4, :4] = a * duration
        big[:4, 4] = b_cmd * duration
        big[:4, 5] = b_bias * duration
        e = scipy.linalg.expm(big)
        out = e[:4, :4] @ np.array([psi, r, rd, d]) + e[:4, 4] * command + e[:4, 5] * forcing
        return tuple(float(v) for v in out)
    rate = math.copysign(max_rate, rate)
    d1 = d + rate * duration
    if (d1 - command) * (d - command) < 0:  # the ramp reaches the command within the part, as in the loop
        d1 = command
    tt = p.T1 * p.T2
    a3 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, -p.n1 / tt, -(p.T1 + p.T2) / tt]])
    b3 = np.array([[0.0], [0.0], [p.K / tt]])
    disc = foh(a3, b3, duration, extra_zoh=b3 * p.T3)
    x3 = disc.phi @ np.array([psi, r, rd]) + disc.gamma0[:, 0] * (d + forcing) + disc.gamma1[:, 0] * (d1 + forcing)
    return float(x3[0]), float(x3[1]), float(x3[2]), float(d1)


def reversal_step(p: NomotoParams, h: float, start, end, level: float, direction: float, old: float, new: float,
                  forcing: float, max_rate: float):
    """The step from ``start`` that ended at ``end`` with the heading change (ψ − ψ0 + error, shifted so the
    threshold is ``level``) crossing it in ``direction`` (+1 up, −1 down), taken again with the command
    ``old`` until the crossing and ``new`` after it. Returns the state at the step's end and the
    crossing's fraction of the step."""
    y0, y1 = direction * start[0], direction * end[0]
    s = crossing_fraction(y0, direction * start[1], y1, direction * end[1], h, direction * level)
    mid = part_step(p, start, old, forcing, s * h, max_rate)
    return part_step(p, mid, new, forcing, (1.0 - s) * h, max_rate), s
