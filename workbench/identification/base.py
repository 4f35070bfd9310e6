"""What every identifier is (:class:`Identifier`) and the one log check they share (:func:`log_arrays`)."""

from __future__ import annotations

from typing import Protocol

import numpy as np

from workbench.errors import NotIdentifiableError
from workbench.data.checks import uniform_step
from workbench.data.records import Log
from workbench.identification.options import IdentifyOptions
from workbench.identification.result import IdentificationResult


class Identifier(Protocol):
    """A registered identification method, ``identify_<method>`` (the method's name with ``_`` for ``-``):
    a log and the shared options in, a frozen result out (or a specific
    :class:`~workbench.errors.NotIdentifiableError`)."""

    def __call__(self, log: Log, options: IdentifyOptions) -> IdentificationResult: ...


def log_arrays(log: Log, min_samples: int = 100) -> tuple[np.ndarray, np.ndarray, float]:
    """(heading, rudder, Δt) of a log every identifier can use, or a specific NotIdentifiableError.

    Checks what all methods need: enough samples, finite values, a uniform
    time grid (:func:`workbench.data.logio.read_log_csv` resamples jittered logs),
    a rudder that moves and a heading that responds.
    """
    psi = np.asarray(log.heading, dtype=float)
    delta = np.asarray(log.rudder, dtype=float)
    if psi.size < min_samples:
        raise NotIdentifiableError(f"the log has {psi.size} samples; at least {min_samples} are needed")
    if not (np.all(np.isfinite(psi)) and np.all(np.isfinite(delta))):
        raise NotIdentifiableError("heading or rudder contains NaN or infinite values")
    h = uniform_step(log.t)
    if h is None:
        raise NotIdentifiableError("identification needs a uniform time grid (resample the log)")
    if np.ptp(delta) == 0:
        raise NotIdentifiableError("the rudder never moves: nothing excites the heading dynamics")
    if np.ptp(psi) == 0:
        raise NotIdentifiableError("the heading never changes while the rudder moves: the log shows no "
                                   "response to identify (a stuck or disconnected compass?)")
    return psi, delta, h
