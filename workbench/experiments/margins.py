"""The heading loop opened at the compass: its transfer function, gain and phase margins, k_d limits.

The loop the simulator runs (article Eq. 1, 3, 5; PD / PID of
:mod:`workbench.ship.autopilot`) is cut at the measured heading: the
controller C(s), the steering gear 1/(T_m·s + 1) and the plant ψ/δ =
(r/δ)/s of :func:`workbench.ship.model.yaw_rate_polynomials` in series::

    L(s) = C(s) · 1/(T_m·s + 1) · K·(1 + T3·s) / (s·(T1·T2·s² + (T1+T2)·s + n1))

    C(s) = sign(K)·(k_p + k_d·s/(T_f·s + 1) [+ k_i/s])

(the derivative acts on the measured heading and the set-point does not
enter L, so the poles of 1 + L are those of
:func:`workbench.ship.autopilot.closed_loop_poles`). The margins are read
off the exact crossovers, roots of polynomials in ω: the phase crossover
ω180 where Im L(jω) = 0 with Re L < 0 (GM = −1/Re L(jω180)) and the gain
crossover ωc where |L(jω)| = 1 (PM = 180° + ∠L(jωc)). Of several, the
gain crossing closest to 0 dB and the smallest phase margin are the ones
reported (as python-control's ``margin`` does).

The closed loop's characteristic polynomial is affine in k_d,
A(s) + k_d·B(s), so the k_d at which a pole reaches the imaginary axis
solves A(jω) + k_d·B(jω) = 0 for real k_d and ω ≥ 0: Im(A·conj B) = 0 gives
ω, and k_d = −Re(A·conj B)/|B|² (the root locus's crossing condition).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import polynomial as P

from workbench.ship import autopilot as ap
from workbench.ship.model import yaw_rate_polynomials
from workbench.ship.vessels import NomotoParams


def _ascending(coefficients) -> np.ndarray:
    return np.asarray(coefficients, dtype=float)[::-1]


def loop_parts(p: NomotoParams, autopilot: ap.Autopilot = ap.P):
    """(controller numerator without k_d, its k_d part, common denominator, plant numerator, plant
    denominator), polynomials in s with ascending powers, so that L = (Cn + k_d·Cd)/Cden · N/D."""
    num, den = yaw_rate_polynomials(abs(p.K), p.T1, p.T2, p.T3, p.n1)  # sign(K)·K = |K|
    plant_num = _ascending(num)
    plant_den = P.polymul(P.polymul(_ascending(den), [0.0, 1.0]), [1.0, p.T_m])  # ψ = r/s, gear
    c_num, c_kd, c_den = np.array([p.k_p]), np.zeros(1), np.array([1.0])
    if autopilot.has_derivative:  # k_p + k_d·s/(T_f·s + 1)
        c_num, c_kd, c_den = np.array([p.k_p, p.k_p * autopilot.T_f]), np.array([0.0, 1.0]), np.array([1.0, autopilot.T_f])
    if autopilot.has_integral:  # + k_i/s
        c_num = P.polyadd(P.polymul(c_num, [0.0, 1.0]), autopilot.k_i * c_den)
        c_kd = P.polymul(c_kd, [0.0, 1.0])
        c_den = P.polymul(c_den, [0.0, 1.0])
    return c_num, c_kd, c_den, plant_num, plant_den


def loop_polynomials(p: NomotoParams, autopilot: ap.Autopilot = ap.P) -> tuple[np.ndarray, np.ndarray]:
    """(numerator, denominator) of L(s), highest power first (the order of ``numpy.roots``, ``control.tf``)."""
    c_num, c_kd, c_den, n, d = loop_parts(p, autopilot)
    num = P.polymul(P.polyadd(c_num, autopilot.k_d * c_kd), n)
    return np.trim_zeros(num[::-1], "f"), np.trim_zeros(P.polymul(c_den, d)[::-1], "f")


def loop_response(p: NomotoParams, omega, autopilot: ap.Autopilot = ap.P) -> np.ndarray:
    """L(jω), complex, for an array of ω (rad/s)."""
    num, den = loop_polynomials(p, autopilot)
    s = 1j * np.asarray(omega, dtype=float)
    return np.polyval(num, s) / np.polyval(den, s)


def _on_jw(poly_ascending) -> tuple[np.ndarray, np.ndarray]:
    """(real part, imaginary part) of poly(jω) as real polynomials in ω, ascending."""
    c = np.asarray(poly_ascending, dtype=complex) * (1j ** np.arange(len(poly_ascending)))
    return c.real.copy(), c.imag.copy()


def _positive_roots(poly_ascending) -> np.ndarray:
    poly = np.trim_zeros(np.asarray(poly_ascending, dtype=float), "b")
    if poly.size < 2:
        return np.zeros(0)
    scale = np.abs(poly).max()
    roots = np.roots(poly[::-1] / scale)
    real = roots[np.abs(roots.imag) <= 1e-7 * np.maximum(np.abs(roots), 1e-12)].real
    return np.sort(real[real > 1e-12])


@dataclass(frozen=True)
class Margins:
    """Gain margin (dB) at the phase crossover ω180 and phase margin (°) at the gain crossover ωc.

    Infinite (and the frequency NaN) where the loop has no such crossover.
    """

    gain_margin_db: float
    phase_crossover: float
    phase_margin_deg: float
    gain_crossover: float

    @property
    def gain_margin(self) -> float:
        """The gain margin as a factor: how much k_p (and every gain with it) can grow."""
        return 10.0 ** (self.gain_margin_db / 20.0)


def margins(p: NomotoParams, autopilot: ap.Autopilot = ap.P) -> Margins:
    """Gain and phase margins of :func:`loop_polynomials` from its exact crossovers."""
    num, den = loop_polynomials(p, autopilot)
    if not np.any(np.asarray(num, dtype=float)):  # k_p = 0 (a number box passing through "0."): no loop
        return Margins(math.inf, math.nan, math.inf, math.nan)
    n_re, n_im = _on_jw(num[::-1])
    d_re, d_im = _on_jw(den[::-1])
    # L = N/D; Im L = 0 ⇔ Im(N·conj D) = n_im·d_re − n_re·d_im = 0
    phase_w = _positive_roots(P.polysub(P.polymul(n_im, d_re), P.polymul(n_re, d_im)))
    gm_db, w180 = math.inf, math.nan
    for w in phase_w:
        value = complex(loop_response(p, [w], autopilot)[0])
        if value.real < 0:
            db = -20.0 * math.log10(abs(value.real))
            if abs(db) < abs(gm_db):
                gm_db, w180 = db, float(w)
    # |N|² − |D|² = 0
    gain_w = _positive_roots(P.polysub(P.polyadd(P.polymul(n_re, n_re), P.polymul(n_im, n_im)),
                                       P.polyadd(P.polymul(d_re, d_re), P.polymul(d_im, d_im))))
    pm, wc = math.inf, math.nan
    for w in gain_w:
        angle = math.degrees(np.angle(loop_response(p, [w], autopilot)[0]))  # in (−180°, 180°]
        phase_margin = (angle + 180.0 + 180.0) % 360.0 - 180.0
        if abs(phase_margin) < abs(pm):
            pm, wc = phase_margin, float(w)
    return Margins(gm_db, w180, pm, wc)


def unwrapped_phase_deg(p: NomotoParams, omega, autopilot: ap.Autopilot = ap.P) -> np.ndarray:
    """∠L(jω) in degrees, continuous in ω and starting from the integrators' −90° per pole at 0."""
    h = loop_response(p, omega, autopilot)
    phase = np.rad2deg(np.unwrap(np.angle(h)))
    start = -90.0 * (2 if autopilot.has_integral else 1)
    return phase - 360.0 * np.round((phase[0] - start) / 360.0)


def bode_band(p: NomotoParams, autopilot: ap.Autopilot = ap.P, points: int = 240,
              m: Margins | None = None) -> np.ndarray:
    """ω (rad/s) from a tenth of the slowest corner of L to ten times the fastest, crossovers
    (``m``, computed when not given) inside."""
    num, den = loop_polynomials(p, autopilot)
    corners = np.abs(np.concatenate([np.roots(num), np.roots(den)]))
    corners = corners[corners > 1e-9]
    m = margins(p, autopilot) if m is None else m
    corners = np.concatenate([corners, [w for w in (m.phase_crossover, m.gain_crossover) if np.isfinite(w)]])
    return np.logspace(math.log10(corners.min() / 10.0), math.log10(corners.max() * 10.0), points)


@dataclass(frozen=True)
class DerivativeLimits:
    """Where raising k_d from 0 moves a closed-loop pole across the imaginary axis.

    ``crossings``: (k_d, ω) with k_d ≥ 0, ascending; ``stable_at_zero``: whether the loop
    is stable with k_d = 0 (the other gains held). The loop is stable on the k_d
    intervals between crossings that alternate from that.
    """

    crossings: tuple[tuple[float, float], ...]
    stable_at_zero: bool

    def stable_interval(self, k_d: float) -> tuple[float, float] | None:
        """(lower, upper) k_d of the stable interval holding ``k_d``, or None when it is unstable."""
        edges = [0.0, *[k for k, _ in self.crossings], math.inf]
        stable = self.stable_at_zero
        for lo, hi in zip(edges[:-1], edges[1:]):
            if lo <= k_d < hi or (hi == math.inf and k_d >= lo):
                return (lo, hi) if stable else None
            stable = not stable
        return None


def derivative_limits(p: NomotoParams, autopilot: ap.Autopilot, upper: float = 1e6) -> DerivativeLimits:
    """The k_d ∈ [0, ``upper``] at which a closed-loop pole of the PD or PID loop reaches the
    imaginary axis (k_p, k_i, T_f held), from the characteristic polynomial A(s) + k_d·B(s)."""
    c_num, c_kd, c_den, n, d = loop_parts(p, autopilot)
    a = P.polyadd(P.polymul(c_den, d), P.polymul(c_num, n))
    b = P.polymul(c_kd, n)
    a_re, a_im = _on_jw(a)
    b_re, b_im = _on_jw(b)
    # Im(A·conj B) = a_im·b_re − a_re·b_im; ω = 0 as well (a real pole through the origin)
    candidates = np.concatenate([[0.0], _positive_roots(P.polysub(P.polymul(a_im, b_re), P.polymul(a_re, b_im)))])
    found = []
    for w in candidates:
        bw = np.polyval(b[::-1], 1j * w)
        if abs(bw) < 1e-300:
            continue
        aw = np.polyval(a[::-1], 1j * w)
        k_d = -(aw * np.conj(bw)).real / abs(bw) ** 2
        if 0.0 < k_d <= upper and abs(aw + k_d * bw) <= 1e-6 * max(abs(aw), 1e-300):
            found.append((float(k_d), float(w)))
    stable0 = bool(np.all(ap.closed_loop_poles(p, ap.Autopilot(autopilot.kind, 0.0, autopilot.k_i,
                                                                autopilot.T_f)).real < 0))
    return DerivativeLimits(tuple(sorted(found)), stable0)
