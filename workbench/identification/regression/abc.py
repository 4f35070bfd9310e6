"""Tuning the LS-SVR constant C: artificial bee colony and leave-one-out (article Table 3).

The article tunes C "by the ABC algorithm" (Table 3: 30 employed bees, 30
onlookers, 30 food sources, limit 35, 30 cycles, domain [1e-2, 1e10]) but
does not name the criterion. Here it is the leave-one-out mean squared
residual, which the linear-kernel LS-SVR gives in closed form: the LS-SVR is
a linear smoother ŷ = H·y, so deleting sample i (w_i = 0) changes its
residual to e_i/(1 − H_ii) (the PRESS identity of ridge regression), and
H_ii needs only the d×d moments, never an n×n matrix.

Cost. :class:`LooCurve` diagonalises the weighted, centred d×d moment
matrix once, after which one candidate C costs four O(n·d) passes. The
ABC's ~1 800 evaluations on the cargo run's 180 000 samples would still take
seconds, so :func:`tune_C` evaluates the criterion on an evenly strided
subsample (``max_samples``, default 5 000: one sample per 0.72 s of the
cargo log's 3600 s of training, denser than its 6 s fastest time constant). The penalty is
rescaled so that the subsample's problem matches the full one: C on m of n
samples is C·n/m (the data term Σ w_i e_i² grows with n, ½‖W‖² does not).
On 50 Hz logs neighbouring samples are almost duplicates, so the
leave-one-out residual is close to the training residual and mostly
favours weak regularisation; that is the criterion's nature, not a bug.

Scaling. Like :class:`~workbench.identification.regression.lssvr.LSSVR` with
``scale=True``, :func:`tune_C` works on standardised columns, so the C it
returns is the one to pass to those estimators.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from workbench.errors import NotIdentifiableError
from workbench.identification.regression.lssvr import Standardised, column_sums, gram

#: Table 3's search domain of C.
C_DOMAIN = (1e-2, 1e10)


@dataclass
class AbcResult:
    """Best point found by :func:`artificial_bee_colony`."""

    x: np.ndarray
    fun: float
    n_evaluations: int
    n_cycles: int
    history: list = field(default_factory=list)  # best objective after each cycle


def artificial_bee_colony(objective: Callable[[np.ndarray], float], bounds,
                          n_employed: int = 30, n_onlookers: int = 30, n_sources: int = 30,
                          limit: int = 35, max_cycles: int = 30, seed: int = 0,
                          log_scale: bool = True) -> AbcResult:
    """Minimise ``objective`` by the artificial bee colony (Karaboga 2005).

    Each cycle: employed bees try a neighbour v_j = x_j + φ·(x_j − x_kj)
    (φ ~ U[−1, 1], k a different source, j one random coordinate) of their
    source and keep the better (greedy selection); onlookers pick sources
    with probability ∝ fitness (1/(1+f) for f ≥ 0, 1+|f| otherwise) and do
    the same; the most exhausted source whose trial counter exceeds
    ``limit`` is abandoned and a scout draws a new random one.

    Parameters
    ----------
    objective : maps a point (1-D array in the natural domain) to a float
    bounds : ``(lo, hi)`` for one dimension or a sequence of such pairs
    n_employed, n_onlookers, n_sources, limit, max_cycles : Table 3 settings
    seed : random seed
    log_scale : search log10 of each coordinate (bounds must be positive),
        as Table 3's 12-decade domain requires

    Returns
    -------
    AbcResult with the best point in the natural domain.
    """
    b = np.atleast_2d(np.asarray(bounds, dtype=float))
    lo, hi = b[:, 0], b[:, 1]
    if np.any(hi <= lo):
        raise ValueError(f"each bound must have lo < hi, got {bounds!r}")
    if log_scale:
        if np.any(lo <= 0):
            raise ValueError(f"log-scale search needs positive bounds, got {bounds!r}")
        lo, hi = np.log10(lo), np.log10(hi)
    to_natural = (lambda u: 10.0 ** u) if log_scale else (lambda u: u)
    if n_sources < 2:
        raise ValueError("the bee colony needs at least two food sources")
    rng = np.random.default_rng(seed)
    dim = lo.size
    n_eval = 0

    def f(u):
        nonlocal n_eval
        n_eval += 1
        value = float(objective(to_natural(u)))
        return value if np.isfinite(value) else np.inf

    def fitness(value):
        return 1.0 / (1.0 + value) if value >= 0 else 1.0 + abs(value)

    X = lo + rng.random((n_sources, dim)) * (hi - lo)
    F = np.array([f(x) for x in X])
    trials = np.zeros(n_sources, dtype=int)
    best = int(np.argmin(F))
    best_x, best_f = X[best].copy(), F[best]

    def try_neighbour(i):
        nonlocal best_x, best_f
        k = rng.integers(n_sources - 1)
        k += k >= i  # a partner other than i
        j = rng.integers(dim)
        v = X[i].copy()
        v[j] = np.clip(v[j] + rng.uniform(-1.0, 1.0) * (v[j] - X[k, j]), lo[j], hi[j])
        fv = f(v)
        if fv < F[i]:
            X[i], F[i], trials[i] = v, fv, 0
            if fv < best_f:
                best_x, best_f = v.copy(), fv
        else:
            trials[i] += 1

    history = []
    for _ in range(max_cycles):
        for bee in range(n_employed):
            try_neighbour(bee % n_sources)
        fit = np.array([fitness(v) for v in F])
        prob = fit / fit.sum()
        for i in rng.choice(n_sources, size=n_onlookers, p=prob):
            try_neighbour(int(i))
        worst = int(np.argmax(trials))
        if trials[worst] > limit:
            X[worst] = lo + rng.random(dim) * (hi - lo)
            F[worst] = f(X[worst])
            trials[worst] = 0
            if F[worst] < best_f:
                best_x, best_f = X[worst].copy(), F[worst]
        history.append(best_f)
    return AbcResult(to_natural(best_x), float(best_f), n_eval, max_cycles, history)


class LooCurve:
    """Leave-one-out criterion of the weighted ridge (Eq. 23) as a function of C.

    Precomputes, on the given data (no scaling here), the weighted-centred
    moments S = Xcᵀ·diag(w)·Xc = V·Λ·Vᵀ and U = Xc·V. For a given C, with
    g_k = 1/(λ_k + 1/C)::

        e_i  = yc_i − Σ_k U_ik·g_k·(Uᵀ·diag(w)·yc)_k
        H_ii = w_i/Σw + w_i·Σ_k U_ik²·g_k
        loo_i = e_i/(1 − H_ii)

    (the intercept is unpenalised, hence the w_i/Σw term).
    """

    def __init__(self, X, y, w=None):
        X = np.asarray(X, dtype=float)
        y = np.asarray(y, dtype=float).ravel()
        n = y.size
        self.w = np.ones(n) if w is None else np.asarray(w, dtype=float).ravel()
        self.sw = float(self.w.sum())
        if self.sw <= 0:
            raise NotIdentifiableError("all sample weights are zero")
        Xc = X - column_sums(X, self.w) / self.sw
        self.yc = y - float(self.w @ y) / self.sw
        S = gram(Xc, self.w)
        lam, V = np.linalg.eigh(S)
        self.lam = np.maximum(lam, 0.0)
        U = Xc @ V
        self.c = column_sums(U, self.w * self.yc)
        # [U, w·U²] in one matrix: one matrix product per C gives e and H_ii together
        self._UU = np.column_stack([U, self.w[:, None] * U * U])
        self._h0 = self.w / self.sw
        self._d = lam.size

    def residuals(self, C: float) -> np.ndarray:
        """Leave-one-out residuals at C."""
        g = 1.0 / (self.lam + 1.0 / C)
        V = np.zeros((2 * self._d, 2))
        V[:self._d, 0] = self.c * g
        V[self._d:, 1] = g
        fit_h = self._UU @ V
        return (self.yc - fit_h[:, 0]) / (1.0 - self._h0 - fit_h[:, 1])

    def __call__(self, C: float) -> float:
        """Weighted mean squared leave-one-out residual Σ w_i·loo_i² / Σ w_i."""
        r = self.residuals(C)
        return float(self.w @ (r * r)) / self.sw


def loo_residuals(X, y, C: float, w=None) -> np.ndarray:
    """Closed-form leave-one-out residuals e_i/(1 − H_ii) of Eq. 23 on the raw data."""
    return LooCurve(X, y, w).residuals(C)


def loo_criterion(X, y, C: float, w=None) -> float:
    """Weighted mean squared leave-one-out residual of Eq. 23 on the raw data."""
    return LooCurve(X, y, w)(C)


@dataclass
class TuneResult:
    """C chosen by :func:`tune_C` (for the standardised problem) and its criterion."""

    C: float
    criterion: float
    method: str
    n_evaluations: int
    n_samples: int
    runtime_s: float


def tune_C(X, y, weights=None, method: str = "abc", seed: int = 0, scale: bool = True,
           max_samples: int = 5_000, bounds=C_DOMAIN, **abc_settings) -> TuneResult:
    """Choose C of Eq. 23 by minimising the leave-one-out criterion.

    Parameters
    ----------
    X, y : regressors and target (original units; standardised here when ``scale``)
    weights : fixed sample weights w_i (RW-LSSVR's adaptive weights, 0 for outliers)
    method : ``"abc"`` (the article: Table 3 bee colony over log10 C) or
        ``"loo-grid"`` (61 log-spaced C values, 5 per decade)
    seed : random seed of the colony
    max_samples : criterion evaluated on an evenly strided subsample of at
        most this many rows (see the module docstring), with C rescaled
    bounds : C domain (Table 3: [1e-2, 1e10])
    abc_settings : passed to :func:`artificial_bee_colony`

    Returns
    -------
    TuneResult; ``criterion`` is in (units of y)².
    """
    start = time.perf_counter()
    std = Standardised.of(X, y, scale)
    n = std.Z.shape[0]
    stride = max(1, -(-n // max_samples))
    Zs = np.ascontiguousarray(std.Z[::stride] / std.s)  # rows contiguous, as gram() reads them
    w = None if weights is None else np.asarray(weights, dtype=float).ravel()
    if w is not None and w.size != n:
        raise ValueError(f"weights has {w.size} entries, expected {n}")
    w_sub = None if w is None else w[::stride]
    ratio = (n if w is None else w.sum()) / (Zs.shape[0] if w is None else w_sub.sum())
    curve = LooCurve(Zs[:, :-1], Zs[:, -1], w_sub)
    unit = std.s[-1] ** 2  # back to (units of y)²

    def criterion(C):
        return curve(float(np.ravel(C)[0]) * ratio) * unit

    if method == "abc":
        res = artificial_bee_colony(criterion, bounds, seed=seed, log_scale=True, **abc_settings)
        C, value, n_eval = float(res.x[0]), res.fun, res.n_evaluations
    elif method == "loo-grid":
        grid = np.logspace(np.log10(bounds[0]), np.log10(bounds[1]), 61)
        values = np.array([criterion(c) for c in grid])
        i = int(np.argmin(values))
        C, value, n_eval = float(grid[i]), float(values[i]), grid.size
    else:
        raise ValueError(f"unknown tuning method {method!r}; choose 'abc' or 'loo-grid'")
    return TuneResult(C, value, method, n_eval, Zs.shape[0], time.perf_counter() - start)
