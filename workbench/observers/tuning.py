"""Observer tuning numbers: re-run the ESO over a recorded window, per-state errors and RMS.

The heading ESO (article Eq. 7–9, 18–20; :mod:`workbench.observers.eso`)
estimates z = [ψ, ψ', ψ'', ψ'''] from the measured heading. Its estimate of
the extended state follows the truth through ω0⁴/(s + ω0)⁴ (bandwidth form,
all poles at −ω0), a delay of 4/ω0 at low frequency, while sensor noise
reaches the k-th derivative amplified roughly as ω0^k: the ψ'' error is
large at small ω0 (lag) and at large ω0 (noise), with a minimum between.

:func:`rerun` runs an observer with new gains over a window of recorded
measurements, from a given estimate at its first sample, and returns the
observer so a live stream continues from its end exactly; so a change of ω0
shows at once over the whole plotted window. :func:`estimation_errors`
gives the per-state error and its RMS against the simulated truth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.errors import InvalidParametersError
from workbench.observers.eso import ExtendedStateObserver

#: Names of the ESO states, in order.
STATES = ("psi", "r", "r_dot", "r_ddot")


def lag_s(omega0: float) -> float:
    """Low-frequency delay of the bandwidth-form ESO's ψ''' estimate, 4/ω0 (s)."""
    if not omega0 > 0:
        raise InvalidParametersError(f"ω0 must be positive, got {omega0!r}")
    return 4.0 / float(omega0)


#: Detail window in multiples of the ψ''' lag 4/ω0, and its bounds in s.
DETAIL_LAGS = 30.0
DETAIL_BOUNDS = (2.0, 1800.0)


def detail_span(omega0: float, window_s: float) -> float:
    """The observer's detail window, s: 30 lags of 4/ω0 (long enough for ψ''' to settle and
    show its lag), within the plot window."""
    return float(np.clip(DETAIL_LAGS * lag_s(omega0), DETAIL_BOUNDS[0], min(DETAIL_BOUNDS[1], window_s)))


def rerun(psi_meas, dt: float, gains, discretisation: str = "tustin", z0=None):
    """(z, observer): ESO estimates over ``psi_meas`` (n × 4) and the observer, ready to continue.

    ``gains``: bandwidth ω0 (rad/s) or [l1..l4]; ``z0``: the estimate at the
    first sample (default: at rest at the first measurement).
    """
    observer = ExtendedStateObserver(gains, dt, discretisation)
    observer.reset(z0=None if z0 is None else np.asarray(z0, dtype=float))
    z = observer.run(np.asarray(psi_meas, dtype=float))
    return z, observer


@dataclass(frozen=True)
class EstimationErrors:
    """Estimate minus truth per state (n × 4, SI) and its RMS per state over the samples given."""

    error: np.ndarray
    rms: np.ndarray


def estimation_errors(truth, estimate) -> EstimationErrors:
    """Per-state error and RMS of ``estimate`` (n × k) against ``truth`` (n × k); NaN rows skipped."""
    truth = np.asarray(truth, dtype=float)
    estimate = np.asarray(estimate, dtype=float)
    if truth.shape != estimate.shape or truth.ndim != 2:
        raise InvalidParametersError(f"truth {truth.shape} and estimate {estimate.shape} must be equal n × k arrays")
    error = estimate - truth
    ok = np.all(np.isfinite(error), axis=1)
    rms = np.sqrt(np.mean(error[ok] ** 2, axis=0)) if ok.any() else np.full(truth.shape[1], np.nan)
    return EstimationErrors(error, rms)


def rms_over_omega0(truth, psi_meas, dt: float, omegas, settle: float = 10.0,
                    discretisation: str = "tustin") -> np.ndarray:
    """RMS error per state (len(omegas) × 4) of the bandwidth ESO at each ω0.

    Each run starts at rest at the first measurement; the first
    ``settle·(4/ω0)`` seconds (the start-up transient) are not scored.
    """
    truth = np.asarray(truth, dtype=float)
    out = np.empty((len(omegas), truth.shape[1]))
    for i, w in enumerate(omegas):
        z, _ = rerun(psi_meas, dt, float(w), discretisation)
        skip = min(int(settle * lag_s(w) / dt), len(z) - 2)
        out[i] = estimation_errors(truth[skip:], z[skip:, :truth.shape[1]]).rms
    return out


#: A state whose best RMS error is still this share of its own RMS is estimated little better than by zero.
POOR_SHARE = 0.8


@dataclass(frozen=True)
class Omega0Sweep:
    """RMS error per state of the bandwidth ESO at each ω0 of a sweep over one recorded window.

    ``omegas`` (rad/s, increasing), ``rms`` (len(omegas) × 4, SI units of each state) and
    ``scale``, each state's own RMS over the window (SI): ``relative`` = rms / scale.
    """

    omegas: np.ndarray
    rms: np.ndarray
    scale: np.ndarray

    @property
    def relative(self) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.scale > 0, self.rms / self.scale, np.nan)

    def best(self, state: str) -> tuple[float, float]:
        """(ω0 with the smallest RMS error of ``state``, that error as a share of the state's RMS)."""
        column = self.rms[:, STATES.index(state)]
        if not np.any(np.isfinite(column)):
            return float("nan"), float("nan")
        i = int(np.nanargmin(column))
        return float(self.omegas[i]), float(self.relative[i, STATES.index(state)])

    def interior(self, state: str) -> bool:
        """Whether the best ω0 of ``state`` lies inside the sweep (lag below it, noise above it)."""
        column = self.rms[:, STATES.index(state)]
        i = int(np.nanargmin(column))
        return 0 < i < len(column) - 1

    def poor(self, state: str) -> bool:
        """Whether even the best ω0 leaves the error near the state's own RMS (≥ :data:`POOR_SHARE`)."""
        share = self.best(state)[1]
        return bool(np.isfinite(share) and share >= POOR_SHARE)


def sweep_omega0(truth, psi_meas, dt: float, omegas, discretisation: str = "tustin") -> Omega0Sweep:
    """Run the bandwidth ESO at every ω0 of ``omegas`` over one window and score it against ``truth``.

    ``truth``: n × 4 true [ψ, ψ', ψ'', ψ'''] (SI), ``psi_meas``: the n measured headings. Every run
    starts from the true state at the window's first sample, so what is scored is the observer's
    steady trade of lag (its error falls as 1/ω0) against noise (amplified about ω0^k in the k-th
    derivative), not a start-up transient that would swamp the low ω0 in a short window.
    """
    truth = np.asarray(truth, dtype=float)
    psi_meas = np.asarray(psi_meas, dtype=float)
    if truth.ndim != 2 or truth.shape[1] != len(STATES) or len(truth) != len(psi_meas) or len(truth) < 10:
        raise InvalidParametersError(f"need n × 4 true states and n ≥ 10 headings, got {truth.shape} and "
                                     f"{psi_meas.shape}")
    omegas = np.asarray(omegas, dtype=float)
    if omegas.size < 3 or not np.all(omegas > 0) or not np.all(np.diff(omegas) > 0):
        raise InvalidParametersError("the sweep needs at least three increasing positive ω0")
    rms = np.empty((omegas.size, truth.shape[1]))
    for i, w in enumerate(omegas):
        z, _ = rerun(psi_meas, dt, float(w), discretisation, z0=truth[0])
        rms[i] = estimation_errors(truth, z).rms
    scale = np.sqrt(np.nanmean(truth ** 2, axis=0))
    return Omega0Sweep(omegas, rms, scale)
