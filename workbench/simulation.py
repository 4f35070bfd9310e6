"""Simulation of the steering loop: Nomoto plant, steering gear, P autopilot, sensors.

Implements the article's (Zhu et al. 2022) Eq. 1 (corrected, method.md §1)
``T1·T2·r'' + (T1+T2)·r' + r = K·(δ + δ0 + T3·δ')``, Eq. 3 (steering gear
``T_m·δ' = δ_c − δ``) and Eq. 5 (autopilot ``δ_c = sign(K)·k_p·(ψ_set − ψ_meas)``).

Three ways to simulate, all on a uniform time grid:

* :func:`simulate_exact` — the linear closed loop, exact for inputs that are
  linear between samples (first-order hold, the same discretisation as
  ``control.forced_response``) but without a per-step Python loop: the FOH
  recursion is diagonalised and each mode is one first-order IIR filter
  (``scipy.signal.lfilter``). Modes keep the gain of poles at z ≈ 1 − 2e-4
  exact to rounding: on the 300 000-sample cargo run this agrees with
  ``forced_response`` to 4e-14 rad, whereas a second-order-section cascade
  built with ``ss2zpk``/``zpk2sos`` had a DC gain of 1.00095 and was off by
  9e-5 rad. Defective or ill-conditioned modal bases (e.g. T1 = T2) fall
  back to a block-lifted recursion.
* :func:`plant_response` — Eq. 1 alone, measured rudder δ as input (FOH),
  for free-run heading prediction on validation data.
* :func:`simulate_nonlinear` — rudder angle/rate limits, the zigzag manoeuvre
  and open-loop rudder commands, by a per-sample loop. Here the autopilot
  is digital: δ_c is computed from the sample ψ[k] and held over the step
  (50 Hz at Δt = 0.02 s), and each step is exact for that held command
  (steering gear and plant discretised together) or, while the rate limit
  is active, for the resulting rudder ramp.

:func:`run` picks the right one and adds the sensor model (:mod:`workbench.sensors`); :class:`StepSimulator`
streams chunks for the live app.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.linalg

from . import model
from .discrete import FOH, foh, mix, propagate
from .errors import InvalidParametersError
from .excitation import RudderLimits
from .records import Log, Trajectory
from .sensors import SensorModel, measure
from .vessels import NomotoParams

# --------------------------------------------------------------------------- helpers

def _uniform_step(t) -> tuple[np.ndarray, float]:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise InvalidParametersError("time grid t must be a 1-D array of at least 2 samples")
    h = (t[-1] - t[0]) / (t.size - 1)
    if not (h > 0) or np.max(np.abs(np.diff(t) - h)) > 1e-6 * h:
        raise InvalidParametersError("time grid t must be uniform and increasing")
    return t, float(h)


def _series(name: str, value, n: int) -> np.ndarray:
    """A scalar or length-n array as a length-n float array."""
    arr = np.broadcast_to(np.asarray(0.0 if value is None else value, dtype=float), (n,)) \
        if np.ndim(value) == 0 else np.asarray(value, dtype=float)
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

def _exact_chunk(p, h, t, u, xi0):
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
    model.require_stable(params)
    t, h = _uniform_step(t)
    n = t.size
    u = np.vstack([_series("psi_set", psi_set, n), _series("psi_noise", psi_noise, n),
                         _series("delta_bias", delta_bias, n)])
    disc, _, _ = _closed_loop_foh(params, h)
    xi0 = _initial_state(x0) - disc.gamma1 @ u[:, 0]
    return _exact_chunk(params, h, t, u, xi0)[0]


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


# --------------------------------------------------------------------------- nonlinear per-step runs

@lru_cache(maxsize=32)
def _step_matrices(p: NomotoParams, h: float):
    """Tuples of floats for the per-sample loop (pure-Python arithmetic is faster than numpy at 4×4)."""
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


def _nonlinear_chunk(p: NomotoParams, h: float, x, kind: str, drive: np.ndarray, noise: np.ndarray,
                     bias: np.ndarray, limits: RudderLimits | None, zigzag_state):
    """Per-sample loop; returns (x[0..N−1] N×4, δ', δ_c, state after, zigzag state after).

    kind: "heading" (drive = ψ_set), "rudder" (drive = δ_c) or "zigzag"
    (zigzag_state = [sign, ψ0, rudder rad, threshold rad]).
    """
    held, ramp = _step_matrices(p, h)
    # Matrix entries as local floats: the loop body is plain float arithmetic.
    ((a00, a01, a02, a03, c0, b0), (a10, a11, a12, a13, c1, b1),
     (a20, a21, a22, a23, c2, b2), (a30, a31, a32, a33, c3, b3)) = held
    ((f00, f01, f02, g00, g01), (f10, f11, f12, g10, g11), (f20, f21, f22, g20, g21)) = ramp
    n = drive.size
    states, rates, cmds = [], [], []
    gain, tm, sign_k = p.loop_gain, p.T_m, math.copysign(1.0, p.K)
    max_angle = limits.max_angle if limits else math.inf
    max_rate = limits.max_rate if limits else math.inf
    zig_sign, zig_psi0, zig_rudder, zig_turn = zigzag_state if zigzag_state else (1.0, 0.0, 0.0, 0.0)
    psi, r, rd, d = (float(v) for v in x)
    is_heading, is_rudder = kind == "heading", kind == "rudder"
    for k, (drv, nz, b) in enumerate(zip(drive.tolist(), noise.tolist(), bias.tolist())):
        if is_heading:
            c = gain * (drv - psi - nz)
        elif is_rudder:
            c = drv
        else:
            change = psi + nz - zig_psi0
            if zig_sign > 0 and change >= zig_turn:
                zig_sign = -1.0
            elif zig_sign < 0 and change <= -zig_turn:
                zig_sign = 1.0
            c = zig_sign * zig_rudder * sign_k
        if c > max_angle:
            c = max_angle
        elif c < -max_angle:
            c = -max_angle
        rate = (c - d) / tm
        states.append((psi, r, rd, d))
        cmds.append(c)
        if -max_rate <= rate <= max_rate:
            rates.append(rate)
            psi, r, rd, d = (a00 * psi + a01 * r + a02 * rd + a03 * d + c0 * c + b0 * b,
                             a10 * psi + a11 * r + a12 * rd + a13 * d + c1 * c + b1 * b,
                             a20 * psi + a21 * r + a22 * rd + a23 * d + c2 * c + b2 * b,
                             a30 * psi + a31 * r + a32 * rd + a33 * d + c3 * c + b3 * b)
        else:
            rate = max_rate if rate > 0 else -max_rate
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
    out = np.array(states).reshape(n, 4)
    rate_out, cmd_out = np.array(rates), np.array(cmds)
    zig_after = (zig_sign, zig_psi0, zig_rudder, zig_turn) if zigzag_state else None
    return out, rate_out, cmd_out, np.array([psi, r, rd, d]), zig_after


def _nonlinear_traj(p, t, out, rate, cmd, bias, psi_set) -> Trajectory:
    r_ddot = model.r_ddot(p, out[:, 1], out[:, 2], out[:, 3], rate, bias)
    return _trajectory(p, t, out.T, r_ddot, rate, cmd, psi_set)


def _drive(excitation, t, closed_loop: bool):
    """(kind, drive signal, ψ_set for the record) of an excitation on grid t."""
    if excitation.kind == "heading":
        sp = excitation.setpoint(t)
        return ("heading", sp, sp) if closed_loop else ("rudder", sp, np.full(t.shape, np.nan))
    nan = np.full(t.shape, np.nan)
    if excitation.kind == "rudder":
        return "rudder", excitation.rudder_command(t), nan
    return "zigzag", np.zeros(t.shape), nan


def simulate_nonlinear(params: NomotoParams, t, excitation, limits: RudderLimits | None = None,
                       psi_noise=None, delta_bias=0.0, closed_loop: bool = True, x0=None) -> Trajectory:
    """Per-sample simulation with zigzag switching, rudder limits or open-loop commands.

    ``closed_loop=False`` with a heading excitation feeds its signal to the
    rudder command directly (e.g. an open-loop sinusoidal rudder); rudder
    steps and the zigzag are open loop by nature. The autopilot and the
    zigzag logic see ψ + ``psi_noise``. Closed-loop runs require a stable loop.
    """
    t, h = _uniform_step(t)
    n = t.size
    kind, drive, psi_set = _drive(excitation, t, closed_loop)
    if kind == "heading":
        model.require_stable(params)
    x = _initial_state(x0)
    zig = None
    if kind == "zigzag":
        zig = (1.0, float(x[0]), np.deg2rad(excitation.rudder_deg), np.deg2rad(excitation.heading_deg))
    bias = _series("delta_bias", delta_bias, n)
    out, rate, cmd, _, _ = _nonlinear_chunk(params, h, x, kind, drive, _series("psi_noise", psi_noise, n),
                                            bias, limits, zig)
    return _nonlinear_traj(params, t, out, rate, cmd, bias, psi_set)


# --------------------------------------------------------------------------- streaming

class StepSimulator:
    """Chunked simulation for the live app, continuing exactly from chunk to chunk.

    With a closed-loop set-point and no rudder limits each chunk is the
    exact FOH solution (:func:`simulate_exact`), so consecutive chunks equal
    one long run; zigzag, open-loop commands and rudder limits use the
    per-sample loop of :func:`simulate_nonlinear`. A chunk covers the samples
    ``t, t+Δt, …, t+(n−1)·Δt`` and the next one starts at ``t+n·Δt``.

    Internally the state is kept as ξ with x[k] = ξ + G·u[k] (the FOH
    recursion needs the input at the sample to give the state there), so a
    change of parameters or of path takes effect without a jump.
    """

    def __init__(self, params: NomotoParams, dt: float = 0.02, excitation=None,
                 limits: RudderLimits | None = None, closed_loop: bool = True, x0=None):
        if not dt > 0:
            raise InvalidParametersError(f"dt must be positive, got {dt!r}")
        model.require_stable(params)
        self._params = params
        self.dt = float(dt)
        self.excitation = excitation
        self.limits = limits
        self.closed_loop = bool(closed_loop)
        self.reset(x0)

    @property
    def params(self) -> NomotoParams:
        return self._params

    @property
    def t(self) -> float:
        """Time of the next sample, s."""
        return self._k * self.dt

    @property
    def state(self) -> np.ndarray:
        """[ψ, r, r', δ] at the next sample (the set-point taken as the last one used)."""
        return self._xi + self._g_ref @ self._last_u

    def reset(self, x0=None) -> None:
        """Back to t = 0 with state ``x0`` (default zeros); the zigzag starts again."""
        self._k = 0
        self._xi = _initial_state(x0)
        self._g_ref = np.zeros((4, 3))
        self._last_u = np.zeros(3)
        self._zigzag = None

    def set_params(self, params: NomotoParams) -> None:
        """Switch vessel parameters from the next sample on.

        Raises UnstableParametersError (and keeps the current parameters and
        state) when the closed loop of ``params`` is unstable.
        """
        model.require_stable(params)
        self._params = params

    def set_excitation(self, excitation, closed_loop: bool | None = None) -> None:
        """Change the manoeuvre from the next sample on (a zigzag starts from the current heading)."""
        self.excitation = excitation
        if closed_loop is not None:
            self.closed_loop = bool(closed_loop)
        self._zigzag = None

    def set_limits(self, limits: RudderLimits | None) -> None:
        self.limits = limits

    def step(self, n_steps: int, psi_set=None, psi_noise=None, delta_bias=0.0) -> Trajectory:
        """Simulate the next ``n_steps`` samples.

        ``psi_set``: a function of the time array, an array of n_steps
        set-points (rad), or None to use the excitation (no excitation: hold
        ψ_set = 0). An explicit set-point always means closed loop.
        """
        n = int(n_steps)
        if n < 1:
            raise InvalidParametersError(f"n_steps must be at least 1, got {n_steps!r}")
        p, h = self._params, self.dt
        t = (self._k + np.arange(n)) * h
        noise = _series("psi_noise", psi_noise, n)
        bias = _series("delta_bias", delta_bias, n)
        if psi_set is not None or self.excitation is None:
            given = 0.0 if psi_set is None else (psi_set(t) if callable(psi_set) else psi_set)
            kind, drive = "heading", _series("psi_set", given, n)
            recorded = drive
        else:
            kind, drive, recorded = _drive(self.excitation, t, self.closed_loop)
        set_now = drive[0] if kind == "heading" else self._last_u[0]
        u_now = np.array([set_now, noise[0], bias[0]])
        if kind == "heading" and self.limits is None:
            u = np.vstack([drive, noise, bias])
            gamma1 = _closed_loop_foh(p, h)[0].gamma1
            xi0 = self._xi + (self._g_ref - gamma1) @ u_now
            traj, self._xi, self._g_ref = _exact_chunk(p, h, t, u, xi0)
            self._last_u = u[:, -1].copy()
        else:
            x = self._xi + self._g_ref @ u_now
            if kind == "zigzag" and self._zigzag is None:
                self._zigzag = (1.0, float(x[0]), np.deg2rad(self.excitation.rudder_deg),
                                np.deg2rad(self.excitation.heading_deg))
            out, rate, cmd, self._xi, zig = _nonlinear_chunk(p, h, x, kind, drive, noise, bias,
                                                             self.limits, self._zigzag)
            if kind == "zigzag":
                self._zigzag = zig
            self._g_ref = np.zeros((4, 3))
            self._last_u = np.array([drive[-1] if kind == "heading" else set_now, noise[-1], bias[-1]])
            traj = _nonlinear_traj(p, t, out, rate, cmd, bias, recorded)
        self._k += n
        return traj


# --------------------------------------------------------------------------- one entry point

def uses_exact(excitation, limits=None, closed_loop: bool = True) -> bool:
    """True when the run is linear (closed-loop set-point, no limits) and simulated exactly."""
    return excitation.kind == "heading" and closed_loop and limits is None


def run(params: NomotoParams, excitation, duration_s: float, dt: float = 0.02,
        sensor: SensorModel = SensorModel(), limits: RudderLimits | None = None, delta_bias: float = 0.0,
        closed_loop: bool = True, x0=None) -> tuple[Trajectory, Log]:
    """Simulate ``duration_s`` seconds (round(duration/dt) samples from t = 0) and measure it.

    Exact FOH simulation for a closed-loop set-point without limits,
    :func:`simulate_nonlinear` otherwise. The heading error the sensor
    records is the one the autopilot (or zigzag logic) sees.
    """
    if not (dt > 0 and duration_s >= 2 * dt):
        raise InvalidParametersError(f"need dt > 0 and duration ≥ 2·dt, got dt={dt!r}, duration={duration_s!r}")
    t = np.arange(int(round(duration_s / dt))) * dt
    errors = sensor.draw(t.size)
    if uses_exact(excitation, limits, closed_loop):
        traj = simulate_exact(params, t, excitation.setpoint(t), errors[0], delta_bias, x0)
    else:
        traj = simulate_nonlinear(params, t, excitation, limits, errors[0], delta_bias, closed_loop, x0)
    log = measure(traj, sensor, errors)
    log.meta.update(excitation=excitation.describe(), limits=limits.describe() if limits else "none",
                    delta_bias=float(delta_bias), closed_loop=bool(closed_loop and excitation.kind == "heading"),
                    duration_s=float(duration_s), simulation="exact FOH" if uses_exact(excitation, limits,
                                                                                      closed_loop)
                    else "per-sample (digital autopilot)")
    return traj, log


def bench_cases(params: NomotoParams | None = None, duration_s: float = 6000.0, dt: float = 0.02) -> dict:
    """Zero-argument callables returning ψ for the same closed-loop run, to time and compare.

    ``"exact"`` is :func:`simulate_exact`; ``"forced_response"`` is
    ``control.forced_response(model.closed_loop(params), T=t, U=u)`` on the
    same inputs (default: cargo, article sinusoid, 300 000 samples).
    """
    import control

    from .excitation import article_sinusoid
    from .vessels import CARGO

    p = CARGO if params is None else params
    t = np.arange(int(round(duration_s / dt))) * dt
    psi_set = article_sinusoid(p).setpoint(t)
    u = np.vstack([psi_set, np.zeros_like(t), np.zeros_like(t)])
    sys = model.closed_loop(p)
    return {"exact": lambda: simulate_exact(p, t, psi_set).psi,
            "forced_response": lambda: control.forced_response(sys, T=t, U=u).outputs[0]}
