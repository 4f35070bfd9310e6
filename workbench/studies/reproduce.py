"""The article's experiment (§4, Table 3) and its Tables 4, 5 and 6, side by side with ours.

Settings from Table 3: Δt = 0.02 s, 6000 s (cargo) / 900 s (patrol), ESO
bandwidth ω0 = 45 rad/s, artificial bee colony for C, first 60 % of samples
to train and the last 40 % to validate. The article gives neither the
sinusoid's amplitude and period nor the noise level: the chosen set-point is
printed with the results, and the noise defaults to zero (``--noise``).
"""

from __future__ import annotations

import time

import numpy as np

from workbench.experiments import excitation
from workbench.data import metrics
from workbench.simulation import run as simulation
from workbench.errors import WorkbenchError
from workbench.identification import IdentifyOptions, identify, methods
from workbench.ship.autopilot import require_stable
from workbench.observers.ekf import ekf_estimate
from workbench.observers.eso import bandwidth_poles, eso_estimate, eso_gains
from workbench.ship.fleet import vessel_named


DT = 0.02
DURATION_S = {"cargo": 6000.0, "patrol": 900.0}
OMEGA0 = 45.0

#: Article Table 5 (identified values) and Table 6 (validation of ψ''').
ARTICLE_TABLE5 = {
    "cargo": {"rw-lssvr": {"T1": 46.21, "T2": 5.960, "T3": 9.751, "K": 0.095},
              "lssvr": {"T1": 46.93, "T2": 6.09, "T3": 9.932, "K": 0.087}},
    "patrol": {"rw-lssvr": {"T1": 2.0896, "T2": 0.3035, "T3": 0.1840, "K": -0.1837},
               "lssvr": {"T1": 2.0231, "T2": 0.297, "T3": 0.1921, "K": -0.189}},
}
ARTICLE_TABLE5_ERRORS = {
    "cargo": {"rw-lssvr": {"T1": 2.689, "T2": -0.6667, "T3": -2.49, "K": 5.23},
              "lssvr": {"T1": 4.289, "T2": 1.5, "T3": -0.68, "K": -3.333}},
    "patrol": {"rw-lssvr": {"T1": 0.1006, "T2": -4.530, "T3": 0.5464, "K": 6.4721},
               "lssvr": {"T1": -3.085, "T2": -6.574, "T3": 4.973, "K": 9.629}},
}
ARTICLE_TABLE6 = {
    "cargo": {"rw-lssvr": {"rmse": 9.9232e-11, "r2": 0.9978}, "lssvr": {"rmse": 17.454e-11, "r2": 0.9961}},
    "patrol": {"rw-lssvr": {"rmse": 544.53e-11, "r2": 0.9974}, "lssvr": {"rmse": 789.04e-11, "r2": 0.9963}},
}
#: Article Table 4: RMSE and R² of ESO and EKF state estimates.
ARTICLE_TABLE4 = {
    "cargo": {"eso": {"psi": (2.3045e-15, 1.0), "r": (2.3045e-11, 0.9999), "r_dot": (3.2407e-8, 0.9732),
                      "delta": (2.3266e-11, 1.0)},
              "ekf": {"psi": (8.9993e-9, 0.9902), "r": (9.9977e-8, 0.9970), "r_dot": (6.4298e-8, 0.9469),
                      "delta": (1.7822e-8, 0.8919)}},
    "patrol": {"eso": {"psi": (2.0021e-14, 1.0), "r": (5.0013e-10, 1.0), "r_dot": (7.324e-8, 0.9651),
                       "delta": (5.2236e-11, 1.0)},
               "ekf": {"psi": (9.6531e-9, 0.9953), "r": (8.4211e-7, float("nan")), "r_dot": (7.0672e-8, 0.9341),
                       "delta": (2.3266e-8, 0.8557)}},
}
STATE_NAMES = {"psi": "ψ (rad)", "r": "ψ' (rad/s)", "r_dot": "ψ'' (rad/s²)", "r_ddot": "ψ''' (rad/s³)",
               "delta": "δ (rad)"}


def _state_scores(truth, estimates: dict, skip: int) -> dict:
    """RMSE and R² of each estimated state against the simulated truth (Table 4)."""
    out = {}
    for name, est in estimates.items():
        y, yhat = getattr(truth, name)[skip:], np.asarray(est)[skip:]
        out[name] = {"rmse": metrics.rmse(y, yhat), "r2": metrics.r2(y, yhat)}
    return out


def run_vessel(name: str, *, noise_deg: float = 0.0, rudder_noise_deg: float = 0.0, seed: int = 0,
               abc: bool = True, method_names=None, excitation_name: str = "sinusoid") -> dict:
    """The whole pipeline for one vessel: simulate, observe, identify with every method, validate.

    ``excitation_name`` ``"sinusoid"`` is the article's set-point; any other
    name of :func:`excitation.from_name` (e.g. ``"multisine"``) shows what the
    same methods do with a persistently exciting one.
    """
    started = time.perf_counter()
    params = vessel_named(name).params
    poles = require_stable(params)
    if excitation_name == "sinusoid":
        setpoint = excitation.article_sinusoid(params)
    else:
        setpoint = excitation.from_name(excitation_name, params, seed=seed)
    sensor = simulation.SensorModel(heading_sigma_deg=noise_deg, rudder_sigma_deg=rudder_noise_deg, seed=seed)
    truth, log = simulation.run(params, setpoint, DURATION_S[name], dt=DT, sensor=sensor)

    # Table 4: observers on the whole record, scored after the ESO start-up (1 s).
    skip = int(round(1.0 / DT))
    gains = eso_gains(bandwidth_poles(OMEGA0))
    eso = eso_estimate(log.heading, DT, gains, discretisation="tustin")
    ekf = ekf_estimate(log, params)
    states = {
        "eso": _state_scores(truth, {"psi": eso.psi, "r": eso.r, "r_dot": eso.r_dot, "r_ddot": eso.r_ddot}, skip),
        "ekf": _state_scores(truth, {"psi": ekf.psi, "r": ekf.r, "r_dot": ekf.r_dot, "delta": ekf.delta},
                             skip),
    }

    options = IdentifyOptions(eso_omega0=OMEGA0, T_m=params.T_m, seed=seed, abc=abc)
    results = {}
    for method in method_names or methods():
        try:
            res = identify(log, method, options)
        except WorkbenchError as exc:
            results[method] = {"error": str(exc)}
            continue
        entry = res.to_dict()
        entry["relative_error_percent"] = metrics.parameter_errors(res.params(), params)
        results[method] = entry
    return {
        "nominal": {k: getattr(params, k) for k in ("K", "T1", "T2", "T3", "T_m", "k_p")},
        "loop_gain": params.loop_gain,
        "closed_loop_poles": [[float(p.real), float(p.imag)] for p in poles],
        "excitation": setpoint.describe(),
        "duration_s": DURATION_S[name], "dt_s": DT, "samples": len(log),
        "noise_deg": {"heading": noise_deg, "rudder": rudder_noise_deg},
        "eso": {"omega0": OMEGA0, "gains": gains.tolist(), "discretisation": "tustin"},
        "states": states,
        "methods": results,
        "article": {"table4": ARTICLE_TABLE4[name], "table5": ARTICLE_TABLE5[name],
                    "table5_relative_error_percent": ARTICLE_TABLE5_ERRORS[name], "table6": ARTICLE_TABLE6[name]},
        "pipeline_s": time.perf_counter() - started,
    }


def run(vessels=("cargo", "patrol"), **kwargs) -> dict:
    return {"vessels": {name: run_vessel(name, **kwargs) for name in vessels}}


def _fmt(x) -> str:
    if x is None or (isinstance(x, float) and not np.isfinite(x)):
        return "—"
    return f"{x:.4g}" if abs(x) >= 1e-3 or x == 0 else f"{x:.3e}"


def format_report(result: dict) -> str:
    """Plain-text tables: ours beside the article's."""
    lines = []
    for name, v in result["vessels"].items():
        lines.append(f"=== {name}: {v['samples']} samples, {v['duration_s']:g} s at Δt {v['dt_s']} s; "
                     f"set-point {v['excitation']}; noise σψ {v['noise_deg']['heading']}°, "
                     f"σδ {v['noise_deg']['rudder']}°")
        poles = ", ".join(f"{re:.4g}{im:+.4g}j" if im else f"{re:.4g}" for re, im in v["closed_loop_poles"])
        lines.append(f"closed-loop poles (loop gain sign(K)·k_p = {v['loop_gain']:g}): {poles}")
        lines.append(f"ESO ω0 = {v['eso']['omega0']} rad/s, gains {', '.join(f'{g:g}' for g in v['eso']['gains'])}"
                     f" ({v['eso']['discretisation']})")
        lines.append("")
        lines.append("Table 4  state estimates        RMSE ours   (article)     R² ours  (article)")
        art4 = v["article"]["table4"]
        for obs in ("eso", "ekf"):
            for state, score in v["states"][obs].items():
                art = art4[obs].get(state, (None, None))
                lines.append(f"  {obs.upper():<4}{STATE_NAMES[state]:<22}{_fmt(score['rmse']):>11} ({_fmt(art[0]):>10})"
                             f"  {_fmt(score['r2']):>9} ({_fmt(art[1])})")
        lines.append("")
        lines.append("Table 5  identified (relative error %)")
        lines.append(f"  {'method':<14}" + "".join(f"{p:>22}" for p in ("K (1/s)", "T1 (s)", "T2 (s)", "T3 (s)")))
        lines.append(f"  {'nominal':<14}" + "".join(f"{v['nominal'][p]:>22.6g}" for p in ("K", "T1", "T2", "T3")))
        for method, r in v["methods"].items():
            if "error" in r:
                lines.append(f"  {method:<14}  not identifiable: {r['error']}")
                continue
            err = r["relative_error_percent"]
            lines.append(f"  {method:<14}" + "".join(f"{r[p]:>12.6g} ({err[p]:+7.3f})" for p in ("K", "T1", "T2", "T3")))
            if method in v["article"]["table5"]:
                art, aerr = v["article"]["table5"][method], v["article"]["table5_relative_error_percent"][method]
                lines.append(f"  {'  article':<14}" + "".join(f"{art[p]:>12.6g} ({aerr[p]:+7.3f})"
                                                             for p in ("K", "T1", "T2", "T3")))
        lines.append("")
        lines.append("Table 6  validation (last 40 %)   RMSE ψ''' (rad/s³)  (article)     R² ψ'''  (article)   heading fit %")
        for method, r in v["methods"].items():
            if "error" in r:
                continue
            m = r.get("metrics", {})
            art = v["article"]["table6"].get(method, {})
            lines.append(f"  {method:<30}{_fmt(m.get('rmse_r_ddot')):>14} ({_fmt(art.get('rmse')):>10})"
                         f"  {_fmt(m.get('r2_r_ddot')):>10} ({_fmt(art.get('r2')):>7})"
                         f"  {_fmt(m.get('heading_fit_percent')):>10}")
        lines.append(f"(whole pipeline {v['pipeline_s']:.2f} s)")
        lines.append("")
    return "\n".join(lines)
