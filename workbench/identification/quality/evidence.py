"""Evidence a stakeholder can check: interval coverage over repeated runs, residual correlations with bands.

* :func:`coverage_check` — "repeat N times": identify N logs of the same ship made with
  different noise seeds and count how often each 95 % interval holds the truth, beside the
  binomial band a calibrated interval falls in (N·0.95 ± the binomial spread).
* :func:`residual_correlation` — the model-quality test of ``resid`` in system-identification
  practice (Ljung, *System Identification*, 2nd ed., §16.6): the residual's autocorrelation
  (whiteness) and the input–residual cross-correlation (no input information left), each with
  the band ±z/√N a white residual independent of the input stays in with the given confidence.
* :func:`innovations` — the residual of an identified result on its held-out part, through the
  noise model's innovations filter (1 − q⁻¹)/(1 − c·q⁻¹) with the fit's noise pole c.
* :func:`model_quality` — both correlations of a result's held-out innovations, the input
  being the log's measured rudder on the same samples.
* :func:`compare_structures` — every structure fitted to one log, each one's free run and fit %.
  A long log is fitted decimated, as ``auto`` fits it (:func:`decimated_structures`): a free run
  at 50 samples per first-order T is finer than the chart's points, and each fit % is still
  scored at the full rate.
"""

from __future__ import annotations

import numpy as np

from workbench.identification.models.response import whiten

PARAMETERS = ("K", "T1", "T2", "T3")


def binomial_band(n: int, level: float = 0.95, confidence: float = 0.95) -> tuple[int, int]:
    """(lo, hi): the count of n runs a calibrated ``level`` interval covers, with probability ``confidence``."""
    from scipy.stats import binom

    lo, hi = binom.interval(confidence, n, level)
    return int(lo), int(hi)


def coverage_check(make_log, truth: dict, n: int, identify_log, names=PARAMETERS, progress=None) -> dict:
    """Identify ``make_log(seed)`` for seeds 0…n−1 and count the 95 % intervals that hold ``truth``.

    ``identify_log(log)`` returns an :class:`~workbench.identification.result.IdentificationResult`
    (e.g. ``lambda log: identify(log, "auto", options)``); ``truth`` maps parameter names to
    the true values. Returns ``{"n", "band": (lo, hi), "covered": {name: count},
    "calibrated": {name: count within the band}, "structures": {structure: count}, "runs": [...]}``;
    a parameter without an interval in a run (a first-order model has no T2) counts as not covered.
    ``progress(done, n)``, when given, is called before the first run and after each (it may
    raise to stop the check).
    """
    if n < 1:
        raise ValueError(f"coverage_check needs at least one run, got n = {n}")
    if progress is not None:
        progress(0, n)
    covered = {k: 0 for k in names}
    structures: dict = {}
    runs = []
    for seed in range(n):
        res = identify_log(make_log(seed))
        row = {"seed": seed, "structure": res.structure}
        structures[res.structure] = structures.get(res.structure, 0) + 1
        for k in names:
            ci = (res.ci95 or {}).get(k)
            hit = ci is not None and None not in ci and ci[0] <= truth[k] <= ci[1]
            covered[k] += hit
            row[k] = {"estimate": float(res.params().get(k, np.nan)), "ci95": ci, "covered": bool(hit)}
        runs.append(row)
        if progress is not None:
            progress(seed + 1, n)
    lo, hi = binomial_band(n)
    return {"n": n, "band": (lo, hi), "covered": covered,
            "calibrated": {k: lo <= c <= hi for k, c in covered.items()}, "structures": structures, "runs": runs}


def correlation(x: np.ndarray, y: np.ndarray, max_lag: int) -> tuple[np.ndarray, np.ndarray]:
    """(lags −max_lag…max_lag, normalised cross-correlation r_xy(τ) = Σ x(t+τ)·y(t) / (N·σx·σy))."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    y = np.asarray(y, dtype=float) - np.mean(y)
    n = x.size
    den = float(np.sqrt((x @ x) * (y @ y)))
    lags = np.arange(-max_lag, max_lag + 1)
    if den == 0.0:
        return lags, np.zeros(lags.size)
    size = 1 << int(np.ceil(np.log2(2 * n)))
    full = np.fft.irfft(np.fft.rfft(x, size) * np.conj(np.fft.rfft(y, size)), size)
    values = np.array([full[k] if k >= 0 else full[size + k] for k in lags]) / den
    return lags, values


def residual_correlation(e: np.ndarray, u: np.ndarray | None = None, max_lag: int = 25,
                         confidence: float = 0.99) -> dict:
    """Residual autocorrelation and input–residual cross-correlation with their confidence bands.

    Returns ``{"lags", "auto", "cross" (or None), "band", "auto_outside", "cross_outside"}``:
    ``band`` = z/√N (z the two-sided normal quantile of ``confidence``, 2.58 at 99 %), and the
    counts of lags ≠ 0 (auto) or of all lags (cross) outside it. A model that leaves nothing
    in the data has about (1 − confidence) of the lags outside.
    """
    from scipy.stats import norm

    e = np.asarray(e, dtype=float)
    max_lag = int(min(max_lag, e.size // 4))
    band = float(norm.ppf(0.5 + confidence / 2.0) / np.sqrt(e.size))
    lags, auto = correlation(e, e, max_lag)
    out = {"lags": lags, "auto": auto, "cross": None, "band": band, "confidence": confidence,
           "auto_outside": int(np.sum((np.abs(auto) > band) & (lags != 0))), "cross_outside": None}
    if u is not None:
        u = np.asarray(u, dtype=float)
        if u.shape != e.shape:
            raise ValueError(f"input has {u.size} samples, the residual {e.size}")
        _, cross = correlation(e, u, max_lag)
        out["cross"] = cross
        out["cross_outside"] = int(np.sum(np.abs(cross) > band))
    return out


def innovations(result) -> np.ndarray:
    """The held-out residual of ``result``'s free run through its noise model's innovations filter.

    The noise pole c is the fit's (``settings["noise_pole_c"]``; for ``auto`` the chosen row's
    of the selection table), else 1 (plain output error).
    """
    o = result.overlay
    if o is None:
        raise ValueError("the result has no overlay to take a residual from")
    c = 1.0
    rows = (result.selection or {}).get("rows") or []
    mine = next((r for r in rows if r["structure"] == result.structure), None)
    if mine is not None and mine.get("noise_pole_c") is not None:
        c = float(mine["noise_pole_c"])
    elif result.settings.get("noise_pole_c") is not None:
        c = float(result.settings["noise_pole_c"])
    k = o.validation_start
    e = np.asarray(o.heading_measured[k:], dtype=float) - np.asarray(o.heading_predicted[k:], dtype=float)
    return whiten(e, c)


def model_quality(result, log, max_lag: int = 25, confidence: float = 0.99) -> dict:
    """:func:`residual_correlation` of ``result``'s held-out innovations against ``log``'s measured rudder.

    The rudder is read at the overlay's instants (a decimated fit draws fewer samples than
    the log has); ``dt`` is their step, so lags read in seconds as ``lags·dt``.
    """
    e = innovations(result)
    o = result.overlay
    t = np.asarray(o.t[o.validation_start:], dtype=float)
    u = np.interp(t, np.asarray(log.t, dtype=float), np.asarray(log.rudder, dtype=float))
    out = residual_correlation(e, u, max_lag, confidence)
    out["dt"] = float(np.median(np.diff(t))) if t.size > 1 else float(log.dt)
    out["samples"] = int(e.size)
    return out


#: The structures :func:`compare_structures` fits, and the method that fits each alone.
STRUCTURE_METHODS = {"first-order": "first-order", "nonlinear": "nonlinear", "second-order": "output-error",
                     "nonlinear-second-order": "nonlinear-second-order"}


#: Samples above which :func:`compare_structures` fits the structures decimated (33 min at 50 Hz):
#: below it every structure fitted alone at the full rate takes a few seconds at most.
LONG_LOG_SAMPLES = 100_000


def compare_structures(log, options=None, names=("first-order", "nonlinear", "second-order"), known=None,
                       progress=None) -> list[dict]:
    """Each structure of ``names`` fitted alone to ``log``: its free run and validation fit %.

    ``known`` is a result already at hand (its structure is taken from it, not fitted
    again). Rows: ``{"structure", "fit_percent", "t", "predicted", "measured",
    "validation_start", "result"}`` or, for a structure that cannot be fitted,
    ``{"structure", "error"}``. ``progress(done, total)`` before the first and after each.
    A log of more than ``LONG_LOG_SAMPLES`` that ``auto`` decimates is compared by
    :func:`decimated_structures`.
    """
    from workbench.errors import WorkbenchError
    from workbench.identification import identify
    from workbench.identification.heading.decimate import decimation_factor
    from workbench.identification.options import IdentifyOptions

    options = options or IdentifyOptions()
    if progress is not None:
        progress(0, len(names))
    if len(log) > LONG_LOG_SAMPLES and decimation_factor(log, options.train_fraction)[0] > 1:
        return decimated_structures(log, options, names, known, progress)
    rows = []
    for i, name in enumerate(names):
        try:
            res = known if known is not None and known.structure == name else identify(
                log, STRUCTURE_METHODS[name], options)
        except WorkbenchError as exc:
            rows.append({"structure": name, "error": str(exc)})
        else:
            rows.append(_row(name, res, res.metrics.get("heading_fit_percent")))
        if progress is not None:
            progress(i + 1, len(names))
    return rows


def _row(name, res, fit) -> dict:
    o = res.overlay
    return {"structure": name, "fit_percent": fit, "t": np.asarray(o.t, dtype=float),
            "predicted": np.asarray(o.heading_predicted, dtype=float),
            "measured": np.asarray(o.heading_measured, dtype=float), "validation_start": int(o.validation_start),
            "result": res}


def decimated_structures(log, options, names, known=None, progress=None) -> list[dict]:
    """:func:`compare_structures` of a long log: the structures fitted as ``auto`` fits them, on the
    decimated log (:func:`~workbench.identification.heading.fits.fit_structures`), their free runs
    drawn at its instants, and each fit % the held-out fit of that model at the full rate
    (:func:`~workbench.identification.quality.validation.held_out_fit`, the start fitted on the
    training part from the full-rate data), so it reads on the same scale as ``known``'s.

    Fitting every structure alone at the full rate validates each over every sample, several
    times (on a 2 h 50 Hz cargo recording 8.8 s of CPU against 2.8 s this way); a fit on the
    decimated log moves the full-rate fit % by less than 0.25 points (0.03 or less on noisy
    multisine cargo logs, 0.01 on that recording; tested).
    """
    from workbench.identification.heading.fits import fit_structures
    from workbench.identification.heading.prepare import prepare
    from workbench.identification.quality.validation import held_out_fit, noise_floor, noise_window, state_window

    names = tuple(names)
    todo = tuple(n for n in names if known is None or known.structure != n)
    step = (lambda done, total: progress(min(done, len(names) - 1), len(names))) if progress else None
    fitted, failures = fit_structures(log, options, todo, progress=step) if todo else ({}, {})
    D = prepare(log, options)
    rows = []
    for name in names:
        res = known if known is not None and known.structure == name else fitted.get(name)
        if res is None:
            rows.append({"structure": name, "error": failures.get(name, "not fitted")})
            continue
        factor = int((res.settings.get("decimation") or {}).get("factor", 1))
        if factor == 1:  # fitted at the full rate: its own held-out fit
            fit = res.metrics.get("heading_fit_percent")
        else:
            T = res.model.params()["T1"]
            window = noise_window(D.psi, D.h, noise_floor(D.psi[:D.n_train], D.sigma_heading),
                                  state_window(D.h, D.psi.size, T))
            fit = held_out_fit(res.model, D.t, D.psi, D.delta, D.n_train, window)
        row = _row(name, res, fit)
        row["decimated_by"] = factor
        rows.append(row)
    if progress is not None:
        progress(len(names), len(names))
    return rows
