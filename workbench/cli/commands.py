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
from workbench.cli.args import OMEGA0_RANGE, Parser
from workbench.cli.studies import compare_command, identify_command
from workbench.errors import WorkbenchError, one_line


def _serve(args) -> int:
    from workbench.app import serve

    saving = {"recordings": None} if args.no_save else {} if args.recordings is None else {
        "recordings": args.recordings}
    if args.max_sessions < 1:
        raise WorkbenchError(f"--max-sessions must be at least 1, got {args.max_sessions}")
    serve(host=args.host, port=args.port, vessel=args.vessel, block=True, max_sessions=args.max_sessions,
          allow_origins=tuple(args.allow_origin), classroom=args.classroom, **saving)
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
    from workbench.cli.simulate import simulate

    return simulate(args)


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
        p.add_argument("--vessel", default="cargo", help="initial preset: cargo, patrol, mariner or kvlcc2")
        p.add_argument("--recordings", default=None,
                       help="folder where a closed tab's recording is saved as CSV "
                            "(default ~/.nomoto-workbench/recordings)")
        p.add_argument("--no-save", action="store_true", help="do not save closed tabs' recordings")
        p.add_argument("--max-sessions", type=int, default=32,
                       help="tabs served at once; one more is told the server is full (default 32)")
        p.add_argument("--allow-origin", action="append", default=[], metavar="ORIGIN",
                       help="also accept pages from ORIGIN, e.g. http://lab.example:8080 ('*': any); "
                            "by default only the workbench's own address may connect")
        p.add_argument("--classroom", action="store_true",
                       help="one lecturer pushes lessons to every tab and sees a roster; prints the "
                            "student link and the lecturer token once")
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
                   help="rudder rate limit, deg/s (default: 65/28 = 2.32 cargo/mariner, 10 patrol)")
    g.add_argument("--gear", default=None, choices=("servo", "article"),
                   help="gear law: servo (rate-limited, 0.5 s lag; default cargo/mariner) or article "
                        "(T_m lag in series with the limits; default patrol)")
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
    g.add_argument("--speed", type=float, default=None,
                   help="forward speed, m/s (default: the vessel's); K and T1, T2, T3 rescale with it "
                        "(K' = K·L/U, T' = T·U/L held), and the ship sails at it")
    g.add_argument("--hull", default=None, choices=("nomoto", "3dof"),
                   help="the true ship: the Nomoto model, or for the mariner its 3-DOF manoeuvring model "
                        "(surge, sway, yaw; with a --manoeuvre). Default: 3dof for the mariner's manoeuvres "
                        "(unless its Nomoto constants or speed are set), nomoto otherwise")
    g.add_argument("--manoeuvre", default=None, choices=("zigzag10", "zigzag20", "turning"),
                   help="a standard manoeuvre instead of --excitation; prints its measures and the IMO criteria")
    g.add_argument("--extra-columns", action="store_true",
                   help="also write the true states, disturbance, wave yaw, position and gear flags")
    p.set_defaults(func=_simulate)

    p = sub.add_parser("identify", help="identify K, T1, T2, T3 from a CSV log, or a table of them from many")
    p.add_argument("log", nargs="+", type=Path,
                   help="CSV: time_s, heading_deg|heading_rad, rudder_deg|rudder_rad[, rudder_cmd_deg, heading_set_deg]; "
                        "several files, folders (their *.csv) or quoted globs give one row per log")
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
    p.add_argument("--json", action="store_true", help="JSON (many logs: a list of single results)")
    p.add_argument("--out", default=None, metavar="TABLE.csv", help="also write the table of results as CSV")
    cli_args.cluster_options(p)
    p.set_defaults(func=identify_command)

    p = sub.add_parser("compare", help="Monte Carlo comparison of every method")
    p.add_argument("--seeds", type=int, default=20)
    p.add_argument("--quick", action="store_true", help="a small grid (minutes, not hours)")
    p.add_argument("--plot", default=None, help="write error-vs-noise plot (HTML) here")
    p.add_argument("--json", action="store_true")
    cli_args.cluster_options(p)
    p.set_defaults(func=compare_command)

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
