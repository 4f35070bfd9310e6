"""``python -m workbench simulate``: the command's body (its options are in :mod:`workbench.cli.commands`).

The Nomoto presets through :func:`workbench.simulation.run.run` with the gear of
:mod:`workbench.ship.gear`, the speed scaling of :mod:`workbench.ship.speed` and
the manoeuvres of :mod:`workbench.experiments.manoeuvres` (with Kempf's
analysis of a zigzag); the mariner's manoeuvres on its 3-DOF hull
(:mod:`workbench.simulation.hull`).
"""

from __future__ import annotations

import sys

from workbench.errors import one_line
from workbench.ship.fleet import vessel_named


def simulate(args) -> int:
    """``simulate``: a preset (or its overrides) under an excitation or a manoeuvre, written as a CSV log."""
    from dataclasses import replace

    import numpy as np

    from workbench.ship import autopilot
    from workbench.experiments import excitation
    from workbench.experiments import manoeuvres
    from workbench.simulation import run as simulation
    from workbench.ship.environment import Environment
    from workbench.errors import InvalidParametersError
    from workbench.data.logio import write_log_csv
    from workbench.data.records import true_columns
    from workbench.ship.gear import SERVO_LAG_S, RudderLimits, gear_params
    from workbench.ship.speed import at_speed


    params = vessel_named(args.vessel).params
    hull = args.hull or ("3dof" if args.vessel.lower() == "mariner" and args.manoeuvre and not any(
        getattr(args, k) is not None for k in ("K", "T1", "T2", "T3", "T_m", "k_p", "nonlinear", "speed"))
        and not args.extra_columns else "nomoto")
    if hull == "3dof":  # the mariner's manoeuvres: its 3-DOF hull, whose hard-over turns are credible
        return simulate_3dof(args, params)
    overrides = {k: getattr(args, k) for k in ("K", "T1", "T2", "T3", "T_m", "k_p") if getattr(args, k) is not None}
    if args.nonlinear is not None:
        try:
            n1, n3 = (float(v) for v in args.nonlinear.split(","))
        except ValueError:
            raise InvalidParametersError(f"--nonlinear takes n1,n3 (two numbers), got {args.nonlinear!r}") from None
        overrides.update(n1=n1, n3=n3)
    if overrides:
        params = params.with_(**overrides, name=f"{params.name} (modified)")
    part = vessel_named(params.name).particulars
    scaling = None
    if args.speed is not None:  # the hull's K', T' held: K and T1, T2, T3 rescale with U
        scaling = at_speed(params, args.speed, part)
        params, part = scaling.params, replace(part, speed_mps=scaling.speed_mps)
    gear = vessel_named(params.name).gear
    servo = {None: gear.servo_lag_s, "servo": SERVO_LAG_S, "article": None}[args.gear]
    limits = None if args.no_limits else RudderLimits(
        gear.max_angle_deg if args.rudder_limit is None else args.rudder_limit,
        gear.max_rate_deg_s if args.rate_limit is None else args.rate_limit, servo)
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
        autopilot.require_stable(gear_params(params, limits), pilot)
    speed = part.speed_mps if args.speed is None else args.speed
    sensor = simulation.SensorModel(heading_sigma_deg=args.noise, rudder_sigma_deg=args.rudder_noise,
                                    outlier_fraction=args.outliers, seed=args.seed)
    traj, log = simulation.run(params, exc, duration, dt=args.dt, sensor=sensor, limits=limits,
                               delta_bias=float(np.deg2rad(args.rudder_offset)), autopilot=pilot,
                               environment=environment, speed=speed, allow_unstable=args.allow_unstable)
    # the log's own columns, then (--extra-columns) the truth beside them
    write_log_csv(log, args.out, wrap_heading=args.wrap, extra=true_columns(traj) if args.extra_columns else None)
    print(f"wrote {len(log)} samples ({duration:g} s at {args.dt:g} s) of {params.name} "
          f"under {exc.describe()}, {limits.describe() if limits else 'unlimited rudder'}, "
          f"{pilot.describe(params.k_p)}, {environment.describe()} to {args.out}", file=sys.stderr)
    if scaling is not None:
        print(scaling.describe(), file=sys.stderr)
    if traj.diverged is not None and traj.diverged.any():
        print("warning: the simulation stopped early: a state left its physical range (unstable loop)",
              file=sys.stderr)
    if args.manoeuvre:
        measures = manoeuvres.measure(args.manoeuvre, traj, part)
        for line in manoeuvres.report_lines(measures, part):
            print(line, file=sys.stderr)
        if args.manoeuvre.startswith("zigzag"):
            from workbench.experiments.kempf import kempf_kt

            try:
                print(kempf_kt(traj.t, traj.psi, traj.delta, traj.r).describe(), file=sys.stderr)
            except InvalidParametersError as exc:  # a run too short for the analysis still wrote its log
                print(f"Kempf's zigzag analysis: {one_line(exc)}", file=sys.stderr)
    return 0


def simulate_3dof(args, params) -> int:
    """``simulate --hull 3dof``: the Mariner's 3-DOF model (Chislett & Strøm-Tejsen) on a manoeuvre."""
    from dataclasses import replace

    from workbench.data.logio import write_log_csv
    from workbench.errors import InvalidParametersError
    from workbench.ship.gear import SERVO_LAG_S, RudderLimits, gear_meta
    from workbench.ship.sensors import SensorModel, measure
    from workbench.simulation import hull

    if params.name != "mariner" or not args.manoeuvre:
        raise InvalidParametersError("--hull 3dof is the Mariner's 3-DOF model: use it with --vessel mariner "
                                     "and a --manoeuvre")
    if args.extra_columns:
        raise InvalidParametersError("--extra-columns is for the Nomoto hull; the 3-DOF log has time, heading, "
                                     "rudder, command and speed")
    gear = vessel_named("mariner").gear
    servo = {None: gear.servo_lag_s, "servo": SERVO_LAG_S, "article": None}[args.gear]
    limits = None if args.no_limits else RudderLimits(
        gear.max_angle_deg if args.rudder_limit is None else args.rudder_limit,
        gear.max_rate_deg_s if args.rate_limit is None else args.rate_limit, servo)
    run, _, lines = hull.run_manoeuvre(args.manoeuvre, limits, dt=args.dt, duration_s=args.duration)
    traj = hull.trajectory(run, params)
    sensor = SensorModel(heading_sigma_deg=args.noise, rudder_sigma_deg=args.rudder_noise,
                         outlier_fraction=args.outliers, seed=args.seed)
    log = measure(traj, sensor)
    log = replace(log, speed=run.speed, meta={**log.meta, **gear_meta(limits, run.lag_s),
                                              "hull": "3-DOF Mariner (Chislett & Strøm-Tejsen 1965)"})
    # the speed through the water beside the log (readers take it)
    write_log_csv(log, args.out, wrap_heading=args.wrap, extra={"speed_mps": run.speed})
    print(f"wrote {len(log)} samples of the 3-DOF Mariner, {limits.describe() if limits else 'unlimited rudder'}, "
          f"to {args.out}", file=sys.stderr)
    for line in lines:
        print(line, file=sys.stderr)
    return 0
