"""Responses that teach the steering loop: open-loop step and Bode, closed-loop modes and zeros.

Plain numbers for the workbench's teaching views (no GUI here), computed with
python-control on the models of :mod:`workbench.ship.model`:

* the rudder → yaw-rate response of the second-order Nomoto model (article
  Eq. 1, corrected)::

      r/δ = K·(1 + T3·s) / ((1 + T1·s)(1 + T2·s))

  against its first-order approximation ``K / (1 + T·s)`` with
  ``T = T1 + T2 − T3`` (the same low-frequency expansion of the
  denominator over the numerator), as a step response and as a Bode plot;
* the closed loop of plant, steering gear (Eq. 3) and the chosen autopilot
  (the article's P of Eq. 5, or PD / PID of :mod:`workbench.ship.autopilot`):
  each mode's pole with its damping ratio ζ = −Re λ / |λ| and natural
  frequency ωn = |λ|, the zeros of ψ/ψ_set, the heading step response to a
  set-point step, and the autopilot gain at which the loop loses stability.

SI inside: rad, s, rad/s; magnitudes in dB of (rad/s)/rad, phases in degrees.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

from workbench.ship import autopilot as ap
from workbench.errors import InvalidParametersError
from workbench.ship.model import (first_order_approximation, plant_matrices, plant_poles, rudder_to_yaw_rate,
                                  system_name)
from workbench.ship.vessels import NomotoParams


def first_order(p: NomotoParams) -> control.TransferFunction:
    """First-order Nomoto r/δ = K/(1 + T·s) of :func:`~workbench.ship.model.first_order_approximation`.

    T must be positive for a directionally stable ship (n1 > 0); a directionally
    unstable one (n1 < 0) has T < 0, a first-order pole in the right half-plane.
    """
    if p.n1 == 0:
        raise InvalidParametersError("the first-order approximation needs n1 ≠ 0 (n1 = 0 is a pure integrator)")
    K, T = first_order_approximation(p)
    if p.n1 > 0 and not T > 0:
        raise InvalidParametersError(
            f"the first-order approximation needs T = (T1 + T2)/n1 − T3 > 0, got {T:.4g} s "
            f"(T3 = {p.T3:g} s exceeds (T1 + T2)/n1)")
    return control.tf([K], [T, 1.0], inputs="delta", outputs="r", name=system_name(p, "first_order"))


def second_order(p: NomotoParams) -> control.TransferFunction:
    """Second-order Nomoto r/δ (Eq. 1), the plant the simulator runs: :func:`~workbench.ship.model.rudder_to_yaw_rate`."""
    return rudder_to_yaw_rate(p)


def default_horizon(p: NomotoParams) -> float:
    """A step-response duration that shows the slow mode settle: 5 times the slowest time constant.

    The slowest of the plant's poles and the first-order T, because a T longer
    than T1 (T2 > T3) would still be rising at 5·T1.
    """
    slowest = 1.0 / np.min(np.abs(plant_poles(p)))
    return 5.0 * max(slowest, abs(first_order_approximation(p)[1]) if p.n1 else slowest)


@dataclass(frozen=True)
class StepResponse:
    """Yaw rate after a unit rudder step at t = 0 (rad/s per rad), both models."""

    t: np.ndarray
    r_second: np.ndarray
    r_first: np.ndarray


def open_loop_step(p: NomotoParams, duration_s: float | None = None, n: int = 400) -> StepResponse:
    """Yaw-rate response to a unit rudder step, second-order model vs first-order approximation."""
    duration = default_horizon(p) if duration_s is None else float(duration_s)
    if not (np.isfinite(duration) and duration > 0):
        raise InvalidParametersError(f"duration must be positive, got {duration_s!r}")
    t = np.linspace(0.0, duration, int(n))
    r2 = control.step_response(second_order(p), T=t).outputs
    r1 = control.step_response(first_order(p), T=t).outputs
    return StepResponse(t, np.asarray(r2, dtype=float).ravel(), np.asarray(r1, dtype=float).ravel())


def bode_grid(p: NomotoParams, points: int = 300) -> np.ndarray:
    """Frequencies (rad/s) from a tenth of the slowest to ten times the fastest corner."""
    corners = np.concatenate([np.abs(plant_poles(p)), [1 / p.T3, 1 / max(abs(first_order_approximation(p)[1])
                                                                          if p.n1 else p.T1, 1e-12)]])
    corners = corners[corners > 0]
    return np.logspace(np.log10(corners.min() / 10), np.log10(corners.max() * 10), points)


@dataclass(frozen=True)
class Bode:
    """Frequency response of r/δ: magnitude in dB, phase in degrees, for both models."""

    omega: np.ndarray
    mag_db_second: np.ndarray
    phase_deg_second: np.ndarray
    mag_db_first: np.ndarray
    phase_deg_first: np.ndarray


def open_loop_bode(p: NomotoParams, omega=None) -> Bode:
    """Bode data of the second-order Nomoto model and its first-order approximation.

    Phases are continuous from ω → 0 (where both are 0° for K > 0 and
    −180° for K < 0, the sign of the gain).
    """
    w = bode_grid(p) if omega is None else np.asarray(omega, dtype=float)
    out = []
    for sys in (second_order(p), first_order(p)):
        h = np.asarray(sys(1j * w), dtype=complex).ravel()
        phase = np.rad2deg(np.unwrap(np.angle(h)))
        if phase[0] > 90:  # a negative gain: start at −180°, not +180°
            phase -= 360.0
        out += [20 * np.log10(np.abs(h)), phase]
    return Bode(w, *out)


@dataclass(frozen=True)
class Mode:
    """One closed-loop mode: a real pole or a complex pair (listed once, Im λ ≥ 0)."""

    pole: complex
    zeta: float      # damping ratio −Re λ/|λ| (1 for a stable real pole, negative when unstable)
    omega_n: float   # natural frequency |λ|, rad/s

    @property
    def stable(self) -> bool:
        return self.pole.real < 0

    @property
    def oscillatory(self) -> bool:
        return abs(self.pole.imag) > 1e-12 * max(abs(self.pole), 1e-300)


def modes(poles) -> list[Mode]:
    """Poles as modes: real poles and one entry per conjugate pair, slowest (largest Re) last."""
    out = []
    for lam in np.asarray(poles, dtype=complex):
        if lam.imag < -1e-12 * max(abs(lam), 1e-300):
            continue  # the conjugate of a pair already listed
        w = abs(lam)
        zeta = -lam.real / w if w > 0 else 1.0
        out.append(Mode(complex(lam.real, abs(lam.imag)), float(zeta), float(w)))
    return sorted(out, key=lambda m: m.pole.real)


@dataclass(frozen=True)
class ClosedLoopMap:
    """Closed-loop poles (as modes) and the zeros of ψ/ψ_set, 1/s."""

    modes: list
    poles: np.ndarray
    zeros: np.ndarray

    @property
    def stable(self) -> bool:
        return bool(np.all(self.poles.real < 0))


def heading_system(p: NomotoParams, autopilot: ap.Autopilot = ap.P) -> control.StateSpace:
    """Closed-loop ψ_set → ψ of plant, gear and ``autopilot`` (state of
    :func:`workbench.ship.autopilot.closed_loop_matrix`).

    The set-point enters through the proportional term s·k_p·ψ_set and, for
    PID, the integral I' = s·k_i·(ψ_set − ψ); the derivative acts on the
    measured heading only, so it adds no set-point path.
    """
    a_cl = ap.closed_loop_matrix(p, autopilot)
    _, b_cmd, _ = plant_matrices(p)
    sign = 1.0 if p.K >= 0 else -1.0
    b = np.zeros(a_cl.shape[0])
    b[:4] = sign * p.k_p * b_cmd
    if autopilot.has_integral:
        b[-1] = sign * autopilot.k_i
    c = np.zeros((1, a_cl.shape[0]))
    c[0, 0] = 1.0
    return control.ss(a_cl, b[:, None], c, np.zeros((1, 1)))


def heading_transfer(p: NomotoParams, autopilot: ap.Autopilot = ap.P) -> control.TransferFunction:
    """Closed-loop ψ/ψ_set as a transfer function (plant, gear and autopilot).

    The state-space → polynomial conversion leaves round-off in place of the
    leading numerator coefficients that are exactly zero; they are dropped
    (relative size below 1e-9), or they would show up as zeros at ~1e12 1/s.
    """
    tf = control.ss2tf(heading_system(p, autopilot))
    num = np.atleast_1d(np.squeeze(tf.num[0][0]))
    den = np.atleast_1d(np.squeeze(tf.den[0][0]))
    scale = np.abs(num).max()
    first = int(np.argmax(np.abs(num) > 1e-9 * scale)) if scale > 0 else num.size - 1
    return control.tf(num[first:], den)


def closed_loop_map(p: NomotoParams, autopilot: ap.Autopilot = ap.P) -> ClosedLoopMap:
    """Poles with ζ and ωn per mode, and the zeros of the heading response to the set-point.

    P: ψ/ψ_set = g·K·(1 + T3·s) / (s·(1 + T1·s)(1 + T2·s)(1 + T_m·s) + g·K·(1 + T3·s)),
    g = sign(K)·k_p: its one finite zero is the plant's, −1/T3 (absent when k_p = 0).
    PD adds the derivative filter's pole and the zero −1/T_f; PID also the
    integral's pole and the zero −k_i/k_p.
    """
    poles = ap.closed_loop_poles(p, autopilot)
    if p.k_p > 0 or (autopilot.has_integral and autopilot.k_i > 0):
        num = np.atleast_1d(np.squeeze(heading_transfer(p, autopilot).num[0][0]))
        zeros = np.roots(num).astype(complex)
    else:
        zeros = np.zeros(0, complex)
    return ClosedLoopMap(modes(poles), poles, zeros)


def closed_loop_step(p: NomotoParams, duration_s: float | None = None, n: int = 400,
                     autopilot: ap.Autopilot = ap.P):
    """(t, ψ) after a unit set-point step: the heading the autopilot steers to, rad per rad."""
    duration = default_horizon(p) if duration_s is None else float(duration_s)
    t = np.linspace(0.0, duration, int(n))
    resp = control.forced_response(heading_system(p, autopilot), T=t, U=np.ones_like(t))
    return t, np.asarray(resp.outputs, dtype=float).ravel()


def critical_gain(p: NomotoParams, upper: float = 1e4, tol: float = 1e-6,
                  autopilot: ap.Autopilot = ap.P) -> float | None:
    """Smallest k_p (rad/rad) at which a closed-loop pole reaches the imaginary axis, or None.

    Found by bisection on the largest real part of the closed-loop poles,
    which grows from the open-loop value (the integrator at 0, three stable
    poles) as the gain rises; None when the loop stays stable up to ``upper``.
    With PD or PID (k_d, k_i, T_f held) the search starts from the current
    k_p, which must give a stable loop: it is the gain at which raising k_p
    from here loses stability (a PID loop is also unstable at too low a k_p,
    so the search from 0 would not be the limit a student crosses).
    """
    def worst(k):
        return float(ap.closed_loop_poles(p.with_(k_p=k), autopilot).real.max())

    lo, hi = 0.0, 1.0
    if autopilot.kind != "p":
        if p.k_p <= 0 or worst(p.k_p) >= 0:
            return None
        lo, hi = p.k_p, 2.0 * p.k_p
    while worst(hi) < 0:
        lo, hi = hi, hi * 2
        if hi > upper:
            return None
    while hi - lo > tol * hi:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if worst(mid) < 0 else (lo, mid)
    return hi
