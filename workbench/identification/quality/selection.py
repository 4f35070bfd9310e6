"""Model selection by likelihood: the structure the data support, and why (``auto``, the default).

Every structure (:mod:`~workbench.identification.models.structures`) is fitted
on the training part. They are then compared on one prediction-error
likelihood (:func:`pem_innovations`): each model's free run over the training
part, its initial heading and yaw rate ψ0, r0 refitted by least squares (two
nuisance numbers shared by every structure; r'0 read from the data), and its
residual passed through the innovations filter of the ARIMA(0,1,1) heading
noise model, (1 − q⁻¹)/(1 − c·q⁻¹), with the noise pole c fitted per
structure. The innovations filter is monic, so the Gaussian log-likelihood
is −n/2·ln(mean ε²) up to a constant, and

    BIC = n·ln(mean ε²) + k·ln n,   k = parameters + c + the initial state (ψ0, r0; and r'0 for second order),

(Schwarz 1978). A more complex structure replaces the simpler choice when its
BIC is lower by more than ``BIC_STRONG`` (2·ln Bayes factor > 6: "strong"
evidence, Kass & Raftery 1995), which for nested structures is a
likelihood-ratio test 2·ΔlnL > k·ln n + 6 (far stricter than χ²₂ at 0.1 %
on any log of more than a few hundred samples).

Checks on data the likelihood never saw or does not weigh, each a veto, not a vote:

* the held-out free run (:func:`anchored_run`: the same refitted ψ0, r0,
  extended over the whole log, scored on the held-out part) must not fit
  worse than the first-order model's by more than ``HELD_OUT_SLACK`` of
  the first-order misfit 100 − fit (at least ``HELD_OUT_FLOOR`` points);
* the whole-run free run (the overlay, its initial state and rudder offset
  fitted over the whole record, :func:`~workbench.identification.quality.validation.whole_record_run`)
  must fit at least as well as the first-order model's;
* its K/T must have the first-order model's sign, and the second-order
  Norrbin model's n3 interval must exclude 0.

Innovations below ``LIKELIHOOD_FLOOR`` of the heading's spread count as
that floor: on a noise-free log the residual is the simulation's rounding,
and no structure is preferred for digits.

The result is the chosen structure's, with ``selection`` holding the
comparison table, the reason and a one-line ``verdict`` (:mod:`~workbench.identification.quality.verdict`).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize_scalar

from workbench.identification.models.response import whiten
from workbench.identification.models.structures import FIRST, NONLINEAR, NONLINEAR_SECOND, SECOND
from workbench.identification.result import Findings

#: Innovations RMS below this share of the heading's spread count as exact (no evidence either way).
LIKELIHOOD_FLOOR = 1e-5
#: BIC difference a more complex structure must win by (2·ln Bayes factor: "strong" evidence).
BIC_STRONG = 6.0
#: Share of the first-order model's misfit 100 − fit a complex structure may lose on held-out data ...
HELD_OUT_SLACK = 0.1
#: ... and the least slack, percentage points (noise moves free-run fits by this much).
HELD_OUT_FLOOR = 0.5
#: Model parameters per structure (the noise pole c and the refitted initial state are added).
N_PARAMS = {FIRST: 3, NONLINEAR: 4, SECOND: 5, NONLINEAR_SECOND: 6}
STATES = {FIRST: 2, NONLINEAR: 2, SECOND: 3, NONLINEAR_SECOND: 3}


def _sign(res) -> float:
    return float(np.sign(res.model.K_over_T if hasattr(res.model, "K_over_T") else res.K / res.T1))


def compare_with_first(res, first, selected: bool = False) -> Findings:
    """What ``res`` shows beside the first-order result ``first`` (:func:`compare_with_first_model`)."""
    return compare_with_first_model(res, first.model, first.metrics.get("heading_fit_percent"), selected)


def compare_with_first_model(res, first_model, first_fit, selected: bool = False) -> Findings:
    """What ``res`` shows beside the first-order model (``first_fit``: its held-out fit %): its held-out
    fit, and a warning when it disagrees on the sign of K or (``selected`` False: a single-structure
    method, so no likelihood comparison was made) predicts worse."""
    f, f1 = res.metrics.get("heading_fit_percent"), first_fit
    leading, warnings = [], []
    if _sign(res) != float(np.sign(first_model.K_over_T)) and not any(w.startswith("SIGN OF K")
                                                                      for w in res.warnings):
        leading.append(f"SIGN OF K DISAGREES with the first-order fit (K/T {first_model.K_over_T:.4g}): "
                       f"the {res.structure} model is not trustworthy on this log")
    if not selected and f is not None and f1 is not None and f < f1 - 0.5:
        warnings.append(f"the {res.structure} model's held-out fit {f:.1f} % is below the first-order "
                        f"model's {f1:.1f} %: prefer the first-order model for this log")
    return Findings(metrics={"first_order_heading_fit_percent": f1}, warnings=tuple(warnings), leading=tuple(leading))


def anchored_run(model, D):
    """The model's free run over the whole log, its initial state refitted on the training part.

    Starts from the state measured in the first seconds (:func:`~workbench.identification.quality.validation.initial_state`)
    and moves ψ0, r0 (and r'0 for the second-order model, whose third state it is) by least
    squares on the training samples only: a noisy measured r0 is a transient and an offset
    T·Δr0 for a stable ship, whatever the structure, and says nothing about it. The effect of
    each state is found by a finite difference of the free run.
    """
    from workbench.identification.quality.validation import initial_state

    psi0, r0, r_dot0 = initial_state(D.psi, D.h, 0, D.window)
    base = model.heading(D.t, D.delta, psi0, r0, r_dot0)
    scale = max(abs(r0), float(np.std(np.diff(base))) / D.h, 1e-6)
    cols = [np.ones_like(base)]
    dr = scale * 1e-3
    cols.append((model.heading(D.t, D.delta, psi0, r0 + dr, r_dot0) - base) / dr)
    if model.structure in (SECOND, NONLINEAR_SECOND):
        dd = max(abs(r_dot0), scale / max(model.T2, D.h)) * 1e-3
        cols.append((model.heading(D.t, D.delta, psi0, r0, r_dot0 + dd) - base) / dd)
    S = np.column_stack(cols)
    n = D.n_train
    if not np.all(np.isfinite(S)) or not np.all(np.isfinite(base)):
        return base
    coef, *_ = np.linalg.lstsq(S[:n], D.psi[:n] - base[:n], rcond=None)
    return base + S @ coef


def pem_innovations(run, D) -> tuple[np.ndarray, float]:
    """(innovations ε over the training part, noise pole c) of a free run under the ARIMA(0,1,1) noise model.

    c minimises the innovations' variance (the prediction-error estimate of the noise model
    for this structure); c = 1 is plain output error.
    """
    e = D.psi[:D.n_train] - run[:D.n_train]
    if not np.all(np.isfinite(e)):
        return np.full(e.size, np.inf), 1.0
    cost = lambda c: float(np.mean(whiten(e, c) ** 2))  # noqa: E731
    sol = minimize_scalar(cost, bounds=(0.0, 1.0 - 1e-9), method="bounded", options={"xatol": 1e-5})
    c = float(sol.x) if sol.fun < cost(1.0) else 1.0
    return whiten(e, c), c


def _fit(meas, pred) -> float:
    spread = np.linalg.norm(meas - np.mean(meas))
    err = pred - meas
    return float(100.0 * (1.0 - np.linalg.norm(err - np.mean(err)) / spread)) if spread > 0 else 0.0


def _row(name, res, D):
    run = anchored_run(res.model, D)
    eps, c = pem_innovations(run, D)
    n = eps.size
    # floored at a relative 1e-5 of the heading's spread: below it the residual is the simulation's
    # own rounding (a noise-free log), where any extra parameter would "win" by digits
    floor = (LIKELIHOOD_FLOOR * float(np.std(D.psi[:D.n_train]))) ** 2
    mse = max(float(np.mean(eps * eps)), floor)
    k = N_PARAMS[name] + STATES[name] + 1
    log_l = -0.5 * n * np.log(max(mse, 1e-300)) if np.isfinite(mse) else -np.inf
    n_train = D.n_train
    held = run[n_train:]
    meas = D.psi[n_train:]
    # held-out: the training offset is kept (fitted on the training part); scored as fit % of the held-out heading
    spread = np.linalg.norm(meas - np.mean(meas))
    held_fit = float(100.0 * (1.0 - np.linalg.norm(held - meas) / spread)) if spread > 0 else 0.0
    return {"structure": name, "parameters": N_PARAMS[name],
            "heading_fit_percent": res.metrics.get("heading_fit_percent"),
            "heading_fit_whole_percent": res.metrics.get("heading_fit_whole_percent"),
            "heading_fit_held_out_anchored_percent": held_fit,
            "heading_fit_whole_offset_free_percent": _fit(D.psi, run),
            "prediction_fit_percent": res.metrics.get("prediction_fit_percent"),
            "log_likelihood": float(log_l), "noise_pole_c": c, "innovations_rms_deg": float(np.rad2deg(np.sqrt(mse))),
            "aic": float(-2.0 * log_l + 2 * k), "bic": float(-2.0 * log_l + k * np.log(n)),
            "K_over_T_sign": _sign(res), "warnings": len(res.warnings),
            "n3_interval": (res.ci95 or {}).get("n3") if name == NONLINEAR_SECOND else None}


def _slack(first_fit: float) -> float:
    return max(HELD_OUT_FLOOR, HELD_OUT_SLACK * (100.0 - first_fit))


def _vetoes(r, f) -> list[str]:
    out = []
    if r["K_over_T_sign"] != f["K_over_T_sign"]:
        out.append("its K/T has the opposite sign")
    key = "heading_fit_held_out_anchored_percent"
    need = f[key] - _slack(f[key])
    if not r[key] >= need:
        out.append(f"its held-out free run fits {r[key]:.1f} %, below first-order's {f[key]:.1f} % less "
                   f"{_slack(f[key]):.2g} points")
    key = "heading_fit_whole_percent"  # the overlay the user looks at: never worse than first-order's
    if r[key] is not None and f[key] is not None and not r[key] >= f[key]:
        out.append(f"its whole-run free run fits {r[key]:.1f} %, below first-order's {f[key]:.1f} %")
    if r.get("n3_interval") is not None and not r["n3_interval"][0] > 0:
        lo, hi = r["n3_interval"]
        out.append(f"its cubic n3 is not distinguishable from 0 (95 % [{lo:.3g}, {hi:.3g}] s²)")
    return out


def select(results: dict, failures: dict, D) -> tuple:
    """(the chosen structure's result, ``selection`` = {chosen, why, rows, failures, n, criterion}, the
    Findings the choice adds to it): the ``auto`` result is made of these
    (:func:`~workbench.identification.assembly.finish`, which adds the verdict)."""
    first = results[FIRST]
    rows = {name: _row(name, res, D) for name, res in results.items()}
    f = rows[FIRST]
    chosen, why = FIRST, []
    for name in (NONLINEAR, SECOND, NONLINEAR_SECOND):
        if name not in rows:
            continue
        r, c = rows[name], rows[chosen]
        gain = c["bic"] - r["bic"]
        vetoes = _vetoes(r, f)
        if gain <= BIC_STRONG:
            why.append(f"not {name}: BIC {r['bic']:.1f} vs {chosen}'s {c['bic']:.1f} (lower by {gain:.1f}, "
                       f"needs > {BIC_STRONG:g})")
        elif vetoes:
            why.append(f"not {name}, although its BIC is lower by {gain:.1f}: " + "; ".join(vetoes))
        else:
            lr = 2.0 * (r["log_likelihood"] - c["log_likelihood"])
            why.append(f"{name} over {chosen}: BIC lower by {gain:.1f} (2·ΔlnL = {lr:.1f} for "
                       f"{r['parameters'] - c['parameters']} more parameters), held-out free run "
                       f"{r['heading_fit_held_out_anchored_percent']:.1f} % vs first-order's "
                       f"{f['heading_fit_held_out_anchored_percent']:.1f} %")
            chosen = name
    for name, msg in failures.items():
        why.append(f"not {name}: {msg}")
    res = results[chosen]
    table = {"chosen": chosen, "why": f"{chosen} — " + "; ".join(why) if why else chosen,
             "rows": list(rows.values()), "failures": dict(failures), "n": int(D.n_train),
             "criterion": (f"BIC of the prediction-error innovations (ARIMA(0,1,1) noise model, ψ0 and r0 "
                           f"refitted) lower by more than {BIC_STRONG:g}; vetoes: held-out free run within "
                           f"{HELD_OUT_SLACK:g} of first-order's misfit (≥ {HELD_OUT_FLOOR:g} points), "
                           f"whole-run free run ≥ first-order's, same sign of K/T, n3 ≠ 0")}
    found = [compare_with_first(res, first, selected=True)] if chosen != FIRST else []
    nl = results.get(NONLINEAR)
    if chosen == FIRST and nl is not None and (nl.ci95 or {}).get("n3/T", [0.0])[0] > 0:
        found.append(Findings(warnings=(
            f"the nonlinear fit finds a cubic yaw damping n3/T = {nl.model.n3_over_T:.3g} s (95 % "
            f"[{nl.ci95['n3/T'][0]:.3g}, {nl.ci95['n3/T'][1]:.3g}]): the first-order T is an equivalent "
            f"constant for the yaw rates of this run, not the ship's linear T at r = 0 "
            f"(nonlinear: 1/T = {nl.model.n1_over_T:.3g} 1/s)",)))
    return res, table, found
