"""Command line: ``python -m workbench [serve|reproduce|simulate|identify|compare|bench]``.

With no command the browser workbench starts on 127.0.0.1:8080. Every error
a user can cause ends with one line ``error: ...`` on stderr and exit
status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys

from .errors import WorkbenchError


def _serve(args) -> int:
    from .app import serve

    saving = {"recordings": None} if args.no_save else {} if args.recordings is None else {
        "recordings": args.recordings}
    if args.max_sessions < 1:
        raise WorkbenchError(f"--max-sessions must be at least 1, got {args.max_sessions}")
    serve(host=args.host, port=args.port, vessel=args.vessel, block=True, max_sessions=args.max_sessions,
          allow_origins=tuple(args.allow_origin), **saving)
    return 0


def _reproduce(args) -> int:
    from . import reproduce

    vessels = ("cargo", "patrol") if args.vessel == "all" else (args.vessel,)
    result = reproduce.run(vessels, noise_deg=args.noise, rudder_noise_deg=args.rudder_noise,
                           seed=args.seed, abc=not args.no_abc, excitation_name=args.excitation)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(reproduce.format_report(result))
    return 0


def _simulate(args) -> int:
    from . import excitation, simulation
    from .logio import write_log_csv
    from .model import require_stable
    from .vessels import preset

    params = preset(args.vessel)
    overrides = {k: getattr(args, k) for k in ("K", "T1", "T2", "T3", "T_m", "k_p") if getattr(args, k) is not None}
    if overrides:
        params = params.with_(**overrides, name=f"{params.name} (modified)")
    require_stable(params)
    exc = excitation.from_name(args.excitation, params, amplitude_deg=args.amplitude,
                               period_s=args.period, seed=args.seed)
    duration = args.duration if args.duration is not None else (6000.0 if params.T1 > 10 else 900.0)
    sensor = simulation.SensorModel(heading_sigma_deg=args.noise, rudder_sigma_deg=args.rudder_noise,
                                    outlier_fraction=args.outliers, seed=args.seed)
    _, log = simulation.run(params, exc, duration, dt=args.dt, sensor=sensor,
                            delta_bias=float(args.rudder_offset) * 3.141592653589793 / 180.0)
    write_log_csv(log, args.out, wrap_heading=args.wrap)
    print(f"wrote {len(log)} samples ({duration:g} s at {args.dt:g} s) of {params.name} "
          f"under {exc.describe()} to {args.out}", file=sys.stderr)
    return 0


def _identify(args) -> int:
    from .identification import IdentifyOptions, identify
    from .logio import read_log_csv

    log = read_log_csv(args.log)
    options = IdentifyOptions(train_fraction=args.train_fraction, eso_omega0=args.omega0,
                              T_m=args.T_m, seed=args.seed, abc=not args.no_abc)
    result = identify(log, args.method, options)
    out = result.to_json()
    out["log"] = {"path": str(args.log), "samples": len(log), "dt_s": log.dt, **log.meta}
    if args.json:
        print(json.dumps(out, indent=2, default=str))
    else:
        print(_format_identification(out))
    return 0


def _format_identification(out: dict) -> str:
    lines = [f"method {out['method']}  ({out['log']['samples']} samples, Δt {out['log']['dt_s']:g} s)"]
    ci = out.get("ci95") or {}
    for name, unit in (("K", "1/s"), ("T1", "s"), ("T2", "s"), ("T3", "s"), ("T", "s")):
        interval = f"   95 % [{ci[name][0]:.6g}, {ci[name][1]:.6g}]" if name in ci else ""
        lines.append(f"  {name:<3} = {out[name]:<12.6g} {unit}{interval}")
    settings = out.get("settings") or {}
    if str(settings.get("bias_unit", "")).startswith("rad"):
        lines.append(f"  rudder offset δ0 = {out['bias'] * 180 / 3.141592653589793:.4g}°")
    if "input" in settings:
        lines.append(f"  input: {settings['input']}")
    for key, value in (out.get("metrics") or {}).items():
        lines.append(f"  {key} = {value:.6g}" if isinstance(value, float) else f"  {key} = {value}")
    for warning in out.get("warnings") or []:
        lines.append(f"  warning: {warning}")
    return "\n".join(lines)


def _compare(args) -> int:
    from . import compare

    result = compare.run_comparison(seeds=range(args.seeds), quick=args.quick)
    if args.plot:
        compare.write_plot(result, args.plot)
    print(json.dumps(result, indent=2, default=str) if args.json else compare.format_table(result))
    return 0


def _bench(args) -> int:
    if args.browser:
        from .app import browser_bench

        result = browser_bench.run_tabs(args.tabs, minutes=args.minutes) if args.tabs else browser_bench.run()
    else:
        from . import bench

        result = bench.run()
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        from .bench import format_report

        print(format_report(result))
    return 0


def build_parser() -> argparse.ArgumentParser:
    from .identification import DEFAULT_METHOD

    parser = argparse.ArgumentParser(
        prog="python -m workbench",
        description="Nomoto Workbench: ship heading dynamics, observers and identification. "
        "Without a command, starts the browser workbench on 127.0.0.1:8080.",
    )
    sub = parser.add_subparsers(dest="command")

    def serve_args(p):
        p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
        p.add_argument("--port", type=int, default=8080, help="port (default 8080; 0 = any free port)")
        p.add_argument("--vessel", default="cargo", help="initial preset: cargo, patrol or mariner")
        p.add_argument("--recordings", default=None,
                       help="folder where a closed tab's recording is saved as CSV "
                            "(default ~/.nomoto-workbench/recordings)")
        p.add_argument("--no-save", action="store_true", help="do not save closed tabs' recordings")
        p.add_argument("--max-sessions", type=int, default=32,
                       help="tabs served at once; one more is told the server is full (default 32)")
        p.add_argument("--allow-origin", action="append", default=[], metavar="ORIGIN",
                       help="also accept pages from ORIGIN, e.g. http://lab.example:8080 ('*': any); "
                            "by default only the workbench's own address may connect")
        p.set_defaults(func=_serve)

    serve_args(sub.add_parser("serve", help="start the browser workbench"))

    p = sub.add_parser("reproduce", help="the article's experiment: Tables 4, 5, 6")
    p.add_argument("--vessel", default="all", choices=("cargo", "patrol", "all"))
    p.add_argument("--noise", type=float, default=0.0, help="heading noise σ, deg (article: unspecified; default 0)")
    p.add_argument("--rudder-noise", type=float, default=0.0, help="rudder noise σ, deg (default 0)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-abc", action="store_true", help="tune C by leave-one-out only (faster)")
    p.add_argument("--excitation", default="sinusoid", choices=("sinusoid", "multisine", "steps", "zigzag"),
                   help="set-point (default: the article's single sinusoid)")
    p.add_argument("--json", action="store_true", help="print JSON instead of tables")
    p.set_defaults(func=_reproduce)

    p = sub.add_parser("simulate", help="simulate a vessel and write a CSV log")
    p.add_argument("--vessel", default="cargo", help="preset: cargo, patrol or mariner")
    for name, unit in (("K", "1/s"), ("T1", "s"), ("T2", "s"), ("T3", "s"), ("T_m", "s"), ("k_p", "rad/rad")):
        p.add_argument(f"--{name}", type=float, default=None, help=f"override {name} ({unit})")
    p.add_argument("--noise", type=float, default=0.0, help="heading noise σ, deg")
    p.add_argument("--rudder-noise", type=float, default=0.0, help="rudder noise σ, deg")
    p.add_argument("--outliers", type=float, default=0.0, help="fraction of heading samples with 5–20° spikes")
    p.add_argument("--rudder-offset", type=float, default=0.0, help="constant rudder bias, deg")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--duration", type=float, default=None, help="s (default 6000 for slow ships, 900 otherwise)")
    p.add_argument("--dt", type=float, default=0.02, help="sample interval, s")
    p.add_argument("--excitation", default="multisine",
                   choices=("sinusoid", "multisine", "steps", "zigzag", "rudder-steps"))
    p.add_argument("--amplitude", type=float, default=None, help="deg (set-point, or rudder for zigzag)")
    p.add_argument("--period", type=float, default=None, help="s")
    p.add_argument("--wrap", action="store_true", help="write compass heading wrapped to [0, 360)")
    p.add_argument("--out", required=True, help="CSV file to write")
    p.set_defaults(func=_simulate)

    p = sub.add_parser("identify", help="identify K, T1, T2, T3 from a CSV log")
    p.add_argument("log", help="CSV: time_s, heading_deg|heading_rad, rudder_deg|rudder_rad[, rudder_cmd_deg, heading_set_deg]")
    p.add_argument("--method", default=DEFAULT_METHOD, help=f"identifier (default {DEFAULT_METHOD}); see --list-methods")
    p.add_argument("--train-fraction", type=float, default=0.6)
    p.add_argument("--omega0", type=float, default=45.0, help="ESO bandwidth, rad/s (ESO-based methods)")
    p.add_argument("--T_m", type=float, default=None, help="steering-gear time constant, s, if known")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--no-abc", action="store_true", help="tune C by leave-one-out only")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_identify)

    p = sub.add_parser("compare", help="Monte Carlo comparison of every method")
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--quick", action="store_true", help="a small grid (minutes, not hours)")
    p.add_argument("--plot", default=None, help="write error-vs-noise plot (HTML) here")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_compare)

    p = sub.add_parser("bench", help="speed benchmark, as ratios against baselines in the same process")
    p.add_argument("--browser", action="store_true", help="benchmark the browser workbench instead")
    p.add_argument("--tabs", type=int, default=0,
                   help="with --browser: N tabs streaming at once (CPU, memory, identify under load)")
    p.add_argument("--minutes", type=float, default=3.0, help="with --tabs: how long the tabs stream (default 3)")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_bench)

    sub.add_parser("methods", help="list identification methods").set_defaults(func=_methods)
    return parser


def _methods(args) -> int:
    from .identification import DEFAULT_METHOD, methods

    for name, summary in methods().items():
        print(f"{name:<16}{summary}{'  (default)' if name == DEFAULT_METHOD else ''}")
    return 0


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or (argv[0].startswith("-") and argv[0] not in ("-h", "--help")):
        argv = ["serve", *argv]  # `python -m workbench [--host ...]` starts the workbench
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except WorkbenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
