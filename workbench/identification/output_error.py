"""Prediction-error identification of the Nomoto model from measured heading and rudder.

The plant is Eq. 1 (corrected, method.md §1) with a rudder offset δ0::

    ψ = G(s)·(δ + δ0),   G(s) = K·(1 + T3·s) / (s·(1 + T1·s)·(1 + T2·s))

driven by a rudder signal δ, so the method works for any log: closed or
open loop, any autopilot, set-point known or not.

Input. The measured rudder carries sensor noise that the plant's K/s
integrates into a heading random walk (an errors-in-variables problem).
When the log also records the rudder command δ_c (the autopilot's output,
exact), the model is driven by the steering gear's response to it instead,
Eq. 3 (corrected): T_m·δ' = δ_c − δ. T_m (``options.T_m``, else fitted:
least squares of the exact gear response to δ_c against the measured δ,
with a rudder level and the gear's initial state as linear parameters),
and the command's hold (first-order for a continuous autopilot, zero-order
for a digital one or open-loop steps; the smaller residual wins) come from
the training part. The gear rudder is used only if it explains the
measured one up to its noise (RMS excess ≤ 0.5·σδ + 1e-5·std δ); a rate-
limited or saturated gear, or a "command" that is something else, falls
back to the measured rudder with a warning (:mod:`workbench.identification.gear`). ``settings["input"]`` says
which was used, ``settings["gear"]`` what was fitted.

Exact fast simulation. In partial fractions
``G = K/s + A1/(1 + T1·s) + A2/(1 + T2·s)`` with
``A1 = −K·T1·(T1 − T3)/(T1 − T2)``, ``A2 = K·T2·(T2 − T3)/(T1 − T2)``, so the
heading is a sum of a trapezoidal integral and two first-order lags of the
rudder, each simulated exactly for a piecewise-linear rudder (first-order
hold) by a one-pole recursion (:func:`scipy.signal.lfilter`, C speed). The
heading is *linear* in (K, K·T3, K·δ0, the initial state) for fixed T1, T2::

    ψ(t) = K·[I − (T1²·m1 − T2²·m2)/(T1 − T2)] + K·T3·(T1·m1 − T2·m2)/(T1 − T2)
           + K·δ0·t + ψ0 + e1·exp(−t/T1) + e2·exp(−t/T2)

(I = ∫δ, m_i = lag of δ with time constant T_i; |T1 − T2| is kept ≥ 1e-6·T2.)
The fit therefore projects out those six linear parameters by least
squares at every trial (T1, T2) ("variable projection");
:func:`scipy.optimize.least_squares` (Levenberg–Marquardt) searches only
T1 > T2 > 0, unconstrained through T2 = e^u1, T1 = T2 + e^u2, and the noise
parameter c = logistic(u3) below. No start values for K, T3, offset or
state are needed. Starts: the ``svf-ls`` estimate (when real) and a grid of
T1 over [5Δt, duration/20] with T2/T1 ∈ {0.05, 0.3}; each gets a short
search on a decimated copy of the data (≤ 10 000 samples) and the best is
refined on all training data. A best probe stuck on an edge of the model
set (T1 = T2, or T2 below two samples) is retried from splits of its
first-order constant T1 + T2 − T3.

Noise model. White rudder-sensor noise e_δ, integrated by the plant's K/s,
puts a random walk K·∫e_δ into the heading residual on top of the white
heading-sensor noise e_ψ. The residual is then ARIMA(0,1,1): its difference
``e_ψ,k − e_ψ,k−1 + K·Δt·e_δ,k`` is an MA(1) process ``ε_k − c·ε_{k−1}``. The
fit minimises the innovations ε = (1 − q⁻¹)/(1 − c·q⁻¹)·(ψ_meas − ψ_model)
(the prediction-error form with a first-order noise filter; c = 1 is plain
output error, c → 0 a pure random walk) jointly over the plant and c. With
a noise-free input (the command through the gear) the a-priori c is 1:
plain output error, after which c < 1 is tried and kept only if it lowers
the innovations (some unmodelled drift).

Outliers. Isolated heading spikes are found before fitting by a Hampel
filter (deviation from a 5-sample running median larger than
max(6·σ_MAD, 0.05°)) and replaced by that median; the count is reported.
``options.extra["outliers"] = "none"`` switches it off.

Validation (article Step 4, Eq. 32–33, method.md §5): fit % and RMSE of
the free-run heading on the validation part, and RMSE and R² of the
model's ψ''' (Eq. 29 with the identified θ on the ESO states, the article
methods' target), with the series ``t_val``, ``heading_val``,
``heading_sim``, ``r_ddot_target``, ``r_ddot_pred``.

Options (``IdentifyOptions.extra``): ``input`` ("auto": the command when
logged and consistent, "measured", "command": the command even if the gear
does not explain the measured rudder), ``starts`` (T1 values of the start
grid, 4; two T2/T1 ratios each), ``noise_model`` (True), ``outliers``
("hampel" / "none"), ``sigma_heading``, ``sigma_rudder`` (rad, for the
Cramér–Rao bound and the gear check; from the log's sensor description or
estimated from the data when absent).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
from scipy.linalg import cho_factor, cho_solve
from scipy.ndimage import median_filter
from scipy.optimize import least_squares
from scipy.signal import lfilter
from scipy.special import expit

from ..errors import NotIdentifiableError, WorkbenchError
from ..metrics import fit_percent, rmse
from ..records import Log, split_index
from .base import IdentificationResult, IdentifyOptions, log_arrays, register
from .gear import lag, select_input

#: Smallest relative gap (T1 − T2)/T2 the search starts from (partial fractions need T1 ≠ T2).
MIN_GAP = 1e-3
#: Smallest relative gap any formula sees: below it T1 is moved away from T2 (the partial
#: fractions lose ~log10(1/gap) digits; 1e-6 keeps ~10 of 16).
GAP_FLOOR = 1e-6
#: Largest number of samples the multistart probes use (every q-th sample).
PROBE_SAMPLES = 10_000
#: A probe with (T1 − T2)/T2 below ESCAPE_GAP or T2 below ESCAPE_T2 steps is on an edge of the
#: model set; it is retried from T1 + T2 − T3 split with these ratios T2/T1.
ESCAPE_GAP, ESCAPE_T2, ESCAPE_RATIOS = 0.02, 2.0, (0.05, 0.15, 0.4)
#: Heading deviations below this are never called outliers, rad (0.05°).
OUTLIER_FLOOR = np.deg2rad(0.05)


# ----------------------------------------------------------------------------- simulation
def integral(u: np.ndarray, h: float) -> np.ndarray:
    """Trapezoidal running integral (exact for a piecewise-linear u), starting at 0."""
    out = np.empty_like(u, dtype=float)
    out[0] = 0.0
    np.cumsum(0.5 * h * (u[1:] + u[:-1]), out=out[1:])
    return out


def hold_corrected(delta: np.ndarray) -> np.ndarray:
    """Rudder samples pre-corrected so that their first-order hold integrates like the smooth rudder.

    A piecewise-linear interpolant lies above a convex signal by
    τ(h − τ)/2·δ'' (mean h²·δ''/12) within each step, so a filter driven by
    it is off by (h²/12)·G(δ''). Feeding δ − Δ²δ/12 cancels that term: the
    simulation error drops from O(h²) to O(h⁴) (patrol ship, Δt = 0.02 s:
    T2/T3 errors 0.1 % → < 0.001 %). The end samples are left unchanged.
    """
    out = np.array(delta, dtype=float)
    out[1:-1] -= (delta[2:] - 2.0 * delta[1:-1] + delta[:-2]) / 12.0
    return out


def separated(T1: float, T2: float) -> tuple[float, float]:
    """(T1, T2) with |T1 − T2| ≥ GAP_FLOOR·T2 (T1 moved, the sign of the gap kept)."""
    floor = GAP_FLOOR * max(abs(T2), 1e-300)
    if abs(T1 - T2) < floor:
        T1 = T2 - floor if T1 < T2 else T2 + floor
    return T1, T2


def heading_columns(delta: np.ndarray, h: float, T1: float, T2: float) -> np.ndarray:
    """(n, 6) columns of the heading, linear in β = [K, K·T3, K·δ0, ψ0, e1, e2].

    ``delta`` is the rudder as the filters see it (see :func:`hold_corrected`).
    T1 ≈ T2 is guarded by :func:`separated` (the formulas divide by T1 − T2).
    """
    T1, T2 = separated(T1, T2)
    n = delta.size
    t = h * np.arange(n)
    m1 = lag(delta, T1, h)
    m2 = lag(delta, T2, h)
    gap = T1 - T2
    cols = np.empty((n, 6))
    cols[:, 0] = integral(delta, h) - (T1 * T1 * m1 - T2 * T2 * m2) / gap
    cols[:, 1] = (T1 * m1 - T2 * m2) / gap
    cols[:, 2] = t
    cols[:, 3] = 1.0
    cols[:, 4] = np.exp(-t / T1)
    cols[:, 5] = np.exp(-t / T2)
    return cols


def beta_from_physical(K, T3, delta0, psi0, e1, e2) -> np.ndarray:
    return np.array([K, K * T3, K * delta0, psi0, e1, e2])


def simulate_heading(K: float, T1: float, T2: float, T3: float, delta: np.ndarray, h: float,
                     psi0: float = 0.0, delta_bias: float = 0.0) -> np.ndarray:
    """Heading of Eq. 1 driven by the rudder ``delta`` (rad, step h), starting in steady turn.

    The start is the steady state of the first rudder sample (ψ(0) = psi0,
    r(0) = K·(δ(0) + δ0), r'(0) = 0); exact for a piecewise-linear rudder.
    """
    T1, T2 = (T1, T2) if T1 >= T2 else (T2, T1)
    cols = heading_columns(hold_corrected(np.asarray(delta, dtype=float)), h, T1, T2)
    return cols[:, :4] @ beta_from_physical(K, T3, delta_bias, psi0, 0.0, 0.0)[:4]


def free_run_heading(psi, delta, h, K, T1, T2, T3, delta0, n_train) -> np.ndarray:
    """Free-run heading of a fitted model over the whole log (validation, method.md §5).

    K, T3, δ0 are fixed; the start heading and the two free decays are fitted
    by least squares on the first ``n_train`` samples.
    """
    T1, T2 = (T1, T2) if T1 >= T2 else (T2, T1)
    cols = heading_columns(hold_corrected(np.asarray(delta, dtype=float)), h, T1, T2)
    forced = cols[:, :3] @ np.array([K, K * T3, K * delta0])
    free = cols[:n_train, 3:]
    coef, *_ = np.linalg.lstsq(free, psi[:n_train] - forced[:n_train], rcond=None)
    return forced + cols[:, 3:] @ coef


def whiten(x: np.ndarray, c: float) -> np.ndarray:
    """Innovations filter (1 − q⁻¹)/(1 − c·q⁻¹) along axis 0 (identity when c = 1)."""
    if c >= 1.0:
        return x
    return lfilter([1.0, -1.0], [1.0, -c], x, axis=0)


# ----------------------------------------------------------------------------- noise statistics
def white_noise_sigma(x: np.ndarray) -> float:
    """Robust σ of white noise on a smooth signal from third differences (Var Δ³e = 20σ²)."""
    d3 = np.diff(np.asarray(x, dtype=float), 3)
    if d3.size < 10:
        return 0.0
    return float(1.4826 * np.median(np.abs(d3 - np.median(d3))) / np.sqrt(20.0))


def noise_pole(sigma_heading: float, sigma_rudder: float, K: float, h: float) -> float:
    """c of the ARIMA(0,1,1) noise model for white heading and rudder noise (see module doc)."""
    lam = sigma_heading ** 2
    q = (K * h * sigma_rudder) ** 2
    if q <= 0.0:
        return 1.0
    if lam <= 0.0:
        return 0.0
    rho = q / lam
    return float(1.0 + rho / 2.0 - np.sqrt(rho + rho * rho / 4.0))


def hampel(x: np.ndarray, window: int = 5, n_sigma: float = 6.0, floor: float = OUTLIER_FLOOR):
    """(cleaned copy, mask of replaced samples): isolated spikes replaced by the running median."""
    med = median_filter(x, size=window, mode="mirror")  # "nearest" would triple a spike at the ends
    dev = x - med
    sigma = 1.4826 * np.median(np.abs(dev - np.median(dev)))
    bad = np.abs(dev) > max(n_sigma * sigma, floor)
    out = x.copy()
    out[bad] = med[bad]
    return out, bad


# ----------------------------------------------------------------------------- the fit
class _Problem:
    """Variable-projection residual over u = [log T2, log(T1 − T2), logit c] (unconstrained).

    The whitening filter and the rudder lags are linear, time-invariant and
    start from rest, so they commute: the whitened rudder, its whitened
    integral and the whitened ramp and constant are computed once per c, and
    a trial (T1, T2) costs two lags and two decays (four ``lfilter`` calls).
    """

    def __init__(self, psi, delta, h, noise_model: bool):
        self.psi = psi
        self.delta = delta
        self.h = h
        self.noise_model = noise_model
        self.t = h * np.arange(psi.size)
        self._per_c = {}

    @staticmethod
    def unpack(u):
        # a non-finite trial (a wild Levenberg–Marquardt step) maps to the range's edge, not NaN
        u = np.nan_to_num(np.asarray(u, dtype=float), nan=0.0, posinf=30.0, neginf=-30.0)
        T2 = float(np.exp(np.clip(u[0], -30.0, 30.0)))
        T1 = T2 + max(float(np.exp(np.clip(u[1], -30.0, 30.0))), GAP_FLOOR * T2)  # partial fractions need T1 ≠ T2
        c = float(expit(u[2])) if len(u) > 2 else 1.0  # logistic without overflow for any u
        return T1, T2, c

    @staticmethod
    def pack(T1, T2, c=1.0):
        T1 = max(T1, T2 * (1 + MIN_GAP))
        c = min(max(c, 1e-9), 1.0 - 1e-12)
        u = [np.log(T2), np.log(T1 - T2), np.log(c / (1.0 - c))]
        return np.array(u)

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
        scale = np.linalg.norm(cw, axis=0)
        scale[scale == 0] = 1.0
        cw /= scale
        beta = _lstsq(cw, yw)
        resid = yw - cw @ beta
        return beta / scale, resid

    def residual(self, u):
        T1, T2, c = self.unpack(u)
        return self.solve(T1, T2, c)[1]


def _lstsq(A, y):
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


def _grid_starts(T1_0, T2_0, duration, h, count):
    """Start points: the regression's estimate, then a spread of T1 and T1/T2."""
    starts = []
    if T1_0 is not None:
        starts.append((T1_0, T2_0))
    T1_grid = np.geomspace(max(5 * h, 1e-2), max(duration / 20.0, 10 * h), max(count, 2))
    for T1 in T1_grid:
        for ratio in (0.05, 0.3):
            starts.append((T1, max(T1 * ratio, 2 * h)))
    return starts


def fit_output_error(log: Log, options: IdentifyOptions) -> IdentificationResult:
    """Prediction-error fit of K, T1, T2, T3, δ0 and the initial state (module docstring)."""
    from .consistent import svf_regression  # late import: consistent imports this module
    from . import uncertainty

    started = time.perf_counter()
    extra = options.extra
    psi_all, delta_all, h = log_arrays(log, min_samples=50)
    warnings = []
    n_outliers = 0
    if extra.get("outliers", "hampel") == "hampel":
        psi_all, bad = hampel(psi_all)
        n_outliers = int(bad.sum())
        delta_all, bad_d = hampel(delta_all)
        n_outliers += int(bad_d.sum())
    n_train = split_index(len(psi_all), options.train_fraction)
    sig_psi, sig_meas, sigma_source = _sensor_sigmas(log, psi_all[:n_train], delta_all[:n_train], extra)
    delta_all, input_label, gear, input_warnings = select_input(log, delta_all, n_train, h, sig_meas, options)
    warnings.extend(input_warnings)
    # The rudder noise that reaches the model: none when it is driven by the command.
    sig_delta = 0.0 if input_label != "measured rudder" else sig_meas
    psi, delta = psi_all[:n_train], delta_all[:n_train]
    delta_held = hold_corrected(delta)

    # start: the consistent filtered regression when it gives a real model
    T1_0 = T2_0 = K_0 = None
    try:
        K_0, T1_0, T2_0, _, _ = svf_regression(Log(log.t[:n_train], psi, delta), options)
    except NotIdentifiableError:
        pass
    noise_model = bool(extra.get("noise_model", True))
    prob = _Problem(psi, delta_held, h, noise_model)
    c0 = noise_pole(sig_psi, sig_delta, K_0 if K_0 is not None else 0.1, h) if noise_model else 1.0

    duration = n_train * h
    starts = _grid_starts(T1_0, T2_0, duration, h, int(extra.get("starts", 4)))

    # With no rudder noise in the model's input (the command through the gear, or a noise-free
    # log) the a-priori noise pole is c = 1, where the logistic has no slope and finite
    # differences in c are rounding noise: fit plain output error, then let c move only if
    # some c < 1 lowers the innovations (for white residuals every c < 1 raises them by 2/(1 + c)).
    fit_c = noise_model and c0 < 1.0 - 1e-9
    C_ONE = 40.0  # logit of c = 1 to double precision

    def refine(problem, u0, max_nfev, with_c):
        if not with_c:
            fun = lambda v: problem.residual(np.append(v, C_ONE))  # noqa: E731  (c = 1: output error)
            sol = least_squares(fun, u0[:2], method="lm", diff_step=1e-7, xtol=1e-12, ftol=1e-12,
                                gtol=1e-12, max_nfev=max_nfev)
            sol.x = np.append(sol.x, C_ONE)
            return sol
        return least_squares(problem.residual, u0, method="lm", diff_step=1e-7, xtol=1e-12,
                             ftol=1e-12, gtol=1e-12, max_nfev=max_nfev)

    # The cost has long flat valleys (T2 is weakly determined and T1 ≈ T2 is a mirror line of
    # the model), so every start gets a short local search — on every q-th sample, at most
    # PROBE_SAMPLES of them, which is plenty to tell the basins apart — and only the best
    # is run to convergence on all the training data.
    q = max(1, -(-n_train // PROBE_SAMPLES))
    probe = prob if q == 1 else _Problem(psi[::q], hold_corrected(delta[::q]), h * q, noise_model)
    c0_probe = c0 if q == 1 else noise_pole(sig_psi, sig_delta * np.sqrt(q), K_0 or 0.1, h * q)
    trials = []
    for T1s, T2s in starts:
        sol = refine(probe, probe.pack(T1s, T2s, c0_probe), int(extra.get("probe_nfev", 16)), fit_c)
        trials.append(sol)
    best = min(trials, key=lambda sol: sol.cost)
    T1b, T2b, cb = probe.unpack(best.x)
    if T1b - T2b < ESCAPE_GAP * T2b or T2b < ESCAPE_T2 * h:
        # Stuck on an edge of the real-pole model set (T1 = T2, or T2 → 0), where the search loses
        # its slope: restart from splits of the fitted first-order constant T1 + T2 − T3, which
        # such edge models still get right.
        beta_b = probe.solve(T1b, T2b, cb)[0]
        T_first = T1b + T2b - beta_b[1] / beta_b[0] if beta_b[0] != 0 else 0.0
        if T_first > 2 * h:
            for ratio in ESCAPE_RATIOS:
                sol = refine(probe, probe.pack(T_first, max(ratio * T_first, h), cb),
                             int(extra.get("probe_nfev", 16)), fit_c)
                trials.append(sol)
            best = min(trials, key=lambda sol: sol.cost)
            T1b, T2b, _ = probe.unpack(best.x)
    final = refine(prob, prob.pack(T1b, T2b, c0), 200, fit_c)
    nfev = sum(sol.nfev for sol in trials) + final.nfev
    T1, T2, c = prob.unpack(final.x)
    if noise_model and not fit_c:
        cost = {cc: float(np.sum(prob.solve(T1, T2, cc)[1] ** 2)) for cc in (1.0, 0.999, 0.99, 0.9)}
        c_best = min(cost, key=cost.get)
        if c_best < 1.0:
            final = refine(prob, prob.pack(T1, T2, c_best), 200, True)
            nfev += final.nfev
            T1, T2, c = prob.unpack(final.x)
    beta, resid = prob.solve(T1, T2, c)
    cols = heading_columns(delta_held, h, T1, T2)
    K = float(beta[0])
    if K == 0.0:
        raise NotIdentifiableError("the fitted rudder gain K is exactly 0: the rudder does not move the heading")
    T3 = float(beta[1] / K)
    delta0 = float(beta[2] / K)
    if T3 <= 0:
        warnings.append(f"identified T3 = {T3:.4g} s is not positive: the zero of Eq. 1 is not "
                        f"supported by these data")

    result = IdentificationResult(method="output-error", K=K, T1=T1, T2=T2, T3=T3, bias=delta0)
    result.settings.update({
        "bias_unit": "rad (rudder offset δ0)", "noise_pole_c": c, "noise_model": noise_model,
        "outliers_replaced": n_outliers, "starts_tried": len(starts), "nfev": int(nfev),
        "sigma_heading": sig_psi, "sigma_rudder": sig_meas, "sigma_rudder_in_model": sig_delta,
        "sigma_source": sigma_source, "input": input_label,
        "gear": None if gear is None else {
            "T_m": gear.T_m, "T_m_source": gear.T_m_source, "sigma_T_m": gear.sigma_T_m,
            "command_hold": gear.hold, "rudder_level": gear.level,
            "rudder_residual_rms": gear.rms_residual},
        "initial_state": {"psi0": float(cols[0] @ beta), "free_e1": float(beta[4]),
                          "free_e2": float(beta[5])},
        "train_samples": n_train,
    })
    _validation(result, log.t, psi_all, delta_all, h, n_train, beta, T1, T2)
    _r_ddot_validation(result, log, options, n_train, gear)
    input_term = None
    if gear is not None and input_label != "measured rudder" and gear.sigma_T_m > 0:
        # the fitted T_m is uncertain too: its effect on the plant estimate widens the intervals
        cmd = np.asarray(log.rudder_cmd, dtype=float)[:n_train]
        input_term = (hold_corrected(gear.rudder_sensitivity(cmd, h)), gear.sigma_T_m)
    uncertainty.attach(result, prob, beta, T1, T2, c, sig_psi, sig_delta, input_term=input_term)
    result.warnings = warnings + result.warnings
    result.runtime_s = time.perf_counter() - started
    return result


def _sensor_sigmas(log: Log, psi, delta, extra):
    """(σψ, σδ, source), rad: from the options, else the log's sensor description, else the data."""
    if "sigma_heading" in extra and "sigma_rudder" in extra:
        return float(extra["sigma_heading"]), float(extra["sigma_rudder"]), "options"
    sensor = log.meta.get("sensor") if isinstance(log.meta, dict) else None
    if isinstance(sensor, dict) and "heading_sigma_deg" in sensor and "rudder_sigma_deg" in sensor:
        return (float(np.deg2rad(sensor["heading_sigma_deg"])), float(np.deg2rad(sensor["rudder_sigma_deg"])),
                "log metadata")
    return white_noise_sigma(psi), white_noise_sigma(delta), "estimated from third differences"


def _validation(result, t, psi_all, delta_all, h, n_train, beta, T1, T2):
    """Free-run heading simulation over the whole log, scored on the validation part (method.md §5)."""
    cols = heading_columns(hold_corrected(delta_all), h, T1, T2)
    sim = cols @ beta
    val = slice(n_train, None)
    if psi_all[val].size > 1:
        result.metrics["heading_fit_percent"] = fit_percent(psi_all[val], sim[val])
        result.metrics["rmse_heading_rad"] = rmse(psi_all[val], sim[val])
        result.metrics["rmse_heading_deg"] = float(np.rad2deg(result.metrics["rmse_heading_rad"]))
    result.series.update({"t_val": np.asarray(t)[val], "heading_val": psi_all[val],
                          "heading_sim": sim[val]})


def _r_ddot_validation(result, log: Log, options: IdentifyOptions, n_train: int, gear):
    """ψ''' of the identified model (Eq. 29) vs the ESO's estimate on the validation part (Eq. 32–33).

    The same target and regressors as the article's methods
    (:func:`workbench.identification.article.article_states`: ESO at
    ``options.eso_omega0``, δ' from the gear when δ_c and T_m are known, a
    fitted T_m counting as known), so Table 6 compares like with like.
    """
    from .. import metrics
    from .article import article_states
    from .regression import regressors, theta_from_params

    if len(log) - n_train < 2:
        return
    if gear is not None and options.T_m is None:
        options = replace(options, T_m=gear.T_m)
    try:
        states = article_states(log, options)
        theta = theta_from_params(result.K, result.T1, result.T2, result.T3)
    except WorkbenchError as exc:
        result.warnings.append(f"no ψ''' validation for this log: {exc}")
        return
    X = regressors(states["r_dot"], states["r"], states["delta_dot"], states["delta"])[n_train:]
    target = states["r_ddot"][n_train:]
    pred = X @ theta + theta[3] * result.bias  # the rudder offset as the intercept b = θ4·δ0
    result.metrics["rmse_r_ddot"] = metrics.rmse(target, pred)
    result.metrics["r2_r_ddot"] = metrics.r2(target, pred)
    result.settings["r_ddot_validation"] = {"eso_omega0": options.eso_omega0,
                                            "rudder_rate": states["rudder_rate_source"]}
    result.series.update({"r_ddot_target": target, "r_ddot_pred": pred})


@register("output-error", "prediction-error fit of heading from measured rudder: offset, "
          "initial state, random-walk noise model, outlier filter, intervals and CRB")
def _fit(log: Log, options: IdentifyOptions) -> IdentificationResult:
    return fit_output_error(log, options)
