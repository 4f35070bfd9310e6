"""First-order Nomoto fit, ``T·r' + r = K·(δ + δ0)`` (Nomoto's first-order reduction of Eq. 1).

Written as ``r' = g·(δ + δ0) − a·r`` with g = K/T and a = 1/T, the model is
regular through the pure integrator (a = 0, where a nearly marginally stable
ship in a zigzag lives) and for a directionally unstable ship (a < 0). The
initial heading is read from the first seconds of the log
(:func:`~workbench.identification.quality.validation.initial_state`); the initial yaw
rate is fitted (one physical number, no free decay), and validation starts
from the measured state. For fixed a the heading is linear in (g, g·δ0)
(:func:`~workbench.identification.models.response.first_order_columns`); a is found
by a grid over its possible range, from −10/duration (unstable) to 1/(2Δt),
refined by a bounded scalar search — no start value needed; a long log is
polished from the answer of a coarse copy instead (``a_guess``: Newton steps on
three-point parabolas, six trials rather than the grid's 31 and the bounded
search's dozen, with the search as the fallback).

Intervals: Gauss–Newton, or the HAC sandwich when the residuals are not
white (:func:`~workbench.identification.quality.uncertainty.least_squares_covariance`).
When the 95 % interval of a = 1/T reaches 0, or T exceeds the training
duration, only K/T is determined: ``determined`` says so, with its interval.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from workbench.errors import NotIdentifiableError
from workbench.identification.heading.varpro import lstsq_normal
from workbench.identification.models.response import first_order_columns, hold_corrected
from workbench.identification.models.structures import FirstOrderModel
from workbench.identification.quality.uncertainty import Z95, least_squares_covariance


@dataclass(frozen=True)
class FirstOrderFit:
    """The fitted first-order model and what the fit knows about it."""

    model: FirstOrderModel
    cov: np.ndarray          # of (g, a, g·δ0, r0)
    covariance_form: str
    whiteness_p: float
    residual: np.ndarray
    state0: tuple            # (ψ0 measured, r0 fitted)


def _solve(cols, psi, state0):
    """(β = [g, g·δ0, r0], residual) for fixed a; ψ0 fixed at the measured value.

    r0 is fitted: for a nearly marginally stable ship an error of the measured
    initial yaw rate would grow into a heading ramp over the whole record and
    bias g and a; validation still starts from the measured state.
    """
    y = psi - cols[:, 2] * state0[0]
    A = cols[:, [0, 1, 3]]
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    beta, *_ = np.linalg.lstsq(A / scale, y, rcond=None)
    beta = beta / scale
    return beta, y - A @ beta


def _trial_rss(cols, y):
    """Residual sum of squares of :func:`_solve` at a trial a (``y`` = ψ − ψ0 measured), for the search.

    By the normal equations of the column-scaled [g, g·δ0, r0] columns with one step of iterative
    refinement (:func:`~workbench.identification.heading.varpro.lstsq_normal`): at the
    least-squares β the sum of squares is second-order in any error of β, so it agrees with the
    orthogonal solve to rounding, at a fraction of the cost of an SVD of the whole (n, 3) matrix
    at each of the search's trials. The fitted a is then solved by :func:`_solve` itself.
    """
    r = lstsq_normal(cols, y, keep=(0, 1, 3))[1]
    return float(r @ r)


#: Trials of a = 1/T around a guess (ratio 1.41 between neighbours).
NEAR_GUESS = 5
#: Spacing of the first three-point parabola around a guess, as a share of a.
POLISH_SPACING = 1e-3
#: Most parabola steps of the polish from a guess.
POLISH_STEPS = 4
#: The polish stops once its spacing and its step are both below this share of a: the next step's
#: error (their squares over a) lies below 1e-10·a, beneath what the cost resolves (the Norrbin fit
#: started from this one moved by 4e-5 on a measured zigzag at 1e-4, by 4e-8 from here on).
POLISH_DONE = 1e-5
#: Rise of the cost, as a share of itself, that a parabola's spacing must give (rounding stays
#: far below it).
POLISH_RISE = 1e-8


def _polish(cost, a_guess: float) -> float | None:
    """a = 1/T at the cost's minimum by Newton steps on three-point parabolas from a nearby guess.

    Each step fits a parabola to the cost at a and a ± s and moves to its vertex; the next
    spacing is the step just taken, so the error falls quadratically (a guess 1e-6 off lands
    within 1e-8 in two steps, six trials where the grid and the bounded search take nineteen).
    The spacing never falls below where the cost rises by ``POLISH_RISE`` of itself, which keeps
    rounding out of the vertex. None when the guess does not bracket a minimum (the first
    parabola's middle is not its lowest point): the caller then searches as without a guess.
    """
    a, s = a_guess, POLISH_SPACING * abs(a_guess)
    for i in range(POLISH_STEPS):
        fm, f0, fp = cost(a - s), cost(a), cost(a + s)
        curvature = fp - 2.0 * f0 + fm
        if not (np.isfinite(curvature) and curvature > 0.0 and f0 <= min(fm, fp)):
            return None if i == 0 else a
        step = -s * (fp - fm) / (2.0 * curvature)
        floor = s * np.sqrt(2.0 * POLISH_RISE * max(f0, 0.0) / curvature)  # cost(a ± floor) ≈ (1 + rise)·f0
        a += step
        if max(s, abs(step)) < POLISH_DONE * abs(a):
            break
        s = max(abs(step), floor)
    return a


def _search_grid(a_guess, duration: float, a_max: float) -> np.ndarray:
    """The values of a = 1/T tried before the bounded search: the whole possible range, or,
    given a stable guess, a factor of two either side of it (a sixth of the trials)."""
    if a_guess is not None and np.isfinite(a_guess) and 1.0 / duration < a_guess < a_max / 2:
        return a_guess * np.geomspace(1 / 2, 2, NEAR_GUESS)
    return np.concatenate([-np.geomspace(10.0 / duration, 0.1 / duration, 6), [0.0],
                           np.geomspace(0.1 / duration, a_max, 24)])


def fit_first_order(psi: np.ndarray, delta: np.ndarray, h: float, state0: tuple,
                    a_guess: float | None = None) -> FirstOrderFit:
    """Least-squares first-order fit of the heading ``psi`` driven by ``delta`` (module docstring).

    ``a_guess``: a = 1/T from an earlier fit of the same ship (e.g. on a coarse copy of a long
    log); the search then starts near it, and falls back to the whole range when the best trial
    lies at the edge of that neighbourhood.
    """
    psi = np.asarray(psi, dtype=float)
    d = hold_corrected(np.asarray(delta, dtype=float))
    duration = h * psi.size

    y = psi - state0[0]  # the ψ0 column is 1 at every a

    def cost(a):
        return _trial_rss(first_order_columns(d, h, a), y)

    a_max = 0.5 / h
    grid = _search_grid(a_guess, duration, a_max)
    if a_guess is not None and grid.size == NEAR_GUESS:
        a = _polish(cost, a_guess)
        if a is not None:
            return _fit_at(psi, d, h, state0, a, duration)
    costs = np.array([cost(a) for a in grid])
    costs[~np.isfinite(costs)] = np.inf
    i = int(np.argmin(costs))
    if a_guess is not None and grid.size == NEAR_GUESS and i in (0, grid.size - 1):
        grid = _search_grid(None, duration, a_max)  # the guess was wrong: search everywhere
        costs = np.array([cost(a) for a in grid])
        costs[~np.isfinite(costs)] = np.inf
        i = int(np.argmin(costs))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    a = grid[i]
    if hi > lo:
        sol = minimize_scalar(cost, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10 * max(abs(a), 1.0 / duration)})
        if sol.fun <= costs[i]:
            a = float(sol.x)
    return _fit_at(psi, d, h, state0, a, duration)


def _fit_at(psi, d, h, state0, a, duration) -> FirstOrderFit:
    """The fit at the searched a: the linear parameters, residual and covariance."""
    cols = first_order_columns(d, h, a)
    beta, e = _solve(cols, psi, state0)
    g, c = float(beta[0]), float(beta[1])
    if g == 0.0:
        raise NotIdentifiableError("the first-order fit found no rudder effect (K/T = 0): the rudder does "
                                   "not move the heading in these data")
    step = 1e-6 * max(abs(a), 1.0 / duration)
    J_a = (first_order_columns(d, h, a + step)[:, [0, 1, 3]] @ beta
           - first_order_columns(d, h, a - step)[:, [0, 1, 3]] @ beta) / (2 * step)
    J = np.column_stack([cols[:, 0], J_a, cols[:, 1], cols[:, 3]])
    cov, form, p = least_squares_covariance(J, e)
    model = FirstOrderModel(K_over_T=g, inv_T=a, rudder_offset=c / g)
    return FirstOrderFit(model, cov, form, p, e, (state0[0], float(beta[2])))


def first_order_intervals(fit: FirstOrderFit, duration: float):
    """(stderr, ci95, determined, warnings) for K/T, 1/T and, where determined, K and T."""
    g, a = fit.model.K_over_T, fit.model.inv_T
    cov = fit.cov
    s_g, s_a = float(np.sqrt(max(cov[0, 0], 0))), float(np.sqrt(max(cov[1, 1], 0)))
    stderr = {"K/T1": s_g, "1/T1": s_a}
    ci = {"K/T1": [g - Z95 * s_g, g + Z95 * s_g], "1/T1": [a - Z95 * s_a, a + Z95 * s_a]}
    warnings = []
    integrator = (ci["1/T1"][0] <= 0.0 <= ci["1/T1"][1]) or (a > 0 and 1.0 / a > duration)
    if integrator:
        determined = ("K/T1",)
        warnings.append(
            f"T is longer than these data can show (1/T = {a:.3g} 1/s, 95 % [{ci['1/T1'][0]:.3g}, "
            f"{ci['1/T1'][1]:.3g}]; {duration:.0f} s of training data): the ship acts as an integrator, "
            f"only K/T is determined: K/T = {g:.4g} 1/s², 95 % [{ci['K/T1'][0]:.4g}, {ci['K/T1'][1]:.4g}]")
        return stderr, ci, determined, warnings
    K, T = g / a, 1.0 / a
    grad_K = np.array([1.0 / a, -g / a ** 2])
    s_K = float(np.sqrt(max(grad_K @ cov[:2, :2] @ grad_K, 0)))
    s_T = s_a / a ** 2
    stderr.update(K=s_K, T1=s_T, T=s_T)
    ci.update(K=[K - Z95 * s_K, K + Z95 * s_K], T1=[T - Z95 * s_T, T + Z95 * s_T], T=[T - Z95 * s_T, T + Z95 * s_T])
    if a < 0:
        warnings.append(f"the ship is directionally unstable in these data (T = {T:.4g} s < 0): "
                        f"without rudder it turns away at the rate e^(t/{-T:.3g} s)")
    return stderr, ci, ("K", "T1", "K/T1"), warnings


def first_order_covariance(fit: FirstOrderFit, determined) -> np.ndarray | None:
    """4×4 covariance of (K, T1, T2, T3) = (g/a, 1/a, 0, 0) from that of (g = K/T, a = 1/T) by the
    delta method (the same gradients as :func:`first_order_intervals`); None in the integrator limit."""
    if "K" not in determined:
        return None
    g, a = fit.model.K_over_T, fit.model.inv_T
    J = np.array([[1.0 / a, -g / a ** 2], [0.0, -1.0 / a ** 2]])
    cov = np.zeros((4, 4))
    cov[:2, :2] = J @ np.asarray(fit.cov, dtype=float)[:2, :2] @ J.T
    return cov


def fit(log_data, options, first=None):
    """The ``first-order`` structure's result on prepared log data."""
    from workbench.identification.assembly import finish
    from workbench.identification.result import Estimate, Findings, Intervals
    from workbench.identification.quality.validation import validate

    started = time.perf_counter()
    D = log_data
    first = first or fit_first_order(D.psi[:D.n_train], D.delta[:D.n_train], D.h, D.state0[:2])
    stderr, ci, determined, warnings = first_order_intervals(first, D.h * D.n_train)
    spread = Intervals(warnings=tuple(D.warnings) + tuple(warnings), stderr=stderr, ci95=ci, determined=determined,
                       covariance=first_order_covariance(first, determined))
    used = Findings(settings={**D.settings, "covariance": first.covariance_form, "initial_state":
                              {"psi0": D.state0[0], "r0_measured": D.state0[1], "r0_fitted": first.state0[1],
                               "source": "cubic fit to the first seconds"}})
    checked = validate(first.model, D.t, D.psi, D.delta, D.n_train, residual=first.residual,
                       sigma_heading=D.sigma_heading, window=D.window, determined=determined)
    return finish(Estimate("first-order", first.model, rudder_offset=first.model.rudder_offset), spread, used,
                  checked, runtime_s=time.perf_counter() - started)
