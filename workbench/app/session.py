"""One browser tab's workbench: its simulation, observers, recording, controls, plots and scene.

A :class:`Session` wires GUI handles to the core and owns two kinds of
threads: a loop that steps the closed loop (:class:`~workbench.simulation.StepSimulator`,
Δt = 0.02 s, article Eq. 1, 3, 5) by ``warp × tick`` seconds per tick, runs
the ESO (Eq. 7–9, 18–20) and the rudder observer on the new measurements,
records them and pushes ~25 updates per second; and, on demand, one
identification job (article §3.3 or the project's methods) that never
blocks the loop.

Threading: viser runs GUI callbacks on a thread pool, concurrently with the
loop, so every change of simulation state happens under ``self.lock``. A
callback that finds an unstable parameter set leaves the simulator on its
last stable parameters and *holds* it (no steps, no NaN) with the reason in
the page, until the settings are stable again.
"""

from __future__ import annotations

import threading
import time
import traceback

import numpy as np
import viser

from .. import excitation
from ..errors import InvalidParametersError, UnstableParametersError, WorkbenchError
from ..model import closed_loop_poles, format_poles
from ..observers import ExtendedStateObserver, eso_gains
from ..observers.eso import ChainObserver
from ..observers.ekf import ekf_estimate
from ..simulation import SensorModel, StepSimulator
from ..vessels import NomotoParams, preset
from .controls import VESSEL_FIELDS, build_controls, pace, slider_range
from .jobs import IdentifyAndDataMixin
from .plots import LivePlots, ValidationPlots
from .recording import LOG_COLUMNS, NoiseStream, Recorder
from .scene import Track, VesselScene, look_for, reset_camera

#: Columns of the plot history (SI units).
HISTORY_COLUMNS = ("t", "psi", "psi_meas", "psi_set", "r", "r_dot", "r_ddot", "delta", "delta_meas",
                   "delta_cmd", "delta_dot", "z1", "z2", "z3", "z4", "delta_hat", "delta_dot_hat")
#: Bandwidth of the rudder observer that estimates δ and δ' for the plots, rad/s.
RUDDER_OBSERVER_OMEGA = 10.0
#: Reruns of the Kalman filter over the plotted window per second, when shown.
EKF_HZ = 4.0


class Session(IdentifyAndDataMixin):
    """The workbench of one client.

    Parameters
    ----------
    client : the viser client (its own ``gui`` and ``scene``)
    vessel : preset name to start with
    dt : simulation step, s
    push_hz : loop ticks (plot pushes) per second
    scene_hz : 3D scene updates per second (each costs the browser a full WebGL frame,
        ~0.1 s under software rendering, so it is kept below the plot rate)
    record_hours : simulated hours kept in the recording before the oldest quarter is dropped
    """

    def __init__(self, client: viser.ClientHandle, vessel: str = "cargo", dt: float = 0.02,
                 push_hz: float = 25.0, scene_hz: float = 10.0, record_hours: float = 2.0):
        self.client = client
        self.gui = client.gui
        self.dt = float(dt)
        self.tick_s = 1.0 / push_hz
        self.push_hz = push_hz
        self.lock = threading.RLock()
        self.vessel = vessel
        self.params = preset(vessel)
        self.controls = build_controls(self.gui, self.params, scene_hz)
        c = self.controls
        self.excitation = self._make_excitation()
        self.sim = StepSimulator(self.params, self.dt, excitation=self.excitation)
        self.noise = NoiseStream(self._sensor)
        self.eso = ExtendedStateObserver(c.omega0.value, self.dt, c.discretisation.value)
        self.rudder_observer = ChainObserver(RUDDER_OBSERVER_OMEGA, self.dt, "tustin", order=2)
        self.record = Recorder(LOG_COLUMNS, int(record_hours * 3600 / self.dt))
        self.history = Recorder(HISTORY_COLUMNS, int(1.2 * c.window.max / self.dt))
        self.record.mark(self._segment_label())
        self.time_offset = 0.0
        self.running = True
        self.held: str | None = None
        self.track = Track(look_for(vessel).speed_m_s)
        self.scene = VesselScene(client.scene, vessel)
        self.plots = LivePlots(self.gui, c.plots_folder, c.window.value)
        self.validation = ValidationPlots(self.gui, c.validation_folder)
        self.uploaded = None
        self.result = None
        self.result_payload = None
        self.ticks = 0
        self.last_error: str | None = None
        self._suspend = False
        self._job: threading.Thread | None = None
        self._job_started = 0.0
        self._job_text = ""
        self._stop = threading.Event()
        self._wake = threading.Event()
        self._last_advance = None
        self._owed = 0.0  # simulation steps due but not yet taken
        self._ekf = None  # (absolute end index, estimates, tick) of the last Kalman run
        self._thread = threading.Thread(target=self._loop, daemon=True, name=f"workbench-session-{client.client_id}")
        self._show_poles(self.params)
        self._show_eso()
        self._wire()

    # ------------------------------------------------------------------ life cycle

    def start(self) -> "Session":
        self._thread.start()
        return self

    def stop(self, timeout: float = 2.0) -> None:
        """Stop the loop (an identification job still running finishes on its own, silently)."""
        self._stop.set()
        self._wake.set()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    @property
    def stopped(self) -> bool:
        return self._stop.is_set()

    def _loop(self) -> None:
        next_tick = time.monotonic()
        while not self._stop.is_set():
            try:
                self.tick()
                self.last_error = None
            except Exception as exc:  # keep the tab alive, and say what went wrong
                if self._stop.is_set():
                    return
                self.last_error = f"{type(exc).__name__}: {exc}"
                traceback.print_exc()
                try:
                    self._warn(f"**Warning:** internal error in the simulation loop: `{self.last_error}`")
                except Exception:
                    pass
            next_tick += self.tick_s
            delay = next_tick - time.monotonic()
            if delay < 0:
                next_tick = time.monotonic()
            # A control change wakes the loop early, so its effect is plotted without
            # waiting for the rest of the tick.
            if self._wake.wait(max(delay, 0.0)):
                self._wake.clear()
                next_tick = time.monotonic()

    def poke(self) -> None:
        """Push the next update now (called after a control changed the system)."""
        self._wake.set()

    def tick(self) -> None:
        """Advance by warp × tick seconds (unless paused or held) and push plots, scene and status."""
        with self.lock:
            now = time.monotonic()
            # Simulated time follows wall time × warp, however late or early this tick is.
            wall = self.tick_s if self._last_advance is None else min(now - self._last_advance, 3 * self.tick_s)
            self._last_advance = now
            if self.running and self.held is None:
                self._owed += self.controls.warp.value * wall / self.dt
                n = int(self._owed)
                if n >= 1:
                    self._owed -= n
                    self.advance(n)
            window = self.history.tail(int(self.plots.window_s / self.dt) + 1)
            if self.controls.ekf.value and len(window["t"]) > 10:
                window.update(self._ekf_window(len(window["t"])))
            if self._stop.is_set():
                return  # the tab is gone: nothing to push to
            self.plots.show(window)
            scene_every = max(1, int(round(self.push_hz / self.controls.scene_rate.value)))
            if len(self.history) and self.ticks % scene_every == 0:
                h = {k: self.history.last(k) for k in ("psi", "delta", "psi_set")}
                with self.client.atomic():
                    self.scene.update(h["psi"], h["delta"], h["psi_set"], self.track)
            self.ticks += 1
            if self.ticks % 6 == 0 or self._job is not None:
                self._show_status()

    def advance(self, n_steps: int) -> None:
        """Simulate ``n_steps`` samples, measure, observe and record them."""
        heading_error, rudder_error = self.noise.take(n_steps)
        traj = self.sim.step(n_steps, psi_noise=heading_error)
        psi_meas = traj.psi + heading_error
        delta_meas = traj.delta + rudder_error
        z = self.eso.run(psi_meas)
        d = self.rudder_observer.run(delta_meas)
        t = traj.t + self.time_offset
        self.record.append({"t": t, "heading": psi_meas, "rudder": delta_meas, "rudder_cmd": traj.delta_cmd,
                            "heading_set": traj.psi_set})
        self.history.append({"t": t, "psi": traj.psi, "psi_meas": psi_meas, "psi_set": traj.psi_set,
                             "r": traj.r, "r_dot": traj.r_dot, "r_ddot": traj.r_ddot, "delta": traj.delta,
                             "delta_meas": delta_meas, "delta_cmd": traj.delta_cmd,
                             "delta_dot": traj.delta_dot, "z1": z[:, 0], "z2": z[:, 1], "z3": z[:, 2],
                             "z4": z[:, 3], "delta_hat": d[:, 0], "delta_dot_hat": d[:, 1]})
        self.track.advance(traj.psi, self.dt)

    def _ekf_window(self, n: int) -> dict:
        """Kalman estimates on the last ``n`` samples.

        The filter reruns over the plotted window (plus a fifth to settle) at
        most :data:`EKF_HZ` times a second, not every tick: a 36 000-sample run
        costs ~14 ms. Samples newer than the last run are NaN at the end of the
        series, which the chart leaves undrawn.
        """
        end = self.record.dropped + len(self.record)  # absolute index after the newest sample
        due = self._ekf is None or self.ticks - self._ekf[2] >= max(1, round(self.push_hz / EKF_HZ))
        if due:
            warm = min(len(self.record), n + n // 5)
            if warm < 10:
                return {}
            try:
                est = ekf_estimate(self.record.to_log(len(self.record) - warm), self.params)
            except WorkbenchError:
                return {}
            self._ekf = (end, {"ekf_psi": est.psi, "ekf_r": est.r, "ekf_r_dot": est.r_dot}, self.ticks)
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

    # ------------------------------------------------------------------ wiring

    def _wire(self) -> None:
        c = self.controls
        c.run.on_click(lambda _: self._toggle_run())
        c.reset.on_click(lambda _: self.reset())
        c.camera.on_click(lambda e: reset_camera(e.client or self.client, self.vessel))
        c.window.on_update(lambda _: self.plots.set_window(c.window.value))
        c.preset.on_update(lambda _: None if self._suspend else self.set_preset(c.preset.value))
        for handle in c.vessel.values():
            handle.on_update(lambda _: None if self._suspend else self._apply_vessel_sliders())
        for handle in (c.excitation, c.amplitude, c.period):
            handle.on_update(lambda _: None if self._suspend else self._apply_excitation())
        for handle in (c.heading_noise, c.rudder_noise, c.outliers):
            handle.on_update(lambda _: self._apply_sensors())
        for handle in (c.eso_mode, c.omega0, c.discretisation, *c.eso_poles):
            handle.on_update(lambda _: self._apply_eso())
        c.identify.on_click(lambda _: self.start_identification())
        c.download_log.on_click(lambda e: self._download_log(e.client or self.client))
        c.download_results.on_click(lambda e: self._download_results(e.client or self.client))
        c.upload.on_upload(lambda _: self._on_upload())

    def _toggle_run(self) -> None:
        with self.lock:
            self.running = not self.running
            self.controls.run.label = "Pause" if self.running else "Run"
            self.controls.run.icon = viser.Icon.PLAYER_PAUSE if self.running else viser.Icon.PLAYER_PLAY
        self._show_status()

    def pause(self) -> None:
        if self.running:
            self._toggle_run()

    def reset(self) -> None:
        """Back to rest at t = 0; the recording keeps its clock and gains a new segment."""
        with self.lock:
            self.sim.reset()
            self.sim.set_excitation(self.excitation)
            self.eso.reset()
            self.rudder_observer.reset()
            if len(self.record):
                self.time_offset = self.record.last("t") + self.dt
            self.record.mark(self._segment_label("reset"))
            self.track = Track(look_for(self.vessel).speed_m_s)

    def set_preset(self, name: str) -> None:
        """Switch vessel: sliders, pace and excitation follow the preset; the ship starts at rest."""
        p = preset(name)
        c = self.controls
        warp, window = pace(name)
        with self.lock:
            self._suspend = True
            try:
                for field, handle in c.vessel.items():
                    lo, hi, step = slider_range(field, getattr(p, field))
                    handle.min, handle.max, handle.step = lo, hi, step
                    handle.value = getattr(p, field)
                c.warp.value = warp
                c.window.value = window
                c.period.value = round(excitation.slowest_period(p), 1)
            finally:
                self._suspend = False
            self.vessel = name
            self.params = p
            self.held = None
            self.excitation = self._make_excitation()
            self.sim = StepSimulator(p, self.dt, excitation=self.excitation)
            self.scene.set_vessel(name)
            self.plots.set_window(window)
            self.reset()
            self._show_poles(p)
            self._warn(None)

    def _apply_vessel_sliders(self) -> None:
        values = {field: float(h.value) for field, h in self.controls.vessel.items()}
        with self.lock:
            base = preset(self.vessel)
            same = all(np.isclose(values[f], getattr(base, f)) for f, _ in VESSEL_FIELDS)
            try:
                candidate = NomotoParams(**values, name=self.vessel if same else f"{self.vessel} (modified)")
            except InvalidParametersError as exc:
                self._hold(f"**Invalid parameters, simulation held.** {exc}")
                return
            self._show_poles(candidate)
            try:
                self.sim.set_params(candidate)
            except UnstableParametersError as exc:
                self._hold(f"**Unstable closed loop, simulation held.** Poles {format_poles(exc.poles)} 1/s: "
                           f"at least one has a non-negative real part. Lower k_p or change K, T1, T2, T3, "
                           f"T_m to resume.")
                return
            self.params = candidate
            self.held = None
            self.record.mark(self._segment_label())
        self._warn(None)
        self.poke()

    def _hold(self, message: str) -> None:
        self.held = message
        self._warn(message)

    def _make_excitation(self):
        c = self.controls
        return excitation.from_name(c.excitation.value, self.params, amplitude_deg=c.amplitude.value,
                                    period_s=c.period.value, seed=0)

    def _apply_excitation(self) -> None:
        with self.lock:
            try:
                self.excitation = self._make_excitation()
            except InvalidParametersError as exc:
                self._warn(f"**Excitation not changed:** {exc}")
                return
            self.sim.set_excitation(self.excitation)
        if self.held is None:
            self._warn(None)
        self.poke()

    def _sensor(self, seed: int) -> SensorModel:
        c = self.controls
        return SensorModel(heading_sigma_deg=c.heading_noise.value, rudder_sigma_deg=c.rudder_noise.value,
                           outlier_fraction=c.outliers.value / 100.0, seed=seed)

    def _apply_sensors(self) -> None:
        with self.lock:
            self.noise = NoiseStream(self._sensor)
        self.poke()

    def _eso_gains_setting(self):
        c = self.controls
        if c.eso_mode.value == "bandwidth ω0":
            return float(c.omega0.value)
        return eso_gains([h.value for h in c.eso_poles])

    def _apply_eso(self) -> None:
        c = self.controls
        bandwidth = c.eso_mode.value == "bandwidth ω0"
        c.omega0.visible = bandwidth
        for handle in c.eso_poles:
            handle.visible = not bandwidth
        with self.lock:
            try:
                eso = ExtendedStateObserver(self._eso_gains_setting(), self.dt, c.discretisation.value)
            except InvalidParametersError as exc:
                c.eso_gains.content = f"**Observer not changed:** {exc}"
                return
            eso.reset(z0=self.eso.z)  # continue from the current estimate, no jump
            self.eso = eso
        self._show_eso()
        self.poke()

    # ------------------------------------------------------------------ page text

    def _segment_label(self, why: str = "parameters") -> str:
        p = self.params
        return (f"{why}: {p.name} K={p.K:g} T1={p.T1:g} T2={p.T2:g} T3={p.T3:g} T_m={p.T_m:g} k_p={p.k_p:g}")

    def _warn(self, message: str | None) -> None:
        self.controls.warning.content = message or ""
        self.controls.warning.visible = bool(message)

    def _show_poles(self, p: NomotoParams) -> None:
        poles = closed_loop_poles(p)
        stable = bool(np.all(poles.real < 0))
        self.controls.poles.content = (
            f"**Closed-loop poles (1/s):** {format_poles(poles)} — {'stable' if stable else '**unstable**'}  \n"
            f"Autopilot δc = {p.loop_gain:+.4g}·(ψset − ψmeas) (sign follows K)")

    def _show_eso(self) -> None:
        l1, l2, l3, l4 = self.eso.gains
        self.controls.eso_gains.content = (
            f"**ESO gains:** l1 = {l1:.6g}, l2 = {l2:.6g}, l3 = {l3:.6g}, l4 = {l4:.6g}  \n"
            f"poles {format_poles(np.sort_complex(self.eso.poles))} 1/s, {self.eso.discretisation}, Δt = {self.dt:g} s")

    def _show_status(self) -> None:
        r = self.record
        seg = (len(r) - r.segment_start()) * self.dt
        state = "held" if self.held else ("running" if self.running else "paused")
        parts = [f"**t = {self.sim.t:,.1f} s** · {state} · warp {self.controls.warp.value:g}×"]
        if len(self.history):
            psi = np.rad2deg(self.history.last("psi")) % 360
            parts.append(f"heading {psi:.1f}° · rudder {np.rad2deg(self.history.last('delta')):+.2f}°")
        parts.append(f"recording {len(r) * self.dt / 60:.1f} min (since last change {seg / 60:.1f} min)"
                     + (f", oldest {r.dropped * self.dt / 60:.0f} min dropped" if r.dropped else ""))
        self.controls.status.content = "  \n".join(parts)
        if self._job is not None:
            elapsed = time.monotonic() - self._job_started
            self.controls.progress.value = float(100 * (1 - np.exp(-elapsed / 1.0)))
            self.controls.identify_status.content = f"**Working:** {self._job_text} {elapsed:.1f} s"
