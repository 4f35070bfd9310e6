"""Monte Carlo comparison of every identification method against the truth and the Cramér–Rao bound.

For each case (vessel × sensor noise × excitation × outlier share) the
simulator (article Eq. 1, 3, 5; method.md §1) produces ``len(seeds)`` logs
with independent noise; every method identifies K, T1, T2, T3 (article
Step 4: the first :data:`TRAIN_FRACTION` = 60 % train). Reported per method and case:

* ``bias_percent`` — mean relative error, % (the article's Table 5 measure),
  for K, T1, T2, T3 and the first-order constant T = T1 + T2 − T3; the
  first-order and nonlinear structures (and ``auto`` when it selects one)
  are scored on K and T only, their T1, T2, T3 count as not estimated;
* ``rmse_percent`` — relative RMSE over the seeds, %;
* ``rmse_over_crb`` — RMSE divided by the Cramér–Rao standard deviation of
  the experiment (1 = as good as any unbiased estimator can be);
* ``failures`` — logs where the method found no real Nomoto model
  (:class:`~workbench.errors.NotIdentifiableError`); ``runtime_s`` — mean.

The bound (``crb_percent``), over the same training samples the methods
fit, is the exact closed-loop one of method.md §7 when the excitation is a
set-point: ψ and δ both measured, set-point, gear and autopilot gain known,
the autopilot fed by the noisy heading as in the simulation
(:func:`~workbench.identification.quality.loop_bound.crb_closed_loop_exact`); for
open-loop manoeuvres such as the zigzag it is the heading-given-rudder
bound (:func:`~workbench.identification.quality.uncertainty.crb_output_error`, true
rudder). Noise σ applies to both heading and rudder sensors, in degrees.
"""

from __future__ import annotations

import html
import math
import time
import warnings

import numpy as np

from workbench.errors import InvalidParametersError, NotIdentifiableError
from workbench.identification import IdentifyOptions, get, methods as registered_methods
from workbench.identification.quality.loop_bound import crb_closed_loop_exact
from workbench.identification.quality.uncertainty import crb_output_error
from workbench.data import metrics
from workbench.data.checks import finite_or_none
from workbench.data.records import split_index
from workbench.ship.fleet import vessel_named


NAMES = ("K", "T1", "T2", "T3")
#: Scored per method: the four parameters and the first-order constant T.
SCORED = NAMES + ("T",)
#: Article durations (Table 3): cargo 6000 s, patrol 900 s; others like the cargo ship.
BASE_DURATION_S = {"cargo": 6000.0, "patrol": 900.0}
DT = 0.02
#: Share of each log the methods fit on and the bound is computed over (article Step 4).
TRAIN_FRACTION = 0.6


def _simulate(vessel, excitation_name, noise_deg, outliers, seed, duration_s):
    from workbench.experiments import excitation
    from workbench.simulation import run as simulation
    from workbench.ship.sensors import SensorModel

    params = vessel_named(vessel).params
    exc = excitation.from_name(excitation_name, params, seed=seed)
    sensor = SensorModel(heading_sigma_deg=noise_deg, rudder_sigma_deg=noise_deg,
                         outlier_fraction=outliers, seed=1000 + seed)
    return simulation.run(params, exc, duration_s, DT, sensor=sensor)


def _crb(traj, noise_deg):
    """(CRB std per parameter in %, form) for the experiment of ``traj``."""
    p = traj.params
    if noise_deg <= 0:
        return {k: 0.0 for k in NAMES}, "none (noise-free)"
    sigma = math.radians(noise_deg)
    if np.all(np.isfinite(traj.psi_set)):
        std = crb_closed_loop_exact(p, traj.t, traj.psi_set, sigma, sigma, TRAIN_FRACTION)
        form = "closed loop: ψ and δ from the known set-point, noisy heading fed back"
    else:
        n = split_index(len(traj), TRAIN_FRACTION)
        std = crb_output_error(p.K, p.T1, p.T2, p.T3, traj.delta[:n], traj.dt, sigma, sigma)
        form = "heading given the true rudder"
    return {k: 100.0 * std[k] / abs(getattr(p, k)) for k in NAMES}, form


def _seed_list(seeds) -> list:
    """``seeds`` (a count, or an iterable of non-negative integers) as a non-empty list of ints."""
    if isinstance(seeds, range) and seeds.start == 0 and seeds.step == 1:
        seeds = seeds.stop  # range(n) from the command line: report n itself
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        if seeds < 1:
            raise InvalidParametersError(f"the number of seeds must be a positive integer, got {seeds}")
        return list(range(int(seeds)))
    try:
        out = list(seeds)
    except TypeError:
        raise InvalidParametersError(f"seeds must be a positive count or a list of seeds, got {seeds!r:.60}") from None
    bad = [s for s in out if isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0]
    if bad or not out:
        raise InvalidParametersError(f"seeds must be one or more non-negative integers, got {out!r:.60}")
    return [int(s) for s in out]


def comparison_grid(vessels=("cargo", "patrol"), noise_deg=(0.0, 0.1, 0.3),
                    excitations=("sinusoid", "multisine", "zigzag"), seeds=range(20), methods=None,
                    outliers=(0.0, 0.02), duration_scale: float = 1.0, quick: bool = False) -> dict:
    """The grid :func:`run_comparison` runs (``quick``: patrol, noise 0 and 0.1°, multisine, no
    outliers, ≤ 2 seeds, a quarter of the duration, ``svf-ls``, ``svf-iv``, ``output-error``, ``auto``)."""
    if quick:
        vessels, noise_deg, excitations, outliers = ("patrol",), (0.0, 0.1), ("multisine",), (0.0,)
        seeds = _seed_list(seeds)[:2]
        duration_scale = 0.25 * duration_scale
        methods = methods or ("svf-ls", "svf-iv", "output-error", "auto")
    return {"vessels": tuple(vessels), "noise_deg": tuple(noise_deg), "excitations": tuple(excitations),
            "seeds": _seed_list(seeds), "outliers": tuple(outliers), "duration_scale": duration_scale,
            "methods": list(methods) if methods is not None else list(registered_methods())}


def run_comparison(vessels=("cargo", "patrol"), noise_deg=(0.0, 0.1, 0.3),
                   excitations=("sinusoid", "multisine", "zigzag"), seeds=range(20), methods=None,
                   outliers=(0.0, 0.02), duration_scale: float = 1.0, quick: bool = False,
                   abc: bool = False, runner=None, progress=None) -> dict:
    """Run the Monte Carlo grid; a JSON-ready dict (see the module docstring).

    Parameters
    ----------
    vessels, noise_deg, excitations, outliers : the grid (noise σ in degrees on
        heading and rudder; outliers as a share of heading samples).
    seeds : noise (and multisine phase) seeds, one log each; or their number n (seeds 0 … n−1).
    methods : registry names; None = every registered method.
    duration_scale : multiplies the article durations (cargo 6000 s, patrol 900 s).
    quick : a small grid for a smoke test: patrol only, noise 0 and 0.1°, the
        multisine, no outliers, at most 2 seeds, a quarter of the duration and
        the three methods ``svf-ls``, ``svf-iv``, ``output-error``.
    abc : tune the LS-SVR C by the bee colony (slow) instead of the leave-one-out grid.
    runner : where the (case, seed) tasks run (:func:`workbench.studies.cluster.runner`;
        default this process); every seed's log is simulated from its seed alone, so the
        numbers do not depend on where or in which order the tasks run.
    progress : ``progress(done, total)`` after each (case, seed) task.
    """
    from workbench.studies.cluster import InProcess

    g = comparison_grid(vessels, noise_deg, excitations, seeds, methods, outliers, duration_scale, quick)
    vessels, noise_deg, excitations, seeds = g["vessels"], g["noise_deg"], g["excitations"], g["seeds"]
    outliers, duration_scale, names = g["outliers"], g["duration_scale"], g["methods"]
    options = IdentifyOptions(abc=abc, train_fraction=TRAIN_FRACTION)
    started = time.perf_counter()
    grid = [(vessel, exc_name, float(noise), float(share), BASE_DURATION_S.get(vessel, 6000.0) * duration_scale)
            for vessel in vessels for exc_name in excitations for noise in noise_deg for share in outliers]
    # The bound depends on the case, not the seed: the task of each case's first seed computes it.
    tasks = [(*case, seed, names, options, k == 0) for case in grid for k, seed in enumerate(seeds)]
    runner = InProcess() if runner is None else runner
    done = runner.map(seed_task, tasks, progress=progress)
    cases = [_case(vessel_named(case[0]).params, *case, done[i * len(seeds):(i + 1) * len(seeds)], names)
             for i, case in enumerate(grid)]
    return {"settings": {"vessels": list(vessels), "noise_deg": [float(x) for x in noise_deg],
                         "excitations": list(excitations), "outliers": [float(x) for x in outliers],
                         "seeds": len(seeds), "methods": names, "dt_s": DT,
                         "duration_scale": duration_scale, "train_fraction": TRAIN_FRACTION,
                         "noise_applies_to": "heading and rudder sensors"},
            "cases": cases, "runtime_s": time.perf_counter() - started}


def seed_task(vessel, exc_name, noise, share, duration, seed, names, options, with_bound) -> dict:
    """One log of one case, identified by every method: a task of the grid (a Dask task on a cluster).

    Per method: ``errors`` (relative errors, :func:`_relative_errors`; None when the method found
    no model), ``runtime_s``, ``structure``; ``crb`` = (CRB std %, form) when ``with_bound``.
    """
    params = vessel_named(vessel).params
    traj, log = _simulate(vessel, exc_name, noise, share, seed, duration)
    out = {"crb": _crb(traj, noise) if with_bound else None, "methods": {}}
    for m in names:
        t0 = time.perf_counter()
        try:
            res = get(m)(log, options)
        except NotIdentifiableError:
            out["methods"][m] = {"errors": None, "structure": None, "runtime_s": time.perf_counter() - t0}
            continue
        out["methods"][m] = {"errors": _relative_errors(res, params), "structure": res.structure,
                             "runtime_s": time.perf_counter() - t0}
    return out


def _case(params, vessel, exc_name, noise, share, duration, done, names):
    """The case's scores from its seeds' task results (in seed order)."""
    crb, form = done[0]["crb"]
    out = {}
    for m in names:
        per_seed = [d["methods"][m] for d in done]
        errors = [r["errors"] for r in per_seed if r["errors"] is not None]
        structures = [r["structure"] for r in per_seed if r["errors"] is not None]
        runtimes = [r["runtime_s"] for r in per_seed]
        e = np.array(errors) if errors else np.full((0, 5), np.nan)
        with np.errstate(invalid="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # a parameter no run estimated: NaN, then null
            bias = np.nanmean(e, axis=0) if len(e) else np.full(5, np.nan)
            rmse = metrics.rms(e, axis=0) if len(e) else np.full(5, np.nan)
        out[m] = {
            "bias_percent": {k: finite_or_none(v) for k, v in zip(SCORED, bias)},
            "rmse_percent": {k: finite_or_none(v) for k, v in zip(SCORED, rmse)},
            "rmse_over_crb": {k: finite_or_none(r / crb[k]) if crb[k] > 0 else None for k, r in zip(NAMES, rmse)},
            "structures": {s: structures.count(s) for s in sorted(set(structures))},
            "failures": len(per_seed) - len(errors), "n": len(errors),
            "runtime_s": finite_or_none(float(np.mean(runtimes))) if runtimes else None,
        }
    return {"vessel": vessel, "excitation": exc_name, "noise_deg": noise, "outliers": share,
            "duration_s": duration, "crb_percent": crb, "crb_form": form, "methods": out}


def _relative_errors(res, params) -> list:
    """100·(estimate − truth)/|truth| for K, T1, T2, T3, T; NaN for what the structure does not estimate."""
    truth = [getattr(params, k) for k in NAMES] + [params.T_first_order]
    if res.structure == "second-order":
        est = [res.K, res.T1, res.T2, res.T3, res.T]
    else:  # first-order or nonlinear (linearised): K and the first-order T
        est = [res.K, np.nan, np.nan, np.nan, res.T1]
    return [100.0 * (e - t) / abs(t) for e, t in zip(est, truth)]


def _fmt(v, width=9):
    if v is None:
        return "—".rjust(width)
    return (f"{v:.3g}" if 1e-3 <= abs(v) < 1000 or v == 0 else f"{v:.1e}").rjust(width)


def format_table(result: dict) -> str:
    """One block per case: relative RMSE (%) and RMSE/CRB per parameter, bias, failures, time."""
    s = result["settings"]
    lines = [f"Monte Carlo comparison: {s['seeds']} seeds per case, Δt {s['dt_s']} s, "
             f"first {100 * s['train_fraction']:g} % train (the bound too); "
             f"noise σ on {s['noise_applies_to']}.",
             "RMSE % = relative RMSE of the estimate over the seeds; ×CRB = RMSE / Cramér–Rao std "
             "(1 is the best possible); bias % = mean relative error."]
    for case in result["cases"]:
        lines.append("")
        lines.append(f"{case['vessel']}, {case['excitation']}, noise {case['noise_deg']:g}°, "
                     f"outliers {100 * case['outliers']:g} %, {case['duration_s']:g} s")
        crb = case["crb_percent"]
        if case["noise_deg"] > 0:
            lines.append("  CRB std %      " + "".join(_fmt(crb[k]) for k in NAMES) + f"   ({case['crb_form']})")
        lines.append("  method         " + "".join(f"{k + ' %':>9}" for k in SCORED)
                     + "".join(f"{k + ' ×CRB':>9}" for k in NAMES) + "  max|bias|%  fail  time s")
        for m, r in case["methods"].items():
            bias = [abs(v) for v in r["bias_percent"].values() if v is not None]
            lines.append(f"  {m:<14} " + "".join(_fmt(r["rmse_percent"][k]) for k in SCORED)
                         + "".join(_fmt(r["rmse_over_crb"][k], 9) for k in NAMES)
                         + f"  {_fmt(max(bias) if bias else None, 10)}  {r['failures']:>4}"
                         + f"  {_fmt(r['runtime_s'], 6)}"
                         + ("  " + ", ".join(f"{s} ×{c}" for s, c in r["structures"].items())
                            if set(r["structures"]) - {"second-order"} else ""))
    lines.append("")
    lines.append(f"total {result['runtime_s']:.1f} s")
    return "\n".join(lines)


_COLOURS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf", "#7f7f7f")


def _panel(cases, vessel, exc, share, param, methods, w=300, h=200) -> str:
    """SVG: relative RMSE (log scale) vs noise for one vessel/excitation/outlier share/parameter."""
    sel = sorted((c for c in cases if c["vessel"] == vessel and c["excitation"] == exc
                  and c["outliers"] == share and c["noise_deg"] > 0), key=lambda c: c["noise_deg"])
    pad = 40
    title = html.escape(f"{vessel} · {exc} · {100 * share:g} % outliers · {param}")
    parts = [f'<svg width="{w}" height="{h}" xmlns="http://www.w3.org/2000/svg" style="font:10px sans-serif">',
             f'<text x="{w / 2}" y="12" text-anchor="middle">{title}</text>']
    series = {m: [(c["noise_deg"], c["methods"][m]["rmse_percent"][param]) for c in sel] for m in methods}
    series["CRB"] = [(c["noise_deg"], c["crb_percent"][param]) for c in sel]
    values = [v for pts in series.values() for _, v in pts if v is not None and v > 0]
    if not sel or not values:
        parts.append(f'<text x="{w / 2}" y="{h / 2}" text-anchor="middle">no noisy cases</text></svg>')
        return "".join(parts)
    xs = [c["noise_deg"] for c in sel]
    x0, x1 = min(xs), max(xs) if max(xs) > min(xs) else min(xs) * 2
    y0, y1 = math.floor(math.log10(min(values))), math.ceil(math.log10(max(values)))
    y1 = y1 if y1 > y0 else y0 + 1
    px = lambda x: pad + (w - pad - 10) * (x - x0) / (x1 - x0)  # noqa: E731
    py = lambda y: h - 25 - (h - 45) * (math.log10(y) - y0) / (y1 - y0)  # noqa: E731
    parts.append(f'<rect x="{pad}" y="20" width="{w - pad - 10}" height="{h - 45}" fill="none" stroke="#999"/>')
    for e in range(y0, y1 + 1):
        parts.append(f'<text x="{pad - 3}" y="{py(10 ** e) + 3}" text-anchor="end">{10 ** e:g}%</text>')
    for x in xs:
        parts.append(f'<text x="{px(x)}" y="{h - 12}" text-anchor="middle">{x:g}°</text>')
    for i, (m, pts) in enumerate(series.items()):
        pts = [(x, v) for x, v in pts if v is not None and v > 0]
        if not pts:
            continue
        colour = "#000" if m == "CRB" else _COLOURS[i % len(_COLOURS)]
        dash = ' stroke-dasharray="4 3"' if m == "CRB" else ""
        coords = " ".join(f"{px(x):.1f},{py(v):.1f}" for x, v in pts)
        parts.append(f'<polyline points="{coords}" fill="none" stroke="{colour}" stroke-width="1.5"{dash}>'
                     f'<title>{html.escape(m)}</title></polyline>')
    parts.append("</svg>")
    return "".join(parts)


def write_plot(result: dict, path) -> None:
    """HTML page (inline SVG, no dependencies): relative RMSE vs noise per parameter, CRB dashed."""
    cases = result["cases"]
    methods = result["settings"]["methods"]
    legend = " ".join(f'<span style="color:{_COLOURS[i % len(_COLOURS)]}">■ {html.escape(m)}</span>'
                      for i, m in enumerate(methods)) + ' <span>- - CRB</span>'
    body = [f"<h1>Identification error vs sensor noise</h1><p>{legend}</p>"]
    keys = sorted({(c["vessel"], c["excitation"], c["outliers"]) for c in cases})
    for vessel, exc, share in keys:
        body.append("<div>" + "".join(_panel(cases, vessel, exc, share, p, methods) for p in NAMES) + "</div>")
    page = ("<!doctype html><html><head><meta charset='utf-8'><title>Nomoto identification comparison"
            "</title></head><body style='font-family:sans-serif'>" + "".join(body) + "</body></html>")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(page)
