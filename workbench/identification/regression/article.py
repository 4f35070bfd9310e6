"""The article's identification pipeline as registered methods (§3.3, Steps 1–4).

Step 1, measurements: heading ψ, rudder δ (and the commanded rudder δ_c
when logged). Step 2, states: the heading ESO (Eq. 7–9, 18–20) gives
ψ', ψ'' and the extended state ψ''' (the regression target); δ' comes from
the steering-gear model (δ_c − δ)/T_m (Eq. 3) when δ_c and T_m are known,
else from a second-order observer on δ whose bandwidth equals the ESO's (so
both channels lag alike). Step 3, regression (Eq. 29) on the first
``train_fraction`` of the samples, after dropping the observers' start-up
transient (20 time constants, 1/ω0 each). Step 4, validation on the rest:
RMSE and R² of the predicted ψ''' (Eq. 32–33) and the fit % of the heading
simulated from the measured rudder with the identified plant.

What the pipeline can and cannot do (noise-free runs, ω0 = 45 rad/s):

* The ESO's ψ''' estimate lags the truth by about 4/ω0 (0.09 s) while its
  ψ', ψ'' estimates do not, which biases θ in proportion to 1/ω0: cargo
  T2 +3.0 %, T3 +2.2 % (the article's size of error), patrol, whose T3 is
  only 0.18 s, T2 ≈ −47 %, T3 ≈ −76 %.
* With the article's single sinusoid the start-up transient carries most
  of the excitation of Eq. 29 (the steady state spans two of its four
  directions). The RW-LSSVR's 3σ rule and adaptive weights discard exactly
  those samples (their residuals are the largest), so the weighted
  regressors' condition number grows ~30× (cargo) to ~1e4× (patrol);
  ``rw-lssvr`` warns, and raises NotIdentifiableError when it exceeds
  ``MAX_CONDITION``. ``lssvr`` and ``ls`` keep them. A multisine avoids it.

Registered methods:

* ``rw-lssvr`` — the article: RW-LSSVR (Eq. 21–27), C by the bee colony
* ``lssvr`` — the article's baseline: plain LS-SVR, C by the bee colony
* ``ls`` — ordinary least squares with an intercept

:func:`fit_regression` is the regression step on its own, for estimators
that build other regressors (e.g. filtered ones) and want these solvers.
"""

from __future__ import annotations

import time

import numpy as np

from workbench.data import metrics
from workbench.errors import NotIdentifiableError
from workbench.data.records import Log, split_index
from workbench.identification.regression.abc import tune_C
from workbench.identification.options import IdentifyOptions
from workbench.identification.assembly import finish
from workbench.identification.result import Estimate, Findings, IdentificationResult
from workbench.identification.models.structures import SecondOrderModel
from workbench.identification.quality.validation import validate
from workbench.identification.regression.lssvr import LSSVR, RWLSSVR, column_sums, gram, matvec
from workbench.identification.regression.form import REGRESSOR_NAMES, params_from_theta, regressors

#: Regressor symbols for messages.
SYMBOLS = dict(zip(REGRESSOR_NAMES, ("ψ''", "ψ'", "δ'", "δ")))
#: Above this condition number of the standardised regressors the data do not determine θ.
MAX_CONDITION = 1e7
#: C of the first RW-LSSVR pass, whose weights the tuning then uses (standardised data).
C_FIRST_PASS = 1e10
#: Observer time constants dropped at the start of the log.
TRANSIENT_TIME_CONSTANTS = 20.0
METHODS = ("ls", "lssvr", "rw-lssvr")


def check_excitation(X: np.ndarray) -> float:
    """Condition number of the column-standardised regressors, or NotIdentifiableError.

    A constant column (no rudder motion, no turning) or a near-linear
    dependence (e.g. a single sinusoid in steady state, where ψ'', ψ', δ', δ
    span only two directions) means the data cannot determine all four θ.
    """
    Xc = X - column_sums(X) / X.shape[0]
    s = np.sqrt(np.einsum("ij,ij->j", Xc, Xc) / X.shape[0])
    flat = [SYMBOLS[REGRESSOR_NAMES[j]] if j < 4 else f"column {j}"
            for j in np.flatnonzero(s <= 1e-300)]
    if flat:
        moving = [s for j, s in enumerate(("ψ''", "ψ'", "δ'", "δ")) if j < X.shape[1] and s not in flat]
        raise NotIdentifiableError(
            f"regressor(s) {', '.join(flat)} are constant over the training data "
            f"({', '.join(moving) or 'nothing'} vary): Eq. 29 cannot separate their coefficients; "
            + ("the rudder must move during the training part" if any(s.startswith("δ") for s in flat)
               else "the yaw rate must change during the training part"))
    lam, vecs = np.linalg.eigh(gram(Xc) / (X.shape[0] * np.outer(s, s)))
    cond = float(np.sqrt(lam[-1] / max(lam[0], 1e-300)))
    if not cond <= MAX_CONDITION:
        v = vecs[:, 0]
        names = [SYMBOLS[REGRESSOR_NAMES[j]] if j < 4 else f"column {j}"
                 for j in np.flatnonzero(np.abs(v) > 0.1 * np.abs(v).max())]
        raise NotIdentifiableError(
            f"the regressors are nearly linearly dependent (condition number {cond:.3g} > "
            f"{MAX_CONDITION:.0e}; the combination of {', '.join(names)} is not excited): the data "
            f"do not determine all four coefficients of Eq. 29. Use a richer excitation "
            f"(multisine, steps, zigzag) or keep the start-up transient")
    return cond


def fit_regression(X, y, method: str, options: IdentifyOptions | None = None):
    """Fit ``y = X·θ + b`` with one of the article's solvers.

    Parameters
    ----------
    X : (n, d) regressors (Eq. 29: ``regressors(ψ'', ψ', δ', δ)``); y : target ψ'''
    method : ``"ls"``, ``"lssvr"`` or ``"rw-lssvr"``
    options : ``abc`` (bee colony, else a leave-one-out grid), ``seed``, and in
        ``regression``: ``C`` (fixed C, no tuning), ``max_tuning_samples``

    Returns
    -------
    theta : (d,) coefficients; b : intercept (units of y); info : dict with
    ``C``, ``tuning``, ``n_iter``, ``outliers_removed``, ``converged``,
    ``condition_number``, ``inliers`` and ``weights`` (arrays, training rows).
    """
    options = options or IdentifyOptions()
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float).ravel()
    if not (np.isfinite(X).all() and np.isfinite(y).all()):
        raise NotIdentifiableError("regressors or target contain NaN or infinite values")
    cond = check_excitation(X)
    info = {"method": method, "condition_number": cond, "n_train": int(y.size)}
    if method == "ls":
        # QR least squares on standardised columns: independent of the ridge solvers
        mu = column_sums(X) / y.size
        s = np.sqrt(np.einsum("ij,ij->j", X - mu, X - mu) / y.size)
        A = np.column_stack([(X - mu) / s, np.ones(y.size)])
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        theta = coef[:-1] / s
        b = float(coef[-1] - theta @ mu)
        info.update(C=None, tuning=None, n_iter=0, outliers_removed=0, converged=True,
                    inliers=np.ones(y.size, bool), weights=np.ones(y.size), condition_number_weighted=cond)
        return theta, b, info
    if method not in METHODS:
        raise NotIdentifiableError(f"unknown regression method {method!r}; choose one of {', '.join(METHODS)}")
    fixed_C = options.regression.C
    max_samples = options.regression.max_tuning_samples
    tuning_method = "abc" if options.abc else "loo-grid"

    def tune(weights=None):
        res = tune_C(X, y, weights, method=tuning_method, seed=options.seed, max_samples=max_samples)
        return res.C, {"method": res.method, "criterion": res.criterion, "n_evaluations": res.n_evaluations,
                       "n_samples": res.n_samples, "runtime_s": res.runtime_s}

    if method == "lssvr":
        C, tuning = (float(fixed_C), None) if fixed_C else tune()
        est = LSSVR(C).fit(X, y)
    else:
        if fixed_C:
            C, tuning = float(fixed_C), None
        else:
            # The weights depend on C and C on the weights: tune with the weights of a
            # lightly regularised first pass, then refit at the tuned C.
            first = RWLSSVR(C_FIRST_PASS).fit(X, y)
            C, tuning = tune(first.weights_)
        est = RWLSSVR(C).fit(X, y)
        _check_reweighted(est)
    info.update(C=C, tuning=tuning, n_iter=int(est.n_iter_), outliers_removed=int(getattr(est, "n_outliers_", 0)),
                converged=bool(est.converged_), inliers=est.inliers_, weights=est.weights_,
                condition_number_weighted=float(est.condition_number_))
    return np.asarray(est.coef_, dtype=float), float(est.intercept_), info


def _check_reweighted(est: RWLSSVR):
    """The kept and reweighted samples must still excite all of Eq. 29."""
    if est.condition_number_ <= MAX_CONDITION:
        return
    dropped = np.flatnonzero(~est.inliers_)
    where = (f"; removed samples span training rows {dropped[0]}–{dropped[-1]}"
             if dropped.size else "")
    raise NotIdentifiableError(
        f"after the 3σ rule removed {dropped.size} samples{where} and the adaptive weights "
        f"(Eq. 26) reweighted the rest, the regressors are nearly linearly dependent (condition "
        f"number {est.condition_number_:.3g} > {MAX_CONDITION:.0e}). The removed samples carried "
        f"the excitation (typically the start-up transient of a single sinusoid, whose steady "
        f"state spans only two of the four directions of Eq. 29): use a multisine, steps or a "
        f"zigzag, or the 'lssvr' / 'ls' methods")


def article_states(log: Log, options: IdentifyOptions) -> dict:
    """Steps 1–2: ESO states of the heading and the rudder channel, on the log's grid."""
    from workbench.observers.eso import bandwidth_poles, eso_estimate, eso_gains, rudder_rate

    dt = float(log.t[1] - log.t[0]) if len(log) > 1 else log.dt  # the observers need a uniform grid
    gains = eso_gains(bandwidth_poles(options.eso_omega0))
    est = eso_estimate(log.heading, dt, gains, discretisation=options.eso_discretisation)
    rud = rudder_rate(log.rudder, dt, delta_cmd=log.rudder_cmd, T_m=options.T_m,
                      omega_delta=options.eso_omega0, discretisation=options.eso_discretisation)
    if rud.delta_dot_gear is not None:
        delta, delta_dot, source = np.asarray(log.rudder, float), rud.delta_dot_gear, "gear model (δ_c − δ)/T_m"
    else:
        delta, delta_dot, source = rud.delta, rud.delta_dot, f"rudder observer, ω_δ = {rud.omega_delta:g} rad/s"
    return {"psi": est.psi, "r": est.r, "r_dot": est.r_dot, "r_ddot": est.r_ddot,
            "delta": delta, "delta_dot": delta_dot, "rudder_rate_source": source,
            "eso_gains": gains}


def _identify_article(log: Log, options: IdentifyOptions, method: str) -> IdentificationResult:
    """Steps 1–4 of the article with the regression solver ``method``."""
    started = time.perf_counter()
    n = len(log)
    split = split_index(n, options.train_fraction)
    dt = float(log.t[1] - log.t[0]) if n > 1 else 0.0
    if not dt > 0:
        raise NotIdentifiableError(f"log too short or time not increasing: {n} samples")
    skip = int(np.ceil(TRANSIENT_TIME_CONSTANTS / options.eso_omega0 / dt))
    if split - skip < 50 or n - split < 10:
        raise NotIdentifiableError(
            f"log too short: {n} samples give {max(split - skip, 0)} training samples after the "
            f"{skip}-sample observer start-up and {n - split} validation samples")
    st = article_states(log, options)
    X = regressors(st["r_dot"], st["r"], st["delta_dot"], st["delta"])
    y = st["r_ddot"]
    theta, b, info = fit_regression(X[skip:split], y[skip:split], method, options)
    K, T1, T2, T3 = params_from_theta(theta)

    y_val, y_pred = y[split:], matvec(X[split:], theta) + b
    b_delta = b / theta[3]  # the intercept as a rudder offset: θ4·δ0 = b
    estimate = Estimate(method, SecondOrderModel(K, T1, T2, T3, rudder_offset=b_delta), intercept=float(b),
                        theta=np.asarray(theta, dtype=float))
    equation_error = Findings(metrics={"rmse_r_ddot": metrics.rmse(y_val, y_pred),
                                       "r2_r_ddot": metrics.r2(y_val, y_pred)})
    resid = y[skip:split] - (matvec(X[skip:split], theta) + b)
    checked = validate(estimate.model, log.t, np.asarray(log.heading, dtype=float),
                       np.asarray(log.rudder, dtype=float), split,
                       residual=resid, r_ddot=(y_val, y_pred, "ψ''' of the model (Eq. 29) vs the ESO's", split))

    mets = {**equation_error.metrics, **checked.metrics}
    warnings = []
    if info["C"] is not None and info["tuning"] is not None:
        if info["C"] >= 0.5e10 or info["C"] <= 2e-2:
            warnings.append(f"tuned C = {info['C']:.3g} is at the edge of the search domain [1e-2, 1e10]")
    if not info["converged"]:
        warnings.append(f"RW-LSSVR weights did not converge in {info['n_iter']} iterations")
    if info["condition_number_weighted"] > 10 * info["condition_number"]:
        warnings.append(f"outlier removal and weights took most of the excitation: condition number "
                        f"{info['condition_number']:.3g} of all training samples, "
                        f"{info['condition_number_weighted']:.3g} as weighted")
    if info["outliers_removed"] > 0.05 * info["n_train"]:
        warnings.append(f"{info['outliers_removed']} of {info['n_train']} training samples removed as outliers")
    if mets["heading_fit_percent"] < 50:
        warnings.append(f"free-run heading fit on validation is only {mets['heading_fit_percent']:.1f} %: "
                        f"the equation-error fit (R² {mets['r2_r_ddot']:.4f}) overstates the model")

    settings = {
        "C": info["C"], "C_scaling": "standardised regressors and target" if info["C"] is not None else None,
        "tuning": info["tuning"], "eso_omega0": options.eso_omega0, "eso_gains": st["eso_gains"],
        "eso_discretisation": options.eso_discretisation, "rudder_rate": st["rudder_rate_source"],
        "outliers_removed": info["outliers_removed"], "iterations": info["n_iter"],
        "converged": info["converged"], "condition_number": info["condition_number"],
        "condition_number_weighted": info["condition_number_weighted"],
        "transient_samples_dropped": skip, "n_train": info["n_train"], "n_val": n - split,
        "train_fraction": options.train_fraction, "intercept_as_rudder_offset_rad": b_delta,
    }
    return finish(estimate, equation_error, checked, Findings(settings=settings, warnings=tuple(warnings)),
                  runtime_s=time.perf_counter() - started)


def identify_rw_lssvr(log: Log, options: IdentifyOptions) -> IdentificationResult:
    return _identify_article(log, options, "rw-lssvr")


def identify_lssvr(log: Log, options: IdentifyOptions) -> IdentificationResult:
    return _identify_article(log, options, "lssvr")


def identify_ls(log: Log, options: IdentifyOptions) -> IdentificationResult:
    return _identify_article(log, options, "ls")
