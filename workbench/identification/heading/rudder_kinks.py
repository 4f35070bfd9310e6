"""Kinks of a measured rudder: where its rate jumps within a sample step, and the samples that say so.

A zigzag or step command changes part-way through a sample step; the gear's rudder then has a
corner there (its rate δ' jumps by J, from the lag's or the rate limit's slope before the change to
the one after it). Between samples the plant model assumes a first-order hold with smooth
curvature (:func:`~workbench.identification.models.response.hold_corrected`), which misses the
area J·h²·s(1−s)/2 of each corner: an O(Δt²) heading error at every change, seen in T2 and T3.

On an exact rudder channel the corners are read from the samples themselves. A corner at the
fraction s of the step j−1 → j leaves the second differences Δ²δ_{j−1} = J·h·(1−s) and
Δ²δ_j = J·h·s on top of the smooth h²·δ'' (the samples on either side lie on the straight line of
their own side), so J = (Δ²δ_{j−1} + Δ²δ_j)/h and s = Δ²δ_j/(Δ²δ_{j−1} + Δ²δ_j), the smooth part
taken from the second differences two samples further out. The kinks are then folded into the
samples by :func:`~workbench.identification.heading.gear_limits.kink_corrected`, as on the
command path.

The same corners look like spikes to a running-median outlier filter (the median of five samples
around a corner cuts it off): :func:`rudder_spikes` keeps a flagged sample that lies on the
straight line through its two neighbours on one side.
"""

from __future__ import annotations

import numpy as np

from workbench.identification.heading.gear_limits import kink_corrected
from workbench.identification.quality.noise import hampel_with_sigma

#: Rudder noise below this share of the rudder's spread counts as none (a real indicator's noise
#: is 1e-3 of it or more; a simulated or 12-digit log's, 1e-10 or less).
EXACT_RUDDER = 1e-6
#: A step holds a corner when its excess exceeds this many times the third differences beside it ...
KINK_RATIO = 20.0
#: ... and this share of the rudder's largest |δ| (the samples' rounding), and this many rudder-noise σ.
KINK_FLOOR, KINK_NOISE = 1e-8, 20.0
#: A flagged sample is a corner, not a spike, when it lies this close to one side's straight line (as a
#: share of its distance from the running median), and that distance is this many noise σ or more.
ON_LINE_SHARE, CLEAR_OF_NOISE = 0.1, 100.0


def rudder_spikes(delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(cleaned copy, mask of replaced samples): :func:`~workbench.identification.quality.noise.hampel`,
    less the samples at a corner of the rudder (each lies on its left or its right neighbours' line)."""
    delta = np.asarray(delta, dtype=float)
    # the running median's window and mirroring are hampel's defaults, so its σ is the one wanted below
    cleaned, bad, sigma = hampel_with_sigma(delta)
    n = delta.size
    k = np.flatnonzero(bad)
    if k.size and n >= 3:
        med_dev = np.abs(delta[k] - cleaned[k])
        # an end sample has one side only (the running median mirrors it into a corner)
        lo, hi = np.clip(k - 1, 1, n - 1), np.clip(k + 1, 0, n - 2)
        left = np.where(k >= 2, np.abs(delta[k] - (2.0 * delta[lo] - delta[lo - 1])), np.inf)
        right = np.where(k <= n - 3, np.abs(delta[k] - (2.0 * delta[hi] - delta[hi + 1])), np.inf)
        # only where the corner stands far above the noise: a spike on a noisy rudder stays a spike
        clear = med_dev >= CLEAR_OF_NOISE * sigma
        bad[k[(np.minimum(left, right) <= ON_LINE_SHARE * med_dev) & clear]] = False
    out = delta.copy()
    out[bad] = cleaned[bad]
    return out, bad


def measured_kinks(delta: np.ndarray, h: float, sigma: float = 0.0) -> dict:
    """{j: (s, J)}: the corners of the rudder samples ``delta`` inside steps j−1 → j (module docstring),
    in the form :func:`~workbench.identification.heading.gear_limits.kink_corrected` takes; none where
    the rudder noise ``sigma`` (rad) would hide them.

    The step's excess E = Δ²δ_{j−1} + Δ²δ_j − Δ²δ_{j−2} − Δ²δ_{j+1} is J·h up to O(h³) (the outer
    two lie wholly on one side of the corner), while away from corners the second differences
    change by O(h³) a sample; of neighbouring steps that pass, the one with the largest |E| holds
    the corner (its neighbours' excess is J·h·|1 − 2s|).
    """
    delta = np.asarray(delta, dtype=float)
    n = delta.size
    if n < 12:
        return {}
    d2 = np.zeros(n)
    d2[1:-1] = delta[2:] - 2.0 * delta[1:-1] + delta[:-2]
    k = np.arange(4, n - 6)  # the step k → k+1: d2 from k−2 to k+3 and the cubics' samples inside
    excess = d2[k] + d2[k + 1] - d2[k - 1] - d2[k + 2]
    smooth = np.abs(d2[k - 1] - d2[k - 2]) + np.abs(d2[k + 3] - d2[k + 2])
    floor = max(KINK_FLOOR * float(np.max(np.abs(delta))), KINK_NOISE * sigma)
    passed = np.flatnonzero(np.abs(excess) > KINK_RATIO * smooth + floor)
    kinks: dict = {}
    if passed.size == 0:
        return kinks
    runs = np.split(passed, np.flatnonzero(np.diff(passed) > 2) + 1)
    for run in runs:
        i = run[np.argmax(np.abs(excess[run]))]
        a = int(k[i])
        s, J = _corner(delta[a - 3:a + 5], h)
        # a corner near a sample may have the larger excess on the step beside its own
        side = 1 if s > 1.0 - 1e-6 else -1 if s < 1e-6 else 0
        if side and 4 <= a + side <= n - 7 and a + side + 1 not in kinks:
            s_side, J_side = _corner(delta[a + side - 3:a + side + 5], h)
            if 0.0 < s_side < 1.0:
                a, s, J = a + side, s_side, J_side
        kinks[a + 1] = (s, J)
    return kinks


def _corner(x: np.ndarray, h: float) -> tuple[float, float]:
    """(s, J) of the corner between x[3] and x[4]: where the cubic through x[0:4] meets the one through
    x[4:8] (each side smooth, so each is good to O(h⁴) over the step), and the jump of their slopes there."""
    left = np.polyfit([-3.0, -2.0, -1.0, 0.0], x[:4], 3)
    right = np.polyfit([1.0, 2.0, 3.0, 4.0], x[4:], 3)
    gap = np.polysub(left, right)
    slope = np.polyder(gap)
    v = 0.5
    for _ in range(4):  # Newton on the cubic, from mid-step
        g = float(np.polyval(slope, v))
        if g == 0.0:
            break
        v = float(np.clip(v - np.polyval(gap, v) / g, -0.5, 1.5))
    v = float(np.clip(v, 0.0, 1.0))
    return v, float(-np.polyval(slope, v) / h)


def kink_folded(delta: np.ndarray, h: float, sigma: float = 0.0) -> tuple[np.ndarray, int]:
    """(the measured rudder with its corners folded in for the first-order hold, how many corners)."""
    kinks = measured_kinks(delta, h, sigma)
    if not kinks:
        return np.asarray(delta, dtype=float), 0
    return kink_corrected(delta, h, kinks), len(kinks)


def exact_rudder(delta: np.ndarray, sigma_rudder: float) -> bool:
    """Whether the rudder channel carries no sensor noise (σδ, or the smooth-signal estimate, below
    ``EXACT_RUDDER`` of its spread)."""
    from workbench.identification.quality.noise import smooth_noise_sigma

    scale = float(np.std(delta))
    return min(sigma_rudder, smooth_noise_sigma(delta)) <= EXACT_RUDDER * max(scale, 1e-300)


def measured_model_rudder(log, delta_meas: np.ndarray, h: float, sigma_rudder: float) -> np.ndarray:
    """The measured rudder of ``log`` as the plant model's samples: on an exact channel, its corners
    folded in (:func:`kink_folded`). A noisy or quantised rudder's corners are not read, its noise
    or its steps would set them: the channel's σδ (with its quantisation floor) must itself be below
    ``EXACT_RUDDER`` of its spread, not only its smooth-signal noise (zero between a quantiser's steps).
    A decimated log's rudder was low-passed, so its corners were folded in at the full rate or are gone."""
    exact = sigma_rudder <= EXACT_RUDDER * max(float(np.std(delta_meas)), 1e-300)
    if "decimated_by" in log.meta or not exact:
        return delta_meas
    return kink_folded(delta_meas, h, sigma_rudder)[0]
