"""Chunked simulation for the live app: :class:`StepSimulator` (Eq. 1, 3, 5 with every option).

Each chunk continues exactly from the previous one: consecutive chunks equal
one long run. The linear loop with the P autopilot, no gear limits and a
stable closed loop is solved exactly (first-order hold,
:mod:`workbench.simulation.exact`); everything else — limits, PD/PID, zigzag, open-loop
commands, the nonlinear manoeuvring term, unstable settings — goes through
the per-sample loop of :mod:`workbench.simulation.stepping` (the PD/PID heading loop
by vectorised stretches between limit events, :mod:`workbench.simulation.stretch`). The environment
(:mod:`workbench.ship.environment`) adds the rudder-equivalent disturbance δ_e to
Eq. 1 and the wave-induced yaw ψ_w to the heading the autopilot sees; the
position follows from heading and speed (:mod:`workbench.ship.kinematics`).
The gear's law sets the lag integrated: the vessel's T_m (the article's
Eq. 3) or, for a rate-limited servo, the servo's lag in its place
(:func:`workbench.ship.gear.gear_params`, :attr:`StepSimulator.plant`).

Internally the state is kept as ξ with x[k] = ξ + G·u[k] (the FOH recursion
needs the input at the sample to give the state there), so a change of
parameters or of path takes effect without a jump.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from workbench.ship import autopilot as ap
from workbench.ship import model
from workbench.ship.environment import CALM, Environment
from workbench.errors import InvalidParametersError
from workbench.simulation.exact import _closed_loop_foh, _initial_state, _series, exact_chunk
from workbench.ship.kinematics import track
from workbench.data.records import Trajectory
from workbench.simulation.stepping import ControllerState, Zigzag, run_chunk
from workbench.simulation.loop_stream import LoopStream
from workbench.simulation.stretch import run_digital
from workbench.ship.gear import RudderLimits, gear_params
from workbench.ship.vessels import NomotoParams
from workbench.ship.fleet import vessel_named


def drive_of(excitation, t, closed_loop: bool):
    """(kind, drive signal, ψ_set for the record) of an excitation on grid t."""
    if excitation.kind == "heading":
        sp = excitation.setpoint(t)
        return ("heading", sp, sp) if closed_loop else ("rudder", sp, np.full(t.shape, np.nan))
    nan = np.full(t.shape, np.nan)
    if excitation.kind == "rudder":
        return "rudder", excitation.rudder_command(t), nan
    return "zigzag", np.zeros(t.shape), nan


def _default_speed(params: NomotoParams) -> float:
    try:
        return vessel_named(params.name).particulars.speed_mps
    except InvalidParametersError:  # a custom vessel: no particulars, it turns on the spot
        return 0.0


class StepSimulator(LoopStream):
    """Streams the steering loop chunk by chunk.

    Parameters
    ----------
    params : the vessel (Eq. 1 with H, gear Eq. 3, k_p of Eq. 5)
    dt : sample interval, s
    excitation : set-point or manoeuvre (:mod:`workbench.experiments.excitation`); None holds ψ_set = 0
    limits : rudder angle/rate limits, or None for the article's unlimited gear
    closed_loop : False feeds a heading excitation's signal to the rudder directly
    x0 : initial [ψ, r, r', δ]
    autopilot : P (default), PD or PID (:class:`workbench.ship.autopilot.Autopilot`)
    environment : yaw disturbance, gusts and waves (default calm)
    speed : forward speed U, m/s, for the position (default: the preset's, 0 for others)
    allow_unstable : run on with an unstable closed loop (bounded by the limits,
        stopped and flagged if a state leaves its physical range) instead of
        refusing it with UnstableParametersError
    t0 : time of the first sample, s
    """

    def __init__(self, params: NomotoParams, dt: float = 0.02, excitation=None,
                 limits: RudderLimits | None = None, closed_loop: bool = True, x0=None, *,
                 autopilot: ap.Autopilot = ap.P, environment: Environment = CALM,
                 speed: float | None = None, allow_unstable: bool = False, t0: float = 0.0):
        self._start_loop(params, dt, t0, excitation, closed_loop, autopilot, limits, environment, allow_unstable)
        self._plant = self._plant_for(params, limits)
        self.speed = _default_speed(params) if speed is None else float(speed)
        #: PD/PID heading chunks by vectorised stretches between limit events (False: per sample only).
        self.vectorise = True
        self.reset(x0)

    # ------------------------------------------------------------------ properties

    @property
    def plant(self) -> NomotoParams:
        """The vessel as integrated: ``params`` with the gear's lag (:func:`workbench.ship.gear.gear_params`),
        kept rather than rebuilt because every chunk reads it."""
        return self._plant

    def _plant_for(self, params: NomotoParams, limits: RudderLimits | None) -> NomotoParams:
        return gear_params(params, limits)

    @property
    def state(self) -> np.ndarray:
        """[ψ, r, r', δ] at the next sample (the set-point taken as the last one used)."""
        return self._xi + self._g_ref @ self._last_u

    @property
    def next_position(self) -> tuple[float, float]:
        """(north, east) of the next sample, m: the last one's carried one step along the track."""
        if self._last_psi is None:
            return self._pos
        north, east = track(np.array([self.state[0]]), self.dt, self.speed, self._pos, self._last_psi)
        return float(north[0]), float(east[0])

    def reset(self, x0=None, position=(0.0, 0.0)) -> None:
        """Back to t = t0 with state ``x0`` (default zeros) at ``position`` (north, east, m): zigzag,
        controller, environment and any divergence start again."""
        self._k = 0
        self._xi = _initial_state(x0)
        self._g_ref = np.zeros((4, 3))
        self._last_u = np.zeros(3)
        self._zigzag = None
        self._controller = ControllerState()
        self._env.reset()
        self._pos = (float(position[0]), float(position[1]))
        self._last_psi = None
        self._diverged = None
        self._analog_step = None
        self._residual = None

    def set_params(self, params: NomotoParams) -> None:
        """Switch vessel parameters from the next sample on.

        Raises UnstableParametersError (and keeps the current parameters and
        state) when the closed loop is unstable and ``allow_unstable`` is off.
        """
        self._check(params, self.autopilot, self.limits)
        self._params = params
        self._plant = self._plant_for(params, self.limits)
        self._analog_step = None

    def set_autopilot(self, autopilot: ap.Autopilot) -> None:
        """Change the controller (its integral and derivative memory start from zero)."""
        self._check(self._params, autopilot, self.limits)
        self.autopilot = autopilot
        self._controller = ControllerState()
        self._analog_step = None

    def set_limits(self, limits: RudderLimits | None) -> None:
        """Change the gear from the next sample on (a servo's lag replaces T_m; an unstable loop with
        the new gear is refused unless ``allow_unstable``)."""
        plant = self._plant_for(self._params, limits)
        if plant != self._plant:
            self._check(self._params, self.autopilot, limits, plant)
            self._analog_step = None
        self.limits, self._plant = limits, plant

    # ------------------------------------------------------------------ stepping

    def _try_exact(self, kind, t, drive, seen, delta_env, u_now) -> Trajectory | None:
        """The chunk by the vectorised exact path when that is what the per-sample loop would
        compute too: the linear (n3 = 0), stable P loop with the gear inside its limits throughout.
        None when it does not apply (then the per-sample loop runs the chunk)."""
        p, h = self._plant, self.dt
        if not (kind == "heading" and self.autopilot.kind == "p" and p.n3 == 0 and self._stable):
            return None
        u = np.vstack([drive, seen, delta_env])
        gamma1 = _closed_loop_foh(p, h)[0].gamma1
        xi0 = self._xi + (self._g_ref - gamma1) @ u_now
        traj, xi_end, g_ref = exact_chunk(p, h, t, u, xi0)
        if not _inside_limits(traj, self.limits):
            return None
        self._xi, self._g_ref, self._last_u = xi_end, g_ref, u[:, -1].copy()
        self._residual = None
        # What the per-sample loop keeps of its last analog step, should the next chunk need it.
        self._analog_step = (float(traj.psi[-1]), float(traj.r[-1]), float(traj.r_dot[-1]), float(traj.delta[-1]),
                             float(traj.delta_cmd[-1]), float(delta_env[-1]), 0.0, 0.0) if self.limits else None
        return traj

    def step(self, n_steps: int, psi_set=None, psi_noise=None, delta_bias=0.0) -> Trajectory:
        """Simulate the next ``n_steps`` samples.

        ``psi_set``: a function of the time array, an array of n_steps
        set-points (rad), or None to use the excitation (no excitation: hold
        ψ_set = 0). An explicit set-point always means closed loop.
        ``psi_noise``: the heading-sensor error the autopilot sees, rad;
        ``delta_bias``: a rudder-equivalent disturbance added to the
        environment's, rad.
        """
        n = int(n_steps)
        if n < 1:
            raise InvalidParametersError(f"n_steps must be at least 1, got {n_steps!r}")
        p, h = self._plant, self.dt
        t = self.t0 + (self._k + np.arange(n)) * h
        noise = _series("psi_noise", psi_noise, n)
        delta_env, wave = self._env.take(t)
        delta_env = delta_env + _series("delta_bias", delta_bias, n)
        seen = noise + wave
        if psi_set is not None or self.excitation is None:
            given = 0.0 if psi_set is None else (psi_set(t) if callable(psi_set) else psi_set)
            kind, drive = "heading", _series("psi_set", given, n)
            recorded = drive
        else:
            kind, drive, recorded = drive_of(self.excitation, t, self.closed_loop)
        set_now = drive[0] if kind == "heading" else self._last_u[0]
        u_now = np.array([set_now, seen[0], delta_env[0]])
        flags = np.zeros(n, dtype=bool)
        if self._diverged is not None:
            x = self.state
            states, rate, cmd = np.tile(x, (n, 1)), np.zeros(n), np.full(n, x[3])
            sat, rlim, div = flags, flags, np.ones(n, dtype=bool)
            traj = None
        elif (exact := self._try_exact(kind, t, drive, seen, delta_env, u_now)) is not None:
            traj = exact
            sat = rlim = div = flags
        else:
            x = self._xi + self._g_ref @ u_now
            if kind == "zigzag" and self._zigzag is None:
                self._zigzag = Zigzag(1.0, float(x[0]), np.deg2rad(self.excitation.rudder_deg),
                                      np.deg2rad(self.excitation.heading_deg))
            if kind == "heading" and self.autopilot.kind != "p" and self.vectorise:
                out = run_digital(p, h, x, drive, seen, delta_env, self.limits, self.autopilot, self._controller,
                                  self._residual)
            else:
                out = run_chunk(p, h, x, kind, drive, seen, delta_env, self.limits, self.autopilot,
                                self._controller, self._zigzag if kind == "zigzag" else None, self._analog_step,
                                self._residual)
            self._analog_step, self._residual = out.analog_step, out.residual
            self._controller = out.controller
            if kind == "zigzag":
                self._zigzag = out.zigzag
            self._xi = out.x_end
            self._g_ref = _closed_loop_foh(p, h)[0].gamma1 if out.foh_pending else np.zeros((4, 3))
            self._last_u = np.array([drive[-1] if kind == "heading" else set_now, seen[-1], delta_env[-1]])
            self._diverged = out.diverged_reason
            states, rate, cmd = out.states, out.rate, out.cmd
            sat, rlim, div = out.saturated, out.rate_limited, out.diverged
            traj = None
        if traj is None:
            traj = Trajectory(t=t, psi=states[:, 0].copy(), r=states[:, 1].copy(), r_dot=states[:, 2].copy(),
                              r_ddot=_r_ddot(p, states, rate, delta_env), delta=states[:, 3].copy(),
                              delta_dot=rate, delta_cmd=cmd, psi_set=recorded, params=self._params)
        elif p is not self._params:
            traj = replace(traj, params=self._params)  # the record names the vessel; its gear is in the log meta
        north, east = track(traj.psi, h, self.speed, self._pos, self._last_psi)
        self._pos, self._last_psi = (float(north[-1]), float(east[-1])), float(traj.psi[-1])
        self._k += n
        return _with_extras(traj, delta_env=delta_env, disturbance=model.lumped_disturbance(p, traj.r, delta_env),
                            wave_psi=wave, north=north, east=east, saturated=sat, rate_limited=rlim,
                            diverged=div)


def _inside_limits(traj: Trajectory, limits: RudderLimits | None) -> bool:
    """True when the P command and the gear rate stay inside the limits at every sample (the
    per-sample loop's own test, so accepting the exact chunk changes nothing)."""
    if limits is None:
        return True
    cmd = traj.delta_cmd
    if np.max(np.abs(cmd)) > limits.max_angle:
        return False
    return bool(np.max(np.abs(cmd - traj.delta)) <= limits.max_rate * gear_params(traj.params, limits).T_m)


def _r_ddot(p, states, rate, delta_env):
    return model.r_ddot(p, states[:, 1], states[:, 2], states[:, 3], rate, delta_env)


def _with_extras(traj: Trajectory, **extras) -> Trajectory:
    return replace(traj, **extras)
