"""Nonlinear first-order Nomoto fit (Norrbin): ``T·r' + n1·r + n3·r³ = K·(δ + δ0)``.

Fitted as ``r' = g·(δ + δ0) − a1·r − a3·r³`` (g = K/T, a1 = n1/T, a3 = n3/T ≥ 0),
regular through a1 = 0 and allowing a directionally unstable ship (a1 < 0,
n1 = −1, stabilised at large rates by the cubic). The heading is simulated
by RK4 (:func:`~workbench.identification.models.structures.nonlinear_rate`) from the
initial state read from the first seconds; the parameters are found by
bounded trust-region least squares from the first-order fit (a3 = 0), on at
most ``FIT_SAMPLES`` samples of the training part (every q-th sample, the
RK4 step then q·Δt, sub-stepped for the model's fastest time constant).
Intervals as for the first-order fit (Gauss–Newton or HAC sandwich); the covariance of the
linearisation (K, T1, T2, T3) follows from the same one by the delta method.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import least_squares

from workbench.errors import NotIdentifiableError
from workbench.identification.models.structures import NonlinearModel
from workbench.identification.quality.uncertainty import Z95, least_squares_covariance

#: Largest number of samples the nonlinear fit simulates per evaluation.
FIT_SAMPLES = 600


def fit_nonlinear(D, first):
    """(NonlinearModel, cov of (g, a1, a3, g·δ0), covariance form, Ljung–Box p, residual)."""
    n = D.n_train
    q = max(1, -(-n // FIT_SAMPLES))
    psi = D.psi[:n:q]
    delta = D.delta[:n:q]
    t = D.t[:n:q]
    psi0 = D.state0[0]
    # typical yaw rate, rad/s, of the first-order fit's (noise-free) heading: the measured heading's
    # differences are dominated by sensor noise at high rates and would set far too many RK4 substeps
    fitted = D.psi[:n] - first.residual if first.residual.size == n else D.psi[:n]
    r_scale = max(float(np.std(np.diff(fitted))) / D.h, 1e-6)
    g0, a0 = first.model.K_over_T, first.model.inv_T
    c0 = g0 * first.model.rudder_offset
    # a3 in units of 1/(s·r_scale²) so the four parameters are of similar size to the optimiser
    x_scale = np.array([abs(g0) or 1e-6, max(abs(a0), 1.0 / (D.h * n)), max(abs(a0), 1.0 / (D.h * n)) / r_scale ** 2,
                        max(abs(c0), 1e-3 * abs(g0) or 1e-9), r_scale])

    def model_of(x):
        g, a1, a3, c = x[:4]
        return NonlinearModel(g, a1, a3, c / g if g != 0 else 0.0)

    def resid(x):
        # x[4]: the initial yaw rate, fitted (see first_order._solve); ψ0 is the measured one
        return model_of(x).heading(t, delta, psi0, x[4], r_max=3.0 * r_scale) - psi

    lower = np.array([-np.inf, -np.inf, 0.0, -np.inf, -np.inf])
    # two starts, the first-order fit and the equation-error regression: they often lie in different
    # basins (a stable linear fit vs a directionally unstable ship with a strong cubic)
    sol = None
    for x0 in (np.array([g0, a0, 0.0, c0]), _regression_start(D)):
        if x0 is None:
            continue
        x0 = np.append(x0, first.state0[1])
        trial = least_squares(resid, x0, bounds=(lower, np.inf), method="trf", x_scale=x_scale,
                              diff_step=1e-6, max_nfev=30, xtol=1e-8, ftol=1e-8)
        if sol is None or trial.cost < sol.cost:
            sol = trial
    if not np.all(np.isfinite(sol.x)) or sol.x[0] == 0.0:
        raise NotIdentifiableError("the nonlinear Nomoto fit did not converge to a finite model")
    cov, form, p = least_squares_covariance(sol.jac, sol.fun)
    cov = cov[:4, :4]
    return model_of(sol.x), cov, form, p, sol.fun


def _regression_start(D):
    """(g, a1, a3 ≥ 0, c) from the equation error r' = g·δ + c − a1·r − a3·r³ on smoothed derivatives.

    Savitzky–Golay derivatives of the heading over the initial-state window;
    the regression finds the sign of a1 (a directionally unstable ship) that a
    start from the first-order fit would have to cross a ridge to reach.
    """
    from scipy.signal import savgol_filter

    n = D.n_train
    w = min(D.window | 1, (n // 2) * 2 - 1)
    if w < 5:
        return None
    r = savgol_filter(D.psi[:n], w, 3, deriv=1, delta=D.h)
    r_dot = savgol_filter(D.psi[:n], w, 3, deriv=2, delta=D.h)
    keep = slice(w, n - w)
    A = np.column_stack([D.delta[:n], np.ones(n), -r, -r ** 3])[keep]
    if A.shape[0] < 10:
        return None
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    coef = np.linalg.lstsq(A / scale, r_dot[keep], rcond=None)[0] / scale
    g, c, a1, a3 = coef
    if not np.all(np.isfinite(coef)) or g == 0:
        return None
    return np.array([g, a1, max(a3, 0.0), c])


def nonlinear_intervals(model: NonlinearModel, cov: np.ndarray, duration: float):
    """(stderr, ci95, determined, warnings) for K/T, n1/T, n3/T and, where determined, K, T, n3."""
    s = np.sqrt(np.maximum(np.diag(cov), 0.0))
    g, a1, a3 = model.K_over_T, model.n1_over_T, model.n3_over_T
    stderr = {"K/T1": float(s[0]), "n1/T": float(s[1]), "n3/T": float(s[2])}
    ci = {k: [v - Z95 * e, v + Z95 * e] for k, v, e in (("K/T1", g, s[0]), ("n1/T", a1, s[1]), ("n3/T", a3, s[2]))}
    warnings = []
    if ci["n1/T"][0] <= 0.0 <= ci["n1/T"][1] or (a1 > 0 and 1.0 / a1 > duration):
        warnings.append(
            f"the linear damping n1/T = {a1:.3g} 1/s (95 % [{ci['n1/T'][0]:.3g}, {ci['n1/T'][1]:.3g}]) is "
            f"not distinguishable from 0 in {duration:.0f} s of data: only K/T = {g:.4g} 1/s² "
            f"(95 % [{ci['K/T1'][0]:.4g}, {ci['K/T1'][1]:.4g}]) and n3/T are determined")
        return stderr, ci, ("K/T1", "n3/T"), warnings
    A = abs(a1)
    grad_K = np.array([1.0 / A, -np.sign(a1) * g / A ** 2, 0.0])
    s_K = float(np.sqrt(max(grad_K @ cov[:3, :3] @ grad_K, 0.0)))
    s_T = float(s[1] / A ** 2)
    K, T = model.n1 * model.K, model.n1 * model.T
    stderr.update(K=s_K, T1=s_T, T=s_T)
    ci.update(K=[K - Z95 * s_K, K + Z95 * s_K], T1=[T - Z95 * s_T, T + Z95 * s_T], T=[T - Z95 * s_T, T + Z95 * s_T])
    if model.directionally_unstable:
        warnings.append(f"the ship is directionally unstable in these data (n1 = −1, |T| = {model.T:.4g} s): "
                        f"its straight course is unstable, the cubic term n3 = {model.n3:.3g} s² limits the turn")
    return stderr, ci, ("K/T1", "K", "T1", "n3/T"), warnings


def nonlinear_covariance(model: NonlinearModel, cov: np.ndarray, determined) -> np.ndarray | None:
    """4×4 covariance of the linearisation (K, T1, T2, T3) = (g/a1, 1/a1, 0, 0) from that of (g, a1) by
    the delta method (the gradients of :func:`nonlinear_intervals`); None where n1/T is not determined."""
    if "K" not in determined:
        return None
    g, a1 = model.K_over_T, model.n1_over_T
    J = np.array([[1.0 / a1, -g / a1 ** 2], [0.0, -1.0 / a1 ** 2]])
    out = np.zeros((4, 4))
    out[:2, :2] = J @ np.asarray(cov, dtype=float)[:2, :2] @ J.T
    return out


def fit(D, options, first):
    """The ``nonlinear`` (Norrbin) structure's result on prepared log data."""
    from workbench.identification.assembly import finish
    from workbench.identification.result import Estimate, Findings, Intervals
    from workbench.identification.quality.validation import validate

    started = time.perf_counter()
    model, cov, form, p, e = fit_nonlinear(D, first)
    stderr, ci, determined, warnings = nonlinear_intervals(model, cov, D.h * D.n_train)
    spread = Intervals(warnings=tuple(D.warnings) + tuple(warnings), stderr=stderr, ci95=ci, determined=determined,
                       covariance=nonlinear_covariance(model, cov, determined))
    used = Findings(settings={**D.settings, "covariance": form, "n1": model.n1, "n3_s2": model.n3})
    checked = validate(model, D.t, D.psi, D.delta, D.n_train, residual=e, sigma_heading=D.sigma_heading,
                       window=D.window, determined=determined)
    return finish(Estimate("nonlinear", model, rudder_offset=model.rudder_offset), spread, used, checked,
                  runtime_s=time.perf_counter() - started)
