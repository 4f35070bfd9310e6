"""Plot helpers: decimation keeps the newest sample, axis scaling picks readable exponents.

Truths: hand-counted indices; powers of ten.
"""

from __future__ import annotations

import numpy as np

from workbench.app.plots import _engineering_exponent, decimate_index


def test_decimation_is_bounded_and_ends_at_the_newest_sample():
    for n in (1, 2, 699, 700, 701, 30_000):
        idx = decimate_index(n, 700)
        assert len(idx) <= 700 and idx[-1] == n - 1 and np.all(np.diff(idx) > 0)


def test_axis_exponent_for_tiny_third_derivatives_and_no_flicker():
    assert _engineering_exponent([np.array([0.0, 2e-4])]) == -6  # shown as 200 × 1e-6
    assert _engineering_exponent([np.array([3.0, np.nan])]) == 0
    assert _engineering_exponent([np.array([5e-3])], current=-6) == -6  # 5000 × 1e-6 still reads well
    assert _engineering_exponent([np.array([50.0])], current=-6) == 0
