"""Command line: ``python -m workbench [serve|reproduce|simulate|identify|compare|bench]``.

With no command the browser workbench starts on 127.0.0.1:8080. Every error
a user can cause ends with one line ``error: ...`` on stderr and exit
status 2, never a traceback; JSON output is strict (:mod:`workbench.jsonsafe`);
a reader that goes away (``| head``) ends the command quietly with status 141.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from . import cli_args, jsonsafe
from .cli_args import OMEGA0_RANGE, Parser, check_train_split
from .errors import WorkbenchError, one_line


def _serve(args) -> int:
    from .app import serve

    saving = {"recordings": None} if args.no_save else {} if args.recordings is None else {
        "recordings": args.recordings}
    serve(host=args.host, port=args.port, vessel=args.vessel, block=True, **saving)
    return 0


def _reproduce(args) -> int:
    from . import reproduce

    vessels = ("cargo", "patrol") if args.vessel == "all" else (args.vessel,)
    result = reproduce.run(vessels, noise_deg=args.noise, rudder_noise_deg=args.rudder_noise,
                           seed=args.seed, abc=not args.no_abc, excitation_name=args.excitation)
    if args.json:
        print(jsonsafe.dumps(result))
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
    check_train_split(len(log), args.train_fraction)
    options = IdentifyOptions(train_fraction=args.train_fraction, eso_omega0=args.omega0,
                              T_m=args.T_m, seed=args.seed, abc=not args.no_abc)
    result = identify(log, args.method, options)
    out = result.to_json()
    out["log"] = {"path": str(args.log), "samples": len(log), "dt_s": log.dt, **log.meta}
    if args.json:
        print(jsonsafe.dumps(out))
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
    print(jsonsafe.dumps(result) if args.json else compare.format_table(result))
    return 0


def _bench(args) -> int:
    if args.browser:
        from .app import browser_bench

        result = browser_bench.run()
    else:
        from . import bench

        result = bench.run()
    if args.json:
        print(jsonsafe.dumps(result))
    else:
        from .bench import format_report

        print(format_report(result))
    return 0


def build_parser() -> Parser:
    from .identification import DEFAULT_METHOD

    parser = Parser(
        prog="python -m workbench",
        description="Nomoto Workbench: ship heading dynamics, observers and identification. "
        "Without a command, starts the browser workbench on 127.0.0.1:8080.",
    )
    sub = parser.add_subparsers(dest="command")

    def serve_args(p):
        p.add_argument("--host", type=cli_args.host, default="127.0.0.1", help="address to bind (default 127.0.0.1)")
        p.add_argument("--port", type=cli_args.port, default=8080, help="port (default 8080; 0 = any free port)")
        p.add_argument("--vessel", default="cargo", help="initial preset: cargo, patrol or mariner")
        p.add_argument("--recordings", default=None,
                       help="folder where a closed tab's recording is saved as CSV "
                            "(default ~/.nomoto-workbench/recordings)")
        p.add_argument("--no-save", action="store_true", help="do not save closed tabs' recordings")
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
    p.add_argument("log", type=Path, help="CSV: time_s, heading_deg|heading_rad, rudder_deg|rudder_rad[, rudder_cmd_deg, heading_set_deg]")
    p.add_argument("--method", default=DEFAULT_METHOD, help=f"identifier (default {DEFAULT_METHOD}); see --list-methods")
    p.add_argument("--train-fraction", type=cli_args.train_fraction, default=0.6,
                   help="first fraction of the log used to fit, the rest validates (0 < f < 1; default 0.6)")
    p.add_argument("--omega0", type=cli_args.omega0, default=45.0,
                   help=f"ESO bandwidth, rad/s, {OMEGA0_RANGE[0]:g}–{OMEGA0_RANGE[1]:g} (ESO-based methods)")
    p.add_argument("--T_m", type=cli_args.positive_seconds, default=None, help="steering-gear time constant, s, if known")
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
    """Run one command; the exit status is 0, 2 (an error the user can fix), 130 (Ctrl-C),
    141 (the reader of stdout went away) or 1 (a bug, reported in one line as well)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or (argv[0].startswith("-") and argv[0] not in ("-h", "--help")):
        argv = ["serve", *argv]  # `python -m workbench [--host ...]` starts the workbench
    args = build_parser().parse_args(argv)
    try:
        status = args.func(args)
        sys.stdout.flush()  # a closed pipe shows here, not in the interpreter's exit
        return status
    except WorkbenchError as exc:
        print(f"error: {one_line(exc)}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        cli_args.quiet_stdout()
        return 141
    except KeyboardInterrupt:
        return 130
    except MemoryError:
        print("error: out of memory: try a shorter log", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 - a bug: still one line, but a status of its own
        if os.environ.get("WORKBENCH_TRACEBACK"):
            raise
        print(f"error: {one_line(f'internal error, please report it: {type(exc).__name__}: {exc}')}",
              file=sys.stderr)
        return 1
