"""The KVLCC2 as a streamed true ship (:class:`HullSimulator` with the MMG hull). Truths: the offline
:func:`workbench.ship.mmg.simulate` fed the same rudder; scipy's DOP853 at rtol 1e-10 on the MMG
equations and the gear, integrated here (not by the stepping code); the rudder derivative of the MMG
formulas (Yasukawa & Yoshimura 2015, Eq. 17–26) worked out by hand for the preset's constants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from workbench.ship import mmg
from workbench.ship.fleet import FLEET, vessel_named
from workbench.ship.gear import RudderLimits
from workbench.ship.hulls import KVLCC2_SPEED_MPS, kvlcc2
from workbench.ship.mariner import gear_rate
from workbench.simulation.hull_stream import HullSimulator

LIMITS = RudderLimits(35.0, 65.0 / 28.0, servo_lag_s=0.5)  # the preset's SOLAS servo
SECONDS = 400.0
DT = 0.05


class RudderSequence:
    """An open-loop rudder order: +20° for 60 s, −10° for 90 s, +35° after (the excitation interface)."""

    kind = "rudder"

    def rudder_command(self, t):
        t = np.asarray(t, dtype=float)
        return np.radians(np.where(t < 60.0, 20.0, np.where(t < 150.0, -10.0, 35.0)))


def _streamed():
    sim = HullSimulator(FLEET["kvlcc2"].params, DT, excitation=RudderSequence(), limits=LIMITS,
                        allow_unstable=True, hull=kvlcc2())
    parts = [sim.step(n) for n in (1000, 1, 6999)]  # chunked: 400 s
    cat = {k: np.concatenate([getattr(p, k) for p in parts]) for k in ("t", "psi", "r", "delta", "north", "east")}
    return sim, cat


def test_the_streamed_kvlcc2_is_the_offline_mmg_run():
    sim, traj = _streamed()
    # the offline run on the rudder the stream's gear made (mmg.simulate takes δ linear between samples)
    offline = mmg.simulate(mmg.KVLCC2, traj["t"], traj["delta"], KVLCC2_SPEED_MPS)
    # the gear's exponential ends inside a sample are not linear (1.5e-7 rad, 0.15 mm measured)
    assert np.max(np.abs(traj["psi"] - offline.psi)) < 1e-6
    assert np.max(np.abs(traj["r"] - offline.r)) < 5e-8
    assert np.max(np.hypot(traj["north"] - offline.north, traj["east"] - offline.east)) < 1e-3
    # and the run is a real manoeuvre: hard over it turns through more than 90° and slows
    assert traj["psi"][-1] > math.radians(90.0) and sim.speed < 0.8 * KVLCC2_SPEED_MPS


def test_the_streamed_kvlcc2_matches_dop853_on_the_mmg_equations():
    sim, traj = _streamed()
    ship, n = mmg.KVLCC2, mmg.self_propulsion_revs(mmg.KVLCC2, KVLCC2_SPEED_MPS)
    order = RudderSequence()
    switches = [0.0, 60.0, 150.0, SECONDS]

    def rate(t, x, command):
        u, v, r, psi, north, east, delta = x
        du, dv, dr = mmg.accelerations(ship, u, v, r, delta, n)
        c, s = math.cos(psi), math.sin(psi)
        return [du, dv, dr, r, u * c - v * s, u * s + v * c, gear_rate(delta, command, LIMITS.servo_lag_s, LIMITS)]

    x = [KVLCC2_SPEED_MPS, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    pieces = []
    for a, b in zip(switches[:-1], switches[1:]):  # the order steps at 60 s and 150 s: integrate piecewise
        command = float(order.rudder_command(a))
        sol = solve_ivp(rate, (a, b), x, args=(command,), method="DOP853", rtol=1e-10, atol=1e-10,
                        dense_output=True)
        pieces.append(sol)
        x = sol.y[:, -1]
    t = traj["t"]
    ref = np.concatenate([p.sol(t[(t >= a) & (t < b)]) for p, a, b in zip(pieces, switches, switches[1:])], axis=1)
    # the order switches on a sample (60 s, 150 s are on the grid); RK4 at 0.05 s: 1.1e-7 rad, 0.13 mm measured
    assert np.max(np.abs(traj["psi"] - ref[3])) < 1e-6
    assert np.max(np.abs(traj["r"] - ref[2])) < 5e-8
    assert np.max(np.hypot(traj["north"] - ref[4], traj["east"] - ref[5])) < 1e-3


def test_the_presets_rudder_gain_is_the_mmg_rudder_derivative():
    """K·T3/(T1·T2) is r/δ's high-frequency gain, ∂ṙ/∂δ: the MMG rudder force at straight ahead by hand
    (F_N' = ½ρ·A_R·u_R²·f_α, Y_δ = −(1 + a_H)·F_N', N_δ = −(x_R + a_H·x_H)·L·F_N', through the mass matrix)."""
    s, U = mmg.KVLCC2, KVLCC2_SPEED_MPS
    n = mmg.self_propulsion_revs(s, U)
    J = U * (1 - s.w_P0) / (n * s.D_P)
    K_T = s.k0 + s.k1 * J + s.k2 * J * J
    eta = s.D_P / s.H_R
    u_R = s.epsilon * U * (1 - s.w_P0) * math.sqrt(
        eta * (1 + s.kappa * (math.sqrt(1 + 8 * K_T / (math.pi * J * J)) - 1)) ** 2 + 1 - eta)
    f_n = 0.5 * s.rho * s.A_R * u_R * u_R * s.f_alpha
    y_d, n_d = -(1 + s.a_H) * f_n, -(s.x_R + s.a_H * s.x_H) * s.L * f_n
    half = 0.5 * s.rho * s.L ** 2 * s.d
    m = s.mass
    m22, m23 = m + s.m_y * half, s.x_G * m
    m33 = m * (s.radius_of_gyration * s.L) ** 2 + s.x_G ** 2 * m + s.J_z * half * s.L ** 2
    r_dot_per_delta = (m22 * n_d - m23 * y_d) / (m22 * m33 - m23 * m23)
    p = vessel_named("kvlcc2").params
    assert p.K * p.T3 / (p.T1 * p.T2) == pytest.approx(r_dot_per_delta, rel=1e-6)
    assert vessel_named("kvlcc2").particulars.length_m == pytest.approx(7.00 * 45.7)


@pytest.mark.parametrize("ship, speed", [(mmg.KVLCC2, KVLCC2_SPEED_MPS), (mmg.KVLCC2, 3.0), (mmg.KVLCC2_MODEL, 1.179)])
def test_the_hulls_propeller_turns_at_the_self_propulsion_point(ship, speed):
    """The closed form the hull uses against mmg's root-finding on X = 0 (brentq, xtol 1e-12)."""
    from workbench.ship.hulls import MMGHull, self_propulsion_revs

    assert self_propulsion_revs(ship, speed) == pytest.approx(mmg.self_propulsion_revs(ship, speed), rel=1e-11)
    assert abs(MMGHull(ship, speed).accelerations(0.0, 0.0, 0.0, 0.0)[0]) < 1e-12 * speed


def test_the_fleet_builds_the_kvlcc2_without_a_root_finder():
    """The KVLCC2 record is built at import: scipy.optimize stays out of every process that knows the fleet."""
    import subprocess
    import sys

    code = "import sys, workbench.ship.fleet; print('scipy.optimize' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
