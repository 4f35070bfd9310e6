"""Vectorised stretches of the digital PD/PID loop between limit events (Eq. 1, 3 and the autopilots).

The per-sample loop of :mod:`workbench.simulation.stepping` runs the digital PD/PID
autopilot with its command held over each step. While the gear stays inside
its angle and rate limits that loop is a *linear* recursion in the state
z = [ψ, r, r', δ, ψ̇_f, I, ψ_meas,prev] with inputs w = [ψ_set, n, δ_e, N, N̂]
(N the cubic residual −n3·r³/K at the sample, N̂ = 2·N[k] − N[k−1] its
extrapolation, as in the loop's exponential AB2 step)::

    z[k+1] = M·z[k] + B·w[k],   δ_c[k] = u_z·z[k] + u_w·w[k]

(the controller's rows and the command are
:func:`workbench.simulation.controller.digital_law_map`, the per-sample
law written as matrices; the plant's are the held step's), so a stretch of samples is computed without a Python loop
(:func:`workbench.simulation.discrete.run_lifted`: a few matrix products per block of samples). The
cubic residual depends on r itself; it is found by Picard iteration on r
over the stretch (r = r_lin + g_N ∗ N + g_N̂ ∗ N̂, convolutions with the
impulse responses). The map is strictly causal, so the iteration converges
on any finite stretch; it stops when r changes by less than a few units of
rounding, and the stretch is handed back to the per-sample loop when it
does not within :data:`MAX_ITERATIONS`.

The stretch is then checked sample by sample with the loop's own tests: the
first sample whose command is beyond the angle limit, whose gear rate is
beyond the rate limit, or whose next state leaves its physical range ends
it, and the per-sample loop takes over from that sample (so a limit binds
exactly where it would in the loop). :func:`run_digital` alternates the two.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from workbench.ship.autopilot import Autopilot
from workbench.simulation.controller import digital_law_map
from workbench.simulation.discrete import Lifted, lift, run_lifted
from workbench.simulation.stepping import (DELTA_MAX, PSI_MAX, R_DOT_MAX, R_MAX, Chunk, ControllerState, _step_matrices, run_chunk)
from workbench.ship.gear import RudderLimits
from workbench.ship.vessels import NomotoParams

#: Longest stretch tried at once (the impulse responses are computed to this length).
SEGMENT = 256
#: Shortest stretch worth vectorising: below it the per-sample loop costs less than the set-up.
MIN_STRETCH = 24
#: Samples the per-sample loop runs after a limit event before a stretch is tried again.
HANDOVER = 16
#: Block length of the lifted recursion (fastest for stretches of a few hundred samples).
_BLOCK = 20
#: The cubic residual's iteration has settled when r changes by less than this fraction of max |r|.
_SETTLED = 8 * np.finfo(float).eps
#: Picard iterations allowed for the cubic residual before the per-sample loop takes the stretch.
MAX_ITERATIONS = 12


@dataclass(frozen=True)
class _Loop:
    """The linear digital loop over one stretch length: recursion, command row, impulse responses."""

    lifted: Lifted         # z[k+1] = M·z[k] + B·w[k], block-lifted
    b: np.ndarray
    u_z: np.ndarray        # δ_c = u_z·z + u_w·w
    u_w: np.ndarray
    free_r: np.ndarray     # SEGMENT×7: r[k] = free_r[k]·z[0] + Σ_j (impulse_j ∗ w_j)[k]
    impulse: np.ndarray    # 3×SEGMENT: r's impulse responses to ψ_set, n and δ_e
    impulse_res: np.ndarray  # SEGMENT: to N, with N̂ = 2·N[k] − N[k−1] folded in
    impulse_before: np.ndarray  # SEGMENT: to the N[−1] that N̂[0] extrapolates from


def _loop(p: NomotoParams, h: float, autopilot: Autopilot) -> _Loop:
    """The last loop again when asked for the same objects (a stream asks once per chunk), else cached."""
    last = _last_loop
    if last and last[0] is p and last[1] == h and last[2] is autopilot:
        return last[3]
    loop = _build_loop(p, h, autopilot)
    _last_loop[:] = [p, h, autopilot, loop]
    return loop


_last_loop: list = []


@lru_cache(maxsize=8)
def _build_loop(p: NomotoParams, h: float, autopilot: Autopilot) -> _Loop:
    held = np.array(_step_matrices(p, h)[0])  # 4×8: Φ, b_cmd, b_bias, Γ0, Γ1 of the held step
    a_h, b_cmd, b_bias, m0, m1 = held[:, :4], held[:, 4], held[:, 5], held[:, 6], held[:, 7]
    m, b = np.zeros((7, 7)), np.zeros((7, 5))
    m[4:], b[4:], u_z, u_w = digital_law_map(p, h, autopilot)  # the per-sample loop's own law
    m[:4, :4] = a_h
    m[:4] += np.outer(b_cmd, u_z)
    b[:4] = np.outer(b_cmd, u_w)
    b[:4, 2] += b_bias
    b[:4, 3] += m0
    b[:4, 4] += m1
    # r[k] = e_r·M^k·z[0] + Σ_{i<k} e_r·M^{k−1−i}·B·w[i]: rows of M's powers, then Toeplitz.
    n = SEGMENT
    rows = np.empty((n, 7))
    rows[0] = np.eye(7)[1]
    for k in range(1, n):
        rows[k] = rows[k - 1] @ m
    impulse = np.zeros((5, n))
    impulse[:, 1:] = (rows[:-1] @ b).T
    # Σ_i g4[k−i]·(2·N[i] − N[i−1]) = Σ_i (2·g4[k−i] − g4[k−1−i])·N[i] − g4[k]·N[−1]
    folded = impulse[3] + 2.0 * impulse[4]
    folded[1:] -= impulse[4, :-1]
    return _Loop(lift(m, _BLOCK, b), b, u_z, u_w, rows, impulse[:3].copy(), folded, -impulse[4].copy())


def _stretch(p, h, x, drive, seen, bias, limits, autopilot, controller, residual):
    """The accepted prefix of a vectorised stretch: (samples, states n×4, rates, cmds, z_end, N_last),
    or None when the cubic residual's iteration did not settle."""
    n = drive.size
    loop = _loop(p, h, autopilot)
    last = controller.last_meas if controller.last_meas is not None else 0.0
    z0 = np.array([*x, controller.derivative, controller.integral, last])
    w = np.zeros((5, n))
    w[0], w[1], w[2] = drive, seen, bias
    cubic = p.n3 / p.K if p.n3 else 0.0
    if cubic:
        base = loop.free_r[:n] @ z0
        for j in range(3):
            base += np.convolve(loop.impulse[j, :n], w[j])[:n]
        r = base
        scale = _SETTLED * max(float(np.max(np.abs(r))), 1e-300)
        for _ in range(MAX_ITERATIONS):
            res = -cubic * r ** 3
            before = res[0] if residual is None else residual
            r_new = base + np.convolve(loop.impulse_res[:n], res)[:n] + before * loop.impulse_before[:n]
            change = np.max(np.abs(r_new - r))
            r = r_new
            if not change > scale:  # NaN (overflow) counts as unsettled
                break
        else:
            return None
        if not np.isfinite(change):
            return None
        res = -cubic * r ** 3
        before = res[0] if residual is None else residual
        w[3] = res
        w[4, 0] = 2.0 * res[0] - before
        w[4, 1:] = 2.0 * res[1:] - res[:-1]
    z, z_end = run_lifted(loop.lifted, w.T, z0)
    z = z.T
    cmd = loop.u_z @ z + loop.u_w @ w
    delta = z[3]
    rate = (cmd - delta) / p.T_m
    ok = np.ones(n, dtype=bool)
    if limits is not None:
        ok &= (cmd >= -limits.max_angle) & (cmd <= limits.max_angle)
        ok &= (rate >= -limits.max_rate) & (rate <= limits.max_rate)
    # The state after each step must stay in range (else the loop stops there).
    after = np.hstack([z[:4, 1:], z_end[:4, None]])
    ok &= np.all(np.abs(after) <= np.array([PSI_MAX, R_MAX, R_DOT_MAX, DELTA_MAX])[:, None], axis=0)
    bad = np.flatnonzero(~ok)
    j = n if bad.size == 0 else int(bad[0])
    if j == 0:
        return 0, None, None, None, None, residual
    z_next = z_end if j == n else z[:, j]
    return j, z[:4, :j].T, rate[:j], cmd[:j], z_next, (w[3, j - 1] if cubic else residual)


def run_digital(p: NomotoParams, h: float, x, drive: np.ndarray, seen: np.ndarray, bias: np.ndarray,
                limits: RudderLimits | None, autopilot: Autopilot, controller: ControllerState,
                residual: float | None) -> Chunk:
    """:func:`workbench.simulation.stepping.run_chunk` for the heading loop with a PD/PID autopilot: vectorised
    stretches while the gear is inside its limits, the per-sample loop around limit events."""
    n = drive.size
    states, rates, cmds, sats, rlims, divs = [], [], [], [], [], []
    x = np.asarray(x, dtype=float)
    reason, k = None, 0
    while k < n:
        m = min(n - k, SEGMENT)
        derivative_ready = controller.last_meas is not None or not autopilot.has_derivative
        if m >= MIN_STRETCH and derivative_ready:
            got = _stretch(p, h, x, drive[k:k + m], seen[k:k + m], bias[k:k + m], limits, autopilot,
                           controller, residual)
            if got is not None and got[0] > 0:
                j, part, rate, cmd, z_next, residual = got
                states.append(part)
                rates.append(rate)
                cmds.append(cmd)
                flags = np.zeros(j, dtype=bool)
                sats.append(flags)
                rlims.append(flags)
                divs.append(flags)
                x = z_next[:4].copy()
                controller = ControllerState(float(z_next[5]), float(z_next[4]), float(z_next[6]))
                k += j
                continue
        # After a limit event the loop takes a few samples; before the derivative filter has its
        # first measurement, just the one sample that gives it one.
        m = 1 if not derivative_ready else min(n - k, HANDOVER if m >= MIN_STRETCH else m)
        out = run_chunk(p, h, x, "heading", drive[k:k + m], seen[k:k + m], bias[k:k + m], limits, autopilot,
                        controller, None, None, residual)
        states.append(out.states)
        rates.append(out.rate)
        cmds.append(out.cmd)
        sats.append(out.saturated)
        rlims.append(out.rate_limited)
        divs.append(out.diverged)
        x, controller, residual = out.x_end, out.controller, out.residual
        k += m
        if out.diverged_reason:
            reason, rest = out.diverged_reason, n - k
            if rest:  # hold the last good state, flagged, as the loop does
                states.append(np.tile(out.states[-1], (rest, 1)))
                rates.append(np.zeros(rest))
                cmds.append(np.full(rest, out.cmd[-1]))
                sats.append(np.full(rest, out.saturated[-1]))
                rlims.append(np.zeros(rest, dtype=bool))
                divs.append(np.ones(rest, dtype=bool))
            break
    return Chunk(np.vstack(states), np.concatenate(rates), np.concatenate(cmds), np.concatenate(sats),
                 np.concatenate(rlims), np.concatenate(divs), x, controller, None, reason, False, None, residual)
