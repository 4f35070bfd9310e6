"""Noise statistics of heading and rudder logs: sensor σ, outliers, the heading noise model, whiteness.

* :func:`mad_sigma` — robust σ, 1.4826·median|x − median x| (the MAD of
  the article's Eq. 21), as :func:`scipy.stats.median_abs_deviation` computes it.
* :func:`white_noise_sigma` — σ of white sensor noise on a smooth signal
  from third differences (Var Δ³e = 20σ²).
* :func:`smooth_noise_sigma` — the same from the lowest of the 3rd, 5th and 7th differences:
  equal to σ for white noise, far below the 3rd-difference value on a noise-free sampled signal
  (whose differences shrink as Δt^k).
* :func:`sensor_sigma` — the one rule for a log's sensor σ: white noise or
  the quantisation step, whichever is larger.
* :func:`hampel` — isolated spikes replaced by the running median.
* :func:`noise_pole`, :func:`innovation_variance` — the ARIMA(0,1,1) model
  of the heading residual: white heading noise e_ψ plus the random walk
  K·∫e_δ that white rudder noise puts into the heading; its difference
  ``e_ψ,k − e_ψ,k−1 + K·Δt·e_δ,k`` is MA(1), ``ε_k − c·ε_{k−1}``.
* :func:`ljung_box` — residual whiteness test (portmanteau statistic).
* :func:`sample_acf`; :func:`band_whiteness` — whiteness below 0.6 of the Nyquist frequency (Bartlett's
  cumulative periodogram), the test a decimated log's residual can pass (its anti-alias low-pass
  colours white noise near the Nyquist frequency, where the Ljung–Box test sees it).
* :func:`fft_length_at_most` — the longest stretch a spectrum is taken over: an FFT of a length
  with a large prime factor (a 2 h log's 216 616 = 2³·27 077) runs through Bluestein's algorithm,
  25× slower than one of 216 000 = 2⁶·3³·5³.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import median_filter

#: The MAD of a unit normal, Φ⁻¹(0.75) (what scipy.stats divides by for ``scale="normal"``).
MAD_NORMAL = 0.6744897501960817
#: Heading deviations below this are never called outliers, rad (0.05°).
OUTLIER_FLOOR = np.deg2rad(0.05)


def mad_sigma(x) -> float:
    """Robust standard deviation: MAD scaled to σ for Gaussian data (Eq. 21's S_MAD)."""
    x = np.asarray(x, dtype=float).ravel()
    if x.size == 0:
        return 0.0
    # scipy.stats.median_abs_deviation(x, scale="normal") to the last bit, without its argument
    # handling, and the deviations (a temporary) partitioned in place
    deviation = np.abs(x - np.median(x))
    return float(np.median(deviation, overwrite_input=True) / MAD_NORMAL)


def white_noise_sigma(x: np.ndarray) -> float:
    """Robust σ of white noise on a smooth signal from third differences (Var Δ³e = 20σ²)."""
    d3 = np.diff(np.asarray(x, dtype=float), 3)
    if d3.size < 10:
        return 0.0
    return mad_sigma(d3) / np.sqrt(20.0)


def smooth_noise_sigma(x: np.ndarray) -> float:
    """σ of white noise on a smooth signal: the least of the estimates from 3rd, 5th, 7th differences.

    Var Δᵏe = C(2k, k)·σ² for white noise, so every order gives σ; a noise-free signal's own
    k-th differences fall as Δt^k, so a higher order shows when the 3rd-difference value was
    the signal's curvature rather than noise (an exact simulated rudder: 5e-7 rad from Δ³,
    6e-13 from Δ⁷).
    """
    x = np.asarray(x, dtype=float)
    out = []
    for k, norm in ((3, 20.0), (5, 252.0), (7, 3432.0)):
        d = np.diff(x, k)
        if d.size >= 10:
            out.append(mad_sigma(d) / np.sqrt(norm))
    return float(min(out)) if out else 0.0


def sensor_sigma(x: np.ndarray) -> float:
    """A channel's sensor σ: white noise from third differences, floored by its quantisation step."""
    return float(max(white_noise_sigma(x), quantisation_sigma(x)))


def quantisation_sigma(x: np.ndarray) -> float:
    """σ of uniform quantisation noise, q/√12, when the samples sit on a grid of step q; else 0.

    A heading logged to 0.1° has third differences that are mostly 0, which
    makes :func:`white_noise_sigma` report 0; the grid step is the honest floor.
    """
    d = np.abs(np.diff(np.asarray(x, dtype=float)))
    d = d[d > 1e-12]
    if d.size < 10:
        return 0.0
    q = float(np.min(d))
    if q <= 0 or np.median(np.abs(d / q - np.round(d / q))) > 0.02:
        return 0.0
    return q / np.sqrt(12.0)


def hampel(x: np.ndarray, window: int = 5, n_sigma: float = 6.0, floor: float = OUTLIER_FLOOR):
    """(cleaned copy, mask of replaced samples): isolated spikes replaced by the running median."""
    out, bad, _ = hampel_with_sigma(x, window, n_sigma, floor)
    return out, bad


def hampel_with_sigma(x: np.ndarray, window: int = 5, n_sigma: float = 6.0, floor: float = OUTLIER_FLOOR):
    """:func:`hampel` and the robust σ of the deviations from the running median it judged them by."""
    med = median_filter(x, size=window, mode="mirror")  # "nearest" would triple a spike at the ends
    dev = x - med
    sigma = mad_sigma(dev)
    bad = np.abs(dev) > max(n_sigma * sigma, floor)
    out = x.copy()
    out[bad] = med[bad]
    return out, bad, sigma


def noise_pole(sigma_heading: float, sigma_rudder: float, K: float, h: float) -> float:
    """c of the ARIMA(0,1,1) noise model for white heading and rudder noise (module docstring)."""
    lam = sigma_heading ** 2
    q = (K * h * sigma_rudder) ** 2
    if q <= 0.0:
        return 1.0
    if lam <= 0.0:
        return 0.0
    rho = q / lam
    return float(1.0 + rho / 2.0 - np.sqrt(rho + rho * rho / 4.0))


def innovation_variance(sigma_heading, sigma_rudder, K, h):
    """(c, λ): noise pole and innovation variance of the ARIMA(0,1,1) noise model."""
    c = noise_pole(sigma_heading, sigma_rudder, K, h)
    if c > 0:
        return c, sigma_heading ** 2 / c
    return c, (K * h * sigma_rudder) ** 2


def ljung_box(e: np.ndarray, lags: int = 20) -> tuple[float, float]:
    """(Q statistic, p-value) of the Ljung–Box test that ``e`` is white over ``lags`` lags.

    Q = n(n+2)·Σ ρ_k²/(n − k), χ² with ``lags`` degrees of freedom under whiteness.
    """
    e = np.asarray(e, dtype=float)
    e = e - e.mean()
    n = e.size
    lags = int(min(lags, n // 4))
    den = float(e @ e)
    if lags < 1 or den == 0.0:
        return 0.0, 1.0
    rho = np.array([float(e[k:] @ e[:-k]) / den for k in range(1, lags + 1)])
    q = float(n * (n + 2) * np.sum(rho ** 2 / (n - np.arange(1, lags + 1))))
    from scipy.stats import chi2

    return q, float(chi2.sf(q, lags))


def sample_acf(e: np.ndarray, lags: int) -> np.ndarray:
    """ρ̂_1 … ρ̂_lags of ``e`` (mean removed, the biased estimator the Ljung–Box test uses)."""
    e = np.asarray(e, dtype=float)
    e = e - e.mean()
    den = float(e @ e)
    if den == 0.0:
        return np.zeros(lags)
    return np.array([float(e[k:] @ e[:-k]) / den if k < e.size else 0.0 for k in range(1, lags + 1)])


def fft_length_at_most(n: int) -> int:
    """The largest m ≤ n (n ≥ 1) whose only prime factors are 2, 3 and 5: a length numpy's FFT
    computes fast. For n of thousands and more it is within 2 % of n."""
    best, p2 = 1, 1
    while p2 <= n:
        p23 = p2
        while p23 <= n:
            p235 = p23
            while p235 * 5 <= n:
                p235 *= 5
            best = max(best, p235)
            p23 *= 3
        p2 *= 2
    return best


def band_whiteness(e: np.ndarray, band_share: float = 0.6) -> float:
    """p-value of Bartlett's cumulative-periodogram test that ``e`` is white below ``band_share`` of
    the Nyquist frequency.

    The periodogram's running sum over the Fourier frequencies 0 < f ≤ band_share·f_N, divided
    by its total, stays within the Kolmogorov–Smirnov band of a straight line for white noise.
    The band leaves out what a zero-phase anti-alias low-pass (cut-off 0.8 f_N) does near f_N,
    so white noise after a decimation passes it, while a misfit (which lives at the low
    frequencies of the dynamics) does not. The periodogram is that of the last
    :func:`fft_length_at_most` samples (a test on the Fourier frequencies of a record a few
    samples shorter, instead of an FFT many times slower).
    """
    from scipy.stats import kstwobign

    e = np.asarray(e, dtype=float)
    e = e[e.size - fft_length_at_most(max(e.size, 1)):]
    e = e - e.mean()
    power = np.abs(np.fft.rfft(e)) ** 2
    m = int(band_share * (power.size - 1))
    if m < 4 or not np.any(power[1:m + 1] > 0):
        return 1.0
    cum = np.cumsum(power[1:m + 1])
    cum /= cum[-1]
    line = np.arange(1, m + 1) / m
    d = float(np.max(np.abs(cum - line)))
    root = np.sqrt(m - 1)
    return float(kstwobign.sf(d * (root + 0.12 + 0.11 / root)))

