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
back to the measured rudder with a warning (:mod:`workbench.identification.heading.gear`). ``settings["input"]`` says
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
squares at every trial (T1, T2) ("variable projection",
:mod:`workbench.identification.heading.varpro`);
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

Outliers: isolated spikes are replaced before fitting
(:func:`workbench.identification.quality.noise.hampel`); the count is reported.

The integrator limit. A nearly marginally stable ship in a zigzag
determines K/T1 and the first-order T, not K and T1 apart. T1 − T2 is
searched below ``T1_CAP`` training durations (a smooth bound), the starts
include the first-order fit's T, and when T1 exceeds the training duration
the result says that only K/T1 (with its interval), T2 and T3 are
determined. A sign of K/T1 that disagrees with the first-order fit is a
loud warning.

Validation (method.md §5, :mod:`workbench.identification.quality.validation`): free
runs from the initial state measured in the first seconds; the model's ψ'''
against the article's ESO target (Eq. 32–33) only when T2 is resolved
(≥ 2 samples) and T1 lies within the data.

Options: :class:`~workbench.identification.options.OutputErrorOptions`
(input, starts, probe_nfev, noise_model, outliers) and σψ, σδ of
:class:`~workbench.identification.options.IdentifyOptions` (rad, for the
Cramér–Rao bound and the gear check; estimated from the data when absent).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from scipy.optimize import least_squares

from workbench.errors import NotIdentifiableError, WorkbenchError
from workbench.data.records import Log
from workbench.identification.quality import uncertainty
from workbench.identification.regression.consistent import svf_regression
from workbench.identification.quality.noise import noise_pole
from workbench.identification.models.response import heading_columns, hold_corrected
from workbench.identification.heading.prepare import LogData
from workbench.identification.assembly import finish
from workbench.identification.result import PARAMETER_NAMES, Estimate, Findings, IdentificationResult, Intervals
from workbench.identification.models.structures import SecondOrderModel
from workbench.identification.quality.validation import validate
from workbench.identification.heading.varpro import HeadingProblem as _Problem

#: A probe with (T1 − T2)/T2 below ESCAPE_GAP or T2 below ESCAPE_T2 steps is on an edge of the
#: model set; it is retried from T1 + T2 − T3 split with these ratios T2/T1.
ESCAPE_GAP, ESCAPE_T2, ESCAPE_RATIOS = 0.02, 2.0, (0.05, 0.15, 0.4)
#: T1 − T2 is searched below this many training durations (smoothly bounded).
T1_CAP = 20.0
#: Heading noise σ (rad) below which a log counts as noise-free: 1e-7 rad is 6e-6°, a thousand
#: times finer than a gyro-compass's 0.01° step.
NOISE_FREE_SIGMA = 1e-7


def _grid_starts(T1_0, T2_0, duration, h, count, T_first=None):
    """Start points: the first-order fit's T, the regression's estimate, then a spread of T1 and T1/T2."""
    starts = []
    if T_first is not None and 2 * h < T_first < T1_CAP * duration:
        starts += [(T_first, max(0.05 * T_first, 2 * h)), (T_first, max(0.2 * T_first, 2 * h))]
    if T1_0 is not None:
        starts.append((T1_0, T2_0))
    T1_grid = np.geomspace(max(5 * h, 1e-2), max(duration / 20.0, 10 * h), max(count, 2))
    for T1 in T1_grid:
        for ratio in (0.05, 0.3):
            starts.append((T1, max(T1 * ratio, 2 * h)))
    return starts


def _search(D: LogData, options, c0, starts, cap):
    """(T1, T2, c, nfev, problem) of the best start refined on all training data."""
    oe = options.output_error
    n_train, h = D.n_train, D.h
    psi, delta_held = D.psi[:n_train], hold_corrected(D.delta[:n_train])
    state = tuple(D.state0) if oe.initial_state == "measured" else None
    prob = _Problem(psi, delta_held, h, oe.noise_model, cap, state)
    fit_c = oe.noise_model and c0 < 1.0 - 1e-9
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
    # ``probe_samples`` of them — and only the best is run to convergence on all the training data.
    q = max(1, -(-n_train // oe.probe_samples))
    probe = prob if q == 1 else _Problem(psi[::q], hold_corrected(D.delta[:n_train:q]), h * q, oe.noise_model, cap,
                                              state)
    c0_probe = c0 if q == 1 else noise_pole(D.sigma_heading, D.sigma_rudder_in_model * np.sqrt(q), 0.1, h * q)
    trials = [refine(probe, probe.pack(T1s, T2s, c0_probe, cap), oe.probe_nfev, fit_c) for T1s, T2s in starts]
    best = min(trials, key=lambda sol: sol.cost)
    T1b, T2b, cb = probe.unpack(best.x, cap)
    if T1b - T2b < ESCAPE_GAP * T2b or T2b < ESCAPE_T2 * h:
        # Stuck on an edge of the real-pole model set (T1 = T2, or T2 → 0), where the search loses
        # its slope: restart from splits of the fitted first-order constant T1 + T2 − T3.
        beta_b = probe.solve(T1b, T2b, cb)[0]
        T_first = T1b + T2b - beta_b[1] / beta_b[0] if beta_b[0] != 0 else 0.0
        if T_first > 2 * h:
            for ratio in ESCAPE_RATIOS:
                trials.append(refine(probe, probe.pack(T_first, max(ratio * T_first, h), cb, cap),
                                     oe.probe_nfev, fit_c))
            best = min(trials, key=lambda sol: sol.cost)
            T1b, T2b, _ = probe.unpack(best.x, cap)
    final = refine(prob, prob.pack(T1b, T2b, c0, cap), 200, fit_c)
    nfev = sum(sol.nfev for sol in trials) + final.nfev
    T1, T2, c = prob.unpack(final.x, cap)
    if oe.noise_model and not fit_c and D.sigma_heading > NOISE_FREE_SIGMA:
        # no rudder noise in the input: c = 1 a priori; keep a c < 1 only if it lowers the innovations
        # (not on noise-free data, whose residual is the simulation's own error: a c < 1 lowers it
        # further at the cost of a hundred full-length iterations, and moves no parameter)
        # at c = 1 the innovations are the final search's own residual (MINPACK returns it at x)
        cost = {1.0: float(final.fun @ final.fun)}
        cost.update({cc: float(np.dot(r, r)) for cc in (0.999, 0.99, 0.9) for r in [prob.solve(T1, T2, cc)[1]]})
        c_best = min(cost, key=cost.get)
        if c_best < 1.0:
            final = refine(prob, prob.pack(T1, T2, c_best, cap), 200, True)
            nfev += final.nfev
            T1, T2, c = prob.unpack(final.x, cap)
    return T1, T2, c, nfev, prob, len(starts)


def fit_output_error(log: Log, options, D: LogData, first) -> IdentificationResult:
    """Prediction-error fit of K, T1, T2, T3, δ0 and the initial state (module docstring).

    ``D`` is the prepared log (:func:`~workbench.identification.heading.prepare.prepare`), ``first``
    the first-order fit that gives a start and the reference for sign and fit.
    """
    n_train, h = D.n_train, D.h
    duration = n_train * h
    cap = T1_CAP * duration
    T1_0 = T2_0 = K_0 = None
    try:
        K_0, T1_0, T2_0, _, _ = svf_regression(Log(D.t[:n_train], D.psi[:n_train], D.delta[:n_train]), options)
        if not T1_0 < cap:
            T1_0 = T2_0 = None
    except NotIdentifiableError:
        pass
    g_first, a_first = first.model.K_over_T, first.model.inv_T
    K_guess = K_0 if K_0 is not None else (g_first / a_first if a_first > 0 else g_first * duration)
    c0 = noise_pole(D.sigma_heading, D.sigma_rudder_in_model, K_guess, h) if options.output_error.noise_model else 1.0
    T_first = 1.0 / a_first if a_first > 0 else None
    starts = _grid_starts(T1_0, T2_0, duration, h, options.output_error.starts, T_first)
    T1, T2, c, nfev, prob, n_starts = _search(D, options, c0, starts, cap)
    beta, resid = prob.solve(T1, T2, c)
    K = float(beta[0])
    if K == 0.0:
        raise NotIdentifiableError("the fitted rudder gain K is exactly 0: the rudder does not move the heading")
    T3, delta0 = float(beta[1] / K), float(beta[2] / K)
    warnings = list(D.warnings)
    if T3 <= 0:
        warnings.append(f"identified T3 = {T3:.4g} s is not positive: the zero of Eq. 1 is not "
                        f"supported by these data")
    model = SecondOrderModel(K=K, T1=T1, T2=T2, T3=T3, rudder_offset=delta0)
    cols0 = heading_columns(prob.delta[:1], h, T1, T2)
    fitted = Findings(settings={
        **D.settings,
        "noise_pole_c": c, "noise_model": options.output_error.noise_model, "starts_tried": n_starts,
        "nfev": int(nfev), "T1_search_cap_s": cap,
        "initial_state": ("measured: cubic fit to the first seconds" if options.output_error.initial_state
                          == "measured" else "fitted (ψ0 and the two free decays)"),
        "gear": None if D.gear is None else {
            "T_m": D.gear.T_m, "T_m_source": D.gear.T_m_source, "sigma_T_m": D.gear.sigma_T_m,
            "command_hold": D.gear.hold, "rudder_level": D.gear.level,
            "rudder_residual_rms": D.gear.rms_residual},
        "fitted_initial_state": {"psi0": float(cols0[0] @ beta), "free_e1": float(beta[4]),
                                 "free_e2": float(beta[5])},
    }, warnings=tuple(warnings))
    input_term = None
    if D.gear is not None and not D.input_label.startswith("measured rudder") and D.gear.sigma_T_m > 0:
        # the fitted T_m is uncertain too: its effect on the plant estimate widens the intervals
        if D.input_sensitivity is not None:  # the gear was fitted at the full rate, before decimation
            sens = np.asarray(D.input_sensitivity, dtype=float)[:n_train]
        else:
            sens = D.gear.rudder_sensitivity(np.asarray(log.rudder_cmd, dtype=float)[:n_train], h)
        input_term = (hold_corrected(sens), D.gear.sigma_T_m)
    spread, cov = uncertainty.output_error_intervals(model, prob, beta, T1, T2, c, D.sigma_heading,
                                                     D.sigma_rudder_in_model, input_term=input_term,
                                                     prior_warnings=warnings)
    limit = _integrator_limit(model, spread.ci95, cov, duration, first)
    r_ddot, r_ddot_findings = _r_ddot_validation(model, log, options, n_train, D)
    checked = validate(model, D.t, D.psi, D.delta, n_train, residual=resid, sigma_heading=D.sigma_heading,
                       r_ddot=r_ddot, window=D.window, determined=limit.determined or PARAMETER_NAMES)
    return finish(Estimate("output-error", model, rudder_offset=delta0), fitted, spread, limit, r_ddot_findings,
                  checked)


def _integrator_limit(model, ci95, cov, duration, first) -> Intervals:
    """K/T1 with its interval; when T1 exceeds the data, say that only K/T1, T2, T3 are determined."""
    K, T1 = model.K, model.T1
    s, ci = uncertainty.ratio_interval(K, T1, cov[:2, :2])
    determined, warnings, leading = None, [], []
    if T1 > duration or ci95["T1"][1] - ci95["T1"][0] > 2 * T1:
        determined = ("K/T1", "T2", "T3")
        warnings.append(
            f"T1 = {T1:.4g} s is longer than these data can show ({duration:.0f} s of training data): the ship "
            f"acts as an integrator over the record, so only K/T1 = {K / T1:.4g} 1/s² (95 % [{ci[0]:.4g}, "
            f"{ci[1]:.4g}]), T2 and T3 are determined, not K and T1 apart")
    if np.sign(K / T1) != np.sign(first.model.K_over_T):
        leading.append(
            f"SIGN OF K DISAGREES: the second-order fit gives K/T1 = {K / T1:.4g}, the first-order fit "
            f"K/T = {first.model.K_over_T:.4g}; the second-order model is not trustworthy on this log")
    return Intervals(warnings=tuple(warnings), leading=tuple(leading), stderr={"K/T1": s}, ci95={"K/T1": ci},
                     determined=determined)


def _r_ddot_validation(model, log: Log, options, n_train: int, D: LogData):
    """((target, predicted, label, start) of ψ''' (Eq. 29 vs the ESO, Eq. 32–33) on the held-out part, or None;
    the Findings of that comparison).

    Meaningful only when both poles lie within the data (T2 ≥ 2Δt, T1 ≤ the
    training duration); else θ of Eq. 29 multiplies the ESO's noise by
    1/(T1·T2) and the number says nothing about the model. The same target
    and regressors as the article's methods (ESO at ``options.eso_omega0``).
    """
    from workbench.data import metrics
    from workbench.identification.regression.article import article_states
    from workbench.identification.regression.form import regressors, theta_from_params

    if len(log) - n_train < 2:
        return None, None
    if D.settings.get("decimation", {}).get("factor", 1) > 1:
        # The article's ESO (omega0 = 45 rad/s) on a decimated log rings at the record's ends.
        return None, Findings(settings={"r_ddot_validation": "not meaningful: the log was decimated for fitting"})
    if model.T2 < 2 * D.h or model.T1 > n_train * D.h:
        return None, Findings(settings={"r_ddot_validation": "not meaningful: a pole outside the data's time scales"})
    if D.gear is not None and options.T_m is None:
        options = replace(options, T_m=D.gear.T_m)
    try:
        states = article_states(log, options)
        theta = theta_from_params(model.K, model.T1, model.T2, model.T3)
    except WorkbenchError as exc:
        return None, Findings(warnings=(f"no ψ''' validation for this log: {exc}",))
    X = regressors(states["r_dot"], states["r"], states["delta_dot"], states["delta"])[n_train:]
    target = states["r_ddot"][n_train:]
    pred = X @ theta + theta[3] * model.rudder_offset  # the rudder offset as the intercept b = θ4·δ0
    found = Findings(metrics={"rmse_r_ddot": metrics.rmse(target, pred), "r2_r_ddot": metrics.r2(target, pred)},
                     settings={"r_ddot_validation": {"eso_omega0": options.eso_omega0,
                                                     "rudder_rate": states["rudder_rate_source"]}})
    return (target, pred, "ψ''' of the model (Eq. 29) vs the ESO's estimate", n_train), found
