"""Standard errors, 95 % intervals and the Cramér–Rao bound of the Nomoto parameters.

Three sources of a covariance of (K, T1, T2, T3):

* :func:`output_error_intervals` — the prediction-error fit (``output_error``): the Gauss–
  Newton covariance s²·(JᵀJ)⁻¹ of the innovations at the optimum, with J the
  Jacobian of the whitened heading prediction with respect to all fitted
  parameters (K, T1, T2, T3, δ0, ψ0 and two free decays; the nuisance
  parameters widen the intervals as they should) and s² the residual
  variance, plus the effect of a fitted steering-gear T_m when the model is
  driven by the rudder command (:func:`_input_covariance`).
* :func:`theta_intervals` — a covariance of θ of Eq. 29 (the IV
  sandwich) mapped through the corrected Eq. 31 by the delta method.
* the Cramér–Rao bound of the experiment, two forms:
  :func:`crb_output_error` — Fisher information of the heading given the
  rudder, with white heading noise σψ and the random walk K·∫e_δ that white
  rudder noise σδ puts into the heading (the noise model of
  ``output_error``), evaluated at the given parameters; it is stored in
  ``settings["crb_std"]`` by :func:`output_error_intervals` for the input the fit
  used (σδ = 0 for the command through the gear).
  :func:`crb_closed_loop` — ψ and δ both measured outputs of the noise-free
  closed loop driven by the known set-point (steering gear and autopilot
  known), Fisher information Σ Sψᵀ·Sψ/σψ² + Sδᵀ·Sδ/σδ² from the
  sensitivities S. It treats the noise as outside the loop (an autopilot
  fed by the true heading), which is 10–40 % optimistic for the usual loop;
  the exact bound of method.md §7, with the noisy heading fed back, is
  :func:`workbench.identification.quality.loop_bound.crb_closed_loop_exact`.

A rudder that moves at essentially one frequency (:func:`excitation_rank`)
determines only two of the four parameters whatever the local intervals
say; T2 and T3 are then reported as not identifiable.

T = T1 + T2 − T3 (first-order Nomoto constant) gets its interval by the
delta method (gradient [0, 1, 1, −1]). Intervals are estimate ± 1.96·stderr;
when an interval is wider than the value itself the parameter is reported
as not identifiable from the log (the usual fate of T2 and T3, a near-
cancelling pole–zero pair, on a single steady sinusoid).
"""

from __future__ import annotations

import numpy as np
from scipy.fft import next_fast_len

from workbench.identification.quality.noise import fft_length_at_most, innovation_variance, ljung_box
from workbench.identification.models.response import heading_columns, integral, lag, separated, whiten
from workbench.identification.result import Intervals

NAMES = ("K", "T1", "T2", "T3")
#: Two-sided 95 % normal quantile.
Z95 = 1.959963984540054
#: Relative eigenvalue below which a direction of the lagged rudder vectors is not excited.
RANK_TOLERANCE = 1e-4
#: Relative step of the central differences in T1, T2.
_STEP = 1e-5


def intervals(values: dict, cov: np.ndarray):
    """(stderr, ci95) dicts for K, T1, T2, T3 and T from their 4×4 covariance."""
    cov = np.asarray(cov, dtype=float)
    grad_T = np.array([0.0, 1.0, 1.0, -1.0])
    var = list(np.diag(cov)) + [float(grad_T @ cov @ grad_T)]
    names = NAMES + ("T",)
    vals = [values[k] for k in NAMES] + [values["T1"] + values["T2"] - values["T3"]]
    stderr, ci95 = {}, {}
    for name, v, s2 in zip(names, vals, var):
        s = float(np.sqrt(s2)) if np.isfinite(s2) and s2 >= 0 else float("inf")
        stderr[name] = s
        ci95[name] = [float(v - Z95 * s), float(v + Z95 * s)]
    return stderr, ci95


def identifiability_warnings(values: dict, ci95: dict) -> list[str]:
    """A warning for each parameter whose 95 % interval is wider than its value."""
    out = []
    for name in NAMES:
        lo, hi = ci95[name]
        if not np.isfinite(hi - lo) or hi - lo > abs(values[name]):
            out.append(f"{name} is not identifiable from this log: its 95 % interval "
                       f"[{lo:.4g}, {hi:.4g}] is wider than the value {values[name]:.4g}"
                       + (" (T2 and T3 nearly cancel; excite the ship over a band of frequencies, "
                          "e.g. a multisine or zigzag)" if name in ("T2", "T3") else ""))
    return out


def excitation_rank(delta, h: float, sigma: float = 0.0) -> tuple[int, float]:
    """(number of independent directions, up to 4, of lagged rudder vectors; dominant frequency, Hz).

    Four real parameters of a rational G(s) need an input persistently
    exciting of order 4, i.e. at least two frequencies: the 4×4 covariance of
    [δ(t), δ(t − L), δ(t − 2L), δ(t − 3L)] (L an eighth of the dominant
    period, each column centred) has rank 2 for one sinusoid (a start-up
    transient adds a third direction). Eigenvalues below RANK_TOLERANCE of
    the largest, after removing the white-noise floor σ², do not count.
    """
    u = np.asarray(delta, dtype=float)
    u = u - u.mean()
    # the dominant frequency from the last samples of a length the FFT computes fast
    tail = u[u.size - fft_length_at_most(max(u.size, 1)):]
    spectrum = np.abs(np.fft.rfft(tail - tail.mean()))
    spectrum[0] = 0.0
    k = int(np.argmax(spectrum))
    if k == 0 or not spectrum[k] > 0:
        return 0, 0.0
    f0 = k / (tail.size * h)
    lag = max(1, int(round(1.0 / (8.0 * f0 * h))))
    m = u.size - 3 * lag
    if m < 10:
        return 4, f0
    X = np.column_stack([u[3 * lag - j * lag:3 * lag - j * lag + m] for j in range(4)])
    X -= X.mean(axis=0)
    lam = np.sort(np.linalg.eigvalsh(X.T @ X / m))[::-1] - sigma ** 2
    return int(np.sum(lam > RANK_TOLERANCE * lam[0])), f0


def _sensitivities(delta, h, K, T1, T2, T3, delta0, linear):
    """(∂ψ/∂[K, T1, T2, T3, δ0, ψ0, e1, e2] of the rudder-driven heading model (unwhitened),
    the heading columns at T1, T2).

    ∂/∂T1 and ∂/∂T2 are central differences of the heading; a step in one time constant
    leaves the other's lag and decay as they are, so each step filters the rudder once.
    """
    cols = heading_columns(delta, h, T1, T2)
    psi0, e1, e2 = linear
    beta = np.array([K, K * T3, K * delta0, psi0, e1, e2])
    t = h * np.arange(delta.size)
    parts = {}

    def lag_and_decay(T):
        if T not in parts:
            parts[T] = (lag(delta, T, h), np.exp(-t / T))
        return parts[T]

    def heading(a, b):
        # heading_columns(delta, h, a, b) @ beta, with the rudder's integral and t computed once
        a, b = separated(a, b)
        (m1, x1), (m2, x2) = lag_and_decay(a), lag_and_decay(b)
        gap = a - b
        return (beta[0] * (rudder_integral - (a * a * m1 - b * b * m2) / gap) + beta[1] * ((a * m1 - b * m2) / gap)
                + beta[2] * t + beta[3] + beta[4] * x1 + beta[5] * x2)

    rudder_integral = integral(delta, h)
    D = np.empty((delta.size, 8))
    D[:, 0] = cols[:, 0] + T3 * cols[:, 1] + delta0 * cols[:, 2]
    for j, (a, b) in ((1, (T1, T2)), (2, (T1, T2))):
        step = _STEP * (a if j == 1 else b)
        plus = (a + step, b) if j == 1 else (a, b + step)
        minus = (a - step, b) if j == 1 else (a, b - step)
        D[:, j] = (heading(*plus) - heading(*minus)) / (2 * step)
    D[:, 3] = K * cols[:, 1]
    D[:, 4] = K * cols[:, 2]
    D[:, 5:] = cols[:, 3:]
    return D, cols


def _scaled_gram(Dw):
    """(the column norms of Dw, the Gram matrix of its columns scaled to unit norm)."""
    norm = np.linalg.norm(Dw, axis=0)
    norm[norm == 0] = 1.0
    A = Dw / norm
    return norm, A.T @ A


def _param_cov(Dw, scale2, gram=None):
    """scale2·(DwᵀDw)⁻¹ restricted to K, T1, T2, T3 (columns scaled for conditioning).

    ``gram``: :func:`_scaled_gram` of Dw when the caller has it already.

    A (near-)singular information matrix means directions the data do not
    determine; their eigenvalues are floored at 1e-15 of the largest, so
    those variances come out huge instead of being dropped (as a
    pseudo-inverse would) and the interval shows the non-identifiability.
    """
    norm, G = _scaled_gram(Dw) if gram is None else gram
    if not np.all(np.isfinite(G)):
        return np.full((4, 4), np.inf)
    lam, V = np.linalg.eigh(G)
    lam = np.maximum(lam, max(lam[-1], 1e-300) * 1e-15)
    inv = (V / lam) @ V.T
    cov = scale2 * inv / np.outer(norm, norm)
    return cov[:4, :4]


def crb_output_error(K, T1, T2, T3, delta, h, sigma_heading, sigma_rudder, delta0=0.0,
                     linear=(0.0, 0.0, 0.0)) -> dict:
    """Cramér–Rao std of K, T1, T2, T3 for the heading given the rudder (module docstring).

    Parameters: the model at which to evaluate, the (noise-free) rudder δ
    (rad, step h), the sensor standard deviations (rad). Returns
    ``{"K": σ_K, ...}`` in the parameters' units (zeros without noise).
    """
    delta = np.asarray(delta, dtype=float)
    if sigma_heading <= 0 and sigma_rudder <= 0:
        return {k: 0.0 for k in NAMES}
    c, lam = innovation_variance(sigma_heading, sigma_rudder, K, h)
    D, _ = _sensitivities(delta, h, K, T1, T2, T3, delta0, linear)
    cov = _param_cov(whiten(D, c), lam)
    return {k: float(np.sqrt(max(cov[i, i], 0.0))) for i, k in enumerate(NAMES)}


def _input_covariance(Dw, c, input_term, K, T3, T1, T2, h, gram=None):
    """4×4 covariance of K, T1, T2, T3 caused by an uncertain parameter of the model's input.

    ``input_term`` = (∂δ/∂p over the training samples, σ_p), e.g. p = the
    fitted steering-gear T_m. A change dp moves the model heading by
    G·(∂δ/∂p)·dp; the least-squares fit absorbs its projection on the
    sensitivities, so the estimate moves by g·dp with g = (DᵀD)⁻¹Dᵀ·w(G·∂δ/∂p).
    """
    d_delta, sigma_p = input_term
    cols = heading_columns(np.asarray(d_delta, dtype=float), h, T1, T2)
    d_psi = whiten(K * (cols[:, 0] + T3 * cols[:, 1]), c)
    norm, G = _scaled_gram(Dw) if gram is None else gram
    lam, V = np.linalg.eigh(G)
    lam = np.maximum(lam, max(lam[-1], 1e-300) * 1e-15)
    g = ((V / lam) @ V.T @ ((Dw.T @ d_psi) / norm)) / norm
    return np.outer(g[:4], g[:4]) * sigma_p ** 2


def output_error_intervals(model, prob, beta, T1, T2, c, sigma_heading, sigma_rudder, input_term=None,
                           prior_warnings=()) -> tuple[Intervals, np.ndarray]:
    """(stderr, ci95, warnings and settings["crb_std"] of an output-error fit of ``model``; the covariance).

    ``sigma_rudder`` is the noise of the rudder *that drives the model*
    (0 when it is the logged command through the steering gear);
    ``input_term`` = (∂δ/∂T_m, σ_T_m) adds the uncertainty of a fitted gear
    time constant to the intervals and the bound (:func:`_input_covariance`).
    ``prior_warnings``: the fit's caveats so far (none is repeated). The covariance is the
    4×4 one of K, T1, T2, T3 behind the intervals.
    """
    values = model.params()
    K, T3, delta0 = values["K"], values["T3"], model.rudder_offset
    settings, warnings = {}, []
    D, cols = _sensitivities(prob.delta, prob.h, K, T1, T2, T3, delta0, beta[3:])
    Dw = whiten(D, c)
    resid = whiten(prob.psi, c) - whiten(cols, c) @ beta
    dof = max(resid.size - D.shape[1], 1)
    s2 = float(resid @ resid) / dof
    gram = _scaled_gram(Dw)  # shared by the covariance, the input term and (at the same c) the bound
    cov = _param_cov(Dw, s2, gram)
    _, p_white = ljung_box(resid[:: max(1, resid.size // 5000)])
    settings["covariance"] = f"Gauss–Newton (white innovations, Ljung–Box p = {p_white:.2g})"
    if p_white < 0.01:
        # the model does not explain everything: intervals from the batch-means sandwich, never narrower
        block = block_length(resid)
        hac = sandwich_covariance(Dw, resid, block)[:4, :4]
        grow = np.sqrt(np.maximum(np.diag(hac), np.diag(cov)) / np.maximum(np.diag(cov), 1e-300))
        cov = cov * np.outer(grow, grow)
        settings["covariance"] = (f"HAC sandwich, blocks of {block} samples (innovations not white, "
                                         f"Ljung–Box p = {p_white:.2g})")
    cov_input = np.zeros((4, 4))
    if input_term is not None:
        cov_input = _input_covariance(Dw, c, input_term, K, T3, T1, T2, prob.h, gram)
        cov = cov + cov_input
    stderr, ci95 = intervals(values, cov)
    warnings.extend(identifiability_warnings(values, ci95))
    if T1 - T2 < 1e-3 * T2 and not any(w.startswith("T2 ") for w in (*prior_warnings, *warnings)):
        # on the mirror line T1 = T2 the first-order sensitivity to T1 − T2 vanishes,
        # so a linearised interval cannot show how little the data say about it
        warnings.append(
            f"T2 is not identifiable from this log: the fit put T1 and T2 at the same value "
            f"({T1:.4g} s), where the data cannot separate the two poles (excite the ship over a "
            f"band of frequencies, e.g. a multisine or zigzag)")
    rank, f0 = excitation_rank(prob.delta, prob.h, sigma_rudder)
    settings["excitation_rank"] = rank
    if rank <= 2:
        # one frequency: the local intervals cannot show it, at a degenerate optimum they can look tight
        for name in ("T2", "T3"):
            if not any(w.startswith(f"{name} is not identifiable") for w in (*prior_warnings, *warnings)):
                warnings.append(
                    f"{name} is not identifiable from this log: the rudder moves at essentially one "
                    f"frequency ({f0:.3g} Hz; {rank} of the 4 directions the four parameters need), so "
                    f"K, T1, T2, T3 are not all determined (excite the ship over a band of frequencies, "
                    f"e.g. a multisine or zigzag)")
    settings["residual_std"] = float(np.sqrt(s2))
    if sigma_heading > 0 or sigma_rudder > 0:
        c_nom, lam = innovation_variance(sigma_heading, sigma_rudder, K, prob.h)
        D_nom = whiten(D, c_nom)
        crb = _param_cov(D_nom, lam, gram if D_nom is Dw else None) + cov_input
        settings["crb_std"] = {k: float(np.sqrt(max(crb[i, i], 0.0))) for i, k in enumerate(NAMES)}
    else:
        settings["crb_std"] = {k: 0.0 for k in NAMES}
    if sigma_rudder > 0:
        settings["crb_form"] = "heading given rudder, white σψ + rudder-noise random walk"
    else:
        settings["crb_form"] = ("heading given a noise-free rudder (the command through the gear), "
                                       "white σψ" + (" + fitted-T_m term" if input_term is not None else ""))
    return Intervals(settings=settings, warnings=tuple(warnings), stderr=stderr, ci95=ci95, covariance=cov), cov


def theta_intervals(model, theta, cov_theta) -> Intervals:
    """stderr, ci95 and warnings of ``model`` from a covariance of its θ (Eq. 29), by the delta method."""
    from workbench.identification.regression.form import params_from_theta

    theta = np.asarray(theta, dtype=float)
    J = np.empty((4, 4))
    for j in range(4):
        step = 1e-6 * max(abs(theta[j]), 1e-300)
        tp, tm = theta.copy(), theta.copy()
        tp[j] += step
        tm[j] -= step
        J[:, j] = (np.array(params_from_theta(tp)) - np.array(params_from_theta(tm))) / (2 * step)
    cov = J @ np.asarray(cov_theta) @ J.T
    values = model.params()
    stderr, ci95 = intervals(values, cov)
    return Intervals(warnings=tuple(identifiability_warnings(values, ci95)), stderr=stderr, ci95=ci95,
                     covariance=cov)


def crb_closed_loop(params, t, psi_set, sigma_heading, sigma_rudder, train_fraction=0.6) -> dict:
    """Cramér–Rao std of K, T1, T2, T3: ψ and δ of the closed loop driven by ``psi_set``, noise outside the loop.

    Steering gear T_m and autopilot gain are taken as known; the training
    part (first ``train_fraction`` of the samples) is the experiment.
    """
    from workbench.data.records import split_index
    from workbench.simulation.run import simulate_exact

    t = np.asarray(t, dtype=float)
    n = split_index(t.size, train_fraction)
    t, psi_set = t[:n], np.asarray(psi_set, dtype=float)[:n]
    S_psi, S_delta = [], []
    for name in NAMES:
        v = getattr(params, name)
        step = 1e-5 * abs(v)
        up = simulate_exact(params.with_(**{name: v + step}), t, psi_set)
        dn = simulate_exact(params.with_(**{name: v - step}), t, psi_set)
        S_psi.append((up.psi - dn.psi) / (2 * step))
        S_delta.append((up.delta - dn.delta) / (2 * step))
    S_psi, S_delta = np.array(S_psi).T, np.array(S_delta).T
    F = np.zeros((4, 4))
    if sigma_heading > 0:
        F += S_psi.T @ S_psi / sigma_heading ** 2
    if sigma_rudder > 0:
        F += S_delta.T @ S_delta / sigma_rudder ** 2
    if not F.any():
        return {k: 0.0 for k in NAMES}
    cov = np.linalg.pinv(F)
    return {k: float(np.sqrt(max(cov[i, i], 0.0))) for i, k in enumerate(NAMES)}


def block_length(e: np.ndarray, max_fraction: float = 0.1) -> int:
    """Batch length for a HAC covariance: twice the lag where the residual's autocorrelation
    first falls below 0.1 (at least 1, at most ``max_fraction`` of the samples)."""
    e = np.asarray(e, dtype=float) - np.mean(e)
    n = e.size
    den = float(e @ e)
    if n < 20 or den == 0.0:
        return 1
    # any length ≥ 2n − 1 gives the linear (not circular) autocorrelation; one of factors 2, 3, 5
    # only is computed 20–40× faster than 2n when n has a large prime factor
    size = next_fast_len(2 * n - 1, real=True)
    spec = np.fft.rfft(e, size)
    acf = np.fft.irfft(spec * np.conj(spec), size)[:n] / den
    below = np.flatnonzero(acf < 0.1)
    lag = int(below[0]) if below.size else n
    return int(np.clip(2 * lag, 1, max(1, int(max_fraction * n))))


def sandwich_covariance(J: np.ndarray, e: np.ndarray, block: int) -> np.ndarray:
    """HAC (batch-means) sandwich (JᵀJ)⁻¹·S·(JᵀJ)⁻¹, S = Σ_b (J_bᵀe_b)(J_bᵀe_b)ᵀ over blocks of ``block`` rows.

    Valid when the residual is coloured (a model that does not explain the
    data); with ``block`` = 1 it is White's heteroscedasticity-robust form.
    """
    n, d = J.shape
    norm = np.linalg.norm(J, axis=0)
    norm[norm == 0] = 1.0
    A = J / norm
    lam, V = np.linalg.eigh(A.T @ A)
    lam = np.maximum(lam, max(lam[-1], 1e-300) * 1e-15)
    inv = (V / lam) @ V.T
    m = n // block
    g = (A[: m * block] * e[: m * block, None]).reshape(m, block, d).sum(axis=0 if m == 0 else 1)
    S = g.T @ g * (n / max(m * block, 1))
    return (inv @ S @ inv) / np.outer(norm, norm)


def least_squares_covariance(J: np.ndarray, e: np.ndarray, n_params: int | None = None):
    """(covariance, form, Ljung–Box p) of a least-squares fit with Jacobian J and residual e.

    Gauss–Newton s²·(JᵀJ)⁻¹ when the residual is white (Ljung–Box p ≥ 0.01);
    else the larger of that and the HAC sandwich (:func:`sandwich_covariance`),
    so a model that does not explain the data gets wider, not tighter, intervals.
    """
    J = np.asarray(J, dtype=float)
    e = np.asarray(e, dtype=float)
    dof = max(e.size - (n_params or J.shape[1]), 1)
    s2 = float(e @ e) / dof
    norm = np.linalg.norm(J, axis=0)
    norm[norm == 0] = 1.0
    lam, V = np.linalg.eigh((J / norm).T @ (J / norm))
    lam = np.maximum(lam, max(lam[-1], 1e-300) * 1e-15)
    cov = s2 * ((V / lam) @ V.T) / np.outer(norm, norm)
    _, p = ljung_box(e[:: max(1, e.size // 5000)])
    if p >= 0.01:
        return cov, "Gauss–Newton (white residuals)", p
    block = block_length(e)
    hac = sandwich_covariance(J, e, block)
    grow = np.sqrt(np.maximum(np.diag(hac), np.diag(cov)) / np.maximum(np.diag(cov), 1e-300))
    return cov * np.outer(grow, grow), f"HAC sandwich, blocks of {block} samples (residuals not white)", p


def ratio_interval(num: float, den: float, cov2: np.ndarray) -> tuple[float, list]:
    """(stderr, 95 % interval) of num/den by the delta method from the 2×2 covariance of (num, den)."""
    grad = np.array([1.0 / den, -num / den ** 2])
    s = float(np.sqrt(max(grad @ cov2 @ grad, 0.0)))
    v = num / den
    return s, [v - Z95 * s, v + Z95 * s]
