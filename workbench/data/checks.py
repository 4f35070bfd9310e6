"""Input checks shared by the observers and filters, with messages that name the input."""

from __future__ import annotations

import numpy as np

from workbench.errors import InvalidParametersError, LogFormatError


def positive(name: str, value) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidParametersError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise InvalidParametersError(f"{name} must be a finite positive number, got {value!r}")
    return v


def finite_series(name: str, values) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1:
        raise LogFormatError(f"{name} must be a 1-D series, got shape {arr.shape}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise LogFormatError(f"{name} has a non-finite value at sample {bad[0]} ({arr[bad[0]]!r})")
    return arr
