"""Validation metrics (article Eq. 32–33, Step 4) and the heading fit of a free-run simulation.

* Eq. 32: RMSE = sqrt(mean((y − ŷ)²))
* Eq. 33: R² = 1 − Σ(y − ŷ)² / Σ(y − ȳ)²
* fit % = 100·(1 − ‖y − ŷ‖ / ‖y − ȳ‖) (the normalised-RMSE fit of system
  identification toolboxes; method.md §5), used on the simulated heading
  because an excellent equation-error R² can hide a poor free-run model.
"""

from __future__ import annotations

import numpy as np


def _pair(y, yhat):
    y = np.asarray(y, dtype=float)
    yhat = np.asarray(yhat, dtype=float)
    if y.shape != yhat.shape:
        raise ValueError(f"shapes differ: {y.shape} vs {yhat.shape}")
    if y.size == 0:
        raise ValueError("no samples")
    return y, yhat


def rms(x, axis=None):
    """Root mean square of ``x`` over ``axis``, ignoring NaN (the samples a window has not filled);
    NaN where nothing is left."""
    x = np.asarray(x, dtype=float)
    with np.errstate(invalid="ignore"):
        count = np.sum(np.isfinite(x), axis=axis)
        total = np.nansum(x * x, axis=axis)
        out = np.sqrt(np.where(count > 0, total / np.maximum(count, 1), np.nan))
    return float(out) if np.ndim(out) == 0 else out


def rmse(y, yhat) -> float:
    """Root-mean-square error, Eq. 32 (units of y)."""
    y, yhat = _pair(y, yhat)
    return float(np.sqrt(np.mean((y - yhat) ** 2)))


def r2(y, yhat) -> float:
    """Coefficient of determination, Eq. 33. NaN when y is constant (undefined)."""
    y, yhat = _pair(y, yhat)
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    if ss_tot == 0.0:
        return float("nan")
    return 1.0 - float(np.sum((y - yhat) ** 2)) / ss_tot


def fit_percent(y, yhat) -> float:
    """Normalised fit, 100·(1 − ‖y − ŷ‖/‖y − ȳ‖), % (100 = perfect, can be negative)."""
    y, yhat = _pair(y, yhat)
    den = float(np.linalg.norm(y - y.mean()))
    if den == 0.0:
        return float("nan")
    return 100.0 * (1.0 - float(np.linalg.norm(y - yhat)) / den)


def noise_floor_fit(y, sigma: float) -> float:
    """Fit % of an exact model when white noise σ is all that is left: 100·(1 − σ·√n/‖y − ȳ‖)."""
    y = np.asarray(y, dtype=float)
    den = float(np.linalg.norm(y - y.mean()))
    return float("nan") if den == 0 else 100.0 * (1.0 - sigma * np.sqrt(y.size) / den)


def relative_error_percent(estimate: float, truth: float) -> float:
    """100·(estimate − truth)/truth, % (the article's Table 5 'relative error')."""
    return 100.0 * (float(estimate) - float(truth)) / float(truth)


def parameter_errors(result_params: dict, truth) -> dict:
    """Relative errors, %, of K, T1, T2, T3 against a :class:`NomotoParams` or dict."""
    get = truth.get if isinstance(truth, dict) else lambda k: getattr(truth, k)
    return {k: relative_error_percent(result_params[k], get(k)) for k in ("K", "T1", "T2", "T3")}
