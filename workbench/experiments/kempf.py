"""Kempf's zigzag analysis: the first-order Nomoto K and T from a zigzag run (Nomoto 1957).

Kempf's zigzag (1944) is the manoeuvre; Nomoto read the first-order model
``T·r' + r = K·δ`` off it by integrating the equation from the start of a
steady straight approach (ψ(0) = ψ0, r(0) = 0)::

    T·r(t) + ψ(t) − ψ0 = K·∫₀ᵗ δ dτ

At every heading extreme t_e (r = 0, the overshoots) this gives K alone,
and at every instant t_0 where the heading is back on the original course
(ψ = ψ0) it gives T once K is known::

    K = (ψ(t_e) − ψ0) / ∫₀^{t_e} δ dτ,      T = K·∫₀^{t_0} δ dτ / r(t_0)

Each extreme and each return to the course gives one value. A real hull
often needs a little rudder to hold a straight course (the Mariner's
propeller: about 1°); a rudder offset δ0 adds K·δ0·t to the left side, and
over a long zigzag it dominates the later extremes. So all the instants are
solved at once for K, T and K·δ0 by least squares (with three instants or
fewer, δ0 = 0 and the formulas as printed), and the per-instant values,
offset removed, show the spread (for a real hull they differ: the
first-order model is a fit). δ is the rudder *angle* (the
gear's output), so the gear law plays no part. For a ship that is first
order the formulas are exact; on samples the integral is the trapezoidal
rule and the instants are interpolated, so the error is O(Δt²).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_trapezoid

from workbench.errors import InvalidParametersError


@dataclass(frozen=True)
class KempfResult:
    """K (1/s) and T (s) of the first-order Nomoto model, and the values they average."""

    K: float
    T: float
    K_values: tuple[float, ...]
    T_values: tuple[float, ...]
    extremes_s: tuple[float, ...]   # times of the heading extremes (r = 0)
    on_course_s: tuple[float, ...]  # times the heading is back on the original course
    rudder_offset: float = 0.0      # δ0, rad: the rudder that would hold the ship straight is −δ0

    def describe(self) -> str:
        return (f"Kempf's zigzag analysis: K = {self.K:.4g} 1/s (from {len(self.K_values)} extremes), "
                f"T = {self.T:.4g} s (from {len(self.T_values)} returns to the course), "
                f"rudder offset {np.rad2deg(self.rudder_offset):.3g}°")


def _zero_crossings(t, y):
    """(times, left indices, fractions) where y changes sign between samples (linear interpolation)."""
    k = np.flatnonzero((y[:-1] != 0) & (np.sign(y[:-1]) != np.sign(y[1:])))
    frac = y[k] / (y[k] - y[k + 1])
    return t[k] + frac * (t[k + 1] - t[k]), k, frac


def kempf_kt(t, psi, delta, r=None) -> KempfResult:
    """K and T of ``T·r' + r = K·δ`` from a zigzag that starts on a steady straight course at t[0].

    Parameters
    ----------
    t : sample times, s (increasing).
    psi : heading, rad (unwrapped).
    delta : rudder angle, rad.
    r : yaw rate, rad/s (default: the central difference of ψ).
    """
    t, psi, delta = (np.asarray(v, dtype=float) for v in (t, psi, delta))
    if not (t.ndim == 1 and t.size >= 3 and psi.shape == t.shape and delta.shape == t.shape):
        raise InvalidParametersError("t, psi and delta must be 1-D arrays of the same length (at least 3)")
    if np.any(np.diff(t) <= 0) or not np.all(np.isfinite(np.concatenate([t, psi, delta]))):
        raise InvalidParametersError("t must increase and t, psi, delta be finite")
    r = np.gradient(psi, t) if r is None else np.asarray(r, dtype=float)
    change = psi - psi[0]
    integral = cumulative_trapezoid(delta, t, initial=0.0)
    at = lambda series, k, f: series[k] + f * (series[k + 1] - series[k])  # noqa: E731
    # Heading extremes: r changes sign (the first samples, before the rudder acts, are skipped).
    moving = np.abs(r) > 1e-9 * max(float(np.max(np.abs(r))), 1e-300)
    start = int(np.argmax(moving))
    t_e, k_e, f_e = _zero_crossings(t[start:], r[start:])
    k_e = k_e + start
    integral_e = np.array([at(integral, k, f) for k, f in zip(k_e, f_e)])
    change_e = np.array([at(change, k, f) for k, f in zip(k_e, f_e)])
    if not np.any(integral_e != 0):
        raise InvalidParametersError("no heading extreme in the run: a zigzag needs at least its first overshoot")
    # Returns to the original course: the heading change changes sign after the first extreme.
    after = int(k_e[0]) + 1
    t_0, k_0, f_0 = _zero_crossings(t[after:], change[after:])
    k_0 = k_0 + after
    if t_0.size == 0:
        raise InvalidParametersError("the heading never came back to the original course: run the zigzag longer")
    integral_0 = np.array([at(integral, k, f) for k, f in zip(k_0, f_0)])
    r_0 = np.array([at(r, k, f) for k, f in zip(k_0, f_0)])
    # All instants at once, with a rudder offset δ0 (a hull that needs rudder to go straight):
    # ψ − ψ0 = K·∫δ − T·r + K·δ0·(t − t0), r = 0 at the extremes, ψ = ψ0 at the returns.
    elapsed_e, elapsed_0 = t_e - t[0], t_0 - t[0]
    rows = np.vstack([np.column_stack([integral_e, np.zeros_like(t_e), elapsed_e]),
                      np.column_stack([integral_0, -r_0, elapsed_0])])
    target = np.concatenate([change_e, np.zeros_like(t_0)])
    if rows.shape[0] >= 4:
        (gain, lag, drift), *_ = np.linalg.lstsq(rows, target, rcond=None)
    else:  # too few instants for the offset as well: Kempf's formulas as printed (δ0 = 0)
        drift = 0.0
        gain = float(np.mean(change_e / integral_e))
        lag = float(np.mean(gain * integral_0 / r_0))
    ks = (change_e - drift * elapsed_e) / integral_e
    ts = (gain * integral_0 + drift * elapsed_0) / r_0
    return KempfResult(float(gain), float(lag), tuple(map(float, ks)), tuple(map(float, ts)),
                       tuple(map(float, t_e)), tuple(map(float, t_0)), float(drift / gain))
