"""LS-SVR / RW-LSSVR in the primal (Eq. 21–27, 30).

Truths: the article's dual KKT system (Eq. 25) solved directly on small n,
hand-computed MAD and weight examples, and the known θ of a simulated ship
for the robustness check.
"""

import numpy as np
import pytest

from workbench.experiments import excitation
from workbench.simulation import run as simulation
from workbench.errors import NotIdentifiableError
from workbench.identification.regression.lssvr import (LSSVR, RWLSSVR, Standardised, adaptive_weights, dual_kkt_solve, mad_inliers, pseudo_median_scale)
from workbench.identification.regression.form import params_from_theta, regressors
from workbench.ship.vessels import CARGO


def _small_problem(n=60, d=4, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, d)) * [1.0, 3.0, 0.2, 5.0] + [0.5, -1.0, 2.0, 0.0]
    y = X @ [0.7, -0.2, 1.5, 0.05] + 0.3 + 0.4 * rng.standard_normal(n)
    w = rng.uniform(0.1, 1.0, n)
    return X, y, w


# The dual's condition number grows like C·‖Ω‖: beyond C ~ 1e2 on this problem it, not the
# primal, loses the ninth digit.
@pytest.mark.parametrize("C", [1e-2, 1.0, 37.0, 100.0])
@pytest.mark.parametrize("weighted", [False, True])
def test_primal_equals_dual_kkt(C, weighted):
    X, y, w = _small_problem()
    w = w if weighted else None
    W_dual, b_dual, alpha, e_dual = dual_kkt_solve(X, y, C, w)
    est = LSSVR(C, scale=False).fit(X, y, sample_weight=w)
    np.testing.assert_allclose(est.coef_, W_dual, rtol=1e-9)
    assert est.intercept_ == pytest.approx(b_dual, rel=1e-9)
    # e_i = α_i/(C·w_i) (KKT) equals the primal residual y_i − W·x_i − b
    np.testing.assert_allclose(est.residuals_, e_dual, rtol=1e-9, atol=1e-12)


def test_scaled_solve_is_the_dual_on_standardised_data():
    X, y, w = _small_problem(seed=3)
    C = 0.5
    est = LSSVR(C, scale=True).fit(X, y, sample_weight=w)
    mu_x, s_x = X.mean(0), X.std(0)
    mu_y, s_y = y.mean(), y.std()
    W_std, b_std, *_ = dual_kkt_solve((X - mu_x) / s_x, (y - mu_y) / s_y, C, w)
    np.testing.assert_allclose(est.coef_, s_y * W_std / s_x, rtol=1e-9)
    assert est.intercept_ == pytest.approx(mu_y + s_y * b_std - (s_y * W_std / s_x) @ mu_x, rel=1e-9)


def test_large_C_is_least_squares():
    X, y, _ = _small_problem(n=200, seed=1)
    coef, *_ = np.linalg.lstsq(np.column_stack([X, np.ones(len(y))]), y, rcond=None)
    est = LSSVR(1e12).fit(X, y)
    np.testing.assert_allclose(np.append(est.coef_, est.intercept_), coef, rtol=1e-8)


def test_mad_rule_hand_example():
    # median 5; |d − 5| = 3 1 1 0 2 8.8 25, median 2; 3·1.4826·2 = 8.8956: 13.8 stays, 30 goes
    np.testing.assert_array_equal(mad_inliers([2, 4, 4, 5, 7, 13.8, 30]), [1, 1, 1, 1, 1, 1, 0])
    # same but 14: |14 − 5| = 9 > 8.8956
    np.testing.assert_array_equal(mad_inliers([2, 4, 4, 5, 7, 14, 30]), [1, 1, 1, 1, 1, 0, 0])
    # even n: median 2.5; deviations 2.5 1.5 .5 .5 1.5 97.5, median 1.5; limit 6.6717
    np.testing.assert_array_equal(mad_inliers([0, 1, 2, 3, 4, 100]), [1, 1, 1, 1, 1, 0])


def test_pseudo_median_scale_eq27():
    # n = 8, sorted |e| = 1..8: 2nd quarter {3, 4} → 3.5, 3rd quarter {5, 6} → 5.5, T' = 4.5
    assert pseudo_median_scale(np.arange(8, 0, -1.0)) == 4.5
    # n = 12: quarters {4, 5, 6} → 5 and {7, 8, 9} → 8, T' = 6.5
    assert pseudo_median_scale(np.random.default_rng(0).permutation(np.arange(1.0, 13))) == 6.5


def test_adaptive_weights_eq26_uses_absolute_errors():
    e = np.array([1, -2, 3, -4, 5, -6, 7, -8], dtype=float)
    expected = 2.0 / (1.0 + np.exp(np.abs(e) / 4.5))
    np.testing.assert_allclose(adaptive_weights(e), expected, rtol=1e-15)
    assert adaptive_weights(np.zeros(5)).tolist() == [1.0] * 5  # exact fit: nothing to reweight


@pytest.fixture(scope="module")
def cargo_regression():
    t = np.arange(40_000) * 0.02
    traj = simulation.simulate_exact(CARGO, t, excitation.default_excitation(CARGO).setpoint(t))
    X = regressors(traj.r_dot, traj.r, traj.delta_dot, traj.delta)
    return X, traj.r_ddot


def _errors(theta):
    got = np.array(params_from_theta(theta))
    return 100 * (got / [CARGO.K, CARGO.T1, CARGO.T2, CARGO.T3] - 1)


def test_rw_lssvr_ignores_gross_outliers(cargo_regression):
    X, y0 = cargo_regression
    rng = np.random.default_rng(7)
    sigma = np.std(y0)
    y = y0 + 0.01 * sigma * rng.standard_normal(y0.size)
    hit = rng.random(y0.size) < 0.03
    y[hit] += 2.0 * sigma * (1 + rng.random(hit.sum()))  # one-sided gross errors
    ls = LSSVR(1e10).fit(X, y)
    rw = RWLSSVR(1e10).fit(X, y)
    err_ls, err_rw = np.abs(_errors(ls.coef_)), np.abs(_errors(rw.coef_))
    assert err_rw.max() < 0.1, err_rw           # % on every parameter
    assert err_ls.max() > 20 * err_rw.max(), (err_ls, err_rw)
    # the 3σ rule removed every injected sample, and few others (the first fit is
    # pulled by the outliers, so some clean samples look suspicious too)
    assert not rw.inliers_[hit].any()
    assert rw.inliers_[~hit].mean() > 0.99
    assert rw.converged_ and 1 <= rw.n_iter_ < 30
    assert np.all(rw.weights_[~rw.inliers_] == 0) and np.all(rw.weights_[rw.inliers_] > 0)


def test_rw_lssvr_without_outlier_rule_keeps_every_sample(cargo_regression):
    X, y = cargo_regression
    rw = RWLSSVR(1e10, outlier_rule=False).fit(X, y)
    assert rw.inliers_.all() and rw.n_outliers_ == 0
    np.testing.assert_allclose(_errors(rw.coef_), 0, atol=1e-7)


def test_standardised_rejects_bad_data():
    X, y, _ = _small_problem()
    y[3] = np.nan
    with pytest.raises(NotIdentifiableError, match="NaN"):
        Standardised.of(X, y)
    with pytest.raises(NotIdentifiableError, match="cannot determine"):
        Standardised.of(X[:4], y[:4])


def test_bad_C():
    X, y, _ = _small_problem()
    with pytest.raises(ValueError, match="C must be"):
        LSSVR(-1.0).fit(X, y)


@pytest.mark.parametrize("n", [1, 2, 7, 10, 1000, 1001])
def test_single_partition_median_equals_numpy_median(n):
    from workbench.identification.regression.lssvr import _median

    rng = np.random.default_rng(n)
    for a in (rng.standard_normal(n), np.round(rng.standard_normal(n), 1), np.abs(rng.standard_normal(n))):
        assert _median(a.copy()) == np.median(a)  # exact: the same two order statistics, the same mean
