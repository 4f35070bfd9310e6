"""Kempf's zigzag analysis as an identifier (``kempf``): the first-order K and T of a zigzag log.

The analysis itself is :func:`workbench.experiments.kempf.kempf_kt` (Nomoto
1957: ``T·r + ψ − ψ0 = K·∫δ`` at the heading extremes and at the returns to
the original course, solved together with a rudder offset δ0). Here it runs
on the training part of a logged zigzag (the first ``train_fraction`` of the
samples, which must start on a steady course) and the first-order model it
gives is validated like every other result on the rest
(:mod:`~workbench.identification.quality.validation`). The yaw rate is the
central difference of the heading, smoothed by a cubic Savitzky–Golay filter
over a tenth of the time between rudder reversals when the heading is noisy
(a noisy derivative crosses zero at every wiggle, and each crossing would
count as an extreme).

Kempf's method gives no covariance: the result has no intervals, and the
per-instant values of K and T (``settings["kempf"]``) show their spread; on a
first-order ship they agree to the quadrature's O(Δt²), on a real hull they
differ, and the first-order model is an equivalent one for this manoeuvre.
"""

from __future__ import annotations

import time

import numpy as np

from workbench.data.records import Log, split_index
from workbench.errors import InvalidParametersError, NotIdentifiableError
from workbench.experiments.kempf import kempf_kt
from workbench.identification.assembly import finish
from workbench.identification.base import log_arrays
from workbench.identification.models.structures import FirstOrderModel
from workbench.identification.options import IdentifyOptions
from workbench.identification.quality.manoeuvre import is_zigzag, rudder_reversals
from workbench.identification.quality.noise import sensor_sigma
from workbench.identification.quality.validation import validate
from workbench.identification.result import Estimate, Findings, IdentificationResult

#: Heading noise σ (rad) above which the yaw rate is smoothed before its zero crossings are read.
NOISY_HEADING = 1e-7
#: Spread (max − min over mean) of the per-instant values above which the result says the ship is not first order.
SPREAD_WARNING = 0.1


def yaw_rate(psi: np.ndarray, delta: np.ndarray, h: float) -> tuple[np.ndarray, str]:
    """(r, rad/s; how it was found): the heading's central difference, smoothed when the heading is noisy."""
    if sensor_sigma(psi) <= NOISY_HEADING:
        return np.gradient(psi, h), "central difference of the heading"
    from scipy.signal import savgol_filter

    rev = rudder_reversals(delta)
    spacing = float(np.median(np.diff(rev))) if rev.size > 1 else psi.size / 10.0
    window = max(7, int(spacing / 10) | 1)
    return (savgol_filter(psi, window, 3, deriv=1, delta=h),
            f"cubic Savitzky–Golay derivative of the heading over {window} samples")


def identify_kempf(log: Log, options: IdentifyOptions) -> IdentificationResult:
    """First-order K, T (and δ0) of a zigzag log by Kempf's analysis (module docstring)."""
    started = time.perf_counter()
    psi, delta, h = log_arrays(log)
    if not is_zigzag(psi, delta):
        raise NotIdentifiableError(
            "Kempf's method needs a zigzag log (the rudder held at ±A and reversed each time the heading "
            "passes ±A from its start, e.g. simulate --manoeuvre zigzag10); in this log the rudder does not "
            "alternate between two held levels — choose another method")
    n_train = split_index(psi.size, options.train_fraction)
    r, r_source = yaw_rate(psi[:n_train], delta[:n_train], h)
    try:
        found = kempf_kt(log.t[:n_train], psi[:n_train], delta[:n_train], r)
    except InvalidParametersError as exc:
        raise NotIdentifiableError(f"Kempf's analysis of the training part ({n_train} samples): {exc}") from None
    if not (np.isfinite(found.K) and np.isfinite(found.T) and found.T != 0 and found.K != 0):
        raise NotIdentifiableError(f"Kempf's analysis gives no first-order model: K = {found.K:.4g} 1/s, "
                                   f"T = {found.T:.4g} s")
    model = FirstOrderModel(K_over_T=found.K / found.T, inv_T=1.0 / found.T, rudder_offset=found.rudder_offset)
    warnings, determined = [], ("K", "T1", "K/T1")
    instants = len(found.K_values) + len(found.T_values)
    if instants < 4:
        warnings.append(f"the training part has {len(found.K_values)} heading extreme(s) and {len(found.T_values)} "
                        f"return(s) to the course: Kempf's formulas as printed (no rudder offset), with nothing "
                        f"to check them against (log more of the zigzag or raise the training fraction)")
    duration = n_train * h
    if found.T > duration:
        determined = ("K/T1",)
        warnings.append(f"Kempf's T = {found.T:.4g} s is longer than the {duration:.0f} s of training data: the ship "
                        f"acts as an integrator over the record, only K/T = {found.K / found.T:.4g} 1/s² is "
                        f"determined")
    for name, values, mean in (("K", found.K_values, found.K), ("T", found.T_values, found.T)):
        spread = (max(values) - min(values)) / abs(mean)
        if spread > SPREAD_WARNING:
            warnings.append(f"Kempf's {name} differs between the instants by {100 * spread:.0f} % "
                            f"({min(values):.4g} … {max(values):.4g}): the ship is not first order over this "
                            f"zigzag, so K, T are an equivalent first-order model of it")
    analysis = Findings(settings={"kempf": {"K_values": found.K_values, "T_values": found.T_values,
                                            "extremes_s": found.extremes_s, "on_course_s": found.on_course_s,
                                            "yaw_rate": r_source},
                                  "train_samples": n_train, "intervals": "none: Kempf's analysis has no covariance"},
                        warnings=tuple(warnings), determined=determined)
    checked = validate(model, log.t, psi, delta, n_train, sigma_heading=options.sigma_heading,
                       heading_label="Kempf's first-order model, free run from the measured initial state",
                       determined=determined)
    return finish(Estimate("kempf", model, rudder_offset=found.rudder_offset), analysis, checked,
                  runtime_s=time.perf_counter() - started)
