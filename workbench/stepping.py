"""The per-sample loop: digital autopilot, steering-gear limits, disturbance, nonlinear Eq. 1.

Implements Eq. 1 (with H(r) = n1·r + n3·r³, :func:`workbench.model.r_ddot`),
Eq. 3 with the limits of :mod:`workbench.steering`, and the autopilots of
:mod:`workbench.autopilot` (or the zigzag logic, or an open-loop command).

The autopilot is digital: at each sample k it reads the measured heading
ψ[k] + n[k] (sensor error and wave-induced yaw), computes δ_c[k], clips it at
the angle limit and holds it over the step, as is the rudder-equivalent
disturbance δ_e[k]. The step to k+1 is then integrated by

* the **exact** solution for the held command when H is linear (the gear
  and plant discretised together by one matrix exponential), or, while the
  rate limit is active, the exact response to the resulting rudder ramp —
  so a rate-limited step is a ramp of exactly the limit slope;
* **classical RK4** with δ_c and δ_e held, when H is nonlinear (n1 ≠ 1 or
  n3 ≠ 0): the gear rate ``clip((δ_c − δ)/T_m, ±δ'_max)`` is evaluated in
  every stage. Global error O(Δt⁴) while the rate limit is not switching
  (tests/test_stepping.py halves Δt against a finer reference).

A state outside its physical range (|r| > 1 rad/s, |r'| > 10 rad/s²,
|δ| > 90°, |ψ| > 10⁶ rad, or not finite) stops the loop: the remaining
samples hold the last good state and are flagged ``diverged``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np
import scipy.linalg

from . import model
from .autopilot import P, Autopilot
from .exact import _plant_foh
from .steering import RudderLimits
from .vessels import NomotoParams

#: Physical range of the states; beyond it the simulation stops (see the module docstring).
R_MAX, R_DOT_MAX, DELTA_MAX, PSI_MAX = 1.0, 10.0, math.pi / 2, 1e6


@dataclass(frozen=True)
class ControllerState:
    """Digital autopilot memory: integral I (rad), filtered derivative ψ̇_f (rad/s), last ψ_meas."""

    integral: float = 0.0
    derivative: float = 0.0
    last_meas: float | None = None


@dataclass(frozen=True)
class Zigzag:
    """Zigzag switching memory: rudder sign, initial heading, rudder and threshold (rad)."""

    sign: float
    psi0: float
    rudder: float
    threshold: float


@dataclass
class Chunk:
    """Per-sample output of :func:`run_chunk` (arrays of n) and the memory after it."""

    states: np.ndarray       # n×4: ψ, r, r', δ
    rate: np.ndarray         # δ'
    cmd: np.ndarray          # δ_c applied (after the angle limit)
    saturated: np.ndarray
    rate_limited: np.ndarray
    diverged: np.ndarray
    x_end: np.ndarray
    controller: ControllerState
    zigzag: Zigzag | None
    diverged_reason: str | None


@lru_cache(maxsize=32)
def _step_matrices(p: NomotoParams, h: float):
    """Tuples of floats for the exact linear steps (pure-Python arithmetic beats numpy at 4×4)."""
    a, b_cmd, b_bias = model.plant_matrices(p)
    big = np.zeros((6, 6))
    big[:4, :4] = a * h
    big[:4, 4] = b_cmd * h
    big[:4, 5] = b_bias * h
    e = scipy.linalg.expm(big)
    held = tuple(tuple(row) for row in np.hstack([e[:4, :4], e[:4, 4:6]]))
    ramp = _plant_foh(p, h)
    # Ramp step of the plant: x3[k+1] = Φ3·x3 + Γ0'·u[k] + Γ1'·u[k+1], u = δ + δ0.
    ramp_rows = tuple(tuple(row) for row in np.hstack([ramp.phi, ramp.gamma0, ramp.gamma1]))
    return held, ramp_rows


def _out_of_range(psi, r, rd, d) -> str:
    return (f"simulation stopped: a state left its physical range (ψ {psi:.3g} rad, r {r:.3g} rad/s, "
            f"r' {rd:.3g} rad/s², δ {math.degrees(d):.3g}°); the loop is unstable, reset to start again")


def run_chunk(p: NomotoParams, h: float, x, kind: str, drive: np.ndarray, seen: np.ndarray,
              bias: np.ndarray, limits: RudderLimits | None, autopilot: Autopilot = P,
              controller: ControllerState = ControllerState(), zigzag: Zigzag | None = None) -> Chunk:
    """Simulate ``drive.size`` samples from state ``x`` (see the module docstring).

    kind: ``"heading"`` (drive = ψ_set, the autopilot closes the loop),
    ``"rudder"`` (drive = δ_c, open loop) or ``"zigzag"``. ``seen`` is what
    the autopilot or zigzag logic sees on top of ψ (sensor error + wave yaw);
    ``bias`` the rudder-equivalent disturbance δ_e, rad.
    """
    held, ramp = _step_matrices(p, h)
    ((a00, a01, a02, a03, c0, b0), (a10, a11, a12, a13, c1, b1),
     (a20, a21, a22, a23, c2, b2), (a30, a31, a32, a33, c3, b3)) = held
    ((f00, f01, f02, g00, g01), (f10, f11, f12, g10, g11), (f20, f21, f22, g20, g21)) = ramp
    n = drive.size
    states, rates, cmds, sats, rlims = [], [], [], [], []
    tm, sign_k = p.T_m, math.copysign(1.0, p.K)
    gain = sign_k * p.k_p
    K, T3, tt, t12, n1, n3 = p.K, p.T3, p.T1 * p.T2, p.T1 + p.T2, p.n1, p.n3
    linear = p.is_linear
    max_angle = limits.max_angle if limits else math.inf
    max_rate = limits.max_rate if limits else math.inf
    use_d, use_i = autopilot.has_derivative, autopilot.has_integral
    k_d, k_i, t_f = autopilot.k_d, autopilot.k_i, autopilot.T_f
    t_t = autopilot.tracking_time(p.k_p)
    integral, deriv, last_meas = controller.integral, controller.derivative, controller.last_meas
    zig = zigzag or Zigzag(1.0, 0.0, 0.0, 0.0)
    zig_sign = zig.sign
    psi, r, rd, d = (float(v) for v in x)
    is_heading, is_rudder = kind == "heading", kind == "rudder"
    reason = None
    half = 0.5 * h

    def rhs(r_, rd_, d_, c_, b_):
        rate_ = (c_ - d_) / tm
        if rate_ > max_rate:
            rate_ = max_rate
        elif rate_ < -max_rate:
            rate_ = -max_rate
        return rd_, (K * (d_ + b_ + T3 * rate_) - n1 * r_ - n3 * r_ * r_ * r_ - t12 * rd_) / tt, rate_

    for drv, nz, b in zip(drive.tolist(), seen.tolist(), bias.tolist()):
        meas = psi + nz
        if is_heading:
            u = gain * (drv - meas)
            if use_d:
                if last_meas is not None:
                    deriv = (t_f * deriv + (meas - last_meas)) / (t_f + h)
                u -= sign_k * k_d * deriv
            last_meas = meas
            if use_i:
                u += integral
            c = u
        elif is_rudder:
            c = u = drv
        else:
            change = meas - zig.psi0
            if zig_sign > 0 and change >= zig.threshold:
                zig_sign = -1.0
            elif zig_sign < 0 and change <= -zig.threshold:
                zig_sign = 1.0
            c = u = zig_sign * zig.rudder * sign_k
        sat = False
        if c > max_angle:
            c, sat = max_angle, True
        elif c < -max_angle:
            c, sat = -max_angle, True
        if is_heading and use_i:
            integral += h * (sign_k * k_i * (drv - meas) + (c - u) / t_t)
        rate = (c - d) / tm
        states.append((psi, r, rd, d))
        cmds.append(c)
        sats.append(sat)
        limited = not (-max_rate <= rate <= max_rate)
        if limited:
            rate = max_rate if rate > 0 else -max_rate
        rlims.append(limited)
        if not linear:
            # RK4, command and disturbance held over the step.
            k1r, k1rd, k1d = rhs(r, rd, d, c, b)
            k2r, k2rd, k2d = rhs(r + half * k1r, rd + half * k1rd, d + half * k1d, c, b)
            k3r, k3rd, k3d = rhs(r + half * k2r, rd + half * k2rd, d + half * k2d, c, b)
            k4r, k4rd, k4d = rhs(r + h * k3r, rd + h * k3rd, d + h * k3d, c, b)
            psi += h / 6 * (r + 2 * (r + half * k1r) + 2 * (r + half * k2r) + r + h * k3r)
            r += h / 6 * (k1r + 2 * k2r + 2 * k3r + k4r)
            rd += h / 6 * (k1rd + 2 * k2rd + 2 * k3rd + k4rd)
            d += h / 6 * (k1d + 2 * k2d + 2 * k3d + k4d)
            rates.append(rate)
        elif not limited:
            rates.append(rate)
            psi, r, rd, d = (a00 * psi + a01 * r + a02 * rd + a03 * d + c0 * c + b0 * b,
                             a10 * psi + a11 * r + a12 * rd + a13 * d + c1 * c + b1 * b,
                             a20 * psi + a21 * r + a22 * rd + a23 * d + c2 * c + b2 * b,
                             a30 * psi + a31 * r + a32 * rd + a33 * d + c3 * c + b3 * b)
        else:
            d1 = d + rate * h
            if (d1 - c) * (d - c) < 0:  # the ramp reaches the command within the step
                d1 = c
                rate = (d1 - d) / h
            rates.append(rate)
            u0, u1 = d + b, d1 + b
            psi, r, rd = (f00 * psi + f01 * r + f02 * rd + g00 * u0 + g01 * u1,
                          f10 * psi + f11 * r + f12 * rd + g10 * u0 + g11 * u1,
                          f20 * psi + f21 * r + f22 * rd + g20 * u0 + g21 * u1)
            d = d1
        if not (abs(r) <= R_MAX and abs(rd) <= R_DOT_MAX and abs(d) <= DELTA_MAX and abs(psi) <= PSI_MAX):
            reason = _out_of_range(psi, r, rd, d)
            psi, r, rd, d = states[-1]
            break
    done = len(states)
    diverged = np.zeros(n, dtype=bool)
    if done < n:  # hold the last good state, flagged
        diverged[done - 1:] = True
        states += [states[-1]] * (n - done)
        cmds += [cmds[-1]] * (n - done)
        rates[-1:] = [0.0] * (n - done + 1)
        sats += [sats[-1]] * (n - done)
        rlims += [False] * (n - done)
    return Chunk(np.array(states).reshape(n, 4), np.array(rates), np.array(cmds), np.array(sats, dtype=bool),
                 np.array(rlims, dtype=bool), diverged, np.array([psi, r, rd, d]),
                 ControllerState(integral, deriv, last_meas),
                 replace(zig, sign=zig_sign) if zigzag else None, reason)
