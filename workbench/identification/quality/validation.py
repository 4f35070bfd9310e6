"""Honest validation of an identified model (article Step 4, Eq. 32–33; method.md §5).

No run is fitted to the data it is scored on. The held-out run starts at the
log's start from the state (ψ0, r0, r'0) fitted by least squares on the
training part only, and runs on through the held-out part: the same run the
selection scores (:func:`~workbench.identification.quality.selection.anchored_run`).
A state read at the held-out start by a local cubic fit would be cheaper, but
its r'0 error δr'0 leaves a heading offset δr'0·T1·T2 (0.7° for the cargo
ship at 5·10⁻⁵ rad/s², what a cubic through 0.02° of noise gives), which
says nothing about the model. The short-horizon runs do start from the state
read locally (a horizon of 2·T1 is too short for a fit). Returned as a :class:`~workbench.identification.result.Validation` (its ``metrics``):

* ``heading_fit_percent`` — the free run from the training-fitted start, scored on the
  held-out part (the selection's criterion);
* ``heading_fit_whole_percent`` — free run over the whole log (the overlay), from the
  initial state and rudder offset fitted over the whole record (:func:`whole_record_run`;
  ``settings["whole_run_start"]`` has them beside the measured state);
* ``prediction_fit_percent`` — short-horizon predictions on the held-out
  part, each from its own measured state, ``prediction_horizon_s`` long;
* ``rmse_heading_deg`` of the held-out free run and ``noise_floor_deg``
  (the larger of the heading noise σ and the quantisation floor q/√12);
* ``residual_whiteness_p`` — Ljung–Box p-value of the fit's residual; ``residual_band_whiteness_p``
  the cumulative-periodogram p-value below 0.6 of Nyquist (:func:`~workbench.identification.quality.noise.band_whiteness`),
  ``residual_acf1`` its lag-1 autocorrelation.

Warnings: a negative held-out fit, an error far above the noise floor
(more than ``FLOOR_FACTOR`` times), non-white residuals.
"""

from __future__ import annotations

import numpy as np

from workbench.data.metrics import fit_percent, rms, rmse
from workbench.identification.quality.noise import (band_whiteness, ljung_box, quantisation_sigma, sample_acf,
                                                   sensor_sigma)
from workbench.identification.heading.varpro import lstsq_normal
from workbench.identification.result import PARAMETER_NAMES, Findings, Overlay, Validation

#: A held-out RMSE more than this many times the noise floor means the model misses the dynamics.
FLOOR_FACTOR = 10.0
#: A noise floor below this, deg, is a noise-free log: the floor is then no scale for an error (a ratio
#: of 10⁷ says nothing a noise-free log does not).
NOISE_FREE_DEG = 1e-3
#: Ljung–Box p-value below which residuals are called not white.
WHITE_P = 0.01
#: Degree of the local polynomial the initial state is read from (a cubic keeps r'0 unbiased
#: where the ship's third derivative of heading is large over the window).
DEGREE = 3


def state_window(h: float, n: int, time_scale: float) -> int:
    """Samples of the local fit: half the model's time scale, at least 10 samples, ≤ 5 % of the log."""
    w = 0.5 * abs(time_scale) / h if np.isfinite(time_scale) and time_scale != 0 else np.inf
    return int(np.clip(w, 10, max(10, 0.05 * n)))


def noise_window(psi: np.ndarray, h: float, floor: float, longest: int) -> int:
    """The longest local-fit window (10 … ``longest`` samples) over which a cubic still fits the
    heading's start to within 1.5× the noise floor: long enough to average noise and quantisation,
    short enough that the ship's own curvature does not bias r0 and r'0."""
    best = 10
    for w in np.unique(np.geomspace(10, max(longest, 10), 12).astype(int)):
        seg = np.asarray(psi[:w], dtype=float)
        if seg.size < w:
            break
        tau = h * np.arange(w)
        c = np.polynomial.polynomial.polyfit(tau, seg, DEGREE)
        e = seg - np.polynomial.polynomial.polyval(tau, c)
        if rms(e) <= 1.5 * floor + 1e-12 * (1.0 + np.max(np.abs(seg))):
            best = int(w)
        else:
            break
    return best


def initial_state(psi: np.ndarray, h: float, k: int, window: int) -> tuple[float, float, float]:
    """(ψ, r, r') at sample ``k`` from a cubic least-squares fit to ψ[k : k + window]."""
    seg = np.asarray(psi[k:k + window], dtype=float)
    if seg.size < 3:
        return float(psi[k]), 0.0, 0.0
    tau = h * np.arange(seg.size)
    c = np.polynomial.polynomial.polyfit(tau, seg, DEGREE if seg.size > DEGREE + 2 else 2)
    return float(c[0]), float(c[1]), float(2.0 * c[2])


def free_run(model, t, psi, delta, k: int, window: int) -> np.ndarray:
    """Model heading over samples k.. driven by ``delta``, from the measured state at k."""
    h = float(t[1] - t[0])
    psi0, r0, r_dot0 = initial_state(psi, h, k, window)
    return model.heading(t[k:], delta[k:], psi0, r0, r_dot0)


def free_run_columns(model, t, psi, delta, window: int, fit_offset: bool = True):
    """(free run from the measured start, its sensitivity columns, their names, the measured start).

    The run starts from the state measured in the first seconds; the columns are the
    effects of ψ0, r0 (and r'0 for a second-order structure) and of the rudder offset δ0
    (``fit_offset``), each by a finite difference of the free run (None: the run is not
    finite). One set of columns serves every fit of the start
    (:func:`start_fitted_run`), so a validation simulates the record once per column.
    """
    from dataclasses import replace

    h = float(t[1] - t[0])
    psi0, r0, r_dot0 = initial_state(psi, h, 0, window)
    # a linear model filters the rudder once for every start (free_runs); the others simulate each
    runs = model.free_runs(t, delta) if hasattr(model, "free_runs") else None
    run = (lambda p, r, rd: runs(p, r, rd, model.rudder_offset)) if runs else (
        lambda p, r, rd: model.heading(t, delta, p, r, rd))
    base = run(psi0, r0, r_dot0)
    start = {"psi0_measured": psi0, "r0_measured": r0, "r_dot0_measured": r_dot0}
    if not np.all(np.isfinite(base)):
        return base, None, None, start
    scale = max(abs(r0), float(np.std(np.diff(base))) / h, 1e-6)
    cols, names = [np.ones_like(base)], ["psi0"]
    dr = 1e-3 * scale
    cols.append((run(psi0, r0 + dr, r_dot0) - base) / dr)
    names.append("r0")
    T2 = getattr(model, "T2", 0.0)
    if T2 and T2 > 0:
        dd = 1e-3 * max(abs(r_dot0), scale / max(T2, h))
        cols.append((run(psi0, r0, r_dot0 + dd) - base) / dd)
        names.append("r_dot0")
    d0 = float(getattr(model, "rudder_offset", 0.0) or 0.0)
    step = 1e-3 * max(float(np.std(delta)), 1e-6)
    try:
        if fit_offset:
            shifted = (runs(psi0, r0, r_dot0, d0 + step) if runs else
                       replace(model, rudder_offset=d0 + step).heading(t, delta, psi0, r0, r_dot0))
            cols.append((shifted - base) / step)
            names.append("delta0")
    except (TypeError, ValueError):
        pass
    return base, np.column_stack(cols), names, start


def start_fitted_run(model, psi, columns, fit_samples: int | None = None, fit_offset: bool = True):
    """(free run, its start) of :func:`free_run_columns` ``columns`` with the start moved by least squares.

    ``fit_samples``: fit on the first samples only; ``fit_offset`` False leaves δ0 out.
    """
    base, S, names, start = columns
    start = dict(start)
    if S is None:
        return base, start
    if not fit_offset and names[-1] == "delta0":
        S, names = S[:, :-1], names[:-1]
    if not np.all(np.isfinite(S)):
        return base, start
    rows = slice(0, psi.size if fit_samples is None else int(fit_samples))
    # scaled normal equations with a refinement step: a few start columns over the whole record,
    # copied so that every caller's columns are summed alike (a strided view of them would take
    # another BLAS kernel, and the held-out fit alone would differ from validate's in the last bits)
    coef = lstsq_normal(np.array(S[rows], order="C"), (psi - base)[rows])[0]
    fitted = base + S @ coef
    moved = dict(zip(names, coef))
    d0 = float(getattr(model, "rudder_offset", 0.0) or 0.0)
    start.update(psi0=start["psi0_measured"] + moved["psi0"], r0=start["r0_measured"] + moved["r0"],
                 r_dot0=start["r_dot0_measured"] + moved.get("r_dot0", 0.0), rudder_offset=d0 + moved.get("delta0", 0.0))
    return fitted, start


def whole_record_run(model, t, psi, delta, window: int, fit_samples: int | None = None, fit_offset: bool = True):
    """(free run over the whole log, its start): the initial state and the rudder offset fitted over the whole record.

    The run starts from the state measured in the first seconds; ψ0, r0 (and r'0 for a
    second-order structure) and the rudder offset δ0 are then moved by least squares
    over the whole record, their effects found by finite differences of the free run.
    An error of a few noisy first seconds' r0 or r'0 would otherwise build a transient
    and an offset (or, near the integrator limit, a ramp) into the whole run that says
    nothing about the model; the fitted start is reported beside the measured one.

    ``fit_samples``: fit on the first samples only (the training part; default the whole
    record); ``fit_offset`` False keeps the model's own rudder offset.
    """
    columns = free_run_columns(model, t, psi, delta, window, fit_offset)
    return start_fitted_run(model, psi, columns, fit_samples, fit_offset)


def held_out_fit(model, t, psi, delta, n_train: int, window: int) -> float:
    """The ``heading_fit_percent`` of :func:`validate` alone: the free run from the start fitted on the
    training part (rudder offset kept), scored on the held-out part."""
    held = whole_record_run(model, t, psi, delta, window, fit_samples=n_train, fit_offset=False)[0][n_train:]
    return fit_percent(psi[n_train:], held)


def short_horizon_fit(model, t, psi, delta, start: int, horizon: int, window: int) -> float:
    """Fit % of predictions ``horizon`` samples ahead, each from its own measured state, over psi[start:]."""
    pred, meas = [], []
    k = start
    while k + max(horizon // 2, 3) <= psi.size:
        stop = min(k + horizon, psi.size)
        pred.append(free_run(model, t[:stop], psi[:stop], delta[:stop], k, min(window, stop - k)))
        meas.append(psi[k:stop])
        k = stop
    if not pred:
        return float("nan")
    return fit_percent(np.concatenate(meas), np.concatenate(pred))


def noise_floor(psi: np.ndarray, sigma_heading: float | None = None) -> float:
    """The smallest heading error a perfect model can have, rad (sensor σ or quantisation)."""
    if sigma_heading is None:
        return sensor_sigma(psi)
    return float(max(sigma_heading, quantisation_sigma(psi)))


def _integrator_check(model, determined: tuple, duration: float) -> tuple[tuple | None, list[str]]:
    """A second-order T1 longer than the training data: only K/T1, T2 and T3 are determined.

    Returns (the names determined, or None when unchanged; the warning)."""
    if model.structure != "second-order" or "K/T1" in determined or not model.T1 > duration:
        return None, []
    return ("K/T1", "T2", "T3"), [
        f"T1 = {model.T1:.4g} s is longer than these data can show ({duration:.4g} s of training data): the "
        f"ship acts as an integrator over the record, so only K/T1 = {model.K_over_T:.4g} 1/s², T2 and T3 "
        f"are determined, not K and T1 apart"]


def validate(model, t, psi, delta, n_train: int, residual=None, sigma_heading=None,
             heading_label: str = "model free run from the measured initial state",
             r_ddot=None, window: int | None = None, determined: tuple = PARAMETER_NAMES) -> Validation:
    """The metrics, overlay and validation warnings of ``model`` on the log (module docstring).

    ``delta`` is the rudder the model was driven by; ``residual`` the fit's
    training residual (innovations); ``r_ddot`` = (target, predicted, label,
    start) for the ψ''' overlay where the method has a meaningful one; ``determined`` what
    the fit found determined.
    """
    t = np.asarray(t, dtype=float)
    psi = np.asarray(psi, dtype=float)
    delta = np.asarray(delta, dtype=float)
    h = float(t[1] - t[0])
    determined, warnings = _integrator_check(model, determined, n_train * h)
    if window is None:
        window = noise_window(psi, h, noise_floor(psi[:n_train], sigma_heading),
                              state_window(h, psi.size, model.params()["T1"]))
    columns = free_run_columns(model, t, psi, delta, window)
    whole, start = start_fitted_run(model, psi, columns)
    m, settings = {}, {}
    m["heading_fit_whole_percent"] = fit_percent(psi, whole)
    settings["whole_run_start"] = start
    floor = noise_floor(psi[:n_train], sigma_heading)
    m["noise_floor_deg"] = float(np.rad2deg(floor))
    if psi.size - n_train >= 10:
        # the same columns, without δ0 and fitted on the training part only
        held = start_fitted_run(model, psi, columns, fit_samples=n_train, fit_offset=False)[0][n_train:]
        m["heading_fit_percent"] = fit_percent(psi[n_train:], held)
        m["rmse_heading_deg"] = float(np.rad2deg(rmse(psi[n_train:], held)))
        T = abs(model.params()["T1"])
        horizon = int(np.clip(2.0 * T / h if np.isfinite(T) else np.inf, 20, max(20, (psi.size - n_train) // 4)))
        m["prediction_horizon_s"] = horizon * h
        m["prediction_fit_percent"] = short_horizon_fit(model, t, psi, delta, n_train, horizon, window)
        if m["heading_fit_percent"] < 0:
            warnings.append(
                f"the model's free run fits the held-out heading worse than its mean "
                f"(fit {m['heading_fit_percent']:.1f} %): the model does not predict this ship")
        floor_deg = float(np.rad2deg(floor))
        if m["rmse_heading_deg"] > FLOOR_FACTOR * max(floor_deg, NOISE_FREE_DEG):
            against = (f"{m['rmse_heading_deg'] / floor_deg:.0f}× the noise floor {floor_deg:.2g}°"
                       if floor_deg >= NOISE_FREE_DEG else f"on a noise-free log (floor below {NOISE_FREE_DEG:g}°)")
            warnings.append(f"held-out heading error {m['rmse_heading_deg']:.3g}° RMS is {against}: "
                            f"the {model.structure} model misses part of the dynamics")
    if residual is not None and np.size(residual) > 20:
        q, p = ljung_box(np.asarray(residual)[:: max(1, np.size(residual) // 5000)])
        m["residual_whiteness_p"] = p
        # below 0.6 of Nyquist: what a decimated log's anti-alias low-pass leaves white
        m["residual_band_whiteness_p"] = band_whiteness(residual)
        m["residual_acf1"] = float(sample_acf(residual, 1)[0])
        settings["residuals_white"] = bool(p >= WHITE_P)
    target = predicted = label = None
    start = 0
    if r_ddot is not None:
        target, predicted, label, start = r_ddot
    overlay = Overlay(t=t, heading_measured=psi, heading_predicted=whole, heading_label=heading_label,
                      validation_start=n_train, r_ddot_target=target, r_ddot_predicted=predicted,
                      r_ddot_label=label, r_ddot_start=start)
    return Validation(metrics=m, settings=settings, warnings=tuple(warnings), overlay=overlay, determined=determined)


def full_rate_whiteness(model, log, D) -> Findings | None:
    """``residual_full_rate_whiteness_p``: Ljung–Box p of ``model``'s residual on the log at its own rate.

    A fit on a decimated log (``D``, :mod:`~workbench.identification.heading.decimate`) sees the
    heading through a zero-phase low-pass, which colours white sensor noise (and, in a closed
    loop, ties it to the low-passed rudder); the question whether the model leaves structure
    is asked here of the full-rate record instead: the free run over the training part from
    its fitted start, driven by the full-rate model input (the measured rudder, or the command
    through the fitted gear), whitened by the noise model at that rate. None for a log fitted
    at its own rate or a model that has no free run.
    """
    from workbench.identification.models.response import whiten
    from workbench.identification.quality.noise import noise_pole
    from workbench.data.records import split_index

    if (D.settings.get("decimation") or {}).get("factor", 1) <= 1:
        return None
    t, psi = np.asarray(log.t, dtype=float), np.asarray(log.heading, dtype=float)
    h = float(t[1] - t[0])
    if D.input_label.startswith("measured rudder") or D.gear is None or log.rudder_cmd is None:
        delta = np.asarray(log.rudder, dtype=float)
    else:
        delta = D.gear.model_rudder(np.asarray(log.rudder_cmd, dtype=float), h)
    n_train = split_index(psi.size, D.n_train / max(D.psi.size, 1))
    window = max(10, int(round(D.window * D.h / h)))
    run = whole_record_run(model, t[:n_train], psi[:n_train], delta[:n_train], window)[0]
    if not np.all(np.isfinite(run)):
        return None
    K = float(model.params()["K"])
    c = noise_pole(D.sigma_heading, D.sigma_rudder_in_model, K, h) if np.isfinite(K) else 1.0
    resid = whiten(psi[:n_train] - run, c)[1:]
    _, p = ljung_box(resid[:: max(1, resid.size // 5000)])
    return Findings(metrics={"residual_full_rate_whiteness_p": p})
