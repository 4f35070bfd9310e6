"""Spectra and autocorrelations over lengths the FFT computes fast, with the same answers.

A 2 h log's residual of 216 616 samples (2³ times a prime) made each of its FFTs run through
Bluestein's algorithm, 25× slower; the identification took five of them.
"""

import numpy as np
import pytest

from workbench.identification.quality.noise import band_whiteness, fft_length_at_most
from workbench.identification.quality.uncertainty import block_length


def _smooth(m: int) -> bool:
    for p in (2, 3, 5):
        while m % p == 0:
            m //= p
    return m == 1


@pytest.mark.parametrize("n", [1, 2, 7, 97, 1000, 4097, 27077, 216616, 361027])
def test_fft_length_at_most_is_the_largest_smooth_length(n):
    m = fft_length_at_most(n)
    assert m <= n and _smooth(m)
    assert not any(_smooth(k) for k in range(m + 1, n + 1))  # brute force: none larger fits
    if n >= 1000:
        assert m >= 0.98 * n


def test_block_length_equals_the_direct_autocorrelation():
    """The batch length read from the FFT autocorrelation (a fast length ≥ 2n − 1) equals the one
    from the autocorrelation summed lag by lag, on a coloured residual of a prime length."""
    rng = np.random.default_rng(3)
    n = 20011  # prime
    e = np.convolve(rng.standard_normal(n + 40), np.ones(40) / 40, mode="valid")[:n]
    c = e - e.mean()
    acf = np.array([c[k:] @ c[:n - k] for k in range(200)]) / (c @ c)
    lag = int(np.flatnonzero(acf < 0.1)[0])
    assert 10 < lag < 200
    assert block_length(e) == 2 * lag


def test_band_whiteness_of_a_prime_length_matches_its_fast_tail():
    """White noise passes and a misfit fails, on a prime length, as on the record's fast tail."""
    rng = np.random.default_rng(5)
    n = 20011
    white = rng.standard_normal(n)
    slow = 0.3 * np.sin(2 * np.pi * np.arange(n) / 2000.0)
    tail = n - fft_length_at_most(n)
    assert band_whiteness(white) == band_whiteness(white[tail:])
    assert band_whiteness(white) > 0.01
    assert band_whiteness(white + slow) < 1e-6
