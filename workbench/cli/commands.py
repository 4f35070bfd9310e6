"""Command line: ``python -m workbench [serve|reproduce|simulate|identify|compare|bench]``.

With no command the browser workbench starts on 127.0.0.1:8080. Every error
a user can cause ends with one line ``error: ...`` on stderr and exit
status 2, never a traceback; JSON output is strict (:mod:`workbench.data.jsonsafe`);
a reader that goes away (``| head``) ends the command quietly with status 141.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from workbench.cli import args as cli_args
from workbench.data import jsonsafe
from workbench.cli.args import OMEGA0_RANGE, Parser, check_train_split
from workbench.errors import WorkbenchError, one_line


def _serve(args) -> int:
    from workbench.app import serve

    saving = {"recordings": None} if args.no_save else {} if args.recordings is None else {
        "recordings": args.recordings}
    if args.max_sessions < 1:
        raise WorkbenchError(f"--max-sessions must be at least 1, got {args.max_sessions}")
    serve(host=args.host, port=args.port, vessel=args.vessel, block=True, max_sessions=args.max_sessions,
          allow_origins=tuple(args.allow_origin), **saving)
    return 0


def _reproduce(args) -> int:
    from workbench.studies import reproduce

    vessels = ("cargo", "patrol") if args.vessel == "all" else (args.vessel,)
    result = reproduce.run(vessels, noise_deg=args.noise, rudder_noise_deg=args.rudder_noise,
                           seed=args.seed, abc=not args.no_abc, excitation_name=args.excitation)
    if args.json:
        print(jsonsafe.dumps(result))
    else:
        print(reproduce.format_report(result))
    return 0


def _simulate(args) -> int:
    import io

    import numpy as np

    from workbench.ship import autopilot
    from workbench.experiments import excitation
    from workbench.experiments import manoeuvres
    from workbench.simulation import run as simulation
    from workbench.ship.environment import Environment
    from workbench.errors import InvalidParametersError
    from workbench.data.logio import write_log_csv
    from workbench.data.records import true_columns
    from workbench.ship.gear import RudderLimits
    from workbench.ship.vessels import particulars, preset

    params = preset(args.vessel)
    overrides = {k: getattr(args, k) for k in ("K", "T1", "T2", "T3", "T_m", "k_p") if getattr(args, k) is not None}
    if args.nonlinear is not None:
        try:
            n1, n3 = (float(v) for v in args.nonlinear.split(","))
        except ValueError:
            raise InvalidParametersError(f"--nonlinear takes n1,n3 (two numbers), got {args.nonlinear!r}") from None
        overrides.update(n1=n1, n3=n3)
    if overrides:
        params = params.with_(**overrides, name=f"{params.name} (modified)")
    part = particulars(params.name)
    limits = None if args.no_limits else RudderLimits(
        float(np.rad2deg(part.rudder_limit)) if args.rudder_limit is None else args.rudder_limit,
        float(np.rad2deg(part.rudder_rate_limit)) if args.rate_limit is None else args.rate_limit)
    base = autopilot.suggested(params, args.controller)
    pilot = autopilot.Autopilot(args.controller, k_d=base.k_d if args.k_d is None else args.k_d,
                                k_i=base.k_i if args.k_i is None else args.k_i,
                                T_f=base.T_f if args.T_f is None else args.T_f)
    environment = Environment(offset_deg=args.disturbance, variation_deg=args.disturbance_variation,
                              variation_period_s=args.disturbance_period, gust_deg=args.gusts,
                              gust_time_s=args.gust_time, wave_std_deg=args.waves,
                              wave_frequency=args.wave_frequency, wave_damping=args.wave_damping, seed=args.seed)
    if args.manoeuvre:
        exc = manoeuvres.excitation_for(args.manoeuvre, limits)
        default_duration = manoeuvres.duration_for(args.manoeuvre, params)
    else:
        exc = excitation.from_name(args.excitation, params, amplitude_deg=args.amplitude,
                                   period_s=args.period, seed=args.seed)
        default_duration = 6000.0 if params.T1 > 10 else 900.0
    duration = args.duration if args.duration is not None else default_duration
    if exc.kind == "heading" and not args.allow_unstable:  # open-loop manoeuvres have no autopilot
        autopilot.require_stable(params, pilot)
    speed = part.speed_mps if args.speed is None else args.speed
    sensor = simulation.SensorModel(heading_sigma_deg=args.noise, rudder_sigma_deg=args.rudder_noise,
                                    outlier_fraction=args.outliers, seed=args.seed)
    traj, log = simulation.run(params, exc, duration, dt=args.dt, sensor=sensor, limits=limits,
                               delta_bias=float(np.deg2rad(args.rudder_offset)), autopilot=pilot,
                               environment=environment, speed=speed, allow_unstable=args.allow_unstable)
    if args.extra_columns:
        # The log's own columns, then the truth beside them (readers ignore unknown columns).
        buf = io.StringIO()
        write_log_csv(log, buf, wrap_heading=args.wrap)
        extra = true_columns(traj)
        rows = buf.getvalue().splitlines()
        table = np.column_stack(list(extra.values()))
        with open(args.out, "w", newline="") as fh:
            fh.write(rows[0] + "," + ",".join(extra) + "\n")
            for line, values in zip(rows[1:], table):
                fh.write(line + "," + ",".join(f"{v:.12g}" for v in values) + "\n")
    else:
        write_log_csv(log, args.out, wrap_heading=args.wrap)
    print(f"wrote {len(log)} samples ({duration:g} s at {args.dt:g} s) of {params.name} "
          f"under {exc.describe()}, {limits.describe() if limits else 'unlimited rudder'}, "
          f"{pilot.describe(params.k_p)}, {environment.describe()} to {args.out}", file=sys.stderr)
    if traj.diverged is not None and traj.diverged.any():
        print("warning: the simulation stopped early: a state left its physical range (unstable loop)",
              file=sys.stderr)
    if args.manoeuvre:
        measures = manoeuvres.measure(args.manoeuvre, traj, part)
        for line in manoeuvres.report_lines(measures):
            print(line, file=sys.stderr)
    return 0


def _identify(args) -> int:
    import math

    from workbench.identification import STRUCTURES, IdentifyOptions, identify
    from workbench.data.logio import read_log_csv

    log = read_log_csv(args.log)
    check_train_split(len(log), args.train_fraction)
    structures = STRUCTURES if args.structures is None else tuple(s.strip() for s in args.structures.split(","))
    rad = (lambda deg: None if deg is None else math.radians(deg))  # noqa: E731
    options = IdentifyOptions(train_fraction=args.train_fraction, eso_omega0=args.omega0,
                              T_m=args.T_m, seed=args.seed, abc=not args.no_abc,
                              sigma_heading=rad(args.sigma_heading), sigma_rudder=rad(args.sigma_rudder),
                              ship_length_m=args.ship_length, structures=structures)
    result = identify(log, args.method, options)
    out = result.to_dict()
    out["log"] = {"path": str(args.log), "samples": len(log), "dt_s": log.dt, **log.meta}
    if args.json:
        print(jsonsafe.dumps(out))
    else:
        print(_format_identification(out))
    return 0


def _format_identification(out: dict) -> str:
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


def _compare(args) -> int:
    from workbench.studies import compare

    result = compare.run_comparison(seeds=range(args.seeds), quick=args.quick)
    if args.plot:
        compare.write_plot(result, args.plot)
    print(jsonsafe.dumps(result) if args.json else compare.format_table(result))
    return 0


def _bench(args) -> int:
    if args.browser:
        from workbench.bench import browser as browser_bench
        from workbench.bench import tabs as tabs_bench

        result = tabs_bench.run_tabs(args.tabs, minutes=args.minutes) if args.tabs else browser_bench.run()
    else:
        from workbench.bench import speed as bench

        result = bench.run()
    if args.json:
        print(jsonsafe.dumps(result))
    else:
        from workbench.bench.speed import format_report

        print(format_report(result))
    return 0


def build_parser() -> Parser:
    from workbench.identification import DEFAULT_METHOD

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
    g = p.add_argument_group("steering gear (on by default, the vessel's limits)")
    g.add_argument("--rudder-limit", type=float, default=None, help="rudder angle limit, deg (default 35)")
    g.add_argument("--rate-limit", type=float, default=None,
                   help="rudder rate limit, deg/s (default: 2.3 cargo/mariner, 10 patrol)")
    g.add_argument("--no-limits", action="store_true", help="the article's unlimited gear")
    g = p.add_argument_group("autopilot")
    g.add_argument("--controller", default="p", choices=("p", "pd", "pid"), help="default p (the article's)")
    g.add_argument("--k-d", dest="k_d", type=float, default=None, help="derivative gain, s (default: ζ = 0.8 design)")
    g.add_argument("--k-i", dest="k_i", type=float, default=None, help="integral gain, 1/s (default: k_p·ω_n/10)")
    g.add_argument("--T-f", dest="T_f", type=float, default=None, help="derivative filter time, s (default T2/5)")
    g.add_argument("--allow-unstable", action="store_true",
                   help="simulate an unstable loop (bounded by the limits) instead of refusing it")
    g = p.add_argument_group("environment")
    g.add_argument("--disturbance", type=float, default=0.0, help="constant yaw disturbance, deg rudder-equivalent")
    g.add_argument("--disturbance-variation", type=float, default=0.0, help="its slow sinusoidal part, deg")
    g.add_argument("--disturbance-period", type=float, default=600.0, help="period of the slow part, s")
    g.add_argument("--gusts", type=float, default=0.0, help="wind-gust σ, deg rudder-equivalent")
    g.add_argument("--gust-time", type=float, default=20.0, help="gust correlation time, s")
    g.add_argument("--waves", type=float, default=0.0, help="wave-induced heading σ, deg (added to the compass)")
    g.add_argument("--wave-frequency", type=float, default=0.8, help="wave peak frequency ω0, rad/s")
    g.add_argument("--wave-damping", type=float, default=0.1, help="wave response damping λ")
    g = p.add_argument_group("ship and manoeuvre")
    g.add_argument("--nonlinear", default=None, metavar="N1,N3",
                   help="manoeuvring term H(r) = n1·r + n3·r³ (n1 < 0: directionally unstable; n3 in s²); "
                        "write --nonlinear=-0.3,500 when n1 is negative")
    g.add_argument("--speed", type=float, default=None, help="forward speed, m/s (default: the vessel's)")
    g.add_argument("--manoeuvre", default=None, choices=("zigzag10", "zigzag20", "turning"),
                   help="a standard manoeuvre instead of --excitation; prints its measures and the IMO criteria")
    g.add_argument("--extra-columns", action="store_true",
                   help="also write the true states, disturbance, wave yaw, position and gear flags")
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
    p.add_argument("--structures", default=None,
                   help="structures the default 'auto' compares, comma separated (default "
                        "first-order,nonlinear,second-order)")
    p.add_argument("--sigma-heading", type=float, default=None, help="heading noise σ, deg, if known")
    p.add_argument("--sigma-rudder", type=float, default=None, help="rudder noise σ, deg, if known")
    p.add_argument("--ship-length", type=float, default=None,
                   help="ship length L, m: with a speed_mps column gives K' = K·L/U and T' = T·U/L")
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
    from workbench.identification import DEFAULT_METHOD, methods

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
