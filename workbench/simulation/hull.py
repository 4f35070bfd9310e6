"""Runs of the 3-DOF Mariner (:mod:`workbench.ship.mariner`): turning circles and zigzags, and their logs.

:func:`simulate` integrates the model by the classical Runge–Kutta method
with a fixed step (error O(Δt⁴) except where the gear's rate limit starts or
stops binding; tests/test_mariner.py checks it against scipy's DOP853 at
rtol 1e-10). A zigzag reverses at the interpolated instant the heading
crosses its threshold, as :mod:`workbench.simulation.switching` does for the
Nomoto ship. :func:`trajectory` turns a run into the project's
:class:`~workbench.data.records.Trajectory`, so the sensors, the CSV log and
the identifiers take it like any other.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workbench.data.records import Trajectory
from workbench.errors import InvalidParametersError
from workbench.ship.gear import RudderLimits
from workbench.ship.mariner import LENGTH_M, SPEED_MPS, accelerations, derivative, gear_rate
from workbench.ship.vessels import MARINER, NomotoParams
from workbench.simulation.switching import crossing_fraction
from workbench.ship.fleet import vessel_named


def _rk4(x, command, h, lag, limits, u0):
    k1 = derivative(x, command, lag, limits, u0)
    k2 = derivative([a + 0.5 * h * b for a, b in zip(x, k1)], command, lag, limits, u0)
    k3 = derivative([a + 0.5 * h * b for a, b in zip(x, k2)], command, lag, limits, u0)
    k4 = derivative([a + h * b for a, b in zip(x, k3)], command, lag, limits, u0)
    return [a + h / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]


@dataclass(frozen=True)
class Run3DOF:
    """A 3-DOF run on a uniform grid (SI arrays): states, rudder, command, and the speed and drift."""

    t: np.ndarray
    u: np.ndarray
    v: np.ndarray
    r: np.ndarray
    north: np.ndarray
    east: np.ndarray
    psi: np.ndarray
    delta: np.ndarray
    delta_cmd: np.ndarray
    u0: float = SPEED_MPS
    lag_s: float = 5.0
    limits: RudderLimits | None = None

    @property
    def speed(self) -> np.ndarray:
        """U = √((U0 + u)² + v²), m/s."""
        return np.hypot(self.u0 + self.u, self.v)

    @property
    def drift(self) -> np.ndarray:
        """Drift angle β = atan2(v, U0 + u), rad (positive: sway to starboard)."""
        return np.arctan2(self.v, self.u0 + self.u)

    @property
    def r_nondimensional(self) -> np.ndarray:
        """r′ = r·L/U (the turn's tightness: 2·L/D for a steady circle of diameter D)."""
        return self.r * LENGTH_M / self.speed


def simulate(duration_s: float, dt: float = 0.1, *, rudder_deg: float | None = None,
             zigzag: tuple[float, float] | None = None, limits: RudderLimits | None = None,
             lag_s: float | None = None, u0: float = SPEED_MPS, x0=None) -> Run3DOF:
    """The Mariner from a straight course at U0 on a held rudder (``rudder_deg``: a turning circle) or a
    zigzag (``zigzag`` = (rudder°, heading°)), with the gear ``limits`` and lag ``lag_s`` (default: the
    limits' servo lag, else 5 s as the mariner preset's T_m). ``x0``: the state [u, v, r, north, east, ψ, δ]
    to start from (default: straight at U0); a zigzag's course is ψ at its start."""
    if (rudder_deg is None) == (zigzag is None):
        raise InvalidParametersError("give either rudder_deg (a held rudder) or zigzag (rudder°, heading°)")
    if not (np.isfinite(dt) and dt > 0 and np.isfinite(duration_s) and duration_s >= 2 * dt):
        raise InvalidParametersError(f"dt must be > 0 and the duration at least 2·dt, got {dt!r}, {duration_s!r}")
    lag = lag_s if lag_s is not None else (limits.servo_lag_s if limits is not None and limits.is_servo else 5.0)
    n = int(round(duration_s / dt))
    x = [0.0] * 7 if x0 is None else [float(v) for v in x0]
    if len(x) != 7 or not all(math.isfinite(v) for v in x):
        raise InvalidParametersError(f"x0 must hold 7 finite numbers, got {x0!r}")
    course = x[5]
    sign, threshold = 1.0, 0.0
    if zigzag is not None:
        command, threshold = math.radians(zigzag[0]), math.radians(zigzag[1])
    else:
        command = math.radians(rudder_deg)
    rows, cmds = [], []
    for _ in range(n):
        rows.append(x)
        cmds.append(command)
        nxt = _rk4(x, command, dt, lag, limits, u0)
        if zigzag is not None and sign * (nxt[5] - course - sign * threshold) >= 0.0:
            # The execute at the crossing: ψ and r at both ends give the cubic through the step.
            s = crossing_fraction(sign * (x[5] - course), sign * x[2], sign * (nxt[5] - course), sign * nxt[2], dt,
                                  threshold)
            mid = _rk4(x, command, s * dt, lag, limits, u0)
            sign, command = -sign, -command
            nxt = _rk4(mid, command, (1.0 - s) * dt, lag, limits, u0)
        x = nxt
    a = np.array(rows)
    return Run3DOF(np.arange(n) * dt, a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4], a[:, 5], a[:, 6],
                   np.array(cmds), u0, lag, limits)


def trajectory(run: Run3DOF, params: NomotoParams = MARINER) -> Trajectory:
    """The run as a :class:`Trajectory` (``params``: the Nomoto preset it stands in for; r', r'' from the
    model's own ṙ and its differences, δ' from the gear)."""
    r_dot = np.array([accelerations(u, v, r, d, run.u0)[2] for u, v, r, d in zip(run.u, run.v, run.r, run.delta)])
    rate = np.array([gear_rate(d, c, run.lag_s, run.limits) for d, c in zip(run.delta, run.delta_cmd)])
    limited = np.zeros(run.t.size, dtype=bool) if run.limits is None else np.abs(rate) >= run.limits.max_rate
    return Trajectory(t=run.t, psi=run.psi, r=run.r, r_dot=r_dot, r_ddot=np.gradient(r_dot, run.t), delta=run.delta,
                      delta_dot=rate, delta_cmd=run.delta_cmd, psi_set=np.full(run.t.size, np.nan), params=params,
                      north=run.north, east=run.east, saturated=np.zeros(run.t.size, dtype=bool),
                      rate_limited=limited, diverged=np.zeros(run.t.size, dtype=bool))


def run_manoeuvre(name: str, limits: RudderLimits | None, dt: float = 0.1, duration_s: float | None = None):
    """A standard manoeuvre (``zigzag10``, ``zigzag20``, ``turning``) of the 3-DOF Mariner from a straight
    course at 15 kn: (run, measures with their IMO criteria, lines to print)."""
    from dataclasses import replace

    from workbench.experiments import manoeuvres


    exc = manoeuvres.excitation_for(name, limits)
    part = vessel_named("mariner").particulars
    if name == "turning":
        run = simulate(1500.0 if duration_s is None else duration_s, dt, rudder_deg=exc.rudder_deg, limits=limits)
        final = float(run.speed[-1])
        m = manoeuvres.turning_measures(run.t, run.psi, run.north, run.east, run.r, final, exc.rudder_deg)
        m = replace(m, criteria=manoeuvres.turning_criteria(m, part))
        extra = [f"  3-DOF hull: steady r' = r·L/U {abs(run.r_nondimensional[-1]):.3g}, speed {final:.3g} m/s "
                 f"({100 * final / run.u0:.0f} % of {run.u0:.4g}), drift angle {abs(math.degrees(run.drift[-1])):.2g}°"]
    else:
        run = simulate(800.0 if duration_s is None else duration_s, dt, zigzag=(exc.rudder_deg, exc.heading_deg),
                       limits=limits)
        m = manoeuvres.zigzag_measures(run.t, run.psi, exc.rudder_deg, exc.heading_deg, part.speed_mps)
        m = replace(m, criteria=manoeuvres.zigzag_criteria(m, part))
        from workbench.experiments.kempf import kempf_kt

        extra = [f"  3-DOF hull: speed {float(np.min(run.speed)):.3g}–{float(np.max(run.speed)):.3g} m/s"]
        try:
            fit = kempf_kt(run.t, run.psi, run.delta, run.r)
            extra.append(f"{fit.describe()}; K' = K·L/U0 {fit.K * LENGTH_M / run.u0:.3g}, "
                         f"T' = T·U0/L {fit.T * run.u0 / LENGTH_M:.3g}")
        except InvalidParametersError:  # too short a run for the analysis
            pass
    return run, m, manoeuvres.report_lines(m, part) + extra
