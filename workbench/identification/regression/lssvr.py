"""LS-SVR and robust weighted LS-SVR with a linear kernel (article Eq. 21–28, 30).

The weighted LS-SVR of Eq. 23::

    min ½‖W‖² + (C/2)·Σ w_i e_i²   s.t.  y_i = W·x_i + b + e_i

is, with the linear kernel the article uses (Eq. 29–30), exactly a weighted
ridge regression with an unpenalised intercept. Its dual KKT system (Eq. 25)
is (n+1)×(n+1) — 259 GB for the cargo run's 180 000 training samples — while
the primal normal equations are (d+1)×(d+1): both give the same W = Σ α_i x_i
(Eq. 30) and e_i = α_i/(C·w_i). :func:`dual_kkt_solve` is kept for small n
to show that equality; the estimators solve the primal.

Scaling. ½‖W‖² is not scale-free (the cargo ship's ψ''' is ~1e-6 rad/s³),
so by default (``scale=True``) each regressor column and y are centred and
divided by their standard deviation before the solve, and W, b are mapped
back to the original units. C then weighs the standardised problem; C → ∞
is ordinary (weighted) least squares in any units. ``scale=False`` solves
Eq. 23 on the raw data.

RW-LSSVR (Eq. 21–22, 26–27):

1. Outliers, robust 3σ rule (Eq. 21–22): d_med = median(d),
   S_MAD = 1.4826·median|d − d_med|, drop |d − d_med| > 3·S_MAD. The article
   does not say which series d is; here d are the residuals of a first
   unweighted LS-SVR fit at the same C (the standard reading: a sample is an
   outlier when the model cannot explain it, not when its value is large).
2. Adaptive weights (Eq. 26–27): w_i = 2/(1 + exp(|e_i|/T')), where
   T' = mean(t1, t2), t1 and t2 the medians of the 2nd and 3rd quarters of
   the ascending sorted |e| (Eq. 27's e'_{n/4+1..n/2} and e'_{n/2+1..3n/4}).
   The article prints e_i without bars, but with signed errors T' would be
   ≈ 0 and weights of negative errors would exceed 1; Eq. 26's statement
   "the bigger the error, the smaller the weight" needs |e|.
3. Weights and fit are iterated to a fixed point, stopping when the relative
   change of W is ≤ ``tol`` (as LS-SVMlab's ``robustlssvm`` stops on ‖Δα‖).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from workbench.errors import NotIdentifiableError

#: Consistency constant of the MAD for Gaussian data (Eq. 21).
MAD_TO_SIGMA = 1.4826


@dataclass(frozen=True)
class Standardised:
    """Centred ``Z = [X − mu_x, y − mu_y]`` and the column scales ``s``.

    The scaling is applied to the d×d moment matrices, never to a copy of
    the data: the standardised problem is the one on ``Z / s``. The data are
    held column by column (``Zt``, (d+1) × n, each column contiguous; ``Z`` is
    its transposed view): the weighted moments and residuals of every
    reweighting pass then stream along rows, about twice as fast as across them.
    """

    Zt: np.ndarray
    mu: np.ndarray
    s: np.ndarray
    _last_moments: list = field(default_factory=lambda: [None], repr=False, compare=False)

    @property
    def Z(self) -> np.ndarray:
        """The centred data as (n, d+1) (a view of ``Zt``)."""
        return self.Zt.T

    @classmethod
    def of(cls, X, y, scale: bool = True) -> "Standardised":
        X = np.asarray(X, dtype=float)
        y = np.asarray(y, dtype=float).ravel()
        if X.ndim != 2 or X.shape[0] != y.size:
            raise ValueError(f"X must be (n, d) with n = len(y) = {y.size}, got {X.shape}")
        if y.size < X.shape[1] + 2:
            raise NotIdentifiableError(
                f"{y.size} samples cannot determine {X.shape[1]} coefficients and an intercept")
        if not (np.isfinite(X).all() and np.isfinite(y).all()):
            raise NotIdentifiableError("regressors or target contain NaN or infinite values")
        n, d = X.shape
        Zt = np.empty((d + 1, n))
        Zt[:d] = X.T
        Zt[d] = y
        mu = row_sums(Zt) / n
        Zt -= mu[:, None]
        if scale:
            s = np.sqrt(np.einsum("ji,ji->j", Zt, Zt) / n)
            s[s == 0] = 1.0  # a constant column stays zero; the excitation check reports it
        else:
            s = np.ones(d + 1)
        return cls(Zt, mu, s)

    def solve(self, C: float, w: np.ndarray | None = None):
        """Weighted ridge of Eq. 23 on the standardised data.

        One pass forms ``Zᵀ·diag(w)·Z`` and the weighted sums; the d×d system
        ``(Sxx + I/C)·W = Sxy`` of the weighted-centred, scaled moments gives W;
        b follows from the weighted means (the intercept is unpenalised).

        Returns
        -------
        W_std, b_std : solution of the standardised problem
        e : residuals y_i − W·x_i − b in the original units
        """
        Zt, s = self.Zt, self.s
        d = Zt.shape[0] - 1
        if w is None:
            sw = float(Zt.shape[1])
        else:
            sw = float(w.sum())
            if sw <= 0:
                raise NotIdentifiableError("all sample weights are zero")
        G, sums = gram_rows(Zt, w)
        m = sums / sw
        Gs = (G - sw * np.outer(m, m)) / np.outer(s, s)
        ms = m / s
        W_std = _solve_spd(Gs[:d, :d] + np.eye(d) / C, Gs[:d, d])
        b_std = float(ms[d] - ms[:d] @ W_std)
        W_c = s[d] * W_std / s[:d]
        e = np.einsum("j,ji->i", np.append(-W_c, 1.0), Zt)
        e -= s[d] * b_std
        self._last_moments[:] = [Gs[:d, :d]]
        return W_std, b_std, e

    def condition_number(self) -> float:
        """Condition number of the regressors (unit-normalised, weighted as in the last solve)."""
        G = self._last_moments[0]
        diag = np.sqrt(np.clip(np.diag(G), 1e-300, None))
        lam = np.linalg.eigvalsh(G / np.outer(diag, diag))
        return float(np.sqrt(lam[-1] / lam[0])) if lam[0] > 0 else float("inf")

    def to_original(self, W_std: np.ndarray, b_std: float) -> tuple[np.ndarray, float]:
        """(W, b) in the original units from the standardised solution."""
        d = W_std.size
        W = self.s[d] * W_std / self.s[:d]
        b = self.mu[d] + self.s[d] * b_std - W @ self.mu[:d]
        return W, float(b)


# Tall-skinny products (n ~ 1e5 rows, 5 columns) are memory-bound. Multi-threaded BLAS
# matrix-vector calls slow down ~10x when the cores are busy (the app's server thread,
# a parallel test run), so sums and matrix-vector products use single-threaded einsum
# and the Gram matrix is accumulated over cache-sized blocks, which BLAS runs on one thread.

def column_sums(Z: np.ndarray, w: np.ndarray | None = None) -> np.ndarray:
    """Σ_i Z_ij (or Σ_i w_i·Z_ij)."""
    return np.einsum("ij->j", Z) if w is None else np.einsum("i,ij->j", w, Z)


def row_sums(Zt: np.ndarray) -> np.ndarray:
    """Σ_i Zt_ji: the column sums of data held as rows."""
    return np.einsum("ji->j", Zt)


def matvec(Z: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Z·v for a tall Z."""
    return np.einsum("ij,j->i", Z, v)


def gram(Z: np.ndarray, w: np.ndarray | None = None, block: int = 8192) -> np.ndarray:
    """Zᵀ·Z (or Zᵀ·diag(w)·Z), accumulated over row blocks."""
    G = np.zeros((Z.shape[1], Z.shape[1]))
    for i in range(0, Z.shape[0], block):
        z = Z[i:i + block]
        G += (z.T @ z) if w is None else (z * w[i:i + block, None]).T @ z
    return G


def gram_rows(Zt: np.ndarray, w: np.ndarray | None = None, block: int = 8192) -> tuple[np.ndarray, np.ndarray]:
    """(Zt·Ztᵀ, Zt's row sums), or with the weights w on every column of Zt (Zt·diag(w)·Ztᵀ, Zt·w),
    accumulated over blocks of columns: the weighted block, still in cache, gives both."""
    G = np.zeros((Zt.shape[0], Zt.shape[0]))
    sums = np.zeros(Zt.shape[0])
    for i in range(0, Zt.shape[1], block):
        z = Zt[:, i:i + block]
        zw = z if w is None else z * w[i:i + block]
        G += zw @ z.T
        sums += np.einsum("ji->j", zw)
    return G, sums


def _solve_spd(A, rhs):
    try:
        return np.linalg.solve(A, rhs)
    except np.linalg.LinAlgError:
        raise NotIdentifiableError(
            "the regressors are linearly dependent (singular normal equations): "
            "the data do not excite all four terms of Eq. 29"
        ) from None


def mad_inliers(d) -> np.ndarray:
    """Robust 3σ rule (Eq. 21–22): True where |d − d_med| ≤ 3·S_MAD.

    d_med = median(d), S_MAD = 1.4826·median|d − d_med| (Eq. 21).
    """
    d = np.asarray(d, dtype=float).ravel()
    median = _median if np.isfinite(d).all() else np.median
    # scipy.stats.median_abs_deviation's arithmetic, without its wrapper (the deviations formed once)
    dev = np.abs(d - median(d))
    s_mad = median(dev) / (1.0 / MAD_TO_SIGMA)  # 1.4826·median|d − d_med|
    return dev <= 3.0 * s_mad


def _median(a: np.ndarray) -> float:
    """``np.median`` of a finite 1-D array, equal to it, by one single-rank partition: numpy's own
    partitions at two ranks (and the last, for NaN), which is ten times slower on residuals."""
    m = a.size // 2
    p = np.partition(a, m)
    if a.size % 2:
        return float(p[m])
    return float((np.max(p[:m]) + p[m]) / 2.0)


def pseudo_median_scale(abs_e) -> float:
    """T' of Eq. 27: mean of the medians of the 2nd and 3rd quarters of sorted |e|.

    With 0-based indices of the ascending sorted |e| the quarters are
    ``[n//4, n//2)`` and ``[n//2, 3n//4)``. Uses ``np.partition`` (O(n))
    instead of a full sort.
    """
    a = np.array(abs_e, dtype=float).ravel()  # a copy: partitioned in place below
    n = a.size
    if n < 4:
        return float(np.median(a))
    blocks = [(n // 4, n // 2), (n // 2, (3 * n) // 4)]
    ranks = []
    for lo, hi in blocks:
        m = hi - lo
        ranks.append((lo + (m - 1) // 2, lo + m // 2))  # the block's middle one or two
    order = _order_statistics(a, sorted({r for pair in ranks for r in pair}))
    t1, t2 = (0.5 * (order[i] + order[j]) for i, j in ranks)
    return float(0.5 * (t1 + t2))


def _order_statistics(a: np.ndarray, ranks) -> dict:
    """``{k: sorted(a)[k]}`` by partitioning ever shorter prefixes (a is overwritten)."""
    out = {}
    hi = a.size
    for k in sorted(ranks, reverse=True):
        head = a[:hi]
        head.partition(k)
        out[k] = head[k]
        hi = k
    return out


def adaptive_weights(e, T: float | None = None) -> np.ndarray:
    """Eq. 26: w_i = 2/(1 + exp(|e_i|/T')), T' from Eq. 27 unless given.

    Returns all ones when T' = 0 (more than half the residuals exactly zero:
    an exact fit has nothing to reweight).
    """
    a = np.abs(np.asarray(e, dtype=float).ravel())
    T = pseudo_median_scale(a) if T is None else T
    if T <= 0:
        return np.ones_like(a)
    # 2/(1 + exp(min(|e|/T', 700))) in place: one array for a reweighting pass, not five
    a /= T
    np.minimum(a, 700.0, out=a)
    np.exp(a, out=a)
    a += 1.0
    return np.divide(2.0, a, out=a)


class LSSVR:
    """Linear-kernel LS-SVR (Eq. 23 with w_i = 1) solved in the primal.

    Parameters
    ----------
    C : regularisation constant of Eq. 23 (on the standardised problem when
        ``scale``; see the module docstring).
    scale : standardise X and y before the solve (default True).

    Attributes (after ``fit``)
    ----------
    coef_ : W (θ of Eq. 29 when X holds its regressors); intercept_ : b
    weights_ : w_i used in the last solve (0 for removed outliers)
    inliers_ : boolean mask of samples kept; n_iter_ : solves after the first
    condition_number_ : of the regressors as weighted in the last solve
    residuals_ : training residuals e_i = y_i − W·x_i − b (original units)
    """

    def __init__(self, C: float = 1e6, scale: bool = True):
        self.C = C
        self.scale = scale

    def _check_C(self):
        if not (np.isfinite(self.C) and self.C > 0):
            raise ValueError(f"C must be a positive finite number, got {self.C!r}")

    def fit(self, X, y, sample_weight=None) -> "LSSVR":
        self._check_C()
        std = Standardised.of(X, y, self.scale)
        w = None if sample_weight is None else np.asarray(sample_weight, dtype=float).ravel()
        W, b, e = std.solve(self.C, w)
        n = std.Zt.shape[1]
        self._finish(std, W, b, e, np.ones(n) if w is None else w, np.ones(n, bool), 0, True)
        return self

    def _finish(self, std, W, b, e, w, inliers, n_iter, converged):
        self.coef_, self.intercept_ = std.to_original(W, b)
        self.residuals_ = e
        self.weights_ = w
        self.inliers_ = inliers
        self.n_iter_ = n_iter
        self.converged_ = converged
        self.coef_std_ = W
        self.condition_number_ = std.condition_number()

    def predict(self, X) -> np.ndarray:
        return matvec(np.asarray(X, dtype=float), self.coef_) + self.intercept_


class RWLSSVR(LSSVR):
    """Robust weighted LS-SVR (Eq. 21–27): MAD outlier removal, adaptive weights.

    Parameters
    ----------
    C : as :class:`LSSVR`
    outlier_rule : apply the robust 3σ rule to the first fit's residuals
    max_iter : at most this many reweighted solves
    tol : stop when ‖W_k − W_{k−1}‖ ≤ tol·‖W_k‖ (standardised W)
    scale : as :class:`LSSVR`

    Attributes: those of :class:`LSSVR`, plus ``n_outliers_``.
    """

    def __init__(self, C: float = 1e6, outlier_rule: bool = True, max_iter: int = 30,
                 tol: float = 1e-4, scale: bool = True):
        super().__init__(C, scale)
        self.outlier_rule = outlier_rule
        self.max_iter = max_iter
        self.tol = tol

    def fit(self, X, y, sample_weight=None) -> "RWLSSVR":
        self._check_C()
        std = Standardised.of(X, y, self.scale)
        n = std.Zt.shape[1]
        base = np.ones(n) if sample_weight is None else np.asarray(sample_weight, float).ravel()
        W, b, e = std.solve(self.C, None if sample_weight is None else base)
        inliers = mad_inliers(e) if self.outlier_rule else np.ones(n, bool)
        inliers &= base > 0
        # Outliers are deleted (weight 0) rather than copied out: same solution, no copy.
        mask = inliers.astype(float) * base
        w = mask
        converged = False
        n_iter = 0
        all_in = bool(inliers.all())
        for n_iter in range(1, self.max_iter + 1):
            abs_e = np.abs(e)
            # T' (Eq. 27) is a statistic of the kept samples only
            w = adaptive_weights(abs_e, None if all_in else pseudo_median_scale(abs_e[inliers]))
            w *= mask
            W_new, b, e = std.solve(self.C, w)
            change = np.linalg.norm(W_new - W) / max(np.linalg.norm(W_new), 1e-300)
            W = W_new
            if change <= self.tol:
                converged = True
                break
        self.n_outliers_ = int(n - inliers.sum())
        self._finish(std, W, b, e, w, inliers, n_iter, converged)
        return self


def dual_kkt_solve(X, y, C: float, w=None):
    """The article's dual KKT system (Eq. 25) with the linear kernel, for small n.

    ``[[0, 1ᵀ], [1, Ω + V_C]]·[b, α] = [0, y]`` with Ω_ij = x_i·x_j and
    V_C = diag(1/(C·w_i)). Builds an (n+1)×(n+1) matrix: use only to check
    the primal solve.

    Returns
    -------
    W : Σ α_i x_i (Eq. 30); b : intercept; alpha : α; e : α_i/(C·w_i)
    """
    X = np.asarray(X, dtype=float)
    y = np.asarray(y, dtype=float).ravel()
    n = y.size
    if n > 5000:
        raise ValueError(f"dual_kkt_solve builds an (n+1)² matrix; n = {n} is too large")
    w = np.ones(n) if w is None else np.asarray(w, dtype=float).ravel()
    M = np.zeros((n + 1, n + 1))
    M[0, 1:] = 1.0
    M[1:, 0] = 1.0
    M[1:, 1:] = X @ X.T + np.diag(1.0 / (C * w))
    sol = np.linalg.solve(M, np.concatenate([[0.0], y]))
    b, alpha = sol[0], sol[1:]
    return X.T @ alpha, float(b), alpha, alpha / (C * w)
