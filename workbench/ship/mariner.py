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

:func:`workbench.simulation.hull.simulate` integrates it. The drift angle
is β = atan2(v, U0 + u).
"""

from __future__ import annotations

import math

from workbench.ship.gear import RudderLimits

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
