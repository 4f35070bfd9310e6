"""Tuning C (Table 3): leave-one-out in closed form and the artificial bee colony.

Truths: brute-force leave-one-out with the article's dual KKT solver (Eq. 25)
on each reduced data set, known minima of test functions, and a dense grid
of the same criterion.
"""

import numpy as np
import pytest

from workbench.identification.regression.abc import LooCurve, artificial_bee_colony, loo_criterion, loo_residuals, tune_C
from workbench.identification.regression.lssvr import Standardised, dual_kkt_solve


def _problem(n=40, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, 3)) * [1.0, 2.0, 0.5] + [1.0, 0.0, -2.0]
    y = X @ [0.4, -0.3, 1.2] + 0.7 + 0.5 * rng.standard_normal(n)
    w = rng.uniform(0.2, 1.0, n)
    return X, y, w


@pytest.mark.parametrize("C", [0.05, 1.0, 50.0])
@pytest.mark.parametrize("weighted", [False, True])
def test_loo_closed_form_equals_brute_force(C, weighted):
    X, y, w = _problem()
    w_used = w if weighted else np.ones(len(y))
    brute = np.empty(len(y))
    for i in range(len(y)):
        keep = np.arange(len(y)) != i
        W, b, *_ = dual_kkt_solve(X[keep], y[keep], C, w_used[keep])
        brute[i] = y[i] - (X[i] @ W + b)
    fast = loo_residuals(X, y, C, w if weighted else None)
    np.testing.assert_allclose(fast, brute, rtol=1e-9, atol=1e-12)
    expected = np.sum(w_used * brute ** 2) / np.sum(w_used)
    assert loo_criterion(X, y, C, w if weighted else None) == pytest.approx(expected, rel=1e-9)


def test_zero_weight_sample_is_excluded():
    X, y, w = _problem()
    w[5] = 0.0
    y_moved = y.copy()
    y_moved[5] += 1e3  # a deleted sample cannot influence the criterion
    assert loo_criterion(X, y_moved, 2.0, w) == pytest.approx(loo_criterion(X, y, 2.0, w), rel=1e-12)


def test_abc_finds_known_minimum_on_log_scale():
    # minimum at C = 10^3.3; the cosine adds local minima every ~1 decade
    def f(c):
        u = np.log10(c[0]) - 3.3
        return u * u - np.cos(6 * u)
    res = artificial_bee_colony(f, (1e-2, 1e10), seed=1)
    assert np.log10(res.x[0]) == pytest.approx(3.3, abs=1e-2)
    assert res.fun == pytest.approx(-1.0, abs=1e-3)
    assert res.n_evaluations >= 30 + 30 * 60  # Table 3: 30 sources, 30 cycles of 30 + 30 bees
    assert all(a >= b for a, b in zip(res.history, res.history[1:]))  # best never gets worse


def test_abc_two_dimensional_linear_scale():
    res = artificial_bee_colony(lambda x: (x[0] - 1.5) ** 2 + 3 * (x[1] + 0.5) ** 2,
                                [(-5, 5), (-5, 5)], log_scale=False, max_cycles=60, seed=2)
    np.testing.assert_allclose(res.x, [1.5, -0.5], atol=2e-2)


def test_abc_rejects_bad_bounds():
    with pytest.raises(ValueError, match="positive bounds"):
        artificial_bee_colony(lambda x: 0.0, (-1.0, 1.0), log_scale=True)


def test_tune_C_matches_dense_grid_of_the_same_criterion():
    # few, noisy samples with nearly collinear columns: the LOO optimum is interior
    rng = np.random.default_rng(4)
    n = 30
    base = rng.standard_normal(n)
    X = np.column_stack([base + 0.05 * rng.standard_normal(n) for _ in range(4)])
    y = X @ [1.0, -1.0, 0.5, 0.2] + 1.0 * rng.standard_normal(n)
    res = tune_C(X, y, method="abc", seed=0)
    std = Standardised.of(X, y)
    Zs = std.Z / std.s
    curve = LooCurve(Zs[:, :-1], Zs[:, -1])
    grid = np.logspace(-2, 10, 4001)
    values = np.array([curve(c) for c in grid]) * std.s[-1] ** 2
    best = grid[np.argmin(values)]
    assert 1e-2 < best < 1e8  # interior: the test is meaningful
    assert np.log10(res.C) == pytest.approx(np.log10(best), abs=0.01)
    assert res.criterion == pytest.approx(values.min(), rel=1e-6)
    grid_res = tune_C(X, y, method="loo-grid")
    assert grid_res.criterion >= res.criterion * (1 - 1e-12)


def test_tune_C_subsample_rescales_C():
    """On a subsample of m of n rows the criterion is evaluated at C·n/m."""
    X, y, _ = _problem(n=400, seed=5)
    res = tune_C(X, y, method="loo-grid", max_samples=100)
    assert res.n_samples == 100
    std = Standardised.of(X, y)
    Zs = (std.Z / std.s)[::4]
    direct = LooCurve(Zs[:, :-1], Zs[:, -1])(res.C * 4) * std.s[-1] ** 2
    assert res.criterion == pytest.approx(direct, rel=1e-12)


def test_tune_C_unknown_method():
    X, y, _ = _problem()
    with pytest.raises(ValueError, match="unknown tuning method"):
        tune_C(X, y, method="simplex")
