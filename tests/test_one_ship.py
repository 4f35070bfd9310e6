"""One ship everywhere: the Ship tab, the Loop tab and the simulator agree, also when n1 ≠ 1.

The Ship tab draws :mod:`workbench.experiments.responses`, the Loop tab the
poles of :func:`workbench.ship.autopilot.closed_loop_poles`, and the simulator
steps :func:`workbench.ship.model.r_ddot` / :func:`workbench.ship.model.closed_loop`.
Each is checked against the simulator's own equations, built another way:
eigenvalues of the plant matrix, the frequency response of the state space,
and ``solve_ivp`` of Eq. 1 solved for r''.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from workbench.errors import InvalidParametersError
from workbench.experiments import responses
from workbench.ship import autopilot as ap
from workbench.ship import model
from workbench.ship.vessels import CARGO, PATROL

SHIPS = [CARGO, CARGO.with_(n1=0.5), CARGO.with_(n1=-0.5), PATROL.with_(n1=-0.3, n3=0.0)]
IDS = ["cargo", "cargo-n1-0.5", "cargo-n1-minus-0.5", "patrol-n1-minus-0.3"]


def _sorted(z):
    z = np.asarray(z, dtype=complex)
    return z[np.lexsort((z.imag, z.real))]


@pytest.mark.parametrize("p", SHIPS, ids=IDS)
def test_ship_tab_poles_are_the_simulated_plant_poles(p):
    """Poles of the Ship tab's r/δ = eigenvalues of the simulator's [r, r'] block, to 1e-12."""
    a, _, _ = model.plant_matrices(p)
    truth = np.linalg.eigvals(a[1:3, 1:3])
    shown = np.asarray(responses.second_order(p).poles())
    np.testing.assert_allclose(_sorted(shown), _sorted(truth), rtol=1e-12, atol=1e-14)
    if p.n1 < 0:
        assert shown.real.max() > 0, "a directionally unstable ship has a pole in the right half-plane"


@pytest.mark.parametrize("p", SHIPS, ids=IDS)
def test_loop_tab_poles_are_the_simulated_loop_poles(p):
    """The Loop tab's poles = eigenvalues of the simulator's closed-loop state space, to 1e-12."""
    truth = np.linalg.eigvals(model.closed_loop(p).A)
    scale = np.abs(truth).max()
    np.testing.assert_allclose(_sorted(ap.closed_loop_poles(p)), _sorted(truth), rtol=0, atol=1e-12 * scale)


@pytest.mark.parametrize("p", SHIPS, ids=IDS)
def test_ship_tab_bode_is_the_plant_frequency_response(p):
    """|r/δ| and phase of the Ship tab = C·(jωI − A)⁻¹·B of the simulator's plant (δ as input), 1e-9."""
    a, _, _ = model.plant_matrices(p)
    sub = a[1:3, 1:3]                 # r, r' driven by δ with δ' = 0 … so use δ as a direct input:
    b = np.array([0.0, p.K / (p.T1 * p.T2)])  # r'' gets K·δ/(T1·T2) (T3·δ' enters as a zero below)
    bode = responses.open_loop_bode(p)
    w = bode.omega
    h = np.array([np.linalg.solve(1j * wk * np.eye(2) - sub, b)[0] for wk in w]) * (1 + 1j * w * p.T3)
    np.testing.assert_allclose(bode.mag_db_second, 20 * np.log10(np.abs(h)), rtol=0, atol=1e-9)
    wrapped = np.angle(np.exp(1j * np.deg2rad(bode.phase_deg_second)) / np.exp(1j * np.angle(h)))
    assert np.abs(wrapped).max() < 1e-9


@pytest.mark.parametrize("p", SHIPS, ids=IDS)
def test_ship_tab_step_is_eq1_integrated(p):
    """The Ship tab's yaw-rate step = solve_ivp of the simulator's r'' (Eq. 1) with δ = 1 rad, rtol 1e-8."""
    step = responses.open_loop_step(p, duration_s=3 * p.T1, n=200)

    def rhs(_, y):
        r, r_dot = y
        return [r_dot, model.r_ddot(p, r, r_dot, 1.0, 0.0)]

    # a step of δ also kicks r' by K·T3/(T1·T2) at t = 0+ (the δ' impulse of Eq. 1's zero)
    y0 = [0.0, p.K * p.T3 / (p.T1 * p.T2)]
    sol = solve_ivp(rhs, (0.0, step.t[-1]), y0, t_eval=step.t, rtol=1e-11, atol=1e-14, method="DOP853")
    scale = np.abs(sol.y[0]).max()
    np.testing.assert_allclose(step.r_second, sol.y[0], rtol=0, atol=1e-7 * scale)


def test_first_order_approximation_of_an_unstable_ship_is_unstable_too():
    """n1 < 0: the first-order model K/n1 / (1 + T·s) has T < 0, its pole in the right half-plane."""
    p = CARGO.with_(n1=-0.5)
    K, T = model.first_order_approximation(p)
    assert K == pytest.approx(p.K / p.n1) and T < 0
    assert responses.first_order(p).poles().real.max() > 0


def test_each_vessel_record_carries_the_gear_and_particulars_its_sources_give():
    """The record's gear, built once from SOLAS II-1 Reg. 29.3.2 (35°, 65°/28 s) and the fast-craft
    10°/s, equals the particulars' limits (the same ship, no second copy), and a modified preset's
    name finds its base."""
    from workbench.ship.fleet import FLEET, vessel_named
    from workbench.ship.gear import SERVO_LAG_S

    for key, ship in FLEET.items():
        assert ship.params.name == key and ship.base is ship.params
        assert ship.gear.max_angle_deg == 35.0
        assert np.deg2rad(ship.gear.max_rate_deg_s) == pytest.approx(ship.particulars.rudder_rate_limit, rel=1e-12)
        assert np.deg2rad(ship.gear.max_angle_deg) == pytest.approx(ship.particulars.rudder_limit, rel=1e-12)
    assert FLEET["cargo"].gear.max_rate_deg_s == 65.0 / 28.0 and FLEET["cargo"].gear.servo_lag_s == SERVO_LAG_S
    assert FLEET["patrol"].gear.servo_lag_s is None  # outside SOLAS: the article's T_m = 1 s gear
    assert vessel_named("Cargo (modified)") is FLEET["cargo"]
    with pytest.raises(InvalidParametersError, match="unknown vessel"):
        vessel_named("tanker")
