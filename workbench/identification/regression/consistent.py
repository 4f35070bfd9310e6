"""Consistent filtered regression of Eq. 29: state-variable filter and instrumental variables.

The article's regression (Eq. 29, corrected, method.md §2)::

    ψ''' = θ1·ψ'' + θ2·ψ' + θ3·δ' + θ4·δ + b

takes ψ''' and ψ'', ψ' from an ESO on the heading and δ' from the rudder.
The ESO's lag differs between target and regressors, which biases θ even on
noise-free data (method.md §7: T2 +2.5 % at ω0 = 45). Here *every* signal
passes through one state-variable filter F(s) = ω0⁴/(s+ω0)⁴ (exact response
to the samples' cubic spline, :func:`workbench.observers.svf.state_variable_filter`): since F
commutes with the plant, Eq. 29 holds exactly for the filtered ψ and δ and
their derivatives (F·ψ''' = θ1·F·ψ'' + …), whatever ω0.

Methods registered here:

* ``svf-ls`` — least squares on the filtered regressors (+ intercept b).
* ``svf-lssvr`` / ``svf-rw-lssvr`` — the article's LS-SVR / RW-LSSVR
  (Eq. 21–28, 30) on the same regressors, C tuned as the article does.
* ``svf-iv`` — iterated instrumental variables (SRIVC-style). Noise on ψ
  and δ correlates with the filtered regressors, so least squares is biased
  (method.md §7: complex roots or 50–400 % errors at σψ = 0.05°). The
  instruments are the same filtered signals computed from a *noise-free*
  auxiliary run of the current model estimate: the rudder's noise-free part
  is the projection of the measured rudder on lagged copies of an external
  signal (the heading set-point, else the rudder command), which no sensor
  noise touches (a two-stage, "projection" closed-loop scheme that needs no
  model of the autopilot); the heading instrument is the plant model driven
  by it. θ = (ZᵀX)⁻¹·Zᵀy, instruments rebuilt from each new θ. Its
  covariance is the IV sandwich with batch-means (HAC) middle term, so the
  filter's coloured residual is accounted for.

ω0 (``options.regression.svf_omega0``, rad/s): default is adaptive — 1 rad/s
first, then 1/T2 of that first estimate (clipped to [0.02, 0.06/Δt]).
"""

from __future__ import annotations

import time

import numpy as np

from workbench.errors import NotIdentifiableError
from workbench.data.metrics import r2, rmse
from workbench.observers.svf import state_variable_filter
from workbench.data.records import Log, split_index
from workbench.identification.base import log_arrays
from workbench.identification.regression.lssvr import LSSVR, RWLSSVR
from workbench.identification.options import IdentifyOptions
from workbench.identification.regression.form import params_from_theta
from workbench.identification.models.response import lag, simulate_heading
from workbench.identification.assembly import finish
from workbench.identification.result import Estimate, Findings, IdentificationResult, Validation
from workbench.identification.models.structures import SecondOrderModel
from workbench.identification.quality.validation import validate

#: Filter settling time skipped at the start of the regression, in filter time constants 1/ω0.
SETTLE = 12.0


def _omega_limits(h):
    """Allowed ω0, rad/s: above ~0.06/Δt the filter's impulse response is no longer smooth on
    the sample scale and the discretisation error reaches Eq. 29 (patrol, Δt = 0.02 s:
    T2 error 2e-6 at ω0 = 3, 3e-5 at 9.4, 7e-4 at 20)."""
    return 0.02, 0.06 / h


def filtered_regression_data(psi, delta, h, omega0):
    """(X, y): X = [F·ψ'', F·ψ', F·δ', F·δ], y = F·ψ''' (Eq. 29 on filtered signals)."""
    # The default cubic-spline hold already keeps Eq. 29 to ~1e-9 relative; an extra
    # hold pre-correction (written for a linear hold) made cargo slightly worse.
    fp = state_variable_filter(psi, h, omega0, order=4, derivatives=3)
    fd = state_variable_filter(delta, h, omega0, order=4, derivatives=3)
    X = np.column_stack([fp[:, 2], fp[:, 1], fd[:, 1], fd[:, 0]])
    return X, fp[:, 3]


def _skip(h, omega0, n):
    k = int(np.ceil(SETTLE / omega0 / h))
    if n - k < 50:
        raise NotIdentifiableError(
            f"the log is too short for the state-variable filter at ω0 = {omega0:.3g} rad/s: "
            f"it needs {SETTLE / omega0:.3g} s to settle; raise ω0 or record longer")
    return k


def _ls(X, y):
    A = np.column_stack([X, np.ones(len(y))])
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    coef, *_ = np.linalg.lstsq(A / scale, y, rcond=None)
    coef /= scale
    return coef[:4], float(coef[4])


def _auto_omega(options, fit_once, h):
    """ω0 from the options, else 1 rad/s then 1/T2 of that estimate."""
    given = options.regression.svf_omega0
    if given is not None:
        return float(given), fit_once(float(given))
    lo, hi = _omega_limits(h)
    first = fit_once(float(np.clip(1.0, lo, hi)))
    try:
        _, _, T2, _ = params_from_theta(first[0])
    except NotIdentifiableError:
        return float(np.clip(1.0, lo, hi)), first
    omega0 = float(np.clip(1.0 / T2, lo, hi))
    return omega0, fit_once(omega0)


def svf_regression(log: Log, options: IdentifyOptions, method: str = "ls"):
    """(K, T1, T2, T3, b) by regression on the filtered signals of the whole ``log``."""
    psi, delta, h = log_arrays(log)

    def fit_once(omega0):
        X, y = filtered_regression_data(psi, delta, h, omega0)
        k = _skip(h, omega0, len(y))
        return _ls(X[k:], y[k:])

    _, (theta, b) = _auto_omega(options, fit_once, h)
    K, T1, T2, T3 = params_from_theta(theta)
    return K, T1, T2, T3, b


def _regress(X, y, method, options):
    """θ, b, settings for ``ls`` / ``lssvr`` / ``rw-lssvr`` (the article's estimators)."""
    if method == "ls":
        theta, b = _ls(X, y)
        return theta, b, {}
    from workbench.identification.regression.abc import tune_C

    C = options.regression.C
    if C is None:
        tuned = tune_C(X, y, method="abc" if options.abc else "loo-grid", seed=options.seed)
        C = tuned.C
    est = (RWLSSVR if method == "rw-lssvr" else LSSVR)(C=float(C)).fit(X, y)
    settings = {"C": float(C)}
    if method == "rw-lssvr":
        settings.update(outliers_removed=int(est.n_outliers_), reweight_iterations=int(est.n_iter_))
    return np.asarray(est.coef_), float(est.intercept_), settings


def _validation(model, log, psi, delta, X, y, theta, b, n_train, k) -> tuple[Findings, Validation, Findings]:
    """(ψ''' metrics, Eq. 32–33 on F·ψ'''; the validation with heading fit and overlay; the samples used)."""
    val = slice(n_train, None)
    pred = X @ theta + b
    equation_error = Findings(metrics={"rmse_r_ddot": rmse(y[val], pred[val]), "r2_r_ddot": r2(y[val], pred[val])}
                              if y[val].size > 1 else {})
    resid = y[k:n_train] - pred[k:n_train]
    checked = validate(model, log.t, psi, delta, n_train, residual=resid,
                       r_ddot=(y[val], pred[val], "F·ψ''' of the model (Eq. 29) vs the filtered heading's", n_train))
    return equation_error, checked, Findings(settings={"train_samples": n_train, "settle_samples_skipped": k})


def _fit_svf(log: Log, options: IdentifyOptions, method: str) -> IdentificationResult:
    started = time.perf_counter()
    psi, delta, h = log_arrays(log)
    n_train = split_index(psi.size, options.train_fraction)
    cache = {}

    def fit_once(omega0):
        X, y = filtered_regression_data(psi, delta, h, omega0)
        k = _skip(h, omega0, n_train)
        cache[omega0] = (X, y, k)
        return _ls(X[k:n_train], y[k:n_train])

    # ω0 is chosen with plain least squares; the named estimator then runs at that ω0
    omega0, _ = _auto_omega(options, fit_once, h)
    X, y, k = cache[omega0]
    theta, b, settings = _regress(X[k:n_train], y[k:n_train], method, options)
    K, T1, T2, T3 = params_from_theta(theta)
    estimate = _regression_estimate(f"svf-{method}", K, T1, T2, T3, theta, b)
    return finish(estimate, Findings(settings={**settings, "svf_omega0": omega0}),
                  *_validation(estimate.model, log, psi, delta, X, y, theta, b, n_train, k),
                  runtime_s=time.perf_counter() - started)


def identify_svf_ls(log: Log, options: IdentifyOptions) -> IdentificationResult:
    return _fit_svf(log, options, "ls")


def identify_svf_lssvr(log: Log, options: IdentifyOptions) -> IdentificationResult:
    return _fit_svf(log, options, "lssvr")


def identify_svf_rw_lssvr(log: Log, options: IdentifyOptions) -> IdentificationResult:
    return _fit_svf(log, options, "rw-lssvr")


def _regression_estimate(method, K, T1, T2, T3, theta, b) -> Estimate:
    """The estimate of a regression of Eq. 29: the intercept b (rad/s³) is the method's own estimate; the
    model simulates it as the equivalent rudder offset b/θ4."""
    offset = b / theta[3] if theta[3] != 0 else 0.0
    return Estimate(method, SecondOrderModel(K, T1, T2, T3, rudder_offset=offset), intercept=float(b),
                    theta=np.asarray(theta, dtype=float))


# ----------------------------------------------------------------------------- instrumental variables
def _external_signal(log: Log):
    """(signal, name) that sensor noise does not touch: the set-point, else the rudder command."""
    for name in ("heading_set", "rudder_cmd"):
        s = getattr(log, name)
        if s is not None and np.all(np.isfinite(s)) and np.ptp(s) > 0:
            return np.asarray(s, dtype=float), name
    return None, "rudder (measured: its noise is not removed)"


def noise_free_rudder(log: Log, n_lags: int = 12):
    """Projection of the measured rudder on lagged copies of the external signal (and the source name).

    Basis: the signal, one and two cascaded first-order lags of it at
    ``n_lags`` time constants log-spaced from 5Δt to a fifth of the log, and
    a constant. Noise on ψ and δ is uncorrelated with the basis, so the
    projection is (asymptotically) the noise-free rudder.
    """
    delta = np.asarray(log.rudder, dtype=float)
    s, source = _external_signal(log)
    if s is None:
        return delta.copy(), source
    h = log.dt
    duration = h * delta.size
    taus = np.geomspace(5 * h, max(duration / 5, 10 * h), n_lags)

    def basis():
        yield s
        yield np.ones_like(s)
        for tau in taus:
            one = lag(s, tau, h) + s[0]
            yield one
            yield lag(one, tau, h)

    # The basis of a long log is large (26 columns of 300 000 samples: 62 MB): it is built once, in
    # LAPACK's column order, and solved in place; the projection sums its columns made again.
    B = np.empty((delta.size, 2 + 2 * n_lags), order="F")
    scale = np.empty(B.shape[1])
    for j, col in enumerate(basis()):
        B[:, j] = col
        scale[j] = np.linalg.norm(col)
    scale[scale == 0] = 1.0
    B /= scale
    coef = _lstsq_in_place(B, delta, rcond=1e-10)
    del B
    fitted = np.zeros(delta.size)
    for c, col in zip(coef / scale, basis()):
        fitted += c * col
    return fitted, source


def _lstsq_in_place(A: np.ndarray, b: np.ndarray, rcond: float) -> np.ndarray:
    """``np.linalg.lstsq(A, b, rcond)[0]`` (LAPACK's gelsd, the same singular-value cut) on a
    Fortran-ordered A that it overwrites: numpy, and scipy's wrapper of gelsd, copy A first."""
    from scipy.linalg import lapack

    m, n = A.shape
    gelsd, gelsd_lwork = lapack.get_lapack_funcs(("gelsd", "gelsd_lwork"), (A,))
    work, iwork, info = gelsd_lwork(m, n, 1, rcond)
    if info != 0:
        raise NotIdentifiableError(f"the least-squares workspace query failed (LAPACK info {info})")
    rhs = np.zeros((max(m, n), 1))
    rhs[:m, 0] = b
    x, _, _, info = gelsd(A, rhs, int(work), int(iwork), rcond, overwrite_a=1, overwrite_b=1)
    if info != 0:
        raise NotIdentifiableError(f"the least-squares solve did not converge (LAPACK info {info})")
    return x[:n, 0]


def _iv_covariance(Z, X, e, block):
    """IV sandwich (ZᵀX)⁻¹·S·(XᵀZ)⁻¹ with S summed over blocks of ``block`` samples (HAC)."""
    n, d = Z.shape
    m = n // block
    g = (Z[: m * block] * e[: m * block, None]).reshape(m, block, d).sum(axis=1)
    S = g.T @ g
    A = np.linalg.inv(Z.T @ X)
    return A @ S @ A.T


def identify_svf_iv(log: Log, options: IdentifyOptions) -> IdentificationResult:
    """SRIVC-style iterated IV estimate of (K, T1, T2, T3) with its covariance (module docstring)."""
    from workbench.identification.quality import uncertainty

    started = time.perf_counter()
    psi, delta, h = log_arrays(log)
    n_train = split_index(psi.size, options.train_fraction)
    delta_hat, source = noise_free_rudder(log.slice(0, psi.size))
    warnings = []
    if source.startswith("rudder"):
        warnings.append("no heading set-point or rudder command in the log: the instruments use the "
                        "measured rudder, so rudder-sensor noise is not fully removed")
    lo, hi = _omega_limits(h)
    given = options.regression.svf_omega0
    omega0 = float(given if given is not None else np.clip(1.0, lo, hi))
    # start: least squares at the same ω0 (biased by noise; only a start)
    X, y = filtered_regression_data(psi, delta, h, omega0)
    k = _skip(h, omega0, n_train)
    theta, b = _ls(X[k:n_train], y[k:n_train])
    start = _start_params(theta)
    K, T1, T2, T3 = start
    iterations = 0
    for iterations in range(1, options.regression.iv_iterations + 1):
        if given is None:
            new = float(np.clip(1.0 / T2, lo, hi))
            if abs(new / omega0 - 1) > 0.05:
                omega0 = new
                X, y = filtered_regression_data(psi, delta, h, omega0)
                k = _skip(h, omega0, n_train)
        psi_hat = simulate_heading(K, T1, T2, T3, delta_hat, h)
        Zs, _ = filtered_regression_data(psi_hat, delta_hat, h, omega0)
        Z = np.column_stack([Zs[k:n_train], np.ones(n_train - k)])
        A = np.column_stack([X[k:n_train], np.ones(n_train - k)])
        coef = np.linalg.solve(Z.T @ A, Z.T @ y[k:n_train])
        theta_new, b = coef[:4], float(coef[4])
        try:
            K, T1, T2, T3 = params_from_theta(theta_new)
        except NotIdentifiableError:
            if iterations == 1:
                raise
            break
        change = np.max(np.abs(theta_new - theta) / np.maximum(np.abs(theta_new), 1e-300))
        theta = theta_new
        if change < 1e-7:
            break
    resid = y[k:n_train] - A @ coef
    block = max(1, int(np.ceil(20.0 / omega0 / h)))
    cov = _iv_covariance(Z, A, resid, block)
    estimate = _regression_estimate("svf-iv", K, T1, T2, T3, theta, b)
    used = Findings(settings={"svf_omega0": omega0, "iterations": iterations, "instrument_source": source,
                              "hac_block_samples": block})
    return finish(estimate, used, *_validation(estimate.model, log, psi, delta, X, y, theta, b, n_train, k),
                  uncertainty.theta_intervals(estimate.model, theta, cov[:4, :4]),
                  Findings(leading=tuple(warnings)), runtime_s=time.perf_counter() - started)


def _start_params(theta):
    """A real model near θ even when least squares gave complex T1, T2 (noise-biased start)."""
    try:
        return params_from_theta(theta)
    except NotIdentifiableError:
        th1, th2, th3, th4 = theta
        if th2 >= 0 or th4 == 0:
            raise
        product = -1.0 / th2
        T = np.sqrt(product)
        return -th4 / th2, T * 1.5, T / 1.5, abs(th3 / th4)
