"""Kalman estimate of the heading states, the article's comparison for the ESO (Table 4).

The article compares its ESO with an extended Kalman filter. With the model
known, the plant (Eq. 1, corrected), the steering gear (Eq. 3) and the
sensors are all linear, so the EKF's Jacobians are the system matrices and
the EKF *is* the linear Kalman filter; :class:`HeadingEKF` implements it with
``predict`` / ``update`` written as in the textbook (Simon, *Optimal State
Estimation*, 2006, §5.1; the layout of filterpy's ``KalmanFilter``).

Two process models, picked by what the log holds:

* ``"gear"`` (δ_c logged): state x = [ψ, r, r', δ], input δ_c (first-order
  hold between samples), ``x' = A·x + B·δ_c + G·w`` with white noise
  w = [w_r on r'', w_δ on δ'] of spectral densities ``q`` (rad²/s⁵) and
  ``q_delta`` (rad²/s): an unmodelled yaw disturbance and gear error.
* ``"rudder_rate"`` (no δ_c): the rudder is only measured, so the state is
  augmented with its rate, x = [ψ, r, r', δ, δ'], and δ'' is white noise of
  density ``q_delta`` (rad²/s³, default :func:`rudder_rate_noise`); Eq. 1
  gives r'' with its K·T3·δ' term.

Measurements y = [ψ_meas, δ_meas] with white noise variances ``r_psi`` and
``r_delta`` (rad²). The defaults are the sensor noise of method.md §7
(σψ = 0.05°, σδ = 0.1°) and process noise small enough that the known model
dominates (see :data:`DEFAULT_NOISE`). Continuous densities are turned into
the discrete covariance Qd exactly (Van Loan's matrix exponential).

:func:`ekf_estimate` runs the steady-state filter (gain from the discrete
algebraic Riccati equation) as a linear recursion, one first-order IIR filter
per mode of the closed-loop filter matrix (:mod:`workbench.simulation.discrete`, shared
with the simulator, as is the first-order-hold discretisation), so 300 000 samples take
milliseconds; ``steady_state=False`` runs the time-varying textbook loop.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from workbench.simulation.discrete import foh, make_recursion, mix, run, van_loan
from workbench.errors import InvalidParametersError, LogFormatError
from workbench.ship.model import open_loop
from workbench.data.records import Log
from workbench.ship.vessels import NomotoParams

#: Default noise settings: q (rad²/s⁵, white noise on r''), q_delta (rad²/s on δ' in the
#: gear model, rad²/s³ on δ'' in the rudder-rate model), r_psi and r_delta (rad²).
DEFAULT_NOISE = {
    "q": 1e-12,
    "q_delta": 1e-8,
    "r_psi": np.deg2rad(0.05) ** 2,
    "r_delta": np.deg2rad(0.1) ** 2,
}
@dataclass(frozen=True)
class KalmanModel:
    """Discrete model x[k+1] = Φ·x[k] + Γ0·u[k] + Γ1·u[k+1] + w[k], y[k] = H·x[k] + v[k]."""

    phi: np.ndarray
    gamma0: np.ndarray
    gamma1: np.ndarray
    h: np.ndarray
    qd: np.ndarray
    r: np.ndarray
    r_ddot_row: np.ndarray      # ψ''' = row·x + r_ddot_input·u
    r_ddot_input: float
    delta_dot_row: np.ndarray   # δ' = row·x + delta_dot_input·u
    delta_dot_input: float
    mode: str
    dt: float


def kalman_model(params: NomotoParams, dt: float, *, with_command: bool = True, q: float | None = None,
                 q_delta: float | None = None, r_psi: float | None = None,
                 r_delta: float | None = None) -> KalmanModel:
    """Discretise the heading model for the Kalman filter (see the module docstring)."""
    noise = _noise(q, q_delta, r_psi, r_delta)
    if not (np.isfinite(dt) and dt > 0):
        raise InvalidParametersError(f"dt must be a positive number of seconds, got {dt!r}")
    tt = params.T1 * params.T2
    if with_command:
        sys = open_loop(params)
        a = np.asarray(sys.A)
        b = np.asarray(sys.B)[:, 0]
        g = np.zeros((4, 2))
        g[2, 0] = g[3, 1] = 1.0
        r_ddot_row, r_ddot_input = a[2].copy(), float(b[2])
        delta_dot_row, delta_dot_input = a[3].copy(), float(b[3])
        mode = "gear"
    else:
        a = np.zeros((5, 5))
        a[0, 1] = a[1, 2] = a[3, 4] = 1.0
        a[2] = [0.0, -1.0 / tt, -(params.T1 + params.T2) / tt, params.K / tt, params.K * params.T3 / tt]
        b = np.zeros(5)
        g = np.zeros((5, 2))
        g[2, 0] = g[4, 1] = 1.0
        r_ddot_row, r_ddot_input = a[2].copy(), 0.0
        delta_dot_row, delta_dot_input = np.eye(5)[4], 0.0
        mode = "rudder_rate"
    n = a.shape[0]
    disc = foh(a, b[:, None], dt)
    phi, gamma0, gamma1 = disc.phi, disc.gamma0[:, 0], disc.gamma1[:, 0]
    qc = np.diag([noise["q"], noise["q_delta"]])
    qd = van_loan(a, g @ qc @ g.T, dt)[1]
    h = np.zeros((2, n))
    h[0, 0] = h[1, 3] = 1.0
    r = np.diag([noise["r_psi"], noise["r_delta"]])
    return KalmanModel(phi, gamma0, gamma1, h, qd, r, r_ddot_row, r_ddot_input,
                       delta_dot_row, delta_dot_input, mode, float(dt))


class HeadingEKF:
    """Kalman filter on the heading states, textbook predict / update.

    Attributes follow the usual symbols: ``x`` state estimate, ``P`` its
    covariance, ``F`` (= Φ), ``Q`` (= Qd), ``H``, ``R``, ``K`` last gain.
    """

    def __init__(self, model: KalmanModel, x0, P0):
        self.model = model
        self.F, self.Q, self.H, self.R = model.phi, model.qd, model.h, model.r
        self.x = np.asarray(x0, dtype=float).copy()
        self.P = np.asarray(P0, dtype=float).copy()
        self.K = np.zeros((self.F.shape[0], 2))

    def predict(self, u: float = 0.0, u_next: float | None = None):
        """x⁻ = Φ·x + Γ0·u[k] + Γ1·u[k+1];  P⁻ = Φ·P·Φᵀ + Q."""
        u_next = u if u_next is None else u_next
        self.x = self.F @ self.x + self.model.gamma0 * u + self.model.gamma1 * u_next
        self.P = self.F @ self.P @ self.F.T + self.Q

    def update(self, z):
        """K = P⁻Hᵀ(HP⁻Hᵀ + R)⁻¹;  x = x⁻ + K(z − Hx⁻);  P = (I−KH)P⁻(I−KH)ᵀ + KRKᵀ (Joseph)."""
        s = self.H @ self.P @ self.H.T + self.R
        self.K = np.linalg.solve(s, self.H @ self.P).T
        self.x = self.x + self.K @ (np.asarray(z, dtype=float) - self.H @ self.x)
        i_kh = np.eye(self.F.shape[0]) - self.K @ self.H
        self.P = i_kh @ self.P @ i_kh.T + self.K @ self.R @ self.K.T


@dataclass(frozen=True)
class EkfEstimate:
    """Kalman estimates on the log's grid (rad, rad/s, rad/s², rad/s³) and the filter used."""

    psi: np.ndarray
    r: np.ndarray
    r_dot: np.ndarray
    delta: np.ndarray
    r_ddot: np.ndarray
    delta_dot: np.ndarray
    gain: np.ndarray | None = None
    covariance: np.ndarray | None = None
    settings: dict = field(default_factory=dict)


def rudder_rate_noise(params: NomotoParams) -> float:
    """Default density of δ'' (rad²/s³) for the rudder-rate model: 1e-5·T2⁻⁴ (T2 in s).

    A rudder that follows an autopilot moves on the ship's fast time scale
    T2; the constant was tuned on the multisine set-points of the cargo
    (T2 = 6 s) and patrol (T2 = 0.32 s) presets with σψ = 0.05°, σδ = 0.1°.
    """
    return 1e-5 / params.T2 ** 4


def steady_state_gain(model: KalmanModel) -> tuple[np.ndarray, np.ndarray]:
    """Steady-state gain K and prior covariance P⁻ from the discrete algebraic Riccati equation."""
    p = scipy.linalg.solve_discrete_are(model.phi.T, model.h.T, model.qd, model.r)
    p = (p + p.T) / 2
    k = np.linalg.solve(model.h @ p @ model.h.T + model.r, model.h @ p).T
    return k, p


def ekf_estimate(log: Log, params: NomotoParams, q: float | None = None, r_psi: float | None = None,
                 r_delta: float | None = None, steady_state: bool = True, *,
                 q_delta: float | None = None, use_command: bool = True) -> EkfEstimate:
    """Kalman estimates of ψ, r, r', δ, ψ''' and δ' along ``log``.

    Parameters
    ----------
    log : heading and rudder (and δ_c when logged), uniform grid
    params : the known model (Eq. 1, 3)
    q, q_delta, r_psi, r_delta : noise settings (:data:`DEFAULT_NOISE` when None)
    steady_state : constant DARE gain run as a linear filter (fast); False
        runs the time-varying filter sample by sample from a wide prior
    use_command : use δ_c as input when the log has it ("gear" model)

    The filter starts at x = [ψ_meas[0], 0, 0, δ_meas[0] (, 0)].
    """
    heading, rudder = _series(log.heading, "heading"), _series(log.rudder, "rudder")
    if rudder.size != heading.size:
        raise LogFormatError(f"rudder has {rudder.size} samples but heading has {heading.size}")
    with_command = use_command and log.rudder_cmd is not None
    u = _series(log.rudder_cmd, "rudder_cmd") if with_command else np.zeros(heading.size)
    dt = log.dt
    if q_delta is None and not with_command:
        q_delta = rudder_rate_noise(params)
    model = kalman_model(params, dt, with_command=with_command, q=q, q_delta=q_delta,
                         r_psi=r_psi, r_delta=r_delta)
    n = model.phi.shape[0]
    x0 = np.zeros(n)
    x0[0], x0[3] = heading[0], rudder[0]
    y = np.vstack([heading, rudder])
    if steady_state:
        k, p = steady_state_gain(model)
        x = _steady_state_run(model, k, y, u, x0)
    else:
        ekf = HeadingEKF(model, x0, _wide_prior(model, n))
        x = np.empty((n, heading.size))
        for i in range(heading.size):
            if i:
                ekf.predict(u[i - 1], u[i])
            ekf.update(y[:, i])
            x[:, i] = ekf.x
        k, p = ekf.K, ekf.P
    r_ddot = mix(model.r_ddot_row, x) + model.r_ddot_input * u
    delta_dot = mix(model.delta_dot_row, x) + model.delta_dot_input * u
    settings = dict(_noise(q, q_delta, r_psi, r_delta), mode=model.mode, steady_state=steady_state, dt=dt)
    return EkfEstimate(x[0], x[1], x[2], x[3], r_ddot, delta_dot, k, p, settings)


def _steady_state_run(model: KalmanModel, k: np.ndarray, y: np.ndarray, u: np.ndarray,
                      x0: np.ndarray) -> np.ndarray:
    """Filtered states x⁺[k] (n×N) of the constant-gain filter, first update at sample 0.

    With ξ[k] = x⁻[k] − Γ1·u[k] the filter is ξ[k+1] = M·ξ[k] + Φ·K·y[k] + (Γ0 + M·Γ1)·u[k],
    M = Φ(I − KH), and x⁺ = (I − KH)(ξ + Γ1·u) + K·y.
    """
    n = model.phi.shape[0]
    i_kh = np.eye(n) - k @ model.h
    m = model.phi @ i_kh
    # One recursion with input [y; u]: ξ[k+1] = M·ξ[k] + [Φ·K, Γ0 + M·Γ1]·[y[k]; u[k]].
    rec = make_recursion(m, np.column_stack([model.phi @ k, model.gamma0 + m @ model.gamma1]))
    xi, _ = run(rec, np.vstack([y, u]), x0 - model.gamma1 * u[0])
    return mix(i_kh, xi + np.outer(model.gamma1, u)) + mix(k, y)


def _wide_prior(model: KalmanModel, n: int) -> np.ndarray:
    """Initial covariance: the sensor variances on ψ, δ and generous spreads on the rates."""
    p0 = np.diag(np.full(n, 1e-4))
    p0[0, 0], p0[3, 3] = model.r[0, 0], model.r[1, 1]
    return p0


def _noise(q, q_delta, r_psi, r_delta) -> dict:
    given = {"q": q, "q_delta": q_delta, "r_psi": r_psi, "r_delta": r_delta}
    out = {}
    for name, value in given.items():
        v = DEFAULT_NOISE[name] if value is None else float(value)
        if not np.isfinite(v) or v < 0 or (name.startswith("r_") and v == 0):
            raise InvalidParametersError(
                f"{name} must be a finite variance/density ≥ 0 (> 0 for measurements), got {value!r}")
        out[name] = float(v)
    return out


def _series(values, name: str) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1 or arr.size < 2:
        raise LogFormatError(f"{name} must be a 1-D series of at least 2 samples, got shape {arr.shape}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise LogFormatError(f"{name} has a non-finite value at sample {bad[0]}")
    return arr
