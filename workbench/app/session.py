"""One browser tab's workbench: settings, live loop, identification job, page.

A :class:`Session` is composed of

* :class:`~workbench.app.state.settings.Settings` — a frozen snapshot of every
  control value. GUI callbacks clean what the client sent and swap in a new
  snapshot (``dataclasses.replace``); the loop never reads a handle.
* :class:`~workbench.app.state.live.LiveLoop` — simulation (Δt = 0.02 s, article
  Eq. 1, 3, 5), sensors, ESO (Eq. 7–9, 18–20), rudder observer, records.
* :class:`~workbench.app.state.jobs.IdentifyJob` — the identification thread and
  its status.
* the page: controls, live and validation plots, 3D scene.

Threading: viser runs GUI callbacks on a thread pool, concurrently with the
loop thread, so every change of the live loop happens under ``self.lock``.
A tick computes under the lock (steps, decimated plot window, status text)
and pushes to the client after releasing it; the loop thread is the only
writer of plots, scene and status lines. A callback that finds an unstable
parameter set leaves the simulator on its last stable parameters and
*holds* it (no steps, no NaN) with the reason in the page.
"""

from __future__ import annotations

import threading
import time
import traceback

import viser

from workbench.errors import InvalidParametersError, WorkbenchError
from workbench.ship.vessels import NomotoParams
from workbench.app import transfer
from workbench.app.controls.panel import build_controls, omega0_text
from workbench.app.state.jobs import IdentifyJob, request_for
from workbench.app.state.live import LiveLoop, true_plant
from workbench.app.state.pacing import Pacer
from workbench.app.views.page import Frame, Page
from workbench.app.state.text import escape_markdown, plain_text
from workbench.app.controls import lessons
from workbench.app.state.scenarios import DEFAULT_SCENARIO, SCENARIOS
from workbench.app.controls.batch_identify import BatchIdentify
from workbench.app.controls.binding import bindings, configure, on_setting, read_settings
from workbench.app.state.frames import build_frame, warning_text
from workbench.app.state.settings import Settings
from workbench.app.controls.vessel import apply_vessel_sliders, switch_preset
from workbench.ship.fleet import Vessel, vessel_named
from workbench.app.controls.speed import show_speed_text
from workbench.app.state.speed import speed_mps
from workbench.app.controls.evidence import Evidence
from workbench.app.controls.staging import DrawnSignal, LaterMessages



#: Pause between a tick's GUI batch and its scene batch, s (longer than viser's message window).
SCENE_GAP_S = 0.02


class Session:
    """The workbench of one client.

    Parameters
    ----------
    client : the viser client (its own ``gui`` and ``scene``)
    vessel : the ship to start with (a :class:`~workbench.ship.fleet.Vessel` or a preset name)
    dt : simulation step, s
    push_hz : loop ticks (plot pushes) per second; 15 is about what a software-rendered page
        draws, and a control change is pushed at once whatever the rate (:meth:`poke`)
    scene_hz : 3D scene updates per second (each costs the browser a full WebGL frame,
        ~0.1 s under software rendering, so it is kept below the plot rate)
    record_samples : samples of the log kept in memory (2.5 h at 50 Hz, 12.6 MB, by default;
        older samples are spilled to a temporary file)
    scenario : scenario preset whose sensors, excitation and observer the tab starts with
        (:data:`~workbench.app.state.scenarios.DEFAULT_SCENARIO`; None: noise-free defaults)
    staged : send the control panel's first tab first, and its other tabs, the chart panel's tabs,
        the charts and the 3D view once the page has drawn it
        (:mod:`~workbench.app.controls.staging`; the server's tabs are staged)
    """

    def __init__(self, client: viser.ClientHandle, vessel: str | Vessel = "cargo", dt: float = 0.02,
                 push_hz: float = 15.0, scene_hz: float = 10.0, record_samples: int = 450_000,
                 scenario: str | None = DEFAULT_SCENARIO, staged: bool = False):
        self.client = client
        self.client_id = client.client_id
        self.gui = client.gui
        self.dt = float(dt)
        self.tick_s = 1.0 / push_hz
        self.push_hz = push_hz
        self.lock = threading.RLock()
        self.vessel = vessel_named(vessel)  # the ship chosen; self.params are its constants now
        self.params = self.vessel.params
        self.observer_detail = False
        self.manoeuvre = None  # (name, start t, excitation key) of a manoeuvre being measured
        # The page's first stage (the panels, their tab rows, the Run tab) leaves as one batch
        # (a message each would wake viser's sender each, about half the build's time), before
        # the simulation is set up; what is built inside the other tabs reaches a staged page
        # once it has drawn that (:mod:`~workbench.app.controls.staging`).
        self.later = LaterMessages(self.gui) if staged else None
        hold = self.later.hold if staged else None
        with client.atomic():
            self.controls = build_controls(self.gui, self.vessel, scene_hz, later=hold)
            if scenario is not None:  # what a new tab starts with (None: the controls' plain defaults)
                lessons.scenario_controls(self, SCENARIOS[scenario], keep_vessel=True)
            self.settings = read_settings(self.controls, self.vessel)
            self.page = Page(client, self.controls, self.vessel, self.settings.window_s, scene=not staged,
                             later=hold)
            # Last of the first stage: the page reports once it has drawn everything sent so far.
            self.staging = DrawnSignal(client) if staged else None
        self.live = LiveLoop(self.params, self.vessel, self.settings, self.dt, record_samples)
        self.job = IdentifyJob(f"workbench-identify-{client.client_id}")
        self.running = True
        self.held: str | None = None
        self.notice: str | None = None  # the last refused change, shown until the next one succeeds
        self.uploaded = None
        self.result = None
        self.result_payload = None
        self.ticks = 0
        self.last_error: str | None = None
        self.saved = None  # (path, samples) of the recording saved when the tab closed
        self._suspend = False
        self._stop = threading.Event()
        self._wake = threading.Event()
        self.urgent = True  # the first frame, or one after a control change, carries every view
        self.changed_tick = None  # the tick at which a control last changed
        self.stale: set = set()  # views not yet drawn since the loop moved or a control changed
        self._last_advance = None
        self.pacing = Pacer(self.dt, self.tick_s)  # steps owed to wall time; the tick period under load
        self.page.on_tab_shown = self.redraw
        self._thread = threading.Thread(target=self._loop, daemon=True, name=f"workbench-session-{client.client_id}")
        self._show_poles(self.params)
        self._show_eso()
        self._wire()
        self.evidence = Evidence(self)  # the Validation tab's coverage check and model quality

    # ------------------------------------------------------------------ life cycle

    def start(self) -> "Session":
        self._thread.start()
        return self

    def stop(self, timeout: float = 2.0) -> None:
        """Stop the loop (an identification job still running finishes on its own, silently)."""
        self._stop.set()
        self._wake.set()
        if self.later is not None:
            self.later.drop()  # (after a release: nothing held, nothing to drop)
        self.job.cancel()
        self.evidence.cancel()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    def release(self) -> None:
        """Drop every buffer, handle and callback target of a stopped session (the tab is gone).

        viser keeps the page's callbacks, which close over this session, in
        reference cycles with the client; without this the recording and
        plot history stay in memory until a full garbage collection.
        """
        self.stop()
        self.batch.cancel()
        with self.lock:
            if self.live is not None:
                self.live.release()
            self.page.release()
            self.live = None
            self.uploaded = self.result = self.result_payload = None
            self.controls = self.client = self.gui = None

    def _loop(self) -> None:
        if self.staging is not None:
            # the second stage (the other tabs, charts, scene) once the controls are on screen
            self.staging.wait()
            self.later.release()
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
                    self._warn("**Warning:** internal error in the simulation loop: "
                               + escape_markdown(self.last_error))
                except Exception:
                    pass
            next_tick += self.pacing.period()  # longer while the server is loaded
            delay = next_tick - time.monotonic()
            if delay < 0:
                next_tick = time.monotonic()
            # A control change wakes the loop early, so its effect is plotted without
            # waiting for the rest of the tick.
            if self._wake.wait(max(delay, 0.0)):
                self._wake.clear()
                next_tick = time.monotonic()

    def poke(self) -> None:
        """Push the next update now, every view (called after a control changed the system)."""
        self.urgent = True
        self.changed_tick = self.ticks
        self._wake.set()

    def redraw(self) -> None:
        """Push every view now, without holding the 3D view as a control change does (the page
        shows another chart tab, whose charts were not fed while hidden)."""
        self.urgent = True
        self._wake.set()

    def mark_stale(self) -> None:
        """Every view is to be drawn again (the loop moved, or a control changed)."""
        self.stale.update(("plots", "observer", "scene"))

    def tick(self) -> None:
        """Advance by warp × tick seconds (unless paused or held), then push plots, scene and status."""
        with self.lock:
            s = self.settings
            now = time.monotonic()
            # Simulated time follows wall time × warp, however late or early this tick is.
            wall = self.tick_s if self._last_advance is None else now - self._last_advance
            self._last_advance = now
            # A loop stopped because a state left its physical range takes no more steps: it would
            # only record its frozen last state until Reset.
            if self.running and self.held is None and self.live.sim.diverged is None:
                n = self.pacing.steps(wall, s.warp)
                if n:
                    self.live.advance(n)
                    self.mark_stale()
            frame = self._frame(s)
        if self._stop.is_set() or self._disconnected():
            return  # the tab is gone: nothing to push to
        if frame.scene is not None and not frame.urgent:
            # Streaming: the scene rides in the charts' batch. The browser applies a batch that
            # touches the 3D scene at its next WebGL frame (27–30 a second here, so the charts
            # still draw 15 times a second), and every batch costs viser's sender and the
            # machine's wake-ups: one batch a tick, not 1.67, is 12 % of a tab's server CPU.
            with self.client.atomic():
                self._push(frame)
                self.page.push_scene(frame)
        else:
            self._push(frame)
            if frame.scene is not None:
                # What a control or a newly shown tab changed must not wait for a WebGL frame:
                # a batch of GUI updates only is applied as it arrives, so the scene follows
                # after viser's 1/60 s message window, in a batch of its own.
                if self._stop.wait(SCENE_GAP_S):
                    return
                self.page.push_scene(frame)
        self.ticks += 1

    def _disconnected(self) -> bool:
        """The page's connection has closed, and its close callback (which stops this loop) may
        not have run yet: what is pushed now would never be delivered (viser warns of it)."""
        connection = getattr(self.client, "_websock_connection", None)
        buffer = connection.get_message_buffer() if connection is not None else None
        return bool(getattr(buffer, "done", False))

    def _frame(self, s: Settings) -> Frame:
        return build_frame(self, s)

    def _push(self, frame: Frame) -> None:
        outcome = self.page.push(frame)
        if outcome is not None and outcome.error is None:
            self.result = outcome.result
            self.result_payload = outcome.payload
        self.evidence.push(outcome)

    def _warn(self, message: str | None) -> None:
        """Say ``message`` (Markdown; None clears it) in the warning line, below any standing warning."""
        self.notice = message
        self.poke()

    def _show_poles(self, p: NomotoParams) -> None:
        # the loop the simulator runs (true_plant): the hull at the tab's speed; with the servo gear its lag
        # stands in for T_m; the 3-DOF hull's own linearisation when it is the true ship
        speed_kn, limits = self.settings.speed_kn, self.settings.limits()
        self.page.show_poles(true_plant(p, self.vessel, self.settings), self.vessel,
                             self.settings.autopilot(), gear_lag_s=limits.servo_lag_s if limits else None,
                             speed_mps=speed_mps(speed_kn, self.vessel))
        show_speed_text(self.controls, p, self.vessel, speed_kn)

    def _show_eso(self) -> None:
        self.page.show_eso(self.live.eso, self.dt)

    def advance(self, n_steps: int) -> None:
        """Simulate ``n_steps`` samples (under the lock)."""
        with self.lock:
            self.live.advance(n_steps)
            self.mark_stale()

    # ------------------------------------------------------------------ wiring

    def _wire(self) -> None:
        c = self.controls
        c.run.on_click(lambda _: self._toggle_run())
        c.reset.on_click(lambda _: self.reset())
        c.camera.on_click(lambda e: self.page.scene and self.page.scene.reset_camera(e.client or self.client))
        c.preset.on_update(lambda _: None if self._suspend else self.set_preset(c.preset.value))
        for handle in c.vessel.values():
            handle.on_update(lambda _: None if self._suspend else self._apply_vessel_sliders())
        for field, handle in bindings(c).items():
            handle.on_update(lambda _, f=field, h=handle: on_setting(self, f, h))
        for i, handle in enumerate(c.eso_poles):
            handle.on_update(lambda _, i=i, h=handle: on_setting(self, "eso_poles", h, index=i))
        c.omega0.on_update(lambda _: lessons.on_omega0(self))
        c.detail.on_update(lambda _: lessons.on_detail(self))
        c.sweep.on_click(lambda _: lessons.on_sweep(self))
        c.use_best.on_click(lambda _: lessons.use_best(self))
        c.apply_scenario.on_click(lambda _: self.apply_scenario(c.scenario.value))
        c.reset_vessel.on_click(lambda _: self.set_preset(self.vessel.key))
        c.scenario.on_update(lambda _: lessons.show_lesson(self))
        c.identify.on_click(lambda _: self.start_identification())
        c.download_log.on_click(lambda e: self._download_log(e.client or self.client))
        c.download_results.on_click(lambda e: self._download_results(e.client or self.client))
        transfer.guard_uploads(self.gui, c.upload, self._on_upload_start)
        c.upload.on_upload(lambda _: self._on_upload())
        self.batch = BatchIdentify(self, c.batch)

    def _toggle_run(self) -> None:
        with self.lock:
            self.running = not self.running
            running = self.running
        self.controls.run.label = "Pause" if running else "Run"
        self.controls.run.icon = viser.Icon.PLAYER_PAUSE if running else viser.Icon.PLAYER_PLAY
        self.poke()

    def pause(self) -> None:
        if self.running:
            self._toggle_run()

    def reset(self) -> None:
        """Back to rest at t = 0; the recording keeps its clock and gains a new segment."""
        with self.lock:
            self.live.reset()
        self.poke()

    def apply_scenario(self, name: str) -> None:
        """Every setting the scenario names, the vessel's sliders from its preset, the ship at rest."""
        lessons.apply_scenario(self, name)

    def set_preset(self, name: str) -> None:
        """Switch vessel: sliders, pace and excitation follow the preset; the ship starts at rest."""
        switch_preset(self, name)

    def _apply_vessel_sliders(self) -> None:
        apply_vessel_sliders(self)

    def _hold(self, message: str) -> None:
        self.held = message
        self.poke()

    def configure(self, **changes) -> Settings:
        """Change settings from code as the controls would (values cleaned, handles updated)."""
        return configure(self, **changes)

    def warning_text(self) -> str:
        return warning_text(self)

    def _apply_eso(self) -> None:
        s = self.settings
        c = self.controls
        c.omega0.visible = c.omega0_value.visible = c.detail.visible = s.eso_bandwidth_mode
        c.omega0_value.content = omega0_text(c.omega0.value)
        for handle in c.eso_poles:
            handle.visible = not s.eso_bandwidth_mode
        try:
            self.live.set_eso(s)
        except InvalidParametersError as exc:
            c.eso_gains.content = f"**Observer not changed:** {exc}"
            return
        self._show_eso()

    # ------------------------------------------------------------------ identification and data

    def start_identification(self) -> bool:
        """Start an identification job unless one is running; False when none was started."""
        with self.lock:
            if self.job.running:
                return False
            try:
                request = request_for(self.live, self.settings, self.uploaded)
            except WorkbenchError as exc:
                self.controls.identify_status.content = f"**Cannot identify:** {escape_markdown(exc)}"
                return False
            # Before the job starts, so its end (which re-enables the button) comes after this.
            self.controls.identify.disabled = True
            self.job.start(request)
        self.poke()  # the loop shows the progress: it is the only writer of the status
        return True

    def _download_log(self, client) -> None:
        transfer.send_log(self, client)

    def _download_results(self, client) -> None:
        transfer.send_results(self, client)

    def _on_upload_start(self, name: str, size: int) -> bool:
        return transfer.upload_started(self, name, size)

    def _on_upload(self) -> None:
        transfer.upload_finished(self, self.controls.upload.value)
        status = self.controls.upload_status.content
        if self.uploaded is None and "not loaded" in status and hasattr(self.client, "add_notification"):
            # The browser's own toast says the *transfer* succeeded; say at once that reading failed.
            # A notification shows plain text (no Markdown), so the escapes are undone for it.
            self.client.add_notification("Log not loaded", plain_text(status.replace("**", "")), color="red",
                                         auto_close_seconds=15.0)
