"""Metrics against hand-computed values (independent arithmetic)."""

import numpy as np
import pytest

from workbench.data import metrics
from workbench.ship.vessels import CARGO


def test_rmse_and_r2_on_hand_example():
    y = np.array([1.0, 2.0, 3.0, 4.0])
    yhat = np.array([1.0, 2.0, 3.0, 6.0])
    # residuals 0,0,0,2 -> RMSE sqrt(4/4)=1; ss_tot = 5 -> R2 = 1 - 4/5
    assert metrics.rmse(y, yhat) == pytest.approx(1.0, rel=1e-15)
    assert metrics.r2(y, yhat) == pytest.approx(0.2, rel=1e-12)
    # ‖e‖ = 2, ‖y-ȳ‖ = sqrt(5)
    assert metrics.fit_percent(y, yhat) == pytest.approx(100 * (1 - 2 / np.sqrt(5)), rel=1e-12)


def test_perfect_prediction_and_mean_prediction():
    y = np.sin(np.linspace(0, 6, 50))
    assert metrics.r2(y, y) == 1.0 and metrics.fit_percent(y, y) == 100.0
    mean = np.full_like(y, y.mean())
    assert metrics.r2(y, mean) == pytest.approx(0.0, abs=1e-12)
    assert metrics.fit_percent(y, mean) == pytest.approx(0.0, abs=1e-10)


def test_relative_errors_match_article_table5_convention():
    # Table 5: T1 identified 46.21 against 45 is +2.689 %
    assert metrics.relative_error_percent(46.21, 45.0) == pytest.approx(2.689, abs=1e-3)
    errs = metrics.parameter_errors({"K": 0.099, "T1": 45.0, "T2": 6.6, "T3": 9.0}, CARGO)
    assert errs == pytest.approx({"K": 10.0, "T1": 0.0, "T2": 10.0, "T3": -10.0})


def test_shape_mismatch_is_reported():
    with pytest.raises(ValueError, match="shapes differ"):
        metrics.rmse([1, 2], [1, 2, 3])


def test_rms_ignores_the_samples_a_window_has_not_filled():
    """Truth: the RMS written out on the finite samples; an all-NaN column is NaN, not 0."""
    x = np.array([[3.0, np.nan], [4.0, np.nan], [np.nan, np.nan]])
    out = metrics.rms(x, axis=0)
    assert out[0] == pytest.approx(np.sqrt((9 + 16) / 2), rel=1e-15) and np.isnan(out[1])
    assert metrics.rms([1.0, -1.0, 1.0, -1.0]) == 1.0
