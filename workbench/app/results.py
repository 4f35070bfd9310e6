"""Identification results as the page shows them: table, overlay series, JSON payload.

The table compares the identified K, T1, T2, T3 (and T = T1 + T2 − T3) with
the nominal values the data were simulated with (none for an uploaded
log), with the validation metrics of Eq. 32–33 and the heading fit on the
last 40 %. Methods that fit heading directly (output error) return no ψ'''
series; :func:`overlay_series` then forms the model's ψ''' from the core's
plant response to the measured rudder and the log's ψ''' from the core's ESO,
so every method gets both overlays.
"""

from __future__ import annotations

import numpy as np

from .. import metrics
from ..identification import IdentificationResult, IdentifyOptions
from ..observers import eso_estimate
from ..records import Log, split_index
from ..simulation import plant_response
from ..vessels import NomotoParams

PARAMETERS = (("K", "K (1/s)"), ("T1", "T1 (s)"), ("T2", "T2 (s)"), ("T3", "T3 (s)"), ("T", "T = T1+T2−T3 (s)"))


def _value(obj, name: str) -> float:
    if name == "T":
        return obj.T1 + obj.T2 - obj.T3
    return float(getattr(obj, name))


def relative_errors(result: IdentificationResult, nominal: NomotoParams | None) -> dict:
    """Identified minus nominal, per cent of nominal, for K, T1, T2, T3, T."""
    if nominal is None:
        return {}
    return {name: metrics.relative_error_percent(_value(result, name), _value(nominal, name))
            for name, _ in PARAMETERS}


def overlay_series(result: IdentificationResult, log: Log, options: IdentifyOptions) -> dict:
    """Validation-window series for both overlays, in rad units.

    Keys ``t_val``, ``r_ddot_target``, ``r_ddot_pred``, ``heading_val``,
    ``heading_sim``; taken from the result where it has them.
    """
    series = {k: np.asarray(v, dtype=float) for k, v in (result.series or {}).items() if v is not None}
    split = split_index(len(log), options.train_fraction)
    if "t_val" not in series:
        series["t_val"] = log.t[split:]
    if ("r_ddot_pred" not in series or "r_ddot_target" not in series) and result.structure == "second-order" \
            and result.T2 > 0:
        params = NomotoParams(result.K, result.T1, result.T2, result.T3, T_m=1.0, k_p=0.0, name="identified")
        # Whole log from its start, so the validation part carries no start-up transient of its own.
        _, _, _, r_ddot_model = plant_response(params, log.t, log.rudder, delta_bias=_rudder_offset(result))
        target = eso_estimate(log.heading, log.dt, options.eso_omega0, options.eso_discretisation).r_ddot
        series["r_ddot_pred"] = r_ddot_model[split:]
        series["r_ddot_target"] = target[split:]
        series["r_ddot_source"] = "model ψ''' from the measured rudder; target ψ''' from the ESO"
    n = len(series["t_val"])
    return {k: (v[-n:] if isinstance(v, np.ndarray) else v) for k, v in series.items()}


def _rudder_offset(result: IdentificationResult) -> float:
    """Rudder offset (rad) the identified model simulates with (a regression's intercept as its equivalent)."""
    return float(result.model.rudder_offset)


def validation_metrics(result: IdentificationResult, series: dict) -> dict:
    """Result metrics, completed with ψ''' RMSE and R² of the overlay series when missing."""
    out = dict(result.metrics or {})
    if "rmse_r_ddot" not in out and "r_ddot_pred" in series:
        out["rmse_r_ddot"] = metrics.rmse(series["r_ddot_target"], series["r_ddot_pred"])
        out["r2_r_ddot"] = metrics.r2(series["r_ddot_target"], series["r_ddot_pred"])
    if "heading_fit_percent" not in out and "heading_sim" in series:
        out["heading_fit_percent"] = metrics.fit_percent(series["heading_val"], series["heading_sim"])
    return out


def _fmt(value: float) -> str:
    return "—" if value is None or not np.isfinite(value) else f"{value:.5g}"


def results_markdown(result: IdentificationResult, nominal: NomotoParams | None, mets: dict,
                     source: str, samples: int) -> str:
    """The results table and metrics as Markdown."""
    errors = relative_errors(result, nominal)
    ci = result.ci95 or {}
    lines = [f"**{result.method}** on {source} ({samples} samples; fit on the first 60 %, "
             f"validated on the last 40 %; {result.runtime_s:.2f} s)", "",
             "| | nominal | identified | error | 95 % interval |", "|---|---|---|---|---|"]
    for name, label in PARAMETERS:
        nominal_value = _fmt(_value(nominal, name)) if nominal is not None else "—"
        error = f"{errors[name]:+.3g} %" if name in errors else "—"
        interval = ci.get(name)
        interval = f"{interval[0]:.6g} … {interval[1]:.6g}" if interval is not None else "—"
        lines.append(f"| {label} | {nominal_value} | {_fmt(_value(result, name))} | {error} | {interval} |")
    lines.append("")
    parts = []
    if "rmse_r_ddot" in mets:
        parts.append(f"ψ''' RMSE {np.rad2deg(mets['rmse_r_ddot']):.3g} deg/s³")
    if "r2_r_ddot" in mets:
        parts.append(f"R² {mets['r2_r_ddot']:.5f}")
    if "heading_fit_percent" in mets:
        parts.append(f"heading fit {mets['heading_fit_percent']:.3f} %")
    if parts:
        lines.append("Validation: " + " · ".join(parts))
    for warning in result.warnings or []:
        lines.append(f"\n**Warning:** {warning}")
    return "\n".join(lines)


def results_payload(result: IdentificationResult, nominal: NomotoParams | None, mets: dict,
                    source: str, log: Log) -> dict:
    """What "Download results JSON" writes: the CLI's identify JSON plus nominal values and errors."""
    out = result.to_json()
    out["metrics"] = {k: (float(v) if isinstance(v, (int, float, np.floating)) else v) for k, v in mets.items()}
    out["nominal"] = None if nominal is None else nominal.as_dict()
    out["relative_error_percent"] = relative_errors(result, nominal)
    out["log"] = {"source": source, "samples": len(log), "dt_s": log.dt,
                  "duration_s": float(log.t[-1] - log.t[0])}
    return out
