"""Simulation of the steering loop: Nomoto plant, steering gear, autopilot, environment, sensors.

Implements the article's (Zhu et al. 2022) Eq. 1 (corrected, method.md §1,
with the optional manoeuvring term H(r) = n1·r + n3·r³)
``T1·T2·r'' + (T1+T2)·r' + H(r) = K·(δ + δ_e + T3·δ')``, Eq. 3 (steering gear
``T_m·δ' = δ_c − δ``, optionally limited) and Eq. 5 (autopilot
``δ_c = sign(K)·k_p·(ψ_set − ψ_meas)``, or PD/PID).

The ways to simulate, all on a uniform time grid:

* :func:`simulate_exact` / :func:`plant_response` (:mod:`workbench.simulation.exact`) —
  the linear loop with the P autopilot, exact for inputs linear between
  samples (first-order hold) and without a per-sample Python loop;
* :func:`simulate_nonlinear` — everything else by the per-sample loop of
  :mod:`workbench.simulation.stepping` (digital autopilot, exact held-command steps for
  the linear model, RK4 for the nonlinear one);
* :class:`StepSimulator` (:mod:`workbench.simulation.streaming`) — chunk by chunk, for
  the live app.

:func:`run` picks the right one and adds the sensor model (:mod:`workbench.ship.sensors`).
"""

from __future__ import annotations

import numpy as np

from workbench.ship.autopilot import P, Autopilot, require_stable
from workbench.ship.environment import CALM, Environment
from workbench.errors import InvalidParametersError
from workbench.simulation.exact import _uniform_step, plant_response, simulate_exact  # noqa: F401  (the public simulators)
from workbench.data.records import Log, Trajectory
from workbench.ship.sensors import SensorModel, measure
from workbench.ship.gear import RudderLimits, gear_meta, gear_params
from workbench.simulation.streaming import StepSimulator
from workbench.ship.vessels import NomotoParams

__all__ = ["simulate_exact", "plant_response", "simulate_nonlinear", "StepSimulator", "run", "uses_exact",
           "SensorModel", "MAX_SAMPLES", "DT_RANGE"]

#: Most samples one run may have (10 million: about 1 GB of trajectory and log arrays).
MAX_SAMPLES = 10_000_000
#: Sample intervals a run accepts, s: below 10 µs rounding swamps the steps of even the fastest
#: gear; above 10 s the autopilot samples slower than any vessel's dynamics.
DT_RANGE = (1e-5, 10.0)


def check_grid(duration_s: float, dt: float) -> int:
    """The number of samples of a run, or InvalidParametersError naming the bad Δt or duration."""
    lo, hi = DT_RANGE
    if not (np.isfinite(dt) and lo <= dt <= hi):
        raise InvalidParametersError(f"dt must be {lo:g}–{hi:g} s, got {dt!r}")
    if not (np.isfinite(duration_s) and duration_s >= 2 * dt):
        raise InvalidParametersError(f"duration must be finite and at least 2·dt = {2 * dt:g} s, got {duration_s!r}")
    n = int(round(duration_s / dt))
    if n > MAX_SAMPLES:
        count = f"{n:,}" if n < 10 ** 15 else f"{n:.3g}"
        raise InvalidParametersError(f"{duration_s:g} s at dt {dt:g} s is {count} samples, more than the "
                                     f"{MAX_SAMPLES:,} samples a run may have; shorten the duration or raise dt")
    return n


def simulate_nonlinear(params: NomotoParams, t, excitation, limits: RudderLimits | None = None,
                       psi_noise=None, delta_bias=0.0, closed_loop: bool = True, x0=None, *,
                       autopilot: Autopilot = P, environment: Environment = CALM, speed: float | None = None,
                       allow_unstable: bool = False) -> Trajectory:
    """Per-sample simulation (:mod:`workbench.simulation.stepping`) of a whole grid: zigzag switching, rudder
    limits, open-loop commands, PD/PID, environment and the nonlinear term.

    ``closed_loop=False`` with a heading excitation feeds its signal to the
    rudder command directly (e.g. an open-loop sinusoidal rudder); rudder
    steps and the zigzag are open loop by nature. The autopilot and the
    zigzag logic see ψ + ψ_w + ``psi_noise``. Closed-loop runs require a
    stable loop unless ``allow_unstable``.
    """
    t, h = _uniform_step(t)
    if excitation.kind == "heading" and closed_loop and not allow_unstable:
        require_stable(gear_params(params, limits), autopilot)
    sim = StepSimulator(params, h, excitation, limits, closed_loop, x0, autopilot=autopilot,
                        environment=environment, speed=speed, allow_unstable=True, t0=float(t[0]))
    return sim.step(t.size, psi_noise=psi_noise, delta_bias=delta_bias)


# --------------------------------------------------------------------------- one entry point

def uses_exact(excitation, limits=None, closed_loop: bool = True, autopilot: Autopilot = P,
               environment: Environment = CALM, params: NomotoParams | None = None) -> bool:
    """True when the run is the linear P loop on a set-point without limits, simulated exactly."""
    return (excitation.kind == "heading" and closed_loop and limits is None and autopilot.kind == "p"
            and (params is None or params.is_linear))


def run(params: NomotoParams, excitation, duration_s: float, dt: float = 0.02,
        sensor: SensorModel = SensorModel(), limits: RudderLimits | None = None, delta_bias: float = 0.0,
        closed_loop: bool = True, x0=None, *, autopilot: Autopilot = P, environment: Environment = CALM,
        speed: float | None = None, allow_unstable: bool = False) -> tuple[Trajectory, Log]:
    """Simulate ``duration_s`` seconds (round(duration/dt) samples from t = 0) and measure it.

    Exact FOH simulation for the linear P loop on a set-point without limits
    (with waves and gusts sampled as inputs), :func:`simulate_nonlinear`
    otherwise. The heading the sensor records, ψ + ψ_w + noise, is the one
    the autopilot (or zigzag logic) sees.
    """
    t = np.arange(check_grid(duration_s, dt)) * dt
    errors = sensor.draw(t.size)
    exact = uses_exact(excitation, limits, closed_loop, autopilot, environment, params)
    if exact and environment.is_calm and speed is None:
        traj = simulate_exact(params, t, excitation.setpoint(t), errors[0], delta_bias, x0)
    else:
        traj = simulate_nonlinear(params, t, excitation, limits, errors[0], delta_bias, closed_loop, x0,
                                  autopilot=autopilot, environment=environment, speed=speed,
                                  allow_unstable=allow_unstable)
    log = measure(traj, sensor, errors)
    log.meta.update(**gear_meta(limits, gear_params(params, limits).T_m),  # the gear identify then models
                    excitation=excitation.describe(), delta_bias=float(delta_bias),
                    closed_loop=bool(closed_loop and excitation.kind == "heading"),
                    autopilot=autopilot.describe(params.k_p), environment=environment.describe(),
                    duration_s=float(duration_s),
                    simulation="exact FOH" if exact else
                    "per-sample (exact linear steps; limits, PD/PID, zigzag held per sample; AB2 cubic term; "
                    "PD/PID stretches between limit events vectorised)")
    return traj, log
