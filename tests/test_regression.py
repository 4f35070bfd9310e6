"""Eq. 29–31: regressors and the θ ↔ (K, T1, T2, T3) map.

Truths: the independent θ formula in ``vessels.NomotoParams.theta``, the
round trip, and an exact closed-loop simulation whose states satisfy Eq. 29
to rounding.
"""

import numpy as np
import pytest

from workbench.experiments import excitation
from workbench.simulation import run as simulation
from workbench.errors import NotIdentifiableError
from workbench.identification.regression.form import params_from_theta, regressors, theta_from_params
from workbench.ship.vessels import CARGO, MARINER, PATROL


@pytest.mark.parametrize("p", [CARGO, PATROL, MARINER], ids=lambda p: p.name)
def test_theta_matches_vessel_formula(p):
    np.testing.assert_allclose(theta_from_params(p.K, p.T1, p.T2, p.T3), p.theta, rtol=1e-15)


@pytest.mark.parametrize("params", [
    (0.09, 45.0, 6.0, 10.0), (-0.1724, 2.0875, 0.3179, 0.1830), (0.185, 118.0, 7.8, 18.5),
    (1.0, 3.0, 3.0, 0.5),  # repeated pole: zero discriminant
    (2e-3, 500.0, 0.01, 1e-3),  # widely separated poles
])
def test_round_trip(params):
    back = params_from_theta(theta_from_params(*params))
    np.testing.assert_allclose(back, params, rtol=1e-12)


def test_round_trip_orders_T1_above_T2():
    K, T1, T2, T3 = params_from_theta(theta_from_params(0.1, 2.0, 30.0, 4.0))
    assert (T1, T2) == pytest.approx((30.0, 2.0), rel=1e-13)


def test_theta2_non_negative_is_not_identifiable():
    with pytest.raises(NotIdentifiableError, match=r"θ2 = 0\.01 ≥ 0"):
        params_from_theta([-0.1, 0.01, 0.02, 0.003])


def test_complex_time_constants_are_reported():
    # T1+T2 = θ1/θ2 = 1, T1·T2 = 4: roots 0.5 ± 1.936j
    with pytest.raises(NotIdentifiableError, match=r"complex \(0\.5 ± 1\.936\d*j s\)"):
        params_from_theta([-0.25, -0.25, 0.1, 0.1])


def test_theta4_zero_is_not_identifiable():
    with pytest.raises(NotIdentifiableError, match="θ4 = 0"):
        params_from_theta([-0.2, -0.004, 0.001, 0.0])


def test_negative_T3_is_reported():
    theta = theta_from_params(0.09, 45.0, 6.0, 10.0) * np.array([1, 1, -1, 1])
    with pytest.raises(NotIdentifiableError, match=r"T3 = -10 s is not a positive"):
        params_from_theta(theta)


def test_negative_pole_time_constants_are_reported():
    # θ1 > 0 with θ2 < 0: T1+T2 < 0 while T1·T2 > 0, both roots negative (unstable plant)
    with pytest.raises(NotIdentifiableError, match="T1 = .* is not a positive"):
        params_from_theta([0.2, -0.01, 0.001, 0.001])


def test_non_finite_theta():
    with pytest.raises(NotIdentifiableError, match="not finite"):
        params_from_theta([np.nan, -0.01, 0.001, 0.001])


def test_regressor_columns_and_lengths():
    X = regressors([1, 2], [3, 4], [5, 6], [7, 8])
    np.testing.assert_array_equal(X, [[1, 3, 5, 7], [2, 4, 6, 8]])
    with pytest.raises(ValueError, match="delta has 1 samples"):
        regressors([1, 2], [3, 4], [5, 6], [7])


@pytest.mark.parametrize("p", [CARGO, PATROL], ids=lambda p: p.name)
def test_exact_states_recover_parameters(p):
    """True ψ'', ψ', δ', δ, ψ''' of an exact simulation satisfy Eq. 29: LS recovers p to 1e-9."""
    t = np.arange(40_000) * 0.02
    traj = simulation.simulate_exact(p, t, excitation.default_excitation(p).setpoint(t))
    X = regressors(traj.r_dot, traj.r, traj.delta_dot, traj.delta)
    theta, *_ = np.linalg.lstsq(X, traj.r_ddot, rcond=None)
    got = params_from_theta(theta)
    np.testing.assert_allclose(got, (p.K, p.T1, p.T2, p.T3), rtol=1e-9)
