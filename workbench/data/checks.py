"""Input checks shared by the core (positive, non-negative, finite, one of a list), with messages that
name the input. Booleans are not numbers here: ``True`` as a time constant is a mistake, not 1 s."""

from __future__ import annotations

import numpy as np

from workbench.errors import InvalidParametersError, LogFormatError


def _number(name: str, value) -> float:
    if isinstance(value, (bool, np.bool_)):
        raise InvalidParametersError(f"{name} must be a number, got {value!r}")
    try:
        return float(value)
    except (TypeError, ValueError):
        raise InvalidParametersError(f"{name} must be a number, got {value!r}") from None


def is_positive(value) -> bool:
    """Whether ``value`` is a finite number > 0 (what :func:`positive` insists on), without raising."""
    if isinstance(value, (bool, np.bool_)):
        return False
    try:
        v = float(value)
    except (TypeError, ValueError):
        return False
    return bool(np.isfinite(v) and v > 0)


def finite_or_none(value) -> float | None:
    """``value`` as a float when it is a finite number, else None (a table's missing entry, JSON null)."""
    if value is None or isinstance(value, (bool, np.bool_)):
        return None
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if np.isfinite(v) else None


def positive(name: str, value, unit: str = "") -> float:
    """``value`` as a float, or :class:`InvalidParametersError` unless it is finite and > 0."""
    v = _number(name, value)
    if not is_positive(v):
        raise InvalidParametersError(f"{name} must be a finite positive number{unit and f' ({unit})'}, "
                                     f"got {value!r}")
    return v


def non_negative(name: str, value, unit: str = "") -> float:
    """``value`` as a float, or :class:`InvalidParametersError` unless it is finite and ≥ 0."""
    v = _number(name, value)
    if not np.isfinite(v) or v < 0:
        raise InvalidParametersError(f"{name} must be a non-negative finite number{unit and f' ({unit})'}, "
                                     f"got {value!r}")
    return v


def finite(name: str, value) -> float:
    """``value`` as a float, or :class:`InvalidParametersError` unless it is finite."""
    v = _number(name, value)
    if not np.isfinite(v):
        raise InvalidParametersError(f"{name} must be a finite number, got {value!r}")
    return v


def one_of(name: str, value, choices):
    """``value`` itself, or :class:`InvalidParametersError` listing the choices."""
    if value not in choices:
        raise InvalidParametersError(f"{name} must be one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def finite_series(name: str, values) -> np.ndarray:
    arr = np.asarray(values, dtype=float)
    if arr.ndim != 1:
        raise LogFormatError(f"{name} must be a 1-D series, got shape {arr.shape}")
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        raise LogFormatError(f"{name} has a non-finite value at sample {bad[0]} ({arr[bad[0]]!r})")
    return arr


#: Largest step deviation, relative to the step (plus 1e-9 s of rounding in a CSV's
#: 12-digit times), for which a time grid counts as uniform.
GRID_TOLERANCE = 1e-6


def uniform_step(t) -> float | None:
    """The step of an increasing uniform time grid, (t[-1] − t[0])/(n − 1) s; None when it is not one.

    The one uniformity rule: the simulator refuses a non-uniform grid, the log
    reader resamples one, the identifiers ask for one.
    """
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        return None
    h = float((t[-1] - t[0]) / (t.size - 1))
    if not h > 0 or np.max(np.abs(np.diff(t) - h)) > GRID_TOLERANCE * h + 1e-9:
        return None
    return h
