"""Model selection: the simplest structure the data support, and why (``auto``, the default).

Every structure (:mod:`~workbench.identification.models.structures`) is fitted on
the training part. A more complex structure replaces the current choice
(first-order to start with) only when all of these hold:

* its free run from the measured state fits the held-out part better by
  ``MARGIN`` percentage points, or by a quarter of the remaining misfit
  100 − fit when that is smaller (validation on data the fit never saw);
* its Akaike criterion on training predictions over two first-order time
  constants (at most ``PREDICTION_SEGMENTS`` of them), each from its
  measured state, is lower,
  AIC = n_eff·ln(mean e²) + 2k, with n_eff the training samples divided by
  the first-order prediction error's correlation length (the samples of a coloured residual are
  not independent; counting them all would always favour the larger model);
* its free run over the whole log (the initial yaw rate refitted for every
  structure alike, mean removed: a noisy measured r0 is a transient and an
  offset T·Δr0 for a stable ship, whatever the structure) fits at least as
  well as the first-order model's, and its K/T has the first-order model's sign.

The result is the chosen structure's, with ``selection`` holding the
comparison table and the reason.
"""

from __future__ import annotations

import numpy as np

from workbench.identification.models.structures import FIRST, NONLINEAR, SECOND
from workbench.identification.quality.uncertainty import block_length

#: Held-out fit improvement, percentage points, a more complex structure must show ...
MARGIN = 2.0
#: ... or this share of the remaining misfit 100 − fit, when that is smaller (fits near 100 %).
MARGIN_SHARE = 0.25
#: Most training prediction segments the information criterion uses.
PREDICTION_SEGMENTS = 40
#: Parameters per structure (initial states are measured, not fitted).
N_PARAMS = {FIRST: 3, NONLINEAR: 4, SECOND: 5}


def _sign(res) -> float:
    return float(np.sign(res.model.K_over_T if hasattr(res.model, "K_over_T") else res.K / res.T1))


def compare_with_first(res, first) -> None:
    """Warn when ``res`` predicts worse than the first-order model or disagrees on the sign of K."""
    f, f1 = res.metrics.get("heading_fit_percent"), first.metrics.get("heading_fit_percent")
    if f is not None and f1 is not None and f < f1 - 0.5:
        res.warnings.append(f"the {res.structure} model's held-out fit {f:.1f} % is below the first-order "
                            f"model's {f1:.1f} %: prefer the first-order model for this log")
    res.metrics["first_order_heading_fit_percent"] = f1
    if _sign(res) != _sign(first) and not any(w.startswith("SIGN OF K") for w in res.warnings):
        res.warnings.insert(0, f"SIGN OF K DISAGREES with the first-order fit (K/T {first.model.K_over_T:.4g}): "
                               f"the {res.structure} model is not trustworthy on this log")


def _offset_free_run(model, o, D):
    """The whole-log free run from the measured state, with the initial yaw rate r0 refitted.

    One nuisance number shared by every structure: the r0 read from the first
    seconds of a noisy log can be off enough that a stable ship's free run
    carries a transient and an offset T·Δr0 that say nothing about the
    structure. Its effect is found by a finite difference of the free run.
    """
    if D is None:
        return o.heading_predicted
    from workbench.identification.quality.validation import initial_state

    psi0, r0, r_dot0 = initial_state(D.psi, D.h, 0, D.window)
    base = o.heading_predicted
    dr = max(abs(r0), float(np.std(np.diff(base))) / D.h, 1e-6) * 1e-3
    sens = (model.heading(o.t, D.delta, psi0, r0 + dr, r_dot0) - base) / dr
    n = o.validation_start
    ss = float(sens[:n] @ sens[:n])
    if not np.isfinite(ss) or ss <= 0:
        return base
    step = float(sens[:n] @ (o.heading_measured[:n] - base[:n])) / ss
    return base + step * sens


def _prediction_errors(model, D, n: int, horizon: int) -> np.ndarray:
    """Errors of free runs ``horizon`` samples long over the training part, each from its measured state.

    The information criterion's residual: it measures how well the structure
    predicts the ship's response over its own time scale; a whole-record free
    run would be dominated by the slow drift an error of one measured initial
    state (or the integrated rudder noise) builds up, which no structure models.
    """
    from workbench.identification.quality.validation import free_run

    out, k = [], 0
    while k + max(horizon // 2, 3) <= n:
        stop = min(k + horizon, n)
        run = free_run(model, D.t[:stop], D.psi[:stop], D.delta[:stop], k, min(D.window, stop - k))
        out.append(D.psi[k:stop] - run)
        k = stop
    return np.concatenate(out) if out else np.zeros(1)


def _horizon(first, D, n: int) -> int:
    """Prediction horizon, samples: two first-order time constants, as in the validation's prediction fit."""
    T = abs(first.model.T)
    # at least n / PREDICTION_SEGMENTS samples: on long logs of fast ships the segments stay few
    return int(np.clip(max(2.0 * T / D.h if np.isfinite(T) else np.inf, n / PREDICTION_SEGMENTS), 20, max(20, n // 4)))


def _row(name, res, n_eff, D=None, horizon: int = 0):
    o = res.overlay
    n = o.validation_start
    # the heading offset is a nuisance shared by every structure: a stable ship turns an error of the
    # measured initial yaw rate into a constant offset T·Δr0 that says nothing about the structure
    # (near the integrator limit the same error is a ramp, which the mean does not remove)
    whole = _offset_free_run(res.model, o, D) - o.heading_measured
    e = _prediction_errors(res.model, D, n, horizon) if D is not None else whole[:n] - np.mean(whole[:n])
    mse = float(np.mean(e * e))
    aic = n_eff * np.log(max(mse, 1e-300)) + 2 * N_PARAMS[name]
    spread = np.linalg.norm(o.heading_measured - np.mean(o.heading_measured))
    whole_fit = 100.0 * (1.0 - np.linalg.norm(whole - np.mean(whole)) / spread) if spread > 0 else 0.0
    return {"structure": name, "parameters": N_PARAMS[name],
            "heading_fit_percent": res.metrics.get("heading_fit_percent"),
            "heading_fit_whole_percent": res.metrics.get("heading_fit_whole_percent"),
            "heading_fit_whole_offset_free_percent": float(whole_fit),
            "prediction_fit_percent": res.metrics.get("prediction_fit_percent"),
            "aic": float(aic), "K_over_T_sign": _sign(res), "warnings": len(res.warnings)}


def select(results: dict, failures: dict, D=None):
    """The chosen result, with ``selection`` = {chosen, why, rows, failures, n_eff}."""
    first = results[FIRST]
    o = first.overlay
    n = o.validation_start
    if D is not None:
        horizon = _horizon(first, D, n)
        block = block_length(_prediction_errors(first.model, D, n, horizon))
    else:
        horizon = 0
        block = block_length(o.heading_measured[:n] - o.heading_predicted[:n])
    n_eff = max(n / block, 1.0)
    rows = {name: _row(name, res, n_eff, D, horizon) for name, res in results.items()}
    chosen, why = FIRST, []
    for name in (NONLINEAR, SECOND):
        if name not in rows:
            continue
        r, c, f = rows[name], rows[chosen], rows[FIRST]
        reasons = []
        if r["K_over_T_sign"] != f["K_over_T_sign"]:
            reasons.append("its K/T has the opposite sign")
        key = "heading_fit_percent"
        need = min(MARGIN, MARGIN_SHARE * (100.0 - c[key]))
        if not (r[key] >= c[key] + need):
            reasons.append(f"held-out fit {r[key]:.2f} % is not {need:.2g} points above "
                           f"{chosen}'s {c[key]:.2f} %")
        if not r["aic"] < c["aic"]:
            reasons.append(f"AIC {r['aic']:.1f} is not below {chosen}'s {c['aic']:.1f}")
        if not r["heading_fit_whole_offset_free_percent"] >= f["heading_fit_whole_offset_free_percent"]:
            reasons.append(f"whole-run fit (offset removed) {r['heading_fit_whole_offset_free_percent']:.1f} % is "
                           f"below first-order's {f['heading_fit_whole_offset_free_percent']:.1f} %")
        if reasons:
            why.append(f"not {name}: " + "; ".join(reasons))
        else:
            why.append(f"{name} over {chosen}: held-out fit {r[key]:.2f} % vs "
                       f"{c[key]:.2f} %, AIC {r['aic']:.1f} vs {c['aic']:.1f}")
            chosen = name
    for name, msg in failures.items():
        why.append(f"not {name}: {msg}")
    res = results[chosen]
    if chosen != FIRST:
        compare_with_first(res, first)
    nl = results.get(NONLINEAR)
    if chosen == FIRST and nl is not None and (nl.ci95 or {}).get("n3/T", [0.0])[0] > 0:
        res.warnings.append(
            f"the nonlinear fit finds a cubic yaw damping n3/T = {nl.model.n3_over_T:.3g} s (95 % "
            f"[{nl.ci95['n3/T'][0]:.3g}, {nl.ci95['n3/T'][1]:.3g}]): the first-order T is an equivalent "
            f"constant for the yaw rates of this run, not the ship's linear T at r = 0 "
            f"(nonlinear: 1/T = {nl.model.n1_over_T:.3g} 1/s)")
    res.method = "auto"
    res.selection = {"chosen": chosen, "why": f"{chosen} — " + "; ".join(why) if why else chosen,
                     "rows": list(rows.values()), "failures": dict(failures), "n_eff": n_eff,
                     "criterion": f"held-out free-run fit (+{MARGIN:g} points or {MARGIN_SHARE:g} of the misfit), AIC with n_eff = {n_eff:.0f}, "
                                  f"whole-run fit ≥ first-order, same sign of K/T"}
    return res
