"""Consistent filtered regression and instrumental variables (workbench.identification.regression.consistent)."""

import numpy as np
import pytest

from workbench.experiments import excitation
from workbench.simulation import run as simulation
from workbench.errors import NotIdentifiableError
from workbench.identification import IdentifyOptions, identify
from workbench.identification.regression.consistent import filtered_regression_data, noise_free_rudder
from workbench.ship.sensors import SensorModel
from workbench.ship.vessels import PATROL

NAMES = ("K", "T1", "T2", "T3")


def max_rel_error(result, p):
    return max(abs(getattr(result, k) - getattr(p, k)) / abs(getattr(p, k)) for k in NAMES)


@pytest.fixture(scope="module")
def clean_patrol():
    return simulation.run(PATROL, excitation.from_name("multisine", PATROL), 300.0, 0.02)


@pytest.mark.parametrize("method", ["svf-ls", "svf-lssvr", "svf-rw-lssvr", "svf-iv"])
def test_noise_free_estimate_is_exact(clean_patrol, method):
    result = identify(clean_patrol[1], method, IdentifyOptions(abc=False))
    assert max_rel_error(result, PATROL) < 1e-4  # 0.01 %
    assert result.metrics["r2_r_ddot"] > 0.9999


@pytest.mark.parametrize("omega0", [0.5, 1.0, 3.0])
def test_filtered_eq29_holds_at_any_bandwidth(clean_patrol, omega0):
    # truth: the true θ of Eq. 29 leaves (almost) no residual on the filtered signals
    log = clean_patrol[1]
    X, y = filtered_regression_data(log.heading, log.rudder, 0.02, omega0)
    k = int(12 / omega0 / 0.02)
    resid = y[k:] - X[k:] @ PATROL.theta
    assert np.sqrt(np.mean(resid ** 2)) < 1e-5 * np.sqrt(np.mean(y[k:] ** 2))


def test_projection_recovers_the_noise_free_rudder():
    traj, log = simulation.run(PATROL, excitation.from_name("multisine", PATROL), 300.0, 0.02,
                               sensor=SensorModel(0.1, 0.3, seed=4))
    delta_hat, source = noise_free_rudder(log)
    assert source == "heading_set"
    noise = np.sqrt(np.mean((log.rudder - traj.delta) ** 2))
    error = np.sqrt(np.mean((delta_hat - traj.delta) ** 2))
    assert error < 0.2 * noise


def test_iv_is_consistent_where_least_squares_is_biased():
    # σψ = σδ = 0.05°: least squares on filtered signals is far off (method.md §7), IV is not
    exc = excitation.from_name("multisine", PATROL, seed=1)
    _, log = simulation.run(PATROL, exc, 900.0, 0.02, sensor=SensorModel(0.05, 0.05, seed=1))
    iv = identify(log, "svf-iv")
    assert abs(iv.K / PATROL.K - 1) < 0.01 and abs(iv.T1 / PATROL.T1 - 1) < 0.03
    try:
        ls = identify(log, "svf-ls")
        ls_error = abs(ls.T1 / PATROL.T1 - 1)
    except NotIdentifiableError:  # complex roots: no model at all
        ls_error = np.inf
    assert ls_error > 3 * abs(iv.T1 / PATROL.T1 - 1)
    lo, hi = iv.ci95["K"]
    assert lo < PATROL.K < hi


def test_in_place_least_squares_equals_numpy_lstsq_also_rank_deficient():
    from workbench.identification.regression.consistent import _lstsq_in_place

    rng = np.random.default_rng(3)
    A = rng.standard_normal((500, 6))
    A[:, 5] = A[:, 4] * (1 + 1e-14)  # numerically rank 5: the singular-value cut decides
    y = rng.standard_normal(500)
    for matrix in (A, A[:, :5]):
        expected = np.linalg.lstsq(matrix, y, rcond=1e-10)[0]
        got = _lstsq_in_place(np.asfortranarray(matrix), y, rcond=1e-10)
        assert np.allclose(got, expected, rtol=1e-12, atol=1e-14 * np.max(np.abs(expected)))
