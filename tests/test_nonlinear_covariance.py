"""The first-order Norrbin structure's covariance of its linearisation (K, T1, T2, T3).

Truths: its diagonal is the square of the standard errors the same fit reports (one computation);
and its K–T1 block equals the sample covariance of (g/a1, 1/a1) over draws of (g, a1) from the
fit's own N(θ̂, Σ) (a second method, Monte Carlo instead of the delta method), to 5 % where the
relative spread of a1 is small enough for the propagation to be linear.
"""

import numpy as np
import pytest

from workbench.experiments import excitation
from workbench.identification import IdentifyOptions, identify
from workbench.identification.heading.first_order import fit_first_order
from workbench.identification.heading.nonlinear import fit_nonlinear
from workbench.identification.heading.prepare import prepare
from workbench.ship.sensors import SensorModel
from workbench.ship.vessels import PATROL
from workbench.simulation import run as simulation

NAMES = ("K", "T1", "T2", "T3")


@pytest.fixture(scope="module")
def log():
    exc = excitation.from_name("multisine", PATROL, seed=1)
    return simulation.run(PATROL, exc, 300.0, 0.05, sensor=SensorModel(0.2, 0.1, seed=11))[1]


def test_the_diagonal_is_the_square_of_the_standard_errors(log):
    result = identify(log, "nonlinear")
    cov = result.covariance
    assert cov is not None and cov.shape == (4, 4)
    np.testing.assert_allclose(cov, cov.T, rtol=1e-12, atol=0.0)
    assert np.all(np.linalg.eigvalsh(cov) >= -1e-12 * np.max(np.diag(cov)))
    np.testing.assert_allclose(np.sqrt(np.diag(cov))[:2], [result.stderr["K"], result.stderr["T1"]], rtol=1e-12)
    assert np.all(cov[2:, :] == 0.0) and np.all(cov[:, 2:] == 0.0)  # T2 = T3 = 0 in a first-order structure


def test_the_block_matches_draws_from_the_fit(log):
    D = prepare(log, IdentifyOptions())
    first = fit_first_order(D.psi[:D.n_train], D.delta[:D.n_train], D.h, D.state0[:2])
    model, cov_theta, _, _, _ = fit_nonlinear(D, first)
    theta = np.array([model.K_over_T, model.n1_over_T])
    sigma = cov_theta[:2, :2]
    assert np.sqrt(sigma[1, 1]) < 0.05 * abs(theta[1])  # the delta method's regime
    draws = np.random.default_rng(3).multivariate_normal(theta, sigma, size=200_000)
    sample = np.cov(np.column_stack([draws[:, 0] / draws[:, 1], 1.0 / draws[:, 1]]).T)
    block = identify(log, "nonlinear").covariance[:2, :2]
    np.testing.assert_allclose(np.diag(block), np.diag(sample), rtol=0.05)
    rho = block[0, 1] / np.sqrt(block[0, 0] * block[1, 1])
    assert rho == pytest.approx(sample[0, 1] / np.sqrt(sample[0, 0] * sample[1, 1]), abs=0.02)
