"""Exact linear simulation (article Eq. 1, 3, 5): the first-order-hold solution without a Python loop.

* :func:`simulate_exact` — the linear closed loop with the P autopilot,
  exact for inputs that are linear between samples (first-order hold, the
  same discretisation as ``control.forced_response``) but without a per-step
  loop: the FOH recursion is diagonalised and each mode is one first-order
  IIR filter (:mod:`workbench.simulation.discrete`). Modes keep the gain of poles at
  z ≈ 1 − 2e-4 exact to rounding: on the 300 000-sample cargo run this
  agrees with ``forced_response`` to 4e-14 rad. Defective or
  ill-conditioned modal bases (e.g. T1 = T2) fall back to a block-lifted
  recursion.
* :func:`plant_response` — Eq. 1 alone, measured rudder δ as input (FOH),
  for free-run heading prediction on validation data. Linear: H(r) is
  taken with its slope n1 at r = 0 (n3 plays no part).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from workbench.ship import autopilot, model
from workbench.simulation.discrete import FOH, foh, mix, propagate
from workbench.errors import InvalidParametersError
from workbench.data.checks import uniform_step
from workbench.data.records import Trajectory
from workbench.ship.vessels import NomotoParams


def _uniform_step(t) -> tuple[np.ndarray, float]:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise InvalidParametersError("time grid t must be a 1-D array of at least 2 samples")
    h = uniform_step(t)
    if h is None:
        raise InvalidParametersError("time grid t must be uniform and increasing")
    return t, h


def _series(name: str, value, n: int) -> np.ndarray:
    """A scalar or length-n array as a length-n float array."""
    if value is None or np.ndim(value) == 0:
        scalar = float(np.asarray(0.0 if value is None else value, dtype=float))
        if not np.isfinite(scalar):
            raise InvalidParametersError(f"{name} contains NaN or infinite values")
        return np.full(n, scalar)
    arr = np.asarray(value, dtype=float)
    if arr.shape != (n,):
        raise InvalidParametersError(f"{name} must be a scalar or have {n} samples, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise InvalidParametersError(f"{name} contains NaN or infinite values")
    return arr


@lru_cache(maxsize=32)
def _closed_loop_foh(p: NomotoParams, h: float):
    sys = model.closed_loop(p)
    return foh(sys.A, sys.B, h), np.asarray(sys.C), np.asarray(sys.D)


@lru_cache(maxsize=32)
def _plant_foh(p: NomotoParams, h: float) -> FOH:
    """State [ψ, r, r'], input δ + δ0 (FOH) and its rate δ' (piecewise constant)."""
    tt = p.T1 * p.T2
    a = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, -p.n1 / tt, -(p.T1 + p.T2) / tt]])
    b = np.array([[0.0], [0.0], [p.K / tt]])
    return foh(a, b, h, extra_zoh=b * p.T3)


def _trajectory(p, t, x, r_ddot, delta_dot, delta_cmd, psi_set) -> Trajectory:
    """``x`` is 4×N: rows ψ, r, r', δ."""
    return Trajectory(t=t, psi=x[0].copy(), r=x[1].copy(), r_dot=x[2].copy(), r_ddot=r_ddot,
                      delta=x[3].copy(), delta_dot=delta_dot, delta_cmd=delta_cmd,
                      psi_set=psi_set, params=p)


def _initial_state(x0, size: int = 4) -> np.ndarray:
    x = np.zeros(size) if x0 is None else np.asarray(x0, dtype=float).reshape(-1)
    if x.shape != (size,) or not np.all(np.isfinite(x)):
        raise InvalidParametersError(f"x0 must hold {size} finite numbers, got {x0!r}")
    return x


# --------------------------------------------------------------------------- exact linear runs

def exact_chunk(p, h, t, u, xi0):
    """One chunk of the exact loop from ξ[0] = xi0; returns (trajectory, ξ[N], Γ1)."""
    disc, c, d = _closed_loop_foh(p, h)
    x, xi_end = propagate(disc, u, xi0)
    y_extra = mix(c[4:], x) + mix(d[4:], u)
    traj = _trajectory(p, t, x, y_extra[0], y_extra[1], y_extra[2], u[0].copy())
    return traj, xi_end, disc.gamma1


def simulate_exact(params: NomotoParams, t, psi_set, psi_noise=None, delta_bias=0.0, x0=None) -> Trajectory:
    """Exact closed-loop response (Eq. 1, 3, 5) for inputs linear between samples.

    Parameters
    ----------
    params : the vessel; its closed loop must be stable.
    t : uniform time grid, s.
    psi_set : heading set-point ψ_set at the samples, rad (array or scalar).
    psi_noise : heading-sensor error the autopilot sees, rad (array, scalar or None).
    delta_bias : rudder bias δ0, rad (array or scalar).
    x0 : initial state [ψ, r, r', δ] (default zeros).

    Raises
    ------
    UnstableParametersError if the closed loop has a pole in the right half plane.
    """
    autopilot.require_stable(params)
    t, h = _uniform_step(t)
    n = t.size
    u = np.vstack([_series("psi_set", psi_set, n), _series("psi_noise", psi_noise, n),
                         _series("delta_bias", delta_bias, n)])
    disc, _, _ = _closed_loop_foh(params, h)
    xi0 = _initial_state(x0) - disc.gamma1 @ u[:, 0]
    return exact_chunk(params, h, t, u, xi0)[0]


def plant_response(params: NomotoParams, t, delta, x0=None, delta_bias=0.0):
    """Heading response of Eq. 1 to a measured rudder angle δ (FOH, exact).

    r/δ = K·(1 + T3·s)/((1 + T1·s)(1 + T2·s)), ψ' = r. The steering gear and
    autopilot play no part: δ is the input.

    Parameters
    ----------
    t : uniform time grid, s.
    delta : rudder angle, rad, one per sample.
    x0 : [ψ, r, r'] at t[0] with δ(t[0]) = delta[0] already acting
        (default zeros). A rudder step at t[0] from rest therefore starts
        from r' = K·T3·Δδ/(T1·T2), not 0.
    delta_bias : δ0 added to δ, rad.

    Returns
    -------
    psi, r, r_dot, r_ddot : arrays, rad, rad/s, rad/s², rad/s³. r_ddot uses
    δ' from central differences of δ.
    """
    t, h = _uniform_step(t)
    u = (_series("delta", delta, t.size) + _series("delta_bias", delta_bias, t.size))[None, :]
    disc = _plant_foh(params, h)
    xi0 = _initial_state(x0, 3) - disc.gamma1 @ u[:, 0]
    x, _ = propagate(disc, u, xi0)
    psi, r, r_dot = x
    r_ddot = model.r_ddot(params, r, r_dot, u[0], np.gradient(u[0], h))
    return psi.copy(), r.copy(), r_dot.copy(), r_ddot
