"""Variable projection for the rudder-driven heading of Eq. 1 (the core of ``output-error``).

For fixed T1, T2 the heading of Eq. 1 with a rudder offset is linear in
(K, K·T3, K·δ0, ψ0, e1, e2) (partial fractions, :mod:`workbench.identification.models.response`)::

    ψ(t) = K·[I − (T1²·m1 − T2²·m2)/(T1 − T2)] + K·T3·(T1·m1 − T2·m2)/(T1 − T2)
           + K·δ0·t + ψ0 + e1·exp(−t/T1) + e2·exp(−t/T2)

so :class:`HeadingProblem` solves those six by least squares at every trial
(T1, T2) and returns the residual after the first-order noise filter
(1 − q⁻¹)/(1 − c·q⁻¹) of the prediction-error form (:mod:`workbench.identification.heading.output_error`).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import cho_factor, cho_solve
from scipy.linalg.lapack import dpotrf as _potrf, dpotrs as _potrs
from scipy.signal import lfilter
from scipy.special import expit

from workbench.identification.models.response import GAP_FLOOR, integral, separated, whiten

#: Smallest relative gap (T1 − T2)/T2 the search starts from (partial fractions need T1 ≠ T2).
MIN_GAP = 1e-3


class HeadingProblem:
    """Variable-projection residual over u = [log T2, log(T1 − T2), logit c] (unconstrained).

    The whitening filter and the rudder lags are linear, time-invariant and
    start from rest, so they commute: the whitened rudder, its whitened
    integral and the whitened ramp and constant are computed once per c, and
    a trial (T1, T2) costs two lags and two decays (four ``lfilter`` calls).
    """

    def __init__(self, psi, delta, h, noise_model: bool, cap: float = np.inf, state=None):
        self.cap = cap
        self.state = state  # (ψ0, r0, r'0) read from the data, or None: the initial state is fitted
        self.psi = psi
        self.delta = delta
        self.h = h
        self.noise_model = noise_model
        self.t = h * np.arange(psi.size)
        self._per_c = {}

    @staticmethod
    def unpack(u, cap: float = np.inf):
        # a non-finite trial (a wild Levenberg–Marquardt step) maps to the range's edge, not NaN
        u = np.asarray(u, dtype=float)
        if not np.isfinite(u).all():
            u = np.nan_to_num(u, nan=0.0, posinf=30.0, neginf=-30.0)
        T2 = float(np.exp(min(max(u[0], -30.0), 30.0)))
        gap = float(np.exp(min(max(u[1], -30.0), 30.0)))
        if np.isfinite(cap):
            gap = -cap * float(np.expm1(-gap / cap))  # ≈ gap below the cap, never above it
        T1 = T2 + max(gap, GAP_FLOOR * T2)  # partial fractions need T1 ≠ T2
        c = float(expit(u[2])) if len(u) > 2 else 1.0  # logistic without overflow for any u
        return T1, T2, c

    @staticmethod
    def pack(T1, T2, c=1.0, cap: float = np.inf):
        T1 = max(T1, T2 * (1 + MIN_GAP))
        c = min(max(c, 1e-9), 1.0 - 1e-12)
        gap = T1 - T2
        if np.isfinite(cap):
            gap = -cap * np.log1p(-min(gap / cap, 1.0 - 1e-9))
        return np.array([np.log(T2), np.log(gap), np.log(c / (1.0 - c))])

    def _whitened_inputs(self, c):
        if c not in self._per_c:
            d = self.delta
            self._per_c = {c: (whiten(self.psi, c), whiten(d - d[0], c), whiten(integral(d, self.h), c),
                               whiten(self.t, c), whiten(np.ones_like(self.t), c))}
        return self._per_c[c]

    def whitened_columns(self, T1, T2, c):
        """whiten(heading_columns(δ, h, T1, T2), c), as an (n, 6) Fortran-ordered array."""
        T1, T2 = separated(T1, T2)
        _, wd, wI, wt, w1 = self._whitened_inputs(c)
        h = self.h
        m = []
        for T in (T1, T2):
            a = np.exp(-h / T)
            beta = 1.0 - T * (1.0 - a) / h
            m.append(lfilter([beta, 1.0 - a - beta], [1.0, -a], wd))
        gap = T1 - T2
        cw = np.empty((self.psi.size, 6), order="F")
        cw[:, 0] = wI - (T1 * T1 * m[0] - T2 * T2 * m[1]) / gap
        cw[:, 1] = (T1 * m[0] - T2 * m[1]) / gap
        cw[:, 2] = wt
        cw[:, 3] = w1
        cw[:, 4] = whiten(np.exp(-self.t / T1), c)
        cw[:, 5] = whiten(np.exp(-self.t / T2), c)
        return cw

    def solve(self, T1, T2, c):
        """(β, whitened residual) at fixed T1, T2, c: linear least squares."""
        yw = self._whitened_inputs(c)[0]
        cw = self.whitened_columns(T1, T2, c)
        if self.state is not None:
            return self._solve_with_state(T1, T2, yw, cw)
        return lstsq_normal(cw, yw)

    def _solve_with_state(self, T1, T2, yw, cw):
        """β with ψ(0), r(0), r'(0) fixed at the measured state: three linear constraints on β.

        ψ(0) = β3 + e1 + e2, r(0) = δ(0)·K + K·δ0 − e1/T1 − e2/T2, r'(0) = e1/T1² + e2/T2², so
        (e1, e2) = e_p − m·(δ(0)·K + K·δ0) with M·e_p = (r0, r'0), M·m = (1, 0); only K, K·T3 and
        K·δ0 remain free, and no free decay can absorb a ramp or a parabola.
        """
        T1, T2 = separated(T1, T2)
        psi0, r0, r_dot0 = self.state
        M = np.array([[-1.0 / T1, -1.0 / T2], [1.0 / T1 ** 2, 1.0 / T2 ** 2]])
        e_p = np.linalg.solve(M, [r0, r_dot0])
        m = np.linalg.solve(M, [1.0, 0.0])
        d0 = float(self.delta[0])
        D1, D2 = cw[:, 4] - cw[:, 3], cw[:, 5] - cw[:, 3]
        F = D1 * m[0] + D2 * m[1]
        A = np.column_stack([cw[:, 0] - d0 * F, cw[:, 1], cw[:, 2] - F])
        y = yw - cw[:, 3] * psi0 - D1 * e_p[0] - D2 * e_p[1]
        z, resid = lstsq_normal(A, y)
        e = e_p - m * (d0 * z[0] + z[2])
        beta = np.array([z[0], z[1], z[2], psi0 - e[0] - e[1], e[0], e[1]])
        return beta, resid

    def residual(self, u):
        T1, T2, c = self.unpack(u, self.cap)
        return self.solve(T1, T2, c)[1]


def lstsq_normal(A, y, keep=None):
    """(β, y − A·β): least squares over the columns ``keep`` of A (all by default; β is 0 elsewhere).

    The normal equations of the columns scaled to unit norm, with one step of iterative
    refinement (as :func:`lstsq_refined`); the scaling is applied to the small Gram matrix,
    not to A, so each call reads A five times and writes nothing of its size. Falls back to
    an SVD solve of the scaled columns if their Gram matrix is singular.
    """
    G = A.T @ A
    b = A.T @ y
    idx = slice(None) if keep is None else np.asarray(keep)
    Gk = G if keep is None else G[np.ix_(idx, idx)]
    scale = np.sqrt(np.diag(Gk))
    scale[~(scale > 0)] = 1.0
    beta = np.zeros(A.shape[1])
    # LAPACK's Cholesky factor and solve (what cho_factor and cho_solve call), without their
    # argument checks: a search calls this some three hundred times
    factor, info = _potrf(Gk / (scale[:, None] * scale[None, :]), lower=False, clean=False)
    if info != 0:
        beta[idx] = np.linalg.lstsq(A[:, idx] / scale, y, rcond=1e-13)[0] / scale
        return beta, y - A @ beta
    z = _potrs(factor, b[idx] / scale, lower=False)[0]
    beta[idx] = z / scale
    r = y - A @ beta
    z = z + _potrs(factor, (A.T @ r)[idx] / scale, lower=False)[0]
    beta[idx] = z / scale
    return beta, y - A @ beta


def lstsq_refined(A, y):
    """Least squares by the normal equations with one step of iterative refinement.

    A's columns are normalised; the refinement step recovers the accuracy of
    an orthogonal solve on these well-scaled six-column problems at a fifth
    of the cost. Falls back to an SVD solve if the Gram matrix is singular.
    """
    G = A.T @ A
    try:
        factor = cho_factor(G, check_finite=False)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(A, y, rcond=1e-13)[0]
    beta = cho_solve(factor, A.T @ y, check_finite=False)
    r = y - A @ beta
    return beta + cho_solve(factor, A.T @ r, check_finite=False)
