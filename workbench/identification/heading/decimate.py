"""Long logs fitted at a rate set by the ship: anti-alias filter, then every q-th sample.

The heading-fitting identifiers (Eq. 1 and its first-order and Norrbin
reductions) cost a few simulations of the whole record per trial, so a 2 h
recording at 50 Hz (360 000 samples) would take minutes; its information on
K, T1, T2, T3 lies far below the sampling rate. The log is therefore
decimated to ``POINTS_PER_T`` samples per first-order time constant T
(T from a first-order fit to a coarse copy), never below ``MIN_SAMPLES``
and never above ``MAX_SAMPLES`` samples (the cap wins: a fast ship on a
very long log is fitted at fewer samples per T). Every column (heading, rudder, command, set-point, speed) passes
the same zero-phase low-pass (Butterworth, order 8, forward and backward,
cut-off at 0.8 of the new Nyquist frequency) before the samples are taken:
one linear time-invariant filter on both input and output keeps the
input–output relation of a linear model, and zero phase keeps them aligned
in time. Spikes are replaced before the filter. Fitting and validation both run on
the decimated log (the noise floor is computed on it too, so fit and floor
stay comparable).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.signal import butter, sosfiltfilt

from workbench.data.checks import is_positive
from workbench.data.records import Log
from workbench.identification.heading.first_order import FirstOrderFit, fit_first_order
from workbench.identification.heading.rudder_kinks import rudder_spikes
from workbench.identification.quality.noise import hampel
from workbench.identification.quality.validation import initial_state

#: Samples per first-order time constant |T| kept after decimation.
POINTS_PER_T = 50
#: Fewest samples a decimated log keeps (and logs shorter than twice this are left alone).
MIN_SAMPLES = 3_000
#: Most samples a decimated log keeps (a fast ship on a very long log is fitted coarser than POINTS_PER_T).
MAX_SAMPLES = 12_000
#: Samples of the coarse copy the first-order T is read from.
PROBE_SAMPLES = 3_000
#: Low-pass cut-off as a share of the decimated Nyquist frequency.
CUTOFF_SHARE = 0.8


def _lowpass(x, sos):
    return None if x is None else sosfiltfilt(sos, np.asarray(x, dtype=float))


def decimate_log(log: Log, q: int) -> Log:
    """``log`` low-passed below the new Nyquist frequency and sampled at every ``q``-th sample."""
    if q <= 1:
        return log
    sos = butter(8, CUTOFF_SHARE / q, output="sos")
    def take(x):
        y = _lowpass(x, sos)
        return None if y is None else y[::q]
    heading_set = None
    if log.heading_set is not None:  # a set-point is a reference, not a signal: NaN where none
        heading_set = np.asarray(log.heading_set, dtype=float)[::q]
    meta = dict(log.meta)
    meta["decimated_by"] = q
    return replace(log, t=np.asarray(log.t, dtype=float)[::q], heading=take(log.heading), rudder=take(log.rudder),
                   rudder_cmd=take(log.rudder_cmd), heading_set=heading_set, speed=take(log.speed), meta=meta)


def white_noise_acf(q: int, lags: int) -> np.ndarray:
    """ρ_0 … ρ_lags, at the decimated rate, of white noise after :func:`decimate_log`'s low-pass.

    The zero-phase filter's power response is |H|⁴ of the Butterworth H; the autocorrelation
    is its inverse transform, read every q-th full-rate lag. What a model that explains the
    data leaves on a decimated log is this, not white noise.
    """
    from scipy.signal import sosfreqz

    if q <= 1:
        out = np.zeros(lags + 1)
        out[0] = 1.0
        return out
    sos = butter(8, CUTOFF_SHARE / q, output="sos")
    size = 1 << int(np.ceil(np.log2(max(4 * (lags + 1), 512) * q)))  # fine enough for the filter's ringing
    _, H = sosfreqz(sos, worN=size // 2 + 1, whole=False)
    r = np.fft.irfft(np.abs(H) ** 4, n=size)
    return r[: (lags + 1) * q: q] / r[0]


def coarse_first_order(psi, delta, h: float, state0) -> "FirstOrderFit | None":
    """A first-order fit to a low-passed copy of ~``PROBE_SAMPLES`` samples (None: no usable fit).

    Its 1/T is good to a few per cent on a long log: enough to size the decimation or to start
    the full-rate fit near its answer (``fit_first_order(..., a_guess=...)``).
    """
    psi, delta = np.asarray(psi, dtype=float), np.asarray(delta, dtype=float)
    p = max(1, psi.size // PROBE_SAMPLES)
    if p > 1:
        sos = butter(8, CUTOFF_SHARE / p, output="sos")
        psi, delta = sosfiltfilt(sos, psi)[::p], sosfiltfilt(sos, delta)[::p]
    try:
        return fit_first_order(psi, delta, h * p, state0)
    except Exception:  # noqa: BLE001 — no usable probe: the caller keeps its default
        return None


def _probe_T(log: Log, train_fraction: float) -> float:
    """|T| of a first-order fit to a decimated copy of the training part, s (or nan)."""
    h = log.dt
    psi, delta = np.asarray(log.heading, dtype=float), np.asarray(log.rudder, dtype=float)
    n = max(int(train_fraction * psi.size), 20)
    window = max(10, int(2.0 / h))
    fo = coarse_first_order(psi[:n], delta[:n], h, initial_state(psi, h, 0, window)[:2])
    return float("nan") if fo is None else abs(fo.model.T)


def decimation_factor(log: Log, train_fraction: float) -> tuple[int, float]:
    """(q, first-order |T| of the probe) for ``log``; q = 1 for short logs or when T is unknown."""
    n = len(log)
    if n < 2 * MIN_SAMPLES:
        return 1, float("nan")
    T = _probe_T(log, train_fraction)
    if not is_positive(T):
        return 1, T
    q = int(min(T / (POINTS_PER_T * log.dt), n // MIN_SAMPLES))
    q = max(q, -(-n // MAX_SAMPLES))
    return max(q, 1), T


def _full_rate_input(log: Log, options, q: int):
    """The rudder that drives the model, chosen at the full rate, and its decimated samples.

    The gear's time constant T_m is often a few samples of the decimated log, where its
    first-order-hold response to a decimated command would miss; fitted at the full rate
    the gear rudder is a noise-free input, and the same low-pass keeps it aligned with
    the heading. The measured rudder's corners (:mod:`~workbench.identification.heading.rudder_kinks`)
    are sharp only at the full rate: folded in there, then low-passed. ``"rudder"`` is None when the
    decimated measured rudder itself drives the model.
    """
    from workbench.data.records import split_index
    from workbench.identification.heading.gear import select_input
    from workbench.identification.quality.noise import sensor_sigma

    delta = np.asarray(log.rudder, dtype=float)
    n_train = split_index(delta.size, options.train_fraction)
    s_delta = options.sigma_rudder if options.sigma_rudder is not None else sensor_sigma(delta[:n_train])
    model_delta, label, gear, warnings = select_input(log, delta, n_train, log.dt, s_delta, options)
    sos = butter(8, CUTOFF_SHARE / q, output="sos")
    if label.startswith("measured rudder"):
        # the measured rudder with its corners folded in at the full rate, where they are sharp
        folded = None if np.array_equal(model_delta, delta) else sosfiltfilt(sos, model_delta)[::q]
        return {"label": label, "gear": gear, "warnings": warnings, "rudder": folded, "sensitivity": None}
    cmd = np.asarray(log.rudder_cmd, dtype=float)
    sens = gear.rudder_sensitivity(cmd, log.dt) if gear is not None and gear.sigma_T_m > 0 else None
    return {"label": label, "gear": gear, "warnings": warnings, "rudder": sosfiltfilt(sos, model_delta)[::q],
            "sensitivity": None if sens is None else sosfiltfilt(sos, sens)[::q]}


def for_fitting(log: Log, options) -> tuple[Log, dict]:
    """(the log the heading fits use, a settings entry saying how it was made).

    Isolated spikes are replaced (:func:`~workbench.identification.quality.noise.hampel`) before the
    low-pass, which would otherwise smear each spike over many samples where no outlier filter
    finds it; their count is ``outliers_replaced``.
    """
    q, T = decimation_factor(log, options.train_fraction)
    if q <= 1:
        return log, {"factor": 1}
    h = log.dt
    replaced = 0
    if options.output_error.outliers == "hampel":
        heading, bad = hampel(np.asarray(log.heading, dtype=float))
        rudder, bad_d = rudder_spikes(np.asarray(log.rudder, dtype=float))
        replaced = int(bad.sum() + bad_d.sum())
        log = replace(log, heading=heading, rudder=rudder)
    model_input = _full_rate_input(log, options, q)
    small = decimate_log(log, q)
    if model_input is not None:
        small.meta["model_input"] = model_input
    return small, {
        "factor": q, "outliers_replaced": replaced, "fit_dt_s": q * h, "original_samples": len(log), "probe_first_order_T_s": T,
        "filter": f"zero-phase Butterworth order 8, cut-off {CUTOFF_SHARE * 0.5 / (q * h):.3g} Hz",
        "white_noise_lag1_autocorrelation": float(white_noise_acf(q, 1)[1]),
        "rule": f"{POINTS_PER_T} samples per first-order T, {MIN_SAMPLES}–{MAX_SAMPLES} samples"}
