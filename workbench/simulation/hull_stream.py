"""A 3-DOF hull streamed chunk by chunk: :class:`HullSimulator`, a true ship for the live loop.

It has the interface of :class:`workbench.simulation.streaming.StepSimulator`
(``step(n)``, ``t``, ``state``, ``speed``, ``diverged``, the setters; the loop's clock,
stability and manoeuvre come from their shared :class:`workbench.simulation.loop_stream.LoopStream`), but the
ship is a surge–sway–yaw hull (:mod:`workbench.ship.hulls`: the Mariner of
:mod:`workbench.ship.mariner` by default, or the KVLCC2 of :mod:`workbench.ship.mmg`):
in a turn it loses speed and drifts, and its position comes from its own u, v and ψ.
The Nomoto ``params`` only supply what the autopilot and the gear read from
a preset: the gain k_p of Eq. 5, the sign of K and the gear's lag T_m
(:func:`workbench.ship.gear.gear_params`: a servo's lag in its place). The
linear loop (:attr:`HullSimulator.plant`, its poles, the true disturbance's
model) is the hull's own linearisation at its approach speed
(:func:`workbench.ship.linearised.hull_plant`), not the preset's constants.

Each sample k is the digital loop of :mod:`workbench.simulation.stepping`:
the autopilot (P of Eq. 5, PD or PID with the same filter and anti-windup)
reads ψ[k] + n[k] (sensor error and wave yaw) and sets δ_c[k]; the command,
clipped to the angle limit, and the rudder-equivalent disturbance δ_e[k] are
held while one classical Runge–Kutta step of Δt carries the hull and its
gear (δ' = clip((δ_c − δ)/T, ±δ'_max)) to k+1 — the step
:func:`workbench.simulation.hull.simulate` takes offline, so a stream with
the same rudder command equals that run to rounding. δ_e acts on the hull
as a rudder offset. The law at each sample is the Nomoto loop's own
(:class:`workbench.simulation.controller.SampledController`). A zigzag
reverses at the interpolated instant the seen heading crosses its threshold:
the step that carries it through is taken again in two Runge–Kutta parts,
the old command to the crossing and the new one after it, the crossing found
on the cubic Hermite interpolant of ψ and r (:func:`workbench.simulation.switching.crossing_fraction`),
so the zigzag's measures do not depend on Δt.
"""

from __future__ import annotations

import math

import numpy as np

from workbench.data.records import Trajectory
from workbench.errors import InvalidParametersError
from workbench.ship import autopilot as ap
from workbench.ship import model
from workbench.ship.environment import CALM, Environment
from workbench.ship.gear import RudderLimits
from workbench.ship.hulls import Hull, MarinerHull
from workbench.ship.linearised import hull_plant
from workbench.ship.mariner import gear_rate
from workbench.ship.vessels import NomotoParams
from workbench.simulation.exact import _series
from workbench.simulation.controller import ControllerState, SampledController, Zigzag
from workbench.simulation.stepping import R_MAX
from workbench.simulation.switching import crossing_fraction
from workbench.simulation.loop_stream import LoopStream
from workbench.simulation.streaming import drive_of


def _derivative(x, command, bias, lag, limits, hull):
    """[u, v, r, north, east, ψ, δ]' with the command held and δ_e added to the rudder the hull feels."""
    u, v, r, _, _, psi, delta = x
    du, dv, dr = hull.accelerations(u, v, r, delta + bias)
    u0 = hull.speed
    c, s = math.cos(psi), math.sin(psi)
    return (du, dv, dr, (u0 + u) * c - v * s, (u0 + u) * s + v * c, r, gear_rate(delta, command, lag, limits))


def rk4_step(x, command, bias, h, lag, limits, hull, k1=None):
    """One classical Runge–Kutta step of the hull and gear (as :func:`workbench.simulation.hull._rk4`);
    ``k1``: the derivative at ``x``, if already known."""
    k1 = _derivative(x, command, bias, lag, limits, hull) if k1 is None else k1
    k2 = _derivative([a + 0.5 * h * b for a, b in zip(x, k1)], command, bias, lag, limits, hull)
    k3 = _derivative([a + 0.5 * h * b for a, b in zip(x, k2)], command, bias, lag, limits, hull)
    k4 = _derivative([a + h * b for a, b in zip(x, k3)], command, bias, lag, limits, hull)
    return [a + h / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(x, k1, k2, k3, k4)]


class HullSimulator(LoopStream):
    """Streams the steering loop with a 3-DOF hull as the ship (see the module docstring).

    Parameters as :class:`~workbench.simulation.streaming.StepSimulator`; ``hull`` the ship
    (:class:`~workbench.ship.hulls.Hull`, default the Mariner), ``speed`` the approach speed U0 it
    starts at (default the hull's own), ``x0`` the hull's [u, v, r, north, east, ψ, δ] (default
    straight ahead at U0), ``t0`` the time of its first sample.
    """

    def __init__(self, params: NomotoParams, dt: float = 0.02, excitation=None,
                 limits: RudderLimits | None = None, closed_loop: bool = True, x0=None, *,
                 autopilot: ap.Autopilot = ap.P, environment: Environment = CALM,
                 speed: float | None = None, allow_unstable: bool = False, t0: float = 0.0,
                 hull: Hull | None = None):
        hull = MarinerHull() if hull is None else hull
        self.hull = hull if speed is None else hull.at_speed(speed)
        self._start_loop(params, dt, t0, excitation, closed_loop, autopilot, limits, environment, allow_unstable)
        self.reset(x0)

    # ------------------------------------------------------------------ properties

    def _plant_for(self, params: NomotoParams, limits: RudderLimits | None) -> NomotoParams:
        """The hull's own linear model at its approach speed with the gear's lag and the preset's k_p
        (:func:`hull_plant`), not the preset's constants."""
        return hull_plant(self.hull, params, limits)

    @property
    def u0(self) -> float:
        """The approach speed U0, m/s (the surge velocity is U0 + u)."""
        return self.hull.speed

    @property
    def hull_state(self) -> list:
        """[u, v, r, north, east, ψ, δ] at the next sample."""
        return list(self._x)

    @property
    def state(self) -> np.ndarray:
        """[ψ, r, r', δ] at the next sample."""
        u, v, r, _, _, psi, delta = self._x
        return np.array([psi, r, self.hull.accelerations(u, v, r, delta + self._last_bias)[2], delta])

    @property
    def speed(self) -> float:
        """The hull's speed through the water U = √((U0 + u)² + v²), m/s (falls in a turn)."""
        return math.hypot(self.u0 + self._x[0], self._x[1])

    @speed.setter
    def speed(self, value: float) -> None:
        """A new approach speed U0: the surge velocity U0 + u carries on, only its reference moves."""
        hull = self.hull.at_speed(value)  # raises InvalidParametersError for a speed ≤ 0
        self._x[0] += self.u0 - hull.speed
        self.hull = hull

    def reset(self, x0=None) -> None:
        x = [0.0] * 7 if x0 is None else [float(v) for v in x0]
        if len(x) != 7 or not all(math.isfinite(v) for v in x):
            raise InvalidParametersError(f"x0 must hold 7 finite numbers [u, v, r, north, east, ψ, δ], got {x0!r}")
        self._x, self._k = x, 0
        self._pos = (x[3], x[4])
        self._controller, self._zigzag = ControllerState(), None
        self._last_bias, self._last_r_dot = 0.0, None
        self._env.reset()
        self._diverged = None

    def set_params(self, params: NomotoParams) -> None:
        self._check(params, self.autopilot, self.limits)
        self._params = params

    def set_autopilot(self, autopilot: ap.Autopilot) -> None:
        self._check(self._params, autopilot, self.limits)
        self.autopilot, self._controller = autopilot, ControllerState()

    def set_limits(self, limits: RudderLimits | None) -> None:
        self._check(self._params, self.autopilot, limits)
        self.limits = limits

    # ------------------------------------------------------------------ stepping

    def step(self, n_steps: int, psi_set=None, psi_noise=None, delta_bias=0.0) -> Trajectory:
        """Simulate the next ``n_steps`` samples (arguments as :meth:`StepSimulator.step`)."""
        n = int(n_steps)
        if n < 1:
            raise InvalidParametersError(f"n_steps must be at least 1, got {n_steps!r}")
        h, p, limits, hull = self.dt, self._params, self.limits, self.hull
        t = self.t0 + (self._k + np.arange(n)) * h
        seen = _series("psi_noise", psi_noise, n)
        delta_env, wave = self._env.take(t)
        delta_env = delta_env + _series("delta_bias", delta_bias, n)
        seen = seen + wave
        if psi_set is not None or self.excitation is None:
            given = 0.0 if psi_set is None else (psi_set(t) if callable(psi_set) else psi_set)
            kind, drive = "heading", _series("psi_set", given, n)
            recorded = drive
        else:
            kind, drive, recorded = drive_of(self.excitation, t, self.closed_loop)
        x = self._x
        if kind == "zigzag" and self._zigzag is None:
            self._zigzag = Zigzag(1.0, x[5], math.radians(self.excitation.rudder_deg),
                                  math.radians(self.excitation.heading_deg))
        lag = self.plant.T_m
        max_angle = limits.max_angle if limits else math.inf
        law = SampledController(p, h, self.autopilot, kind, max_angle, self._controller, self._zigzag)
        command, switch = law.command, law.switch
        is_zigzag = kind == "zigzag"
        rows, cmds, sats, r_dots, rates = [], [], [], [], []
        div = np.zeros(n, dtype=bool)
        for k, (drv, nz, b) in enumerate(zip(drive.tolist(), seen.tolist(), delta_env.tolist())):
            rows.append(x)
            if self._diverged is not None:
                div[k] = True  # the last good state held
                cmds.append(x[6])
                sats.append(False)
                r_dots.append(0.0)
                rates.append(0.0)
                continue
            c, u = command(drv, x[5] + nz)
            sats.append(c != u)
            cmds.append(c)
            k1 = _derivative(x, c, b, lag, limits, hull)
            r_dots.append(k1[2])
            rates.append(k1[6])
            start, x = x, rk4_step(x, c, b, h, lag, limits, hull, k1)
            if is_zigzag and (crossed := switch(x[5], nz)) is not None:
                # The execute at the crossing instant: the step again, to it on the old command
                # and from it on the new (as workbench.simulation.hull.simulate).
                level, direction, new = crossed
                frac = crossing_fraction(direction * start[5], direction * start[2], direction * x[5],
                                      direction * x[2], h, direction * level)
                mid = rk4_step(start, c, b, frac * h, lag, limits, hull, k1)
                x = rk4_step(mid, new, b, (1.0 - frac) * h, lag, limits, hull)
            if not (all(math.isfinite(v) for v in x) and abs(x[2]) <= R_MAX):
                self._diverged = (f"simulation stopped: the 3-DOF hull left its physical range (r {x[2]:.3g} rad/s); "
                                  "reset to start again")
                x = rows[k]
        self._controller, self._zigzag = law.memory()
        self._x = x
        self._last_bias = float(delta_env[-1])
        self._k += n
        u, v, r, north, east, psi, delta = np.array(rows).T
        r_dot, rate, cmds, sats = np.array(r_dots), np.array(rates), np.array(cmds), np.array(sats, dtype=bool)
        previous = r_dot[0] if self._last_r_dot is None else self._last_r_dot
        r_ddot = np.diff(r_dot, prepend=previous) / h  # backward difference, continued across chunks
        self._last_r_dot = float(r_dot[-1])
        self._pos = (float(x[3]), float(x[4]))
        limited = np.zeros(n, dtype=bool) if limits is None else np.abs(rate) >= limits.max_rate
        return Trajectory(t=t, psi=psi.copy(), r=r.copy(), r_dot=r_dot, r_ddot=r_ddot, delta=delta.copy(),
                          delta_dot=rate, delta_cmd=cmds, psi_set=recorded, params=p, delta_env=delta_env,
                          disturbance=model.unexplained_yaw(self.plant, r_ddot, r_dot, r, delta, rate), wave_psi=wave,
                          north=north.copy(), east=east.copy(), saturated=sats, rate_limited=limited,
                          diverged=div)
