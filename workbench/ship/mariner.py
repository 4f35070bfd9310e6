"""The Mariner class ship as a 3-DOF manoeuvring model (surge, sway, yaw): speed loss, drift, pivot.

Chislett & Strøm-Tejsen (1965), *Planar motion mechanism tests and full-scale
steering and manoeuvring predictions for a Mariner class vessel*, Hy-5,
Hydro- and Aerodynamics Laboratory, Lyngby; the coefficients as tabulated in
Fossen's MSS toolbox (``VESSELS/mariner.m``), L = 160.93 m, U0 = 7.7175 m/s
(15 kn). Non-dimensional (prime system) with the current speed
U = √((U0 + u)² + v²): u′ = u/U, v′ = v/U, r′ = r·L/U; the forces are
polynomials in u′, v′, r′, δ (Abkowitz form)::

    (m′ − X′u̇)·u̇ = X′·U²/L
    [m′ − Y′v̇,  m′x′G − Y′ṙ] [v̇      ]   [Y′·U²/L ]
    [m′x′G − N′v̇, I′z − N′ṙ] [ṙ·L    ] = [N′·U²/L ]

    north' = (U0 + u)·cos ψ − v·sin ψ,   east' = (U0 + u)·sin ψ + v·cos ψ,   ψ' = r

u is the surge velocity's change from U0, v the sway velocity (positive to
starboard), r the yaw rate. The rudder sign is this project's: δ > 0 turns
the ship to positive r (the source's δ is −δ here). The steering gear is the
project's (:mod:`workbench.ship.gear`): δ' = clip((δ_c − δ)/T, ±δ'_max), T the
servo's lag or the gear time constant, the command clipped to ±δ_max.

:func:`simulate` integrates it by the classical Runge–Kutta method with a
fixed step (error O(Δt⁴); tests/test_mariner.py checks it against scipy's
DOP853 at rtol 1e-10); a zigzag reverses at the interpolated instant the
heading crosses its threshold, as in :mod:`workbench.simulation.switching`.
The drift angle is β = atan2(v, U0 + u) (positive: the bow inside the turn).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workbench.errors import InvalidParametersError
from workbench.ship.gear import RudderLimits
from workbench.simulation.switching import crossing_fraction

#: Length between perpendiculars, m, and the speed the coefficients are for, m/s (15 kn).
LENGTH_M, SPEED_MPS = 160.93, 7.7175

# Non-dimensional mass, inertia and centre of gravity, and the hydrodynamic derivatives (×1e-5 in the
# source's table, Chislett & Strøm-Tejsen 1965 via MSS mariner.m).
_E = 1e-5
M, IZ, XG = 798 * _E, 39.2 * _E, -0.023
X_UDOT, Y_VDOT, Y_RDOT, N_VDOT, N_RDOT = -42 * _E, -748 * _E, -9.354 * _E, 4.646 * _E, -43.8 * _E
X = dict(u=-184, uu=-110, uuu=-215, vv=-899, rr=18, dd=-95, udd=-190, rv=798, vd=93, uvd=93)
Y = dict(v=-1160, r=-499, vvv=-8078, vvr=15356, vu=-1160, ru=-499, d=278, ddd=-90, ud=556, uud=278,
         vdd=-4, vvd=1190, c0=-4, c0u=-8, c0uu=-4)
N = dict(v=-264, r=-166, vvv=1636, vvr=-5483, vu=-264, ru=-166, d=-139, ddd=45, ud=-278, uud=-139,
         vdd=13, vvd=-489, c0=3, c0u=6, c0uu=3)
X, Y, N = ({k: v * _E for k, v in table.items()} for table in (X, Y, N))

_M11 = M - X_UDOT
_M22, _M23 = M - Y_VDOT, M * XG - Y_RDOT
_M32, _M33 = M * XG - N_VDOT, IZ - N_RDOT
_DET = _M22 * _M33 - _M23 * _M32


def accelerations(u: float, v: float, r: float, delta: float, u0: float = SPEED_MPS):
    """(u̇, v̇, ṙ), SI, of the Mariner at surge change u, sway v, yaw rate r and rudder δ (this project's sign)."""
    speed = math.sqrt((u0 + u) ** 2 + v * v)
    un, vn, rn, d = u / speed, v / speed, r * LENGTH_M / speed, -delta
    fx = (X["u"] * un + X["uu"] * un ** 2 + X["uuu"] * un ** 3 + X["vv"] * vn ** 2 + X["rr"] * rn ** 2
          + X["rv"] * rn * vn + X["dd"] * d ** 2 + X["udd"] * un * d ** 2 + X["vd"] * vn * d + X["uvd"] * un * vn * d)
    fy = (Y["v"] * vn + Y["r"] * rn + Y["vvv"] * vn ** 3 + Y["vvr"] * vn ** 2 * rn + Y["vu"] * vn * un
          + Y["ru"] * rn * un + Y["d"] * d + Y["ddd"] * d ** 3 + Y["ud"] * un * d + Y["uud"] * un ** 2 * d
          + Y["vdd"] * vn * d ** 2 + Y["vvd"] * vn ** 2 * d + Y["c0"] + Y["c0u"] * un + Y["c0uu"] * un ** 2)
    fn = (N["v"] * vn + N["r"] * rn + N["vvv"] * vn ** 3 + N["vvr"] * vn ** 2 * rn + N["vu"] * vn * un
          + N["ru"] * rn * un + N["d"] * d + N["ddd"] * d ** 3 + N["ud"] * un * d + N["uud"] * un ** 2 * d
          + N["vdd"] * vn * d ** 2 + N["vvd"] * vn ** 2 * d + N["c0"] + N["c0u"] * un + N["c0uu"] * un ** 2)
    scale = speed * speed / LENGTH_M
    return (fx * scale / _M11, (_M33 * fy - _M23 * fn) * scale / _DET,
            (_M22 * fn - _M32 * fy) * scale / (_DET * LENGTH_M))


def gear_rate(delta: float, command: float, lag: float, limits: RudderLimits | None) -> float:
    """δ' of the limited gear: clip((clip(δ_c) − δ)/T, ±δ'_max)."""
    if limits is None:
        return (command - delta) / lag
    c = min(max(command, -limits.max_angle), limits.max_angle)
    return min(max((c - delta) / lag, -limits.max_rate), limits.max_rate)


def derivative(x, command: float, lag: float, limits: RudderLimits | None, u0: float = SPEED_MPS):
    """Time derivative of x = [u, v, r, north, east, ψ, δ] for a rudder command held at ``command``."""
    u, v, r, _, _, psi, delta = x
    du, dv, dr = accelerations(u, v, r, delta, u0)
    c, s = math.cos(psi), math.sin(psi)
    return (du, dv, dr, (u0 + u) * c - v * s, (u0 + u) * s + v * c, r, gear_rate(delta, command, lag, limits))


def _rk4(x, command, h, lag, limits, u0):
    k1 = derivative(x, command, lag, limits, u0)
    k2 = derivative([a + 0.5 * h * b for a, b in zip(x, k1)], command, lag, limits, u0)
    k3 = derivative([a + 0.5 * h * b for a, b in zip(x, k2)], command, lag, limits, u0)
    k4 = derivative([a + h * b for a, b in zip(x, k3)], command, lag, limits, u0)
    return [a + h / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]


@dataclass(frozen=True)
class Run3DOF:
    """A 3-DOF run on a uniform grid (SI arrays): states, rudder, command, and the speed and drift."""

    t: np.ndarray
    u: np.ndarray
    v: np.ndarray
    r: np.ndarray
    north: np.ndarray
    east: np.ndarray
    psi: np.ndarray
    delta: np.ndarray
    delta_cmd: np.ndarray
    u0: float = SPEED_MPS

    @property
    def speed(self) -> np.ndarray:
        """U = √((U0 + u)² + v²), m/s."""
        return np.hypot(self.u0 + self.u, self.v)

    @property
    def drift(self) -> np.ndarray:
        """Drift angle β = atan2(v, U0 + u), rad (positive: sway to starboard)."""
        return np.arctan2(self.v, self.u0 + self.u)

    @property
    def r_nondimensional(self) -> np.ndarray:
        """r′ = r·L/U (the turn's tightness: 2·L/D for a steady circle of diameter D)."""
        return self.r * LENGTH_M / self.speed


def simulate(duration_s: float, dt: float = 0.1, *, rudder_deg: float | None = None,
             zigzag: tuple[float, float] | None = None, limits: RudderLimits | None = None,
             lag_s: float | None = None, u0: float = SPEED_MPS) -> Run3DOF:
    """The Mariner from a straight course at U0 on a held rudder (``rudder_deg``: a turning circle) or a
    zigzag (``zigzag`` = (rudder°, heading°)), with the gear ``limits`` and lag ``lag_s`` (default: the
    limits' servo lag, else 5 s as the mariner preset's T_m)."""
    if (rudder_deg is None) == (zigzag is None):
        raise InvalidParametersError("give either rudder_deg (a held rudder) or zigzag (rudder°, heading°)")
    if not (np.isfinite(dt) and dt > 0 and np.isfinite(duration_s) and duration_s >= 2 * dt):
        raise InvalidParametersError(f"dt must be > 0 and the duration at least 2·dt, got {dt!r}, {duration_s!r}")
    lag = lag_s if lag_s is not None else (limits.servo_lag_s if limits is not None and limits.is_servo else 5.0)
    n = int(round(duration_s / dt))
    x = [0.0] * 7
    sign, threshold = 1.0, 0.0
    if zigzag is not None:
        command, threshold = math.radians(zigzag[0]), math.radians(zigzag[1])
    else:
        command = math.radians(rudder_deg)
    rows, cmds = [], []
    for _ in range(n):
        rows.append(x)
        cmds.append(command)
        nxt = _rk4(x, command, dt, lag, limits, u0)
        if zigzag is not None and sign * (nxt[5] - sign * threshold) >= 0.0:
            # The execute at the crossing: ψ and r at both ends give the cubic through the step.
            s = crossing_fraction(sign * x[5], sign * x[2], sign * nxt[5], sign * nxt[2], dt, threshold)
            mid = _rk4(x, command, s * dt, lag, limits, u0)
            sign, command = -sign, -command
            nxt = _rk4(mid, command, (1.0 - s) * dt, lag, limits, u0)
        x = nxt
    a = np.array(rows)
    return Run3DOF(np.arange(n) * dt, a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], a[:, 5], a[:, 6],
                   np.array(cmds), u0)
