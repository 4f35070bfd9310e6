"""The rudder-driven heading response of the linear Nomoto models (article Eq. 1, corrected).

One home for the numerics every identifier shares: the second-order plant
in partial fractions (method.md §1)::

    ψ = G(s)·(δ + δ0),   G(s) = K·(1 + T3·s) / (s·(1 + T1·s)·(1 + T2·s))
    G = K/s + A1/(1 + T1·s) + A2/(1 + T2·s),
    A1 = −K·T1·(T1 − T3)/(T1 − T2),  A2 = K·T2·(T2 − T3)/(T1 − T2)

so the heading is a trapezoidal integral plus two first-order lags of the
rudder, each exact for a piecewise-linear rudder (first-order hold) by a
one-pole recursion (:func:`scipy.signal.lfilter`). For fixed T1, T2 the
heading is linear in β = [K, K·T3, K·δ0, ψ0, e1, e2] (:func:`heading_columns`).

The first-order model ``T·r' + r = K·(δ + δ0)`` is written in the
well-conditioned form ``r' = g·(δ + δ0) − a·r`` (g = K/T, a = 1/T, any
sign of a): :func:`first_order_columns` is regular through the pure
integrator a = 0 and for a directionally unstable ship (a < 0).

:func:`whiten` is the innovations filter of the ARIMA(0,1,1) heading noise
model (see :mod:`workbench.identification.quality.noise`).
"""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

#: Smallest relative gap any formula sees: below it T1 is moved away from T2 (the partial
#: fractions lose ~log10(1/gap) digits; 1e-6 keeps ~10 of 16).
GAP_FLOOR = 1e-6


def integral(u: np.ndarray, h: float) -> np.ndarray:
    """Trapezoidal running integral (exact for a piecewise-linear u), starting at 0."""
    out = np.empty_like(u, dtype=float)
    out[0] = 0.0
    np.cumsum(0.5 * h * (u[1:] + u[:-1]), out=out[1:])
    return out


def lag(u: np.ndarray, T: float, h: float) -> np.ndarray:
    """Exact first-order-hold response of 1/(1 + T·s) to ``u − u[0]`` from rest."""
    a = np.exp(-h / T)
    beta = 1.0 - T * (1.0 - a) / h
    return lfilter([beta, 1.0 - a - beta], [1.0, -a], u - u[0])


def pole_filter(u: np.ndarray, a: float, h: float, powers: np.ndarray | None = None) -> np.ndarray:
    """Exact first-order-hold response of 1/(s + a) to ``u`` from rest (y(0) = 0), any real a.

    Regular at a = 0 (the integral) and for a < 0: the coefficients are
    written with expm1 so that a·h → 0 loses no digits. ``powers``: :func:`pole_powers` of
    the same a, h and length, when the caller filters several signals with one pole.
    """
    x = -a * h
    phi = np.exp(x)
    # ∫0^h e^{−a(h−τ)} dτ = h·E1, ∫0^h e^{−a(h−τ)}·τ/h dτ = h·E2 (E1, E2 → 1, 1/2 as x → 0)
    if abs(x) < 1e-5:
        E1 = 1.0 + x / 2.0 + x * x / 6.0
        E2 = 0.5 + x / 6.0 + x * x / 24.0
    else:
        E1 = np.expm1(x) / x
        E2 = (np.expm1(x) - x) / (x * x)
    b_new = h * E2          # weight of u[k+1]
    b_old = h * (E1 - E2)   # weight of u[k]
    # lfilter starts with y_0 = b_new·u_0; the response from rest has y_0 = 0, so remove that start
    y = lfilter([b_new, b_old], [1.0, -phi], u)
    if powers is None:
        powers = pole_powers(a, h, u.size)
    return y - b_new * u[0] * powers


def pole_powers(a: float, h: float, n: int) -> np.ndarray:
    """φ^k, k = 0 … n − 1, of :func:`pole_filter`'s pole φ = e^(−a·h) (how its start from rest decays)."""
    with np.errstate(over="ignore"):
        return np.exp(-a * h) ** np.arange(n)


def hold_corrected(delta: np.ndarray) -> np.ndarray:
    """Rudder samples pre-corrected so that their first-order hold integrates like the smooth rudder.

    A piecewise-linear interpolant lies above a convex signal by
    τ(h − τ)/2·δ'' (mean h²·δ''/12) within each step, so a filter driven by
    it is off by (h²/12)·G(δ''). Feeding δ − Δ²δ/12 cancels that term: the
    simulation error drops from O(h²) to O(h⁴) (patrol ship, Δt = 0.02 s:
    T2/T3 errors 0.1 % → < 0.001 %). The end samples are left unchanged.
    """
    out = np.array(delta, dtype=float)
    out[1:-1] -= (delta[2:] - 2.0 * delta[1:-1] + delta[:-2]) / 12.0
    return out


def separated(T1: float, T2: float) -> tuple[float, float]:
    """(T1, T2) with |T1 − T2| ≥ GAP_FLOOR·T2 (T1 moved, the sign of the gap kept)."""
    floor = GAP_FLOOR * max(abs(T2), 1e-300)
    if abs(T1 - T2) < floor:
        T1 = T2 - floor if T1 < T2 else T2 + floor
    return T1, T2


def heading_columns(delta: np.ndarray, h: float, T1: float, T2: float) -> np.ndarray:
    """(n, 6) columns of the heading, linear in β = [K, K·T3, K·δ0, ψ0, e1, e2].

    ``delta`` is the rudder as the filters see it (see :func:`hold_corrected`).
    T1 ≈ T2 is guarded by :func:`separated` (the formulas divide by T1 − T2).
    The forced part starts in a steady turn: ψ(0) = 0, r(0) = K·(δ(0) + δ0), r'(0) = 0.
    """
    T1, T2 = separated(T1, T2)
    n = delta.size
    t = h * np.arange(n)
    m1 = lag(delta, T1, h)
    m2 = lag(delta, T2, h)
    gap = T1 - T2
    cols = np.empty((n, 6))
    cols[:, 0] = integral(delta, h) - (T1 * T1 * m1 - T2 * T2 * m2) / gap
    cols[:, 1] = (T1 * m1 - T2 * m2) / gap
    cols[:, 2] = t
    cols[:, 3] = 1.0
    cols[:, 4] = np.exp(-t / T1)
    cols[:, 5] = np.exp(-t / T2)
    return cols


def beta_from_physical(K, T3, delta0, psi0, e1, e2) -> np.ndarray:
    return np.array([K, K * T3, K * delta0, psi0, e1, e2])


def decays_from_state(K, T1, T2, r0, r_dot0, delta_start) -> tuple[float, float]:
    """(e1, e2) of :func:`heading_columns` that give the initial yaw rate r0 and acceleration r'0.

    The forced part starts with r = K·δ_start (δ_start = δ(0) + δ0), r' = 0; the
    decays add −e1/T1 − e2/T2 to r and e1/T1² + e2/T2² to r'.
    """
    T1, T2 = separated(T1, T2)
    A = np.array([[-1.0 / T1, -1.0 / T2], [1.0 / T1 ** 2, 1.0 / T2 ** 2]])
    e = np.linalg.solve(A, [r0 - K * delta_start, r_dot0])
    return float(e[0]), float(e[1])


def simulate_heading(K: float, T1: float, T2: float, T3: float, delta: np.ndarray, h: float,
                     psi0: float = 0.0, delta_bias: float = 0.0, r0: float | None = None,
                     r_dot0: float = 0.0) -> np.ndarray:
    """Heading of Eq. 1 driven by the rudder ``delta`` (rad, step h); exact for a piecewise-linear rudder.

    The start is ψ(0) = psi0, r(0) = r0 and r'(0) = r_dot0; without r0 the
    steady turn of the first rudder sample (r(0) = K·(δ(0) + δ0), r'(0) = 0).
    """
    return heading_runs(K, T1, T2, T3, delta, h)(psi0, r0, r_dot0, delta_bias)


def heading_runs(K: float, T1: float, T2: float, T3: float, delta: np.ndarray, h: float):
    """``run(psi0, r0, r_dot0, delta_bias)``: :func:`simulate_heading` from any start and rudder offset,
    the rudder filtered once (r0 None: the steady turn of the first sample)."""
    T1, T2 = (T1, T2) if T1 >= T2 else (T2, T1)
    delta = np.asarray(delta, dtype=float)
    cols = heading_columns(hold_corrected(delta), h, T1, T2)

    def run(psi0: float = 0.0, r0: float | None = None, r_dot0: float = 0.0, delta_bias: float = 0.0):
        e1 = e2 = 0.0
        if r0 is not None:
            e1, e2 = decays_from_state(K, T1, T2, r0, r_dot0, delta[0] + delta_bias)
        return cols @ beta_from_physical(K, T3, delta_bias, psi0 - e1 - e2, e1, e2)
    return run


def first_order_columns(delta: np.ndarray, h: float, a: float) -> np.ndarray:
    """(n, 4) heading columns of ``r' = g·(δ + δ0) − a·r``, linear in [g, g·δ0, ψ0, r0].

    The yaw rate is exact for a piecewise-linear rudder, the heading its trapezoidal
    integral (O(Δt²)); regular at a = 0 and for a < 0.
    """
    n = delta.size
    t = h * np.arange(n)
    powers = pole_powers(a, h, n)  # one pole for both signals: its powers once
    r_per_g = pole_filter(np.asarray(delta, dtype=float), a, h, powers)
    r_per_c = pole_filter(np.ones(n), a, h, powers)
    x = -a * t
    cols = np.empty((n, 4))
    cols[:, 0] = integral(r_per_g, h)
    cols[:, 1] = integral(r_per_c, h)
    cols[:, 2] = 1.0
    # ∫0^t e^{−aτ} dτ = t·expm1(x)/x
    small = np.abs(x) < 1e-8
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        cols[:, 3] = np.where(small, t * (1.0 + x / 2.0), t * np.expm1(x) / np.where(small, 1.0, x))
    return cols


def whiten(x: np.ndarray, c: float) -> np.ndarray:
    """Innovations filter (1 − q⁻¹)/(1 − c·q⁻¹) along axis 0 (identity when c = 1)."""
    if c >= 1.0:
        return x
    return lfilter([1.0, -1.0], [1.0, -c], x, axis=0)
