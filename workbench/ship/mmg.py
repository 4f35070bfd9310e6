"""A 3-DOF manoeuvring model of a real hull: the MMG standard method for the KVLCC2 tanker.

Surge, sway and yaw of a ship with propeller and rudder, as in Yasukawa &
Yoshimura, *Introduction of MMG standard method for ship maneuvering
predictions*, J. Mar. Sci. Technol. 20 (2015) 37–52 (their Eq. 4 for the
motion, Eq. 8–10 hull, 13–16 propeller, 17–26 rudder, Tables 1–3 for the
KVLCC2). Midship-fixed axes, x forward, y to starboard, r clockwise seen
from above (the compass sense of ψ), v_m the sway velocity at midship::

    (m + m_x)·u' − (m + m_y)·v_m·r − x_G·m·r²      = X_H + X_R + X_P
    (m + m_y)·v_m' + (m + m_x)·u·r + x_G·m·r'       = Y_H + Y_R
    (I_zG + x_G²·m + J_z)·r' + x_G·m·(v_m' + u·r)   = N_H + N_R

Hull forces are polynomials in v' = v_m/U and r' = r·L/U; the propeller
thrust follows K_T(J) with a wake that changes with the drift β_P; the
rudder normal force F_N = ½ρ·A_R·U_R²·f_α·sin α_R uses the propeller
slipstream (ε, κ, η) and flow straightening (γ_R, l'_R). A positive rudder
angle turns the ship to starboard, as δ > 0 does in the Nomoto presets with K > 0.

The propeller turns at a constant rate. :func:`self_propulsion_revs` finds
the one that holds the approach speed on a straight course (the model
basin's self-propulsion point), so the approach speed is the only choice.

:func:`simulate` integrates the equations by classical RK4 on the samples
of the rudder (linear between samples); the tests check it against
``scipy.integrate.solve_ivp`` at tight tolerance, and against the MARIN
free-running zigzags of the same hull (SIMMAN 2008).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from workbench.errors import InvalidParametersError

RHO_FRESH = 1000.0  # kg/m³, the model basin's water


@dataclass(frozen=True)
class MMGShip:
    """Principal particulars (SI) and non-dimensional MMG coefficients of one hull.

    Defaults: the KVLCC2 at the 1/45.7 model scale of the MARIN tests
    (L = 7.00 m), Yasukawa & Yoshimura (2015) Tables 1–3.
    """

    name: str = "KVLCC2 (1/45.7 model)"
    L: float = 7.00           # length between perpendiculars, m
    B: float = 1.27           # breadth, m
    d: float = 0.46           # draught, m
    x_G: float = 0.25         # longitudinal centre of gravity (+ forward of midship), m
    volume: float = 3.27      # displacement volume ∇, m³
    D_P: float = 0.216        # propeller diameter, m
    H_R: float = 0.345        # rudder span, m
    A_R: float = 0.0539       # rudder area, m²
    rho: float = RHO_FRESH
    radius_of_gyration: float = 0.25  # k_zz / L
    # added masses (Table 3), by ½ρL²d and ½ρL⁴d
    m_x: float = 0.022
    m_y: float = 0.223
    J_z: float = 0.011
    # hull (Table 3)
    R_0: float = 0.022
    X_vv: float = -0.040
    X_vr: float = 0.002
    X_rr: float = 0.011
    X_vvvv: float = 0.771
    Y_v: float = -0.315
    Y_r: float = 0.083
    Y_vvv: float = -1.607
    Y_vvr: float = 0.379
    Y_vrr: float = -0.391
    Y_rrr: float = 0.008
    N_v: float = -0.137
    N_r: float = -0.049
    N_vvv: float = -0.030
    N_vvr: float = -0.294
    N_vrr: float = 0.055
    N_rrr: float = -0.013
    # propeller (Table 2)
    t_P: float = 0.220
    w_P0: float = 0.40
    k0: float = 0.2931
    k1: float = -0.2753
    k2: float = -0.1385
    x_P: float = -0.48        # propeller position / L
    C_1: float = 2.0
    C_2_plus: float = 1.6     # β_P > 0
    C_2_minus: float = 1.1
    # rudder (Table 2)
    t_R: float = 0.387
    a_H: float = 0.312
    x_H: float = -0.464       # / L
    x_R: float = -0.5         # / L
    epsilon: float = 1.09
    kappa: float = 0.50
    l_R: float = -0.710       # / L
    gamma_R_minus: float = 0.395  # β_R < 0
    gamma_R_plus: float = 0.640
    f_alpha: float = 2.747

    def __post_init__(self):
        for field in ("L", "B", "d", "volume", "D_P", "H_R", "A_R", "rho", "radius_of_gyration"):
            value = getattr(self, field)
            if not (math.isfinite(value) and value > 0):
                raise InvalidParametersError(f"{field} must be a positive finite number, got {value!r}")

    @property
    def mass(self) -> float:
        return self.rho * self.volume

    def scaled(self, factor: float, name: str | None = None) -> "MMGShip":
        """The same hull ``factor`` times larger (Froude scaling: lengths ×λ, areas ×λ², volume ×λ³)."""
        f = float(factor)
        return replace(self, name=name or f"{self.name} ×{f:g}", L=self.L * f, B=self.B * f, d=self.d * f,
                       x_G=self.x_G * f, volume=self.volume * f ** 3, D_P=self.D_P * f, H_R=self.H_R * f,
                       A_R=self.A_R * f * f)


#: The KVLCC2 at the scale of the MARIN free-running tests (the measured zigzags).
KVLCC2_MODEL = MMGShip()
#: The full-scale KVLCC2 (L = 320 m), Froude-scaled from the model in salt water.
KVLCC2 = replace(KVLCC2_MODEL.scaled(45.7, name="KVLCC2 (full scale)"), rho=1025.0)


def _mass_matrix(s: MMGShip) -> np.ndarray:
    half = 0.5 * s.rho * s.L * s.L * s.d
    m, mx, my = s.mass, s.m_x * half, s.m_y * half
    jz = s.J_z * half * s.L * s.L
    izg = m * (s.radius_of_gyration * s.L) ** 2
    return np.array([[m + mx, 0.0, 0.0],
                     [0.0, m + my, s.x_G * m],
                     [0.0, s.x_G * m, izg + s.x_G ** 2 * m + jz]])


def thrust_coefficient(s: MMGShip, J):
    """K_T(J) = k0 + k1·J + k2·J² (Eq. 15)."""
    return s.k0 + s.k1 * J + s.k2 * J * J


def forces(s: MMGShip, u, v, r, delta, n):
    """(X, Y, N) of hull, propeller and rudder, N and N·m, at surge u, sway v_m, yaw rate r, rudder δ
    (rad) and propeller revolutions n (1/s); the right-hand side of the motion equations."""
    U = math.hypot(u, v)
    half = 0.5 * s.rho * s.L * s.d * U * U
    vp, rp = v / U, r * s.L / U
    beta = math.atan2(-v, u)
    X_H = half * (-s.R_0 + s.X_vv * vp * vp + s.X_vr * vp * rp + s.X_rr * rp * rp + s.X_vvvv * vp ** 4)
    Y_H = half * (s.Y_v * vp + s.Y_r * rp + s.Y_vvv * vp ** 3 + s.Y_vvr * vp * vp * rp
                  + s.Y_vrr * vp * rp * rp + s.Y_rrr * rp ** 3)
    N_H = half * s.L * (s.N_v * vp + s.N_r * rp + s.N_vvv * vp ** 3 + s.N_vvr * vp * vp * rp
                        + s.N_vrr * vp * rp * rp + s.N_rrr * rp ** 3)
    # propeller (Eq. 13–16): the wake fraction changes with the drift at the propeller
    beta_P = beta - s.x_P * rp
    C_2 = s.C_2_plus if beta_P > 0 else s.C_2_minus
    w_P = 1.0 - (1.0 - s.w_P0) * (1.0 + (1.0 - math.exp(-s.C_1 * abs(beta_P))) * (C_2 - 1.0))
    J = u * (1.0 - w_P) / (n * s.D_P)
    K_T = thrust_coefficient(s, J)
    X_P = (1.0 - s.t_P) * s.rho * n * n * s.D_P ** 4 * K_T
    # rudder (Eq. 17–26): slipstream speed u_R, flow straightened by the hull (γ_R, l'_R)
    eta = s.D_P / s.H_R
    slip = 1.0 + s.kappa * (math.sqrt(1.0 + 8.0 * K_T / (math.pi * J * J)) - 1.0) if J > 1e-9 else 1.0
    u_R = s.epsilon * u * (1.0 - w_P) * math.sqrt(eta * slip * slip + (1.0 - eta))
    beta_R = beta - s.l_R * rp
    gamma_R = s.gamma_R_plus if beta_R > 0 else s.gamma_R_minus
    v_R = U * gamma_R * beta_R
    alpha_R = delta - math.atan2(v_R, u_R)
    F_N = 0.5 * s.rho * s.A_R * (u_R * u_R + v_R * v_R) * s.f_alpha * math.sin(alpha_R)
    X_R = -(1.0 - s.t_R) * F_N * math.sin(delta)
    Y_R = -(1.0 + s.a_H) * F_N * math.cos(delta)
    N_R = -(s.x_R + s.a_H * s.x_H) * s.L * F_N * math.cos(delta)
    return X_H + X_P + X_R, Y_H + Y_R, N_H + N_R


def accelerations(s: MMGShip, u, v, r, delta, n, _inverse=None) -> np.ndarray:
    """(u', v_m', r') of the motion equations at one state."""
    X, Y, N = forces(s, u, v, r, delta, n)
    m = s.mass
    rhs = np.array([X + (m + s.m_y * 0.5 * s.rho * s.L * s.L * s.d) * v * r + s.x_G * m * r * r,
                    Y - (m + s.m_x * 0.5 * s.rho * s.L * s.L * s.d) * u * r,
                    N - s.x_G * m * u * r])
    inverse = np.linalg.inv(_mass_matrix(s)) if _inverse is None else _inverse
    return inverse @ rhs


def self_propulsion_revs(s: MMGShip, speed: float) -> float:
    """Propeller revolutions (1/s) that hold ``speed`` (m/s) on a straight course: X(u, 0, 0, 0, n) = 0."""
    from scipy.optimize import brentq

    if not (math.isfinite(speed) and speed > 0):
        raise InvalidParametersError(f"speed must be a positive finite number (m/s), got {speed!r}")
    lo, hi = 1e-3 * speed / s.D_P, 100.0 * speed / s.D_P
    return float(brentq(lambda n: forces(s, speed, 0.0, 0.0, 0.0, n)[0], lo, hi, xtol=1e-12))


@dataclass(frozen=True)
class MMGRun:
    """A 3-DOF run on the samples ``t``: velocities (midship), heading and position (north, east), SI."""

    t: np.ndarray
    u: np.ndarray
    v: np.ndarray
    r: np.ndarray
    psi: np.ndarray
    north: np.ndarray
    east: np.ndarray
    delta: np.ndarray

    @property
    def speed(self) -> np.ndarray:
        return np.hypot(self.u, self.v)

    @property
    def drift_angle(self) -> np.ndarray:
        """β = atan(−v_m/u), rad (positive when the bow points inside a starboard turn)."""
        return np.arctan2(-self.v, self.u)


def _state_rate(s, inverse, x, delta, n):
    u, v, r, psi = x[0], x[1], x[2], x[3]
    acc = accelerations(s, u, v, r, delta, n, inverse)
    c, sn = math.cos(psi), math.sin(psi)
    return np.array([acc[0], acc[1], acc[2], r, u * c - v * sn, u * sn + v * c])


def rk4_step(s: MMGShip, inverse, x, delta0: float, delta1: float, n: float, h: float) -> np.ndarray:
    """One classical RK4 step of the state [u, v_m, r, ψ, north, east] over ``h`` s, the rudder
    linear from ``delta0`` to ``delta1`` (``inverse``: the inverse of the mass matrix)."""
    mid = 0.5 * (delta0 + delta1)
    k1 = _state_rate(s, inverse, x, delta0, n)
    k2 = _state_rate(s, inverse, x + 0.5 * h * k1, mid, n)
    k3 = _state_rate(s, inverse, x + 0.5 * h * k2, mid, n)
    k4 = _state_rate(s, inverse, x + h * k3, delta1, n)
    return x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)


def simulate(s: MMGShip, t, delta, speed: float, *, v0: float = 0.0, r0: float = 0.0, psi0: float = 0.0,
             revs: float | None = None, substeps: int = 1) -> MMGRun:
    """The ship driven by the rudder ``delta`` (rad, on the uniform grid ``t``), classical RK4.

    The run starts at surge ``speed`` (m/s) with sway ``v0``, yaw rate ``r0``,
    heading ``psi0``; the propeller turns at ``revs`` (default: the
    self-propulsion point of ``speed``). δ is linear between samples;
    ``substeps`` RK4 steps per sample.
    """
    t = np.asarray(t, dtype=float)
    delta = np.broadcast_to(np.asarray(delta, dtype=float), t.shape)
    if t.ndim != 1 or t.size < 2:
        raise InvalidParametersError("t must be a 1-D grid of at least 2 samples")
    if not np.all(np.isfinite(delta)):
        raise InvalidParametersError("the rudder angle contains NaN or infinite values")
    n = self_propulsion_revs(s, speed) if revs is None else float(revs)
    inverse = np.linalg.inv(_mass_matrix(s))
    out = np.zeros((t.size, 6))
    x = np.array([speed, v0, r0, psi0, 0.0, 0.0])
    out[0] = x
    for k in range(t.size - 1):
        h = (t[k + 1] - t[k]) / substeps
        for j in range(substeps):
            f0, f1 = j / substeps, (j + 1) / substeps
            x = rk4_step(s, inverse, x, delta[k] + (delta[k + 1] - delta[k]) * f0,
                         delta[k] + (delta[k + 1] - delta[k]) * f1, n, h)
        out[k + 1] = x
    return MMGRun(t, out[:, 0], out[:, 1], out[:, 2], out[:, 3], out[:, 4], out[:, 5], np.array(delta))
