"""Identification results as the page shows them: table, overlay series, JSON payload.

The table compares the identified K, T1, T2, T3 (and T = T1 + T2 − T3) with
the values the data were simulated with (none for an uploaded log), each
with as many digits as its 95 % interval supports, and a mark for whether
the interval covers the truth. Beside the heading fit on the last 40 % it
gives the noise floor: the fit an exact model would reach when only the
sensor's white heading noise is left, 100·(1 − σψ·√n/‖y − ȳ‖). The ψ'''
comparison of Eq. 32–33 is shown only for noise-free data, where it tests
the model; under noise it tests the observer. The overlays are the
identification result's own (:class:`workbench.identification.result.Overlay`):
the app draws them and computes no model response of its own.
"""

from __future__ import annotations

import numpy as np

from workbench.data import metrics
from workbench.identification import IdentificationResult, IdentifyOptions
from workbench.data.records import Log, split_index
from workbench.identification.quality.noise import sensor_sigma
from workbench.ship.vessels import NomotoParams, first_order_T
from workbench.app.state.text import escape_markdown

PARAMETERS = (("K", "K (1/s)"), ("T1", "T1 (s)"), ("T2", "T2 (s)"), ("T3", "T3 (s)"), ("T", "T (s)"))


def _value(obj, name: str) -> float:
    if name == "T":
        return first_order_T(obj.T1, obj.T2, obj.T3)
    return float(getattr(obj, name))


def relative_errors(result: IdentificationResult, nominal: NomotoParams | None) -> dict:
    """Identified minus nominal, per cent of nominal, for K, T1, T2, T3, T."""
    if nominal is None:
        return {}
    return {name: metrics.relative_error_percent(_value(result, name), _value(nominal, name))
            for name, _ in PARAMETERS}


def overlay_series(result: IdentificationResult, log: Log, options: IdentifyOptions) -> dict:
    """The result's own overlay on the validation window (rad units), with its labels.

    Keys ``t_val``, ``heading_val``, ``heading_sim`` and, where the method
    provides a meaningful ψ''' target, ``r_ddot_target``, ``r_ddot_pred``;
    ``heading_label`` and ``r_ddot_label`` say what the predictions are. The
    app draws what the identification returns and computes nothing of its own.
    """
    overlay = result.overlay
    drawn = overlay.validation_series() if overlay is not None else {}
    series = {k: np.asarray(v, dtype=float) for k, v in drawn.items() if v is not None}
    if "t_val" not in series:
        series["t_val"] = log.t[split_index(len(log), options.train_fraction):]
    n = len(series["t_val"])
    out = {k: v[-n:] for k, v in series.items()}
    out["heading_label"] = getattr(overlay, "heading_label", None) or "identified model, free run"
    out["r_ddot_label"] = getattr(overlay, "r_ddot_label", None) or "identified model"
    return out


def validation_metrics(result: IdentificationResult, series: dict) -> dict:
    """Result metrics, completed with ψ''' RMSE and R² of the overlay series when missing."""
    out = dict(result.metrics or {})
    if "rmse_r_ddot" not in out and "r_ddot_pred" in series:
        out["rmse_r_ddot"] = metrics.rmse(series["r_ddot_target"], series["r_ddot_pred"])
        out["r2_r_ddot"] = metrics.r2(series["r_ddot_target"], series["r_ddot_pred"])
    if "heading_fit_percent" not in out and "heading_sim" in series:
        out["heading_fit_percent"] = metrics.fit_percent(series["heading_val"], series["heading_sim"])
    return out




def complete_metrics(mets: dict, series: dict, log: Log, options: IdentifyOptions,
                     result: IdentificationResult | None = None) -> dict:
    """Add the heading noise floor and whether the ψ''' comparison means anything."""
    out = dict(mets)
    if "heading_val" in series:
        sigma, source = heading_noise_sigma(log, result)
        out["heading_sigma_rad"], out["heading_sigma_source"] = sigma, source
        out["heading_fit_floor_percent"] = metrics.noise_floor_fit(series["heading_val"], sigma)
        out["r_ddot_meaningful"] = bool(np.rad2deg(sigma) < R_DDOT_NOISE_LIMIT_DEG)
    out["r_ddot_omega0"] = float(options.eso_omega0)
    return out


def _fmt(value: float, digits: int = 4) -> str:
    return "—" if value is None or not np.isfinite(value) else f"{value:.{digits}g}"


def shown_with(value: float, digits: int):
    """A formatter for ``value`` and its interval ends: the decimals that give ``value`` its
    ``digits`` significant digits, the same for all three (so 0.095 … 0.12 reads 0.095 … 0.120,
    never one end with one significant digit beside one with two); e-notation for extremes."""
    if value is None or not np.isfinite(value) or value == 0 or not 1e-4 <= abs(value) < 1e6:
        return lambda x: _fmt(x, digits)
    decimals = max(0, digits - 1 - int(np.floor(np.log10(abs(value)))))
    return lambda x: "—" if x is None or not np.isfinite(x) else f"{x:.{decimals}f}"


def significant_digits(value: float, interval) -> int:
    """Digits that show ``value`` down to the 95 % half-width's first significant digit (its
    second when that digit is 1 or 2, as uncertainties are usually quoted), within 2 … 6."""
    if interval is None or not np.isfinite(value) or value == 0:
        return 4
    half = abs(interval[1] - interval[0]) / 2
    if not np.isfinite(half) or half <= 0:
        return 6
    top = np.floor(np.log10(half))
    extra = 1 if half / 10 ** top < 3 else 0
    return int(np.clip(np.floor(np.log10(abs(value))) - top + 1 + extra, 2, 6))


def heading_noise_sigma(log: Log, result: IdentificationResult | None = None) -> tuple[float, str]:
    """(σψ in rad, where it came from): the recording's sensor setting, else the σ the identifier used,
    else the one sensor-σ rule of :func:`~workbench.identification.quality.noise.sensor_sigma`."""
    sigma_deg = log.meta.get("heading_sigma_deg") if isinstance(log.meta, dict) else None
    if sigma_deg is not None:
        return float(np.deg2rad(sigma_deg)), "the sensor setting"
    used = (result.settings or {}).get("sigma_heading") if result is not None else None
    if used is not None and np.isfinite(used):
        return float(used), "estimated from the data"
    return sensor_sigma(log.heading), "estimated from the data"


#: The ψ''' comparison is shown only below this heading noise (deg): above it the ESO's
#: ψ''' is noise amplified about ω0³ and its R² says nothing about the model.
R_DDOT_NOISE_LIMIT_DEG = 0.01


def results_markdown(result: IdentificationResult, nominal: NomotoParams | None, mets: dict,
                     source: str, samples: int) -> str:
    """The results table and metrics as Markdown (short columns, digits set by the intervals)."""
    errors = relative_errors(result, nominal)
    ci = result.ci95 or {}
    lines = [f"**{result.method}** on {source}: {samples} samples, fit on the first 60 %, "
             f"validated on the last 40 % ({result.runtime_s:.2f} s)", "",
             "| | true | identified | 95 % interval | error |", "|---|---|---|---|---|"]
    # the one verdict the command line prints too: structure, why, and whether the intervals hold
    verdict = (result.settings or {}).get("verdict")
    if verdict:
        lines.insert(1, f"\n**Verdict:** {escape_markdown(verdict)}")
    elif result.structure:
        lines.insert(1, f"\nModel: **{result.structure}**")
    for name, label in PARAMETERS:
        interval = ci.get(name)
        value = _value(result, name)
        digits = significant_digits(value, interval)
        true = _fmt(_value(nominal, name), 5) if nominal is not None else "—"
        error = f"{errors[name]:+.2g} %" if name in errors else "—"
        mark = ""
        if interval is not None and nominal is not None:
            mark = " ✓" if interval[0] <= _value(nominal, name) <= interval[1] else " ✗"
        fmt = shown_with(value, digits)
        shown = f"{fmt(interval[0])} … {fmt(interval[1])}{mark}" if interval is not None else "—"
        lines.append(f"| {label} | {true} | {fmt(value)} | {shown} | {error} |")
    lines.append("")
    if "heading_fit_percent" in mets:
        floor = mets.get("heading_fit_floor_percent")
        beside = ""
        if floor is not None and np.isfinite(floor):
            beside = (f"; an exact model would reach **{floor:.1f} %** at this noise "
                      f"(σψ {np.rad2deg(mets['heading_sigma_rad']):.2g}°, {mets['heading_sigma_source']})")
        lines.append(f"Heading fit on the validation window: **{mets['heading_fit_percent']:.1f} %**{beside}")
    if mets.get("r_ddot_meaningful") and "r2_r_ddot" in mets:
        lines.append(f"\nψ''' R² {mets['r2_r_ddot']:.4f} on noise-free data (target from the identification's "
                     f"own ESO at ω0 = {mets['r_ddot_omega0']:g} rad/s, not the Observer tab's)")
    for warning in result.warnings or []:
        lines.append(f"\n**Warning:** {warning}")
    return "\n".join(lines)


def results_payload(result: IdentificationResult, nominal: NomotoParams | None, mets: dict,
                    source: str, log: Log) -> dict:
    """What "Download results JSON" writes: the CLI's identify JSON plus nominal values and errors."""
    out = result.to_dict()
    out["metrics"] = {k: (float(v) if isinstance(v, (int, float, np.floating)) else v) for k, v in mets.items()}
    out["nominal"] = None if nominal is None else nominal.as_dict()
    out["relative_error_percent"] = relative_errors(result, nominal)
    out["log"] = {"source": source, "samples": len(log), "dt_s": log.dt,
                  "duration_s": float(log.t[-1] - log.t[0])}
    return out


def frequency_pair(result: IdentificationResult, nominal: NomotoParams | None):
    """(identified, true or None) frequency evidence of ``result`` on one ω grid, or None when a parameter
    is not finite (:func:`workbench.identification.quality.frequency.frequency_evidence`; the Validation
    tab's Bode and pole–zero views draw it)."""
    from workbench.identification.quality import frequency as fq

    params = result.model.params()
    if not all(np.isfinite(float(v)) for v in params.values()):
        return None
    true_params = None if nominal is None else {k: float(getattr(nominal, k)) for k in (*fq.PARAMETER_NAMES, "n1")}
    omega = fq.omega_grid(params, *([true_params] if true_params else []))
    ev = fq.frequency_evidence(result, omega)
    truth = None if true_params is None else fq.evidence_of(true_params, None, omega, source="true")
    return ev, truth
