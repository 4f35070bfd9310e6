"""The live closed loop of one tab, without any GUI: simulate, measure, observe, record.

:class:`LiveLoop` streams the closed loop (:class:`~workbench.simulation.run.StepSimulator`,
article Eq. 1, 3, 5) chunk by chunk, measures it with the core's sensor
model (:func:`workbench.ship.sensors.sensor_readings`), runs the ESO (Eq. 7–9, 18–20)
and a rudder observer on the measurements, and keeps two records: the log
(what ``identify`` reads) and the recent history behind the plots. It
knows nothing of viser; the session holds its lock while calling it.
"""

from __future__ import annotations

import numpy as np

from workbench.experiments import excitation as excitations
from workbench.errors import WorkbenchError
from workbench.observers.eso import ExtendedStateObserver, eso_gains
from workbench.observers.ekf import ekf_estimate
from workbench.observers.eso import ChainObserver
from workbench.ship.sensors import sensor_readings
from workbench.simulation.run import StepSimulator
from workbench.simulation.handover import hull_to_nomoto, nomoto_to_hull
from workbench.simulation.hull_stream import HullSimulator
from workbench.ship.fleet import Vessel
from workbench.ship.gear import gear_params
from workbench.ship.hulls import hull_for
from workbench.ship.linearised import hull_plant
from workbench.ship.vessels import NomotoParams
from workbench.app.state.recording import LOG_COLUMNS, LOG_DTYPES, NoiseStream, Recorder
from workbench.app.state.recording_meta import recording_meta
from workbench.app.state.track import Track
from workbench.app.state.settings import LIMITS, Settings
from workbench.app.state.speed import sailing, speed_mps

#: Columns of the plot history (SI units).
#: ``disturbance`` is the true lumped disturbance (rad/s³, next to the ESO's z4), ``delta_env`` the
#: rudder-equivalent wind/current/gust angle, ``wave_psi`` the wave yaw the compass sees,
#: ``north``/``east`` the position (m), ``saturated``/``rate_limited`` 1 where the gear hit a limit.
HISTORY_COLUMNS = ("t", "psi", "psi_meas", "psi_set", "r", "r_dot", "r_ddot", "delta", "delta_meas",
                   "delta_cmd", "delta_dot", "z1", "z2", "z3", "z4", "delta_hat", "delta_dot_hat",
                   "disturbance", "delta_env", "wave_psi", "north", "east", "saturated", "rate_limited")
#: Bandwidth of the rudder observer that estimates δ and δ' for the plots, rad/s.
RUDDER_OBSERVER_OMEGA = 10.0


def make_excitation(settings: Settings, params: NomotoParams):
    return excitations.from_name(settings.excitation, params, amplitude_deg=settings.amplitude_deg,
                                 period_s=settings.period_s, seed=0)


def make_eso(settings: Settings, dt: float) -> ExtendedStateObserver:
    gains = settings.omega0 if settings.eso_bandwidth_mode else eso_gains(list(settings.eso_poles))
    return ExtendedStateObserver(gains, dt, settings.discretisation)


def true_plant(params: NomotoParams, vessel: Vessel, settings: Settings) -> NomotoParams:
    """The linear loop of the ship a tab simulates, ``params`` at the vessel's service speed: the Nomoto
    model at the tab's speed with the gear's lag, or, when the true ship is the 3-DOF hull, the hull's
    own linearisation at the tab's speed (:func:`workbench.ship.linearised.hull_plant`). The poles,
    root locus and margins, the ESO's true disturbance and the Kalman filter all read this one plant
    (:attr:`LiveLoop.plant` is the simulator's, the same)."""
    speed = speed_mps(settings.speed_kn, vessel)
    scaled = sailing(params, vessel, settings.speed_kn)
    if settings.uses_hull(vessel.key):
        return hull_plant(hull_for(vessel.key, speed), scaled, settings.limits())
    return gear_params(scaled, settings.limits())


class LiveLoop:
    """Simulator, sensors, observers and records of one tab.

    Parameters
    ----------
    params : the plant to start with, at the vessel's service speed (its closed loop must be stable)
    vessel : the ship (its length and service speed rescale ``params`` to the tab's speed)
    settings : the tab's settings (excitation, sensors, observer)
    dt : simulation step, s
    record_samples : samples the log keeps in memory (see :class:`Recorder`)
    """

    def __init__(self, params: NomotoParams, vessel: Vessel, settings: Settings, dt: float = 0.02,
                 record_samples: int = 450_000):
        self.dt = float(dt)
        self.vessel = vessel
        self.hull = params  # at the service speed; ``params`` is the vessel at the tab's speed
        self.params = sailing(params, vessel, settings.speed_kn)
        self.settings = settings
        self.excitation = make_excitation(settings, self.params)
        self.sim = self._simulator(self.params, settings)
        self.noise = NoiseStream(lambda seed: self.settings.sensor(seed))
        self.eso = make_eso(settings, self.dt)
        self.rudder_observer = ChainObserver(RUDDER_OBSERVER_OMEGA, self.dt, "tustin", order=2)
        self.record = Recorder(LOG_COLUMNS, record_samples, LOG_DTYPES, spill=True)
        # float32 is far finer than a plotted pixel; t stays float64 for the relative time axis.
        self.history = Recorder(HISTORY_COLUMNS, int(1.2 * LIMITS["window_s"][1] / self.dt),
                                {c: np.float32 for c in HISTORY_COLUMNS if c not in ("t", "north", "east")})
        self.time_offset = 0.0
        self.track = Track()
        self._ekf = None  # (absolute end index, estimates, tick) of the last Kalman run
        self._stated = None  # (settings, segment) the row file's metadata was last written for
        self.record.mark(self.segment_label())

    def _simulator(self, params: NomotoParams, settings: Settings, t0: float = 0.0) -> StepSimulator | HullSimulator:
        """The Nomoto loop, or the 3-DOF hull when the settings choose it for this preset, at rest at
        ``t0``; an unstable setting runs on (within the gear's limits) instead of being refused."""
        options = dict(self._options(settings), t0=t0)
        if settings.uses_hull(self.vessel.key):
            return HullSimulator(params, self.dt, hull=hull_for(self.vessel.key), **options)
        return StepSimulator(params, self.dt, **options)

    def _options(self, settings: Settings) -> dict:
        return dict(excitation=self.excitation, limits=settings.limits(), autopilot=settings.autopilot(),
                    environment=settings.environment(), speed=speed_mps(settings.speed_kn, self.vessel),
                    allow_unstable=True)

    # ------------------------------------------------------------------ stepping

    def advance(self, n_steps: int) -> None:
        """Simulate ``n_steps`` samples, measure, observe and record them."""
        heading_error, rudder_error = self.noise.take(n_steps)
        traj = self.sim.step(n_steps, psi_noise=heading_error)
        heading, rudder = sensor_readings(traj, heading_error, rudder_error)
        z = self.eso.run(heading)
        d = self.rudder_observer.run(rudder)
        t = traj.t + self.time_offset
        self.record.append({"t": t, "heading": heading, "rudder": rudder, "rudder_cmd": traj.delta_cmd,
                            "heading_set": traj.psi_set})
        self.history.append({"t": t, "psi": traj.psi, "psi_meas": heading, "psi_set": traj.psi_set,
                             "r": traj.r, "r_dot": traj.r_dot, "r_ddot": traj.r_ddot, "delta": traj.delta,
                             "delta_meas": rudder, "delta_cmd": traj.delta_cmd,
                             "delta_dot": traj.delta_dot, "z1": z[:, 0], "z2": z[:, 1], "z3": z[:, 2],
                             "z4": z[:, 3], "delta_hat": d[:, 0], "delta_dot_hat": d[:, 1],
                             "disturbance": traj.disturbance, "delta_env": traj.delta_env,
                             "wave_psi": traj.wave_psi, "north": traj.north, "east": traj.east,
                             "saturated": traj.saturated, "rate_limited": traj.rate_limited})
        self.track.follow(traj.north, traj.east, self.dt)
        stated = (self.settings, self.record.segments[-1].label if self.record.segments else "")
        if stated != self._stated:  # what a recovery of the row file would say has changed
            self._stated = stated
            self.record.describe(recording_meta(self, self.settings))

    # ------------------------------------------------------------------ changes

    def reset(self) -> None:
        """Back to rest at t = 0; the recording keeps its clock and gains a new segment."""
        self.sim.reset()
        self.sim.set_excitation(self.excitation)
        self.eso.reset()
        self.rudder_observer.reset()
        if len(self.record):  # (a simulator that took over under way starts at its own t0)
            self.time_offset = self.record.last("t") + self.dt - self.sim.t0
        self.record.mark(self.segment_label("reset"))
        self.track = Track()

    def set_vessel(self, vessel: Vessel, params: NomotoParams, settings: Settings) -> None:
        """A new preset: new plant and excitation, the ship at rest."""
        self.vessel = vessel
        self.hull = params
        self.params = sailing(params, vessel, settings.speed_kn)
        self.settings = settings
        self.excitation = make_excitation(settings, self.params)
        self.sim = self._simulator(self.params, settings)
        self.history.clear()  # the plots start afresh: no tail of the previous vessel
        self.reset()

    def set_true_ship(self, settings: Settings) -> None:
        """The Nomoto model or the 3-DOF hull as ``settings.true_ship`` says, taking over where the ship
        is (:mod:`workbench.simulation.handover`): time, heading, yaw rate, rudder and position run on,
        and the recording and plots keep every sample."""
        old, hull = self.sim, settings.uses_hull(self.vessel.key)
        self.settings = settings
        if hull == isinstance(old, HullSimulator):
            return
        if old.t == old.t0:  # no sample made since the start: the new ship starts at rest
            self.sim = self._simulator(self.params, settings, old.t0)
        elif hull:
            self.sim = nomoto_to_hull(old, hull_for(self.vessel.key), **self._options(settings))
        else:
            self.sim = hull_to_nomoto(old, self.params, **self._options(settings))
        self.record.mark(self.segment_label("true ship"))

    def set_params(self, params: NomotoParams) -> None:
        """Change the plant (at the service speed) from the next sample on; raises
        UnstableParametersError (nothing changed)."""
        scaled = sailing(params, self.vessel, self.settings.speed_kn)
        self.sim.set_params(scaled)
        self.hull, self.params = params, scaled
        self.record.mark(self.segment_label())

    def set_speed(self, settings: Settings) -> None:
        """Sail at ``settings.speed_kn`` from the next sample on: the hull rescaled through K′, T′ and
        the path at the new speed, continuing from where the ship is."""
        scaled = sailing(self.hull, self.vessel, settings.speed_kn)
        self.sim.set_params(scaled)
        speed = speed_mps(settings.speed_kn, self.vessel)
        if speed is not None:
            self.sim.speed = speed
        self.settings, self.params = settings, scaled
        self.record.mark(self.segment_label("speed"))

    def set_excitation(self, settings: Settings) -> None:
        """Raises InvalidParametersError (nothing changed) for an impossible manoeuvre."""
        exc = make_excitation(settings, self.params)
        self.settings = settings
        self.excitation = exc
        self.sim.set_excitation(exc)

    def set_physics(self, settings: Settings) -> None:
        """Gear limits, autopilot and environment from ``settings`` (raises InvalidParametersError,
        with nothing changed, for an impossible combination)."""
        limits, autopilot, environment = settings.limits(), settings.autopilot(), settings.environment()
        gear_changed = limits != self.settings.limits()
        self.sim.set_limits(limits)
        self.sim.set_autopilot(autopilot)
        if environment != self.sim.environment:
            self.sim.set_environment(environment)
        self.settings = settings
        if gear_changed:  # the rudder's path from the command changed: data on either side fit different gears
            self.record.mark(self.segment_label("gear"))

    @property
    def condition(self) -> str | None:
        """Why the loop needs the user's attention: unstable, diverged, at a gear limit; or None."""
        sim = self.sim
        if sim.diverged is not None:
            return f"stopped: {sim.diverged}"
        if sim.unstable:
            return "unstable"
        return None

    def set_sensors(self, settings: Settings) -> None:
        self.settings = settings
        self.noise = NoiseStream(lambda seed: self.settings.sensor(seed))

    def set_eso(self, settings: Settings) -> ExtendedStateObserver:
        """Swap the observer, continuing from the current estimate (no jump); raises InvalidParametersError."""
        eso = make_eso(settings, self.dt)
        self.settings = settings
        self.eso = eso
        self.rerun_eso()
        return eso

    def rerun_eso(self) -> None:
        """Re-run the current ESO over the whole plot history, so a new ω0 shows at once.

        It starts from the old estimate at the history's first sample and
        continues exactly from the history's end (observer_tuning.rerun).
        """
        h = self.history
        columns = ("z1", "z2", "z3", "z4")
        if len(h) < 2:
            if self.eso.z is None:
                return
            self.eso.reset(z0=self.eso.z)
            return
        self.eso.reset(z0=[h.column(k)[0] for k in columns])
        z = self.eso.run(h.column("psi_meas"))
        for i, k in enumerate(columns):
            h.column(k)[:] = z[:, i]

    # ------------------------------------------------------------------ reading

    @property
    def plant(self) -> NomotoParams:
        """The linear loop of the simulated ship now (:func:`true_plant`; the simulator's own)."""
        return self.sim.plant

    def segment_label(self, why: str = "parameters") -> str:
        p = self.params
        hull = "; true ship: the 3-DOF hull" if isinstance(self.sim, HullSimulator) else ""
        limits = self.settings.limits()
        gear = f"; {limits.describe()}" if limits is not None else "; no rudder limits"
        return (f"{why}: {p.name} K={p.K:g} T1={p.T1:g} T2={p.T2:g} T3={p.T3:g} T_m={p.T_m:g} k_p={p.k_p:g}"
                f"{gear}{hull}")

    def window_index(self, window_s: float, max_points: int) -> tuple[int, np.ndarray]:
        """(n, idx): the last ``window_s`` seconds are the last n samples; ``idx`` picks at most
        ``max_points`` of them, evenly strided and always including the newest."""
        n = min(len(self.history), int(window_s / self.dt) + 1)
        stride = max(1, -(-n // max_points))
        return n, np.arange(n - 1, -1, -stride)[::-1]

    def window(self, window_s: float, max_points: int, extra: dict | None = None, keys=None) -> dict:
        """Copies of the decimated plot window (so the plots can be pushed after the lock is
        released); ``extra`` maps names to arrays over the same n samples (e.g. EKF estimates);
        ``keys``: only these history columns (and ``t``), None for all."""
        n, idx = self.window_index(window_s, max_points)
        tail = self.history.tail(n)
        if keys is not None:
            tail = {k: tail[k] for k in ("t", *keys) if k in tail}
        columns = dict(tail, **(extra or {}))
        return {name: np.asarray(column)[idx] for name, column in columns.items()}

    def ekf_columns(self, n: int, tick: int, every: int) -> dict:
        """Kalman estimates on the last ``n`` samples of history (full resolution).

        The filter reruns over the plotted window (plus a fifth to settle) at
        most once every ``every`` ticks, not every tick: a 36 000-sample run
        costs ~14 ms. Samples newer than the last run are NaN at the end of the
        series, which the chart leaves undrawn.
        """
        record = self.record
        end = record.dropped + len(record)  # absolute index after the newest sample
        due = self._ekf is None or tick - self._ekf[2] >= every
        if due:
            warm = min(len(record), n + n // 5)
            if warm < 10:
                return {}
            try:
                # With gear limits δ_c → δ is not the linear gear the filter models: it then takes
                # the measured rudder as its input instead.
                est = ekf_estimate(record.to_log(len(record) - warm), self.plant,
                                   use_command=self.sim.limits is None)
            except WorkbenchError:
                return {}
            self._ekf = (end, {"ekf_psi": est.psi, "ekf_r": est.r, "ekf_r_dot": est.r_dot}, tick)
        ekf_end, series, _ = self._ekf
        out = {}
        for key, values in series.items():
            column = np.full(n, np.nan)
            lag = end - ekf_end  # samples recorded since the filter last ran
            keep = max(0, min(n - lag, len(values)))
            if keep:
                column[n - lag - keep:n - lag] = values[len(values) - keep:]
            out[key] = column
        return out

    def latest(self) -> dict:
        """ψ, δ, ψ_set of the newest sample (NaN before the first)."""
        return {k: self.history.last(k) for k in ("psi", "delta", "psi_set")}

    def release(self) -> None:
        """Drop every buffer (the tab is gone); the object is unusable afterwards."""
        for recorder in (self.record, self.history):
            if recorder is not None:
                recorder.close()
        self.record = self.history = self.noise = self.sim = self.eso = self.rudder_observer = None
        self._ekf = None
