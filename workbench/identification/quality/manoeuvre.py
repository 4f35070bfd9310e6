"""Manoeuvre measures from a log: zigzag overshoots (measured beside predicted) and the speed.

Zigzag (IMO-style), measured only when the log is one (:func:`is_zigzag`:
the rudder held at ±A between reversals, the heading across its start at
each): at each rudder reversal the heading keeps turning; the
overshoot angle is how far it goes beyond its value at the reversal, the
overshoot time how long until it turns back. The same measures are read
from the model's free run under the same rudder, so the two stand side by
side. A rudder reversal is a crossing of the rudder's mid level with
hysteresis of a quarter of its range.

Speed (optional ``speed_mps`` log column): the mean speed U of the
training part, the largest relative speed drop, and with a ship length L
the non-dimensional K' = K·L/U and T' = T·U/L.
"""

from __future__ import annotations

import numpy as np

from workbench.identification.result import Findings


def rudder_reversals(delta: np.ndarray) -> np.ndarray:
    """Sample indices where the rudder crosses its mid level (hysteresis ± a quarter of its range)."""
    delta = np.asarray(delta, dtype=float)
    mid = 0.5 * (np.max(delta) + np.min(delta))
    band = 0.25 * np.ptp(delta)
    state, out = 0, []
    for k in np.flatnonzero(np.abs(delta - mid) > band):
        s = 1 if delta[k] > mid else -1
        if state != 0 and s != state:
            # the crossing itself: last sample on the old side of the mid level
            j = k
            while j > 0 and np.sign(delta[j - 1] - mid) == s:
                j -= 1
            out.append(j)
        state = s
    return np.array(out, dtype=int)


#: Rudder plateaus of a zigzag: each within this share of the mean amplitude A of ±A ...
LEVEL_TOLERANCE = 0.15
#: ... and held there: at least this share of the samples between reversals within 0.1·A of it.
HELD_SHARE = 0.4


def is_zigzag(psi, delta) -> bool:
    """Whether the log is a zigzag: the rudder alternates between ±A (about its mid level), held there
    between reversals, and each reversal comes with the heading on the other side of its start value.

    A closed-loop log (multisine, set-point steps) has reversals too, but its rudder does not dwell at
    two equal and opposite levels, so the overshoot measures would mean nothing there.
    """
    psi, delta = np.asarray(psi, dtype=float), np.asarray(delta, dtype=float)
    rev = rudder_reversals(delta)
    if rev.size < 2:
        return False
    mid = 0.5 * (np.max(delta) + np.min(delta))
    bounds = list(zip(rev[:-1], rev[1:]))
    if delta.size - rev[-1] >= 0.5 * np.median(np.diff(rev)):  # a tail cut short may end mid-transition
        bounds.append((rev[-1], delta.size))
    levels, segments = [], []
    for a, b in bounds:
        seg = delta[a:b] - mid
        if seg.size < 3:
            continue
        top = seg[np.abs(seg) >= 0.5 * np.max(np.abs(seg))]
        levels.append(float(np.median(top)))
        segments.append(seg)
    if len(levels) < 2:
        return False
    levels = np.array(levels)
    A = float(np.mean(np.abs(levels)))
    if A <= 0 or np.any(np.abs(np.abs(levels) - A) > LEVEL_TOLERANCE * A) or np.any(np.diff(np.sign(levels)) == 0):
        return False
    if any(np.mean(np.abs(seg - lv) <= 0.1 * A) < HELD_SHARE for seg, lv in zip(segments, levels)):
        return False
    # executes at a heading threshold: the heading across its start, by a similar amount, at each reversal
    dev = psi[rev] - psi[0]
    side = np.sign(dev)
    size = np.median(np.abs(dev))
    return bool(np.all(side[1:] * side[:-1] < 0) and np.all(np.abs(np.abs(dev) - size) <= 0.35 * size))


def zigzag_measures(t, psi, delta) -> list[dict]:
    """Per reversal: time, heading at reversal (deg), overshoot angle (deg) and time (s)."""
    t, psi = np.asarray(t, dtype=float), np.asarray(psi, dtype=float)
    rev = rudder_reversals(delta)
    out = []
    for i, k in enumerate(rev):
        stop = rev[i + 1] if i + 1 < len(rev) else psi.size
        if stop - k < 3:
            continue
        seg = psi[k:stop] - psi[k]
        turning = np.sign(psi[k] - psi[max(k - 5, 0)]) or 1.0
        j = int(np.argmax(turning * seg))
        if j == seg.size - 1 and i + 1 >= len(rev):
            continue  # the log ends before the heading turns back
        out.append({"t_reversal_s": float(t[k]), "heading_at_reversal_deg": float(np.rad2deg(psi[k] - psi[0])),
                    "overshoot_deg": float(np.rad2deg(turning * seg[j])), "overshoot_time_s": float(t[k + j] - t[k])})
    return out


def speed_report(speed, n_train: int, K: float, T: float, length: float | None, drop_limit: float):
    """(metrics dict, warnings) for a speed log; K', T' when the length is known."""
    u = np.asarray(speed, dtype=float)
    U = float(np.mean(u[:n_train]))
    w = max(1, u.size // 50)
    smooth = np.convolve(u, np.ones(w) / w, mode="valid")
    start = float(smooth[0])
    drop = 1.0 - float(np.min(smooth)) / start if start > 0 else 0.0
    out = {"speed_mean_mps": U, "speed_start_mps": start, "speed_drop": drop}
    warnings = []
    if length is not None and U > 0:
        out["K_prime"] = K * length / U
        out["T_prime"] = T * U / length
        out["ship_length_m"] = length
    if drop > drop_limit:
        warnings.append(f"the speed fell by {100 * drop:.0f} % during the log (from {start:.3g} to "
                        f"{start * (1 - drop):.3g} m/s, more than {100 * drop_limit:.0f} %): K and T change with "
                        f"speed, so the model is an average over the run")
    return out, warnings


def manoeuvre_report(res, log, D, options) -> Findings:
    """Zigzag measures (measured and predicted) and the speed report of ``res`` on ``log``."""
    o = res.overlay
    metrics, warnings = {}, ()
    if o is not None and is_zigzag(o.heading_measured, D.delta_measured):
        measured = zigzag_measures(o.t, o.heading_measured, D.delta)
        if measured:
            predicted = zigzag_measures(o.t, o.heading_predicted, D.delta)
            metrics["zigzag"] = {"measured": measured, "predicted": predicted}
    speed = getattr(log, "speed", None)
    if speed is not None:
        T = res.T1 if res.structure != "second-order" else res.T
        metrics["speed"], warnings = speed_report(speed, D.n_train, res.K, T, options.ship_length_m,
                                                  options.speed_drop_warning)
    return Findings(metrics=metrics, warnings=tuple(warnings))
