"""Second-order Norrbin fit: ``T1·T2·r'' + (T1 + T2)·r' + r + n3·r³ = K·(δ + δ0 + T3·δ')``.

The simulator's own Eq. 1 with the cubic manoeuvring term H(r) = r + n3·r³.
Moved to the right-hand side, the cubic is one more input of the linear
plant, ``−n3·r³`` through 1/(s·(1 + T1·s)·(1 + T2·s)) (the heading of
Eq. 1 with K = 1, T3 = 0 driven by −r³), so for a given yaw-rate history r̂
the heading is linear in (K, K·T3, K·δ0, ψ0, e1, e2, n3) for fixed T1, T2 —
the variable projection of :mod:`~workbench.identification.heading.varpro`
with one column more. The fit alternates: r̂ from the current model's free
run (:func:`~workbench.identification.models.structures.nonlinear_second_heading`, RK4),
then T1, T2 by Levenberg–Marquardt with the seven linear parameters
projected out, until n3 and the time constants settle (a fixed point where r̂
is the model's own yaw rate: the output-error estimate of the nonlinear
model). It starts from the linear second-order fit (n3 = 0), whose noise
pole c it keeps.

Intervals: Gauss–Newton (or the HAC sandwich when the innovations are not
white) of the whitened heading with respect to K, T1, T2, T3, δ0, n3 and the
initial state, r̂ held; the linearisation at r = 0 is Eq. 1 with the same
K, T1, T2, T3, reported with those intervals.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.optimize import least_squares

from workbench.errors import NotIdentifiableError
from workbench.identification.heading.varpro import lstsq_refined
from workbench.identification.models.response import heading_columns, hold_corrected, whiten
from workbench.identification.models.structures import NonlinearSecondOrderModel
from workbench.identification.quality.uncertainty import (Z95, identifiability_warnings, intervals, least_squares_covariance,
                                                          ratio_interval)

#: Alternations of r̂ and the fit at most, and the relative change of n3·r_scale² that ends them.
ITERATIONS, TOLERANCE = 6, 1e-6


def _columns(delta_held, cubic_held, h, T1, T2):
    cols = heading_columns(delta_held, h, T1, T2)
    cubic = heading_columns(cubic_held, h, T1, T2)
    return np.column_stack([cols, -cubic[:, 0] + 0.0])  # −r̂³ through 1/(s(1+T1 s)(1+T2 s)), from rest


def _solve(psi_w, delta_held, cubic_held, h, T1, T2, c):
    A = whiten(_columns(delta_held, cubic_held, h, T1, T2), c)
    # Not varpro.lstsq_normal, its twin: the same solve rounds differently (it scales the Gram
    # matrix, not A), and on a measured zigzag where only K/T1 is determined that moved the
    # search to another point of its flat valley (kvlcc2_marin_zz-10: K 12.3 → 16.7 1/s).
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    beta = lstsq_refined(A / scale, psi_w) / scale
    return beta, psi_w - A @ beta


def _model(beta, T1, T2):
    K = float(beta[0])
    return NonlinearSecondOrderModel(K=K, T1=T1, T2=T2, T3=float(beta[1] / K), n3=float(beta[6]),
                                     rudder_offset=float(beta[2] / K))


def fit_nonlinear_second(D, linear):
    """(model, covariance of K, T1, T2, T3, δ0, n3, whitened residual, covariance form, ψ-state) from ``linear``."""
    n, h = D.n_train, D.h
    psi = D.psi[:n]
    t = D.t[:n]
    delta_held = hold_corrected(D.delta[:n])
    c = float(linear.settings.get("noise_pole_c", 1.0))
    psi_w = whiten(psi, c)
    T1, T2 = linear.T1, linear.T2
    if not (T1 > 0 and T2 > 0):
        raise NotIdentifiableError("the second-order Norrbin fit needs a stable linear second-order start "
                                   f"(T1 = {T1:.4g} s, T2 = {T2:.4g} s)")
    r_hat = np.gradient(linear.overlay.heading_predicted[:n], h)
    r_scale = max(float(np.std(r_hat)), 1e-9)
    n3_prev = 0.0
    model = beta = None
    for _ in range(ITERATIONS):
        cubic_held = hold_corrected(r_hat ** 3)
        fun = lambda u: _solve(psi_w, delta_held, cubic_held, h, *np.exp(u), c)[1]  # noqa: E731
        sol = least_squares(fun, np.log([T1, T2]), method="lm", diff_step=1e-7, xtol=1e-10, ftol=1e-10,
                            max_nfev=40)
        T1, T2 = (float(v) for v in np.exp(sol.x))
        if T1 < T2:
            T1, T2 = T2, T1
        beta, _ = _solve(psi_w, delta_held, cubic_held, h, T1, T2, c)
        if beta[0] == 0 or not np.all(np.isfinite(beta)):
            raise NotIdentifiableError("the second-order Norrbin fit found no rudder effect")
        model = _model(beta, T1, T2)
        psi0 = float(beta[3] + beta[4] + beta[5])
        r0 = float(-beta[4] / T1 - beta[5] / T2 + beta[0] * (D.delta[0] + model.rudder_offset)
                   - model.n3 * r_hat[0] ** 3)
        r_dot0 = float(beta[4] / T1 ** 2 + beta[5] / T2 ** 2)
        run = model.heading(t, D.delta[:n], psi0, r0, r_dot0)
        if not np.all(np.isfinite(run)):
            raise NotIdentifiableError("the second-order Norrbin model diverges on this log")
        r_hat = np.gradient(run, h)
        change = abs(model.n3 - n3_prev) * r_scale ** 2
        n3_prev = model.n3
        if change < TOLERANCE:
            break
    cubic_held = hold_corrected(r_hat ** 3)
    beta, resid = _solve(psi_w, delta_held, cubic_held, h, T1, T2, c)
    model = _model(beta, T1, T2)

    def predict(p):
        K, T1_, T2_, T3, d0, n3 = p[:6]
        cols = _columns(delta_held, cubic_held, h, T1_, T2_)
        b = np.array([K, K * T3, K * d0, p[6], p[7], p[8], n3])
        return whiten(cols @ b, c)

    p0 = np.array([model.K, T1, T2, model.T3, model.rudder_offset, model.n3, beta[3], beta[4], beta[5]])
    J = np.empty((n, p0.size))
    for j in range(p0.size):
        step = 1e-6 * max(abs(p0[j]), 1e-6 if j != 5 else 1e-3 / r_scale ** 2)
        up, dn = p0.copy(), p0.copy()
        up[j] += step
        dn[j] -= step
        J[:, j] = (predict(up) - predict(dn)) / (2 * step)
    cov, form, _ = least_squares_covariance(J, resid)
    return model, cov[:6, :6], resid, form


def fit(D, options, first, linear):
    """The ``nonlinear-second-order`` structure's result on prepared data, from the linear second-order fit."""
    from workbench.identification.assembly import finish
    from workbench.identification.quality.validation import validate
    from workbench.identification.result import Estimate, Findings, Intervals

    started = time.perf_counter()
    model, cov, resid, form = fit_nonlinear_second(D, linear)
    values = model.params()
    stderr, ci = intervals(values, cov[:4, :4])
    s_n3 = float(np.sqrt(max(cov[5, 5], 0.0)))
    stderr["n3"], ci["n3"] = s_n3, [model.n3 - Z95 * s_n3, model.n3 + Z95 * s_n3]
    stderr["K/T1"], ci["K/T1"] = ratio_interval(model.K, model.T1, cov[:2, :2])
    s_d0 = float(np.sqrt(max(cov[4, 4], 0.0)))
    stderr["delta0"] = s_d0
    spread = Intervals(warnings=tuple(D.warnings) + tuple(identifiability_warnings(values, ci)), stderr=stderr,
                       ci95=ci, covariance=cov[:4, :4])
    used = Findings(settings={**D.settings, "covariance": form, "n3_s2": model.n3,
                              "noise_pole_c": float(linear.settings.get("noise_pole_c", 1.0)),
                              "linearisation": "Eq. 1 at r = 0: the same K, T1, T2, T3"})
    checked = validate(model, D.t, D.psi, D.delta, D.n_train, residual=resid, sigma_heading=D.sigma_heading,
                       window=D.window)
    return finish(Estimate("nonlinear-second-order", model, rudder_offset=model.rudder_offset), spread, used,
                  checked, runtime_s=time.perf_counter() - started)
