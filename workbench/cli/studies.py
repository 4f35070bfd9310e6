"""The ``identify`` and ``compare`` commands: one log or many, in this process or on a Dask cluster.

``identify LOG`` prints one identification (text or ``--json``);
``identify LOG LOG ...`` (files, folders, globs) prints a table of them
(:mod:`workbench.studies.batch`), ``--json`` a list of single results,
``--out FILE.csv`` the table as CSV. ``--workers N`` / ``--scheduler ADDRESS``
run the logs, or the Monte Carlo grid of ``compare``, as Dask tasks
(:mod:`workbench.studies.cluster`); progress goes to stderr.
"""

from __future__ import annotations

import math
import sys

from workbench.cli.args import check_train_split
from workbench.data import jsonsafe
from workbench.errors import WorkbenchError, shown_name


def _options(args):
    from workbench.identification import STRUCTURES, IdentifyOptions

    structures = STRUCTURES if args.structures is None else tuple(s.strip() for s in args.structures.split(","))
    rad = (lambda deg: None if deg is None else math.radians(deg))  # noqa: E731
    return IdentifyOptions(train_fraction=args.train_fraction, eso_omega0=args.omega0,
                           T_m=args.T_m, seed=args.seed, abc=not args.no_abc,
                           sigma_heading=rad(args.sigma_heading), sigma_rudder=rad(args.sigma_rudder),
                           ship_length_m=args.ship_length, structures=structures)


def _check_writable(path) -> None:
    """Refuse an ``--out`` that cannot be written before any log is identified."""
    import os

    if os.path.isdir(path):
        raise WorkbenchError(f"--out {shown_name(path)} is a directory; give a file name")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise WorkbenchError(f"--out {shown_name(path)}: its folder does not exist")


def identify_command(args) -> int:
    from workbench.studies import batch

    paths, is_batch = batch.expand_logs(args.log)
    if not is_batch and args.out is None and args.workers is None and args.scheduler is None:
        out = batch.identify_log(paths[0], args.method, _options(args), check=check_train_split)
        print(jsonsafe.dumps(out) if args.json else format_identification(out))
        return 0
    if not paths:
        raise WorkbenchError("no logs to identify: the folders and patterns given match no .csv file")
    from workbench.studies import cluster

    if args.out is not None:
        _check_writable(args.out)
    options = _options(args)
    with cluster.runner(workers=args.workers, scheduler=args.scheduler) as run:
        progress = cluster.ProgressLine(f"identify ({run.description})")
        results = batch.identify_logs(paths, args.method, options, runner=run, progress=progress,
                                      check=check_train_split)
    if args.out is not None:
        try:
            batch.write_csv(results, args.out)
        except OSError as exc:
            raise WorkbenchError(f"cannot write {shown_name(args.out)}: {exc.strerror or exc}") from None
    if args.json:
        print("[" + ",\n".join(jsonsafe.dumps(r) for r in results) + "]")
    else:
        print(batch.format_table(results))
    failed = sum("error" in r for r in results)
    if failed:
        sys.stdout.flush()
        raise WorkbenchError(f"{failed} of {len(results)} logs could not be identified (their rows say why)")
    return 0


def format_identification(out: dict) -> str:
    def num(v, fmt=".6g"):
        return "—" if v is None else format(v, fmt)

    lines = [f"method {out['method']}, model {out['structure']}  ({out['log']['samples']} samples, "
             f"Δt {out['log']['dt_s']:g} s)"]
    ci = out.get("ci95") or {}
    determined = set(out.get("determined") or ())
    rows = [("K/T1", "1/s²", out.get("K_over_T1"))]
    rows += [(name, unit, out[name]) for name, unit in (("K", "1/s"), ("T1", "s"), ("T2", "s"), ("T3", "s"),
                                                         ("T", "s"))]
    model = out.get("model") or {}
    if out["structure"] == "nonlinear":
        rows += [("n1", "", 1.0 if (model.get("n1_over_T") or 0) >= 0 else -1.0),
                 ("n3/T", "s", model.get("n3_over_T"))]
    for name, unit, value in rows:
        if out["structure"] not in ("second-order", "nonlinear-second-order") and name in ("T2", "T3", "T"):
            continue
        interval = f"   95 % [{ci[name][0]:.6g}, {ci[name][1]:.6g}]" if ci.get(name) and None not in ci[name] else ""
        undetermined = name in ("K", "T1", "T2", "T3") and name not in determined
        note = "   (not determined by these data)" if undetermined else ""
        lines.append(f"  {name:<4} = {num(value):<12} {unit}{interval}{note}")
    if out.get("rudder_offset_rad") is not None:
        lines.append(f"  rudder offset δ0 = {out['rudder_offset_rad'] * 180 / 3.141592653589793:.4g}°")
    if out.get("intercept_rad_s3") is not None:
        lines.append(f"  intercept b of Eq. 29 = {out['intercept_rad_s3']:.4g} rad/s³")
    settings = out.get("settings") or {}
    if "input" in settings:
        lines.append(f"  input: {settings['input']}")
    selection = out.get("selection")
    if selection:
        lines.append("  structures compared (fit % of the free run from the measured initial state):")
        lines.append(f"    {'structure':<14}{'held-out':>10}{'whole run':>11}{'short-horizon':>15}{'BIC':>10}")
        for row in selection["rows"]:
            lines.append(f"    {row['structure']:<14}{num(row['heading_fit_percent'], '.1f'):>10}"
                         f"{num(row['heading_fit_whole_percent'], '.1f'):>11}"
                         f"{num(row['prediction_fit_percent'], '.1f'):>15}{num(row['bic'], '.1f'):>10}")
        lines.append(f"  selected: {selection['why']}")
    if settings.get("verdict"):
        lines.append(f"  verdict: {settings['verdict']}")
    for key, value in (out.get("metrics") or {}).items():
        if key == "zigzag":
            for which in ("measured", "predicted"):
                shots = ", ".join(f"{z['overshoot_deg']:.1f}° in {z['overshoot_time_s']:.1f} s" for z in value[which])
                lines.append(f"  zigzag overshoots, {which}: {shots}")
        elif isinstance(value, dict):
            lines.append(f"  {key}: " + ", ".join(f"{k} = {num(v, '.4g') if not isinstance(v, str) else v}"
                                                  for k, v in value.items()))
        else:
            lines.append(f"  {key} = {num(value)}" if isinstance(value, (float, type(None))) else f"  {key} = {value}")
    for warning in out.get("warnings") or []:
        lines.append(f"  warning: {warning}")
    return "\n".join(lines)


def compare_command(args) -> int:
    from workbench.studies import cluster, compare

    with cluster.runner(workers=args.workers, scheduler=args.scheduler) as run:
        progress = cluster.ProgressLine(f"compare ({run.description})")
        result = compare.run_comparison(seeds=range(args.seeds), quick=args.quick, runner=run, progress=progress)
    if args.plot:
        compare.write_plot(result, args.plot)
    print(jsonsafe.dumps(result) if args.json else compare.format_table(result))
    return 0
