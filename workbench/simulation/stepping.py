"""The per-sample loop: digital autopilot, steering-gear limits, disturbance, nonlinear Eq. 1.

Implements Eq. 1 (with H(r) = n1·r + n3·r³, :func:`workbench.ship.model.r_ddot`),
Eq. 3 with the limits of :mod:`workbench.ship.gear`, and the autopilots of
:mod:`workbench.ship.autopilot` (or the zigzag logic, or an open-loop command),
all through the per-sample law of :mod:`workbench.simulation.controller`.

At each sample k the autopilot reads the measured heading ψ[k] + n[k]
(sensor error and wave-induced yaw) and computes δ_c[k]; the set-point, the
measurement error and the rudder-equivalent disturbance δ_e[k] are held over
the step. The step to k+1 is then integrated by

* with the P autopilot inside the gear's limits, the
  **exact** step of the loop closed continuously (as in the exact path, so
  limits that never bind change nothing). Its inputs are linear between
  samples; the chunk's last step needs the next chunk's first input, so it
  ends ``foh_pending`` and the caller adds Γ1·u[n];
* otherwise the **exact** solution for the command
  δ_c[k] clipped and held over the step (digital PD/PID, zigzag, open-loop
  commands, a saturated P loop; gear and plant discretised together by one
  matrix exponential), or, while the rate limit is active, the exact
  response to the resulting rudder ramp — so a rate-limited step is a ramp
  of exactly the limit slope.

The linear part of Eq. 1 uses H's slope n1, so every step above is exact for
any n1. The cubic part of H enters as a rudder-equivalent input
N = −n3·r³/K, taken linear over the step between N[k] and its extrapolation
2·N[k] − N[k−1]: the exponential Adams–Bashforth 2 scheme, global error
O(Δt²) in the cubic term alone (tests/test_stepping.py halves Δt against
scipy's DOP853). It costs a few multiplications per sample, where RK4 would
cost four evaluations of Eq. 1.

A zigzag reverses the rudder at the instant the heading crosses its
threshold, not at the next sample: the step that carries the heading through
it is taken again in two parts (:mod:`workbench.simulation.switching`), so the
zigzag measures do not depend on Δt (0.05 s and 0.01 s agree within 0.001°).

With a PD/PID autopilot the stream runs most of a chunk as vectorised
stretches of this same recursion (:mod:`workbench.simulation.stretch`, equal to this loop
to rounding) and hands the samples around each limit event to this loop.

A state outside its physical range (|r| > 1 rad/s, |r'| > 10 rad/s²,
|δ| > 90°, |ψ| > 10⁶ rad, or not finite) stops the loop: the remaining
samples hold the last good state and are flagged ``diverged``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from workbench.ship import model
from workbench.ship.autopilot import P, Autopilot
from workbench.simulation.discrete import foh, zoh
from workbench.simulation.exact import _closed_loop_foh, _plant_foh
from workbench.simulation.controller import ControllerState, SampledController, Zigzag
from workbench.simulation.switching import reversal_step
from workbench.ship.gear import RudderLimits
from workbench.ship.vessels import NomotoParams

#: Physical range of the states; beyond it the simulation stops (see the module docstring).
R_MAX, R_DOT_MAX, DELTA_MAX, PSI_MAX = 1.0, 10.0, math.pi / 2, 1e6


@dataclass
class Chunk:
    """Per-sample output of :func:`run_chunk` (arrays of n) and the memory after it."""

    states: np.ndarray       # n×4: ψ, r, r', δ
    rate: np.ndarray         # δ'
    cmd: np.ndarray          # δ_c applied (after the angle limit)
    saturated: np.ndarray
    rate_limited: np.ndarray
    diverged: np.ndarray
    x_end: np.ndarray        # state after the chunk, less Γ1·u[n] when ``foh_pending``
    controller: ControllerState
    zigzag: Zigzag | None
    diverged_reason: str | None
    foh_pending: bool = False
    analog_step: tuple | None = None  # the last step's inputs when it was an analog P step
    residual: float | None = None     # cubic residual at the last sample (AB2 memory)


@lru_cache(maxsize=32)
def _step_matrices(p: NomotoParams, h: float):
    """Tuples of floats for the exact linear steps (pure-Python arithmetic beats numpy at 4×4).

    The linear part of Eq. 1 has H's slope n1; the cubic residual enters like the
    rudder-equivalent disturbance, so each step also gets its FOH columns for it.
    """
    a, b_cmd, b_bias = model.plant_matrices(p)
    phi, gamma = zoh(a, np.column_stack([b_cmd, b_bias]), h)
    residual = foh(a, b_bias[:, None], h)
    held = tuple(tuple(row) for row in np.hstack([phi, gamma, residual.gamma0, residual.gamma1]))
    ramp = _plant_foh(p, h)
    # Ramp step of the plant: x3[k+1] = Φ3·x3 + Γ0'·u[k] + Γ1'·u[k+1], u = δ + δ0.
    ramp_rows = tuple(tuple(row) for row in np.hstack([ramp.phi, ramp.gamma0, ramp.gamma1]))
    # The P loop closed continuously, inputs [ψ_set, n, δ0] linear between samples (FOH), as
    # in the exact path: x[k+1] = Φ·x[k] + Γ0·u[k] + Γ1·u[k+1].
    loop = _closed_loop_foh(p, h)[0]
    closed = tuple(tuple(row) for row in np.hstack([loop.phi, loop.gamma0, loop.gamma1]))
    return held, ramp_rows, closed


def _out_of_range(psi, r, rd, d) -> str:
    return (f"simulation stopped: a state left its physical range (ψ {psi:.3g} rad, r {r:.3g} rad/s, "
            f"r' {rd:.3g} rad/s², δ {math.degrees(d):.3g}°); the loop is unstable, reset to start again")


def run_chunk(p: NomotoParams, h: float, x, kind: str, drive: np.ndarray, seen: np.ndarray,
              bias: np.ndarray, limits: RudderLimits | None, autopilot: Autopilot = P,
              controller: ControllerState = ControllerState(), zigzag: Zigzag | None = None,
              analog_step: tuple | None = None, residual: float | None = None) -> Chunk:
    """Simulate ``drive.size`` samples from state ``x`` (see the module docstring).

    kind: ``"heading"`` (drive = ψ_set, the autopilot closes the loop),
    ``"rudder"`` (drive = δ_c, open loop) or ``"zigzag"``. ``seen`` is what
    the autopilot or zigzag logic sees on top of ψ (sensor error + wave yaw);
    ``bias`` the rudder-equivalent disturbance δ_e, rad. ``analog_step`` and
    ``residual`` are the previous chunk's: the analog P step that led to ``x``
    (taken again with the command held if ``x`` is beyond a limit) and the
    cubic residual at the previous sample (for the AB2 extrapolation).
    """
    held, ramp, closed = _step_matrices(p, h)
    ((q00, q01, q02, q03, q04, q05, q06, q07, q08, q09), (q10, q11, q12, q13, q14, q15, q16, q17, q18, q19),
     (q20, q21, q22, q23, q24, q25, q26, q27, q28, q29), (q30, q31, q32, q33, q34, q35, q36, q37, q38, q39)) = closed
    ((a00, a01, a02, a03, c0, b0, m00, m01), (a10, a11, a12, a13, c1, b1, m10, m11),
     (a20, a21, a22, a23, c2, b2, m20, m21), (a30, a31, a32, a33, c3, b3, m30, m31)) = held
    ((f00, f01, f02, g00, g01), (f10, f11, f12, g10, g11), (f20, f21, f22, g20, g21)) = ramp
    n = drive.size
    states, rates, cmds, sats, rlims = [], [], [], [], []
    tm = p.T_m
    cubic = p.n3 / p.K if p.n3 else 0.0  # residual −n3·r³ of H, as a rudder angle: −n3·r³/K
    analog_p = kind == "heading" and not autopilot.has_derivative and not autopilot.has_integral
    max_angle = limits.max_angle if limits else math.inf
    max_rate = limits.max_rate if limits else math.inf
    law = SampledController(p, h, autopilot, kind, max_angle, controller, zigzag)
    command, switch = law.command, law.switch
    psi, r, rd, d = (float(v) for v in x)
    is_zigzag = kind == "zigzag"
    reason = None
    drives, seens, biases = drive.tolist(), seen.tolist(), bias.tolist()
    pending = False  # the last step still lacks its Γ1·u[n] term (added by the caller)
    res = res_next = 0.0
    res_prev = residual
    prev = analog_step if analog_p else None
    # Bound methods and bounds as locals: the loop body runs once per sample.
    add_state, add_cmd, add_sat, add_rlim, add_rate = (states.append, cmds.append, sats.append, rlims.append,
                                                       rates.append)
    r_max, d_max, rd_max, psi_max = R_MAX, DELTA_MAX, R_DOT_MAX, PSI_MAX

    for k, drv, nz, b in zip(range(n), drives, seens, biases):
        c, u = command(drv, psi + nz)
        if prev is not None:
            # The analog step into this sample assumed the gear stayed inside its limits; if the
            # command here is beyond one, the limit bound within that step: take it again with
            # the previous command held (the same decision whatever the chunking).
            if c != u or abs(c - d) > max_rate * tm:
                psi0, r0, rd0, d0, c0_, b0_, n0_, n1_ = prev
                psi, r, rd, d = (a00 * psi0 + a01 * r0 + a02 * rd0 + a03 * d0 + c0 * c0_ + b0 * b0_ + m00 * n0_ + m01 * n1_,
                                 a10 * psi0 + a11 * r0 + a12 * rd0 + a13 * d0 + c1 * c0_ + b1 * b0_ + m10 * n0_ + m11 * n1_,
                                 a20 * psi0 + a21 * r0 + a22 * rd0 + a23 * d0 + c2 * c0_ + b2 * b0_ + m20 * n0_ + m21 * n1_,
                                 a30 * psi0 + a31 * r0 + a32 * rd0 + a33 * d0 + c3 * c0_ + b3 * b0_ + m30 * n0_ + m31 * n1_)
                c, u = command(drv, psi + nz)  # the P law keeps no memory but the measurement it replaces
            prev = None
        if cubic:
            # Exponential Adams–Bashforth 2: the residual linear between its value now and
            # its extrapolation 2·N[k] − N[k−1].
            res = -cubic * r * r * r
            res_next = 2.0 * res - (res if res_prev is None else res_prev)
            res_prev = res
        sat = c != u
        rate = (c - d) / tm
        add_state((psi, r, rd, d))
        add_cmd(c)
        add_sat(sat)
        limited = not (-max_rate <= rate <= max_rate)
        add_rlim(limited)
        if analog_p and not (limited or sat):
            # Inside the gear's limits the P loop is linear: the exact step of the loop closed
            # continuously, as the exact path has it (limits that never bind change nothing).
            add_rate(rate)
            prev = (psi, r, rd, d, c, b, res, res_next)
            if k + 1 < n:
                s1, e1 = drives[k + 1], seens[k + 1]
                w1 = biases[k + 1] + res_next
            else:
                s1, e1, w1, pending = 0.0, 0.0, res_next, True
            w0 = b + res
            psi, r, rd, d = (
                q00 * psi + q01 * r + q02 * rd + q03 * d + q04 * drv + q05 * nz + q06 * w0 + q07 * s1 + q08 * e1 + q09 * w1,
                q10 * psi + q11 * r + q12 * rd + q13 * d + q14 * drv + q15 * nz + q16 * w0 + q17 * s1 + q18 * e1 + q19 * w1,
                q20 * psi + q21 * r + q22 * rd + q23 * d + q24 * drv + q25 * nz + q26 * w0 + q27 * s1 + q28 * e1 + q29 * w1,
                q30 * psi + q31 * r + q32 * rd + q33 * d + q34 * drv + q35 * nz + q36 * w0 + q37 * s1 + q38 * e1 + q39 * w1)
        elif not limited:
            add_rate(rate)
            psi, r, rd, d = (a00 * psi + a01 * r + a02 * rd + a03 * d + c0 * c + b0 * b + m00 * res + m01 * res_next,
                             a10 * psi + a11 * r + a12 * rd + a13 * d + c1 * c + b1 * b + m10 * res + m11 * res_next,
                             a20 * psi + a21 * r + a22 * rd + a23 * d + c2 * c + b2 * b + m20 * res + m21 * res_next,
                             a30 * psi + a31 * r + a32 * rd + a33 * d + c3 * c + b3 * b + m30 * res + m31 * res_next)
        else:
            rate = max_rate if rate > 0 else -max_rate
            d1 = d + rate * h
            if (d1 - c) * (d - c) < 0:  # the ramp reaches the command within the step
                d1 = c
                rate = (d1 - d) / h
            add_rate(rate)
            u0, u1 = d + b + res, d1 + b + res_next
            psi, r, rd = (f00 * psi + f01 * r + f02 * rd + g00 * u0 + g01 * u1,
                          f10 * psi + f11 * r + f12 * rd + g10 * u0 + g11 * u1,
                          f20 * psi + f21 * r + f22 * rd + g20 * u0 + g21 * u1)
            d = d1
        if is_zigzag and (crossed := switch(psi, nz)) is not None:
            # The execute at the crossing instant, not at the next sample (workbench.simulation.switching).
            level, direction, new = crossed
            (psi, r, rd, d), _ = reversal_step(p, h, states[-1], (psi, r, rd, d), level, direction, c, new,
                                               b + res, max_rate)
        if not (-r_max <= r <= r_max and -d_max <= d <= d_max and -rd_max <= rd <= rd_max
                and -psi_max <= psi <= psi_max):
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
    ok = pending and not reason
    memory, zig_memory = law.memory()
    return Chunk(np.array(states).reshape(n, 4), np.array(rates), np.array(cmds), np.array(sats, dtype=bool),
                 np.array(rlims, dtype=bool), diverged, np.array([psi, r, rd, d]), memory, zig_memory, reason, ok,
                 prev if ok else None, res_prev)
