"""What one tab shows, pushed from plain data: status lines, live plots, 3D scene, job progress.

The session's loop builds a :class:`Frame` under its lock (copies only) and
hands it to :meth:`Page.push` after releasing the lock; the loop thread is
the only writer of the plots, the scene and the status lines, so nothing
it shows can be overwritten by a stale value from another thread.
"""

from __future__ import annotations

import math

import numpy as np
import viser

from workbench.ship import autopilot as ap
from workbench.ship.fleet import Vessel
from workbench.ship.model import format_poles
from workbench.app.views.layout import (ESTIMATES, LOOP, SHIP, VALIDATION, configure_page, layout_for,
                                        parse_shown_tabs, parse_viewport)
from workbench.app.views.manoeuvre import ManoeuvreView
from workbench.app.controls.steering import nondimensional_text
from workbench.app.views.observer import ObserverView
from workbench.app.views.plots import LivePlots
from workbench.app.views.scene import VesselScene
from workbench.app.views.teaching import LoopView, ShipModelView, stability_word
from workbench.app.state.text import escape_markdown
from workbench.app.views.tuning import Omega0CurveView
from workbench.app.views.validation import ValidationView
from workbench.app.state.frames import Frame, TrackSnapshot, status_markdown  # noqa: F401 (the page's input)


class Page:
    """Controls, plots and scene of one client, and how frames and outcomes reach them."""

    def __init__(self, client: viser.ClientHandle, controls, vessel: Vessel, window_s: float,
                 scene: bool = True, later=None):
        self.client = client
        self.controls = controls
        # scene=False: the 3D view is built by the first push_scene (the page's second stage,
        # :mod:`workbench.app.controls.staging`)
        self.scene = VesselScene(client.scene, vessel, client.camera) if scene else None
        # later: given each chart tab, whose contents a staged page gets once its controls are drawn
        self.layout = configure_page(client, later)
        tabs = self.layout.tabs
        self.plots = LivePlots(client.gui, tabs[LivePlots.tab], window_s)
        self.observer = ObserverView(client.gui, tabs[ObserverView.tab], window_s)
        self.loop_view = LoopView(client.gui, tabs[LOOP])
        self.manoeuvre_view = ManoeuvreView(client.gui, tabs[SHIP])
        self.ship_view = ShipModelView(client.gui, tabs[SHIP])
        self.validation = ValidationView(client.gui, tabs[VALIDATION])
        self.tuning = Omega0CurveView(client.gui, tabs[ESTIMATES])  # the ω0 sweep, beside the estimates
        self._vessel = vessel
        self._warning = ""
        self._working_shown = None  # the elapsed time the "Working" line last showed, s
        self._teach = None  # (params, vessel) the teaching views should show next
        self._layout = None  # a Layout the page's size asks for, applied by the next push
        self._shown_tabs = None  # the chart panel's tab the page shows (None: not reported, all count)
        self.on_tab_shown = None  # called (any thread) when the page shows another chart tab
        if self.layout.viewport is not None:
            self.layout.viewport.on_update(lambda _: self._on_viewport())
        if self.layout.shown is not None:
            self.layout.shown.on_update(lambda _: self._on_shown_tabs())

    @property
    def vessel_shown(self) -> Vessel:
        """The ship the 3D view shows."""
        return self._vessel

    # ------------------------------------------------------------------ per tick (loop thread)

    def push(self, frame: Frame):
        """Show ``frame``'s charts and text (the scene: :meth:`push_scene`); returns the finished
        job outcome it carried, if any.

        One tick's GUI updates leave as one batch: viser wakes its sender once per batch instead
        of once per property (a cross-thread wake-up each, a tenth of the server's time at 25
        pushes a second), and a batch of GUI updates only is applied by the browser on arrival.
        An urgent frame (after a control change) is flushed at once.
        """
        with self.client.atomic():
            outcome = self._push(frame)
        if frame.urgent:
            # viser holds a batch that follows another within 1/60 s (its message window, spent
            # e.g. on the slider's own echo): the frame that shows a control's effect leaves now.
            self.client.flush()
        return outcome

    def push_scene(self, frame: Frame) -> None:
        """Pose the ship and move the world under it from ``frame`` (which must carry a scene); a
        vessel switch also gives the new ship's default view."""
        with self.client.atomic():
            if self.scene is None:
                self.scene = VesselScene(self.client.scene, self._vessel, self.client.camera)
            switched = frame.vessel != self._vessel
            if switched:
                self.scene.set_vessel(frame.vessel)
                self._vessel = frame.vessel
            s = frame.scene
            self.scene.update(s["psi"], s["delta"], s["psi_set"], s["track"])
            if switched:
                self.scene.reset_camera(self.client)  # the new ship fills the view

    def _on_viewport(self) -> None:
        """The page reported its size (any thread): the next push lays it out."""
        size = parse_viewport(self.layout.viewport.value)
        if size is not None:
            self._layout = layout_for(*size)

    def _on_shown_tabs(self) -> None:
        """The page reported its selected tabs (any thread): a chart tab just shown is drawn at once."""
        shown = parse_shown_tabs(self.layout.shown.value)
        if shown != self._shown_tabs:
            self._shown_tabs = shown
            if self.on_tab_shown is not None:
                self.on_tab_shown()

    def shows(self, view) -> bool:
        """Whether the chart tab ``view`` (``plots``, ``observer``) was placed in is on screen."""
        return self.tab_shown(view.tab)

    def tab_shown(self, name: str) -> bool:
        """Whether the chart panel's tab ``name`` is on screen (True until the page says which is):
        the charts of a tab not shown are not fed, the browser would not draw them anyway."""
        shown = self._shown_tabs
        return shown is None or name in shown

    def charts(self) -> list:
        """Every chart of the chart panel."""
        return [*self.plots.charts.values(), *self.observer.charts.values(), self.loop_view.step,
                self.ship_view.step, self.ship_view.magnitude, self.ship_view.phase,
                *self.validation.charts.values(), *self.tuning.charts()]

    def _apply_layout(self) -> None:
        layout, self._layout = self._layout, None
        if layout is not None and self.layout.apply(self.client.gui, layout):
            for chart in self.charts():
                chart.set_height_scale(layout.height_scale)

    def _push(self, frame: Frame):
        if self._layout is not None:
            self._apply_layout()
        if frame.window_s != self.plots.window_s:
            self.plots.set_window(frame.window_s)
        if frame.window is not None:
            self.plots.show(frame.window)
        if frame.sweep is not None:
            self.tuning.show(frame.sweep, frame.window_s)
        if frame.observer is not None:
            self.observer.show(frame.observer, frame.window_s, frame.omega0, frame.detail, frame.params)
        teach, self._teach = self._teach, None
        if teach is not None:
            self.loop_view.update(*teach)
            self.ship_view.update(teach[0])
        self.loop_view.refresh()
        self.manoeuvre_view.refresh()
        self.validation.refresh()
        if frame.status is not None:
            self.controls.status.content = frame.status
        if frame.gear is not None and self.controls.gear_state is not None:
            self.controls.gear_state.content = frame.gear
        if frame.manoeuvre is not None:
            self.manoeuvre_view.show(frame.manoeuvre)
        if frame.warning is not None and frame.warning != self._warning:
            self._warning = frame.warning
            self.warn(frame.warning or None)
        if frame.job is None:
            return None
        if frame.job[0] == "working":
            _, request, elapsed = frame.job
            # twice a second: each new line is a markdown render in the browser, on the cores the job needs
            shown = math.floor(2.0 * elapsed) / 2.0
            if shown != self._working_shown or not self.controls.progress.visible:
                self._working_shown = shown
                self.controls.progress.visible = True
                self.controls.progress.value = float(100 * (1 - np.exp(-shown / 1.0)))
                self.controls.identify_status.content = f"**Working:** {job_text(request)} {shown:.1f} s"
            return None
        self._working_shown = None
        outcome = frame.job[1]
        self.show_outcome(outcome)
        return outcome

    def show_outcome(self, outcome) -> None:
        c = self.controls
        if outcome.error is None:
            drawn = self.validation.show(outcome.markdown, outcome.series, outcome.metrics or {}, outcome.result,
                                         getattr(outcome.request, "nominal", None), getattr(outcome, "later", None))
            c.identify_status.content = (f"**Done** in {outcome.elapsed_s:.2f} s: see the chart panel's "
                                         f"**Validation** tab ({', '.join(drawn) or 'no'} overlay)")
            c.download_results.disabled = False
        else:
            c.identify_status.content = outcome.error
        c.progress.visible = False
        c.identify.disabled = False

    # ------------------------------------------------------------------ text (any thread)

    def warn(self, message: str | None) -> None:
        self.controls.warning.content = message or ""
        self.controls.warning.visible = bool(message)

    def show_poles(self, p, vessel: Vessel | None = None, autopilot=None, gear_lag_s: float | None = None,
                   speed_mps: float | None = None) -> None:
        # Drawn by the loop thread's next push; the Loop tab follows the chosen controller.
        self._teach = (p, vessel or self._vessel, autopilot or ap.P)
        poles = ap.closed_loop_poles(p, autopilot or ap.P)
        word = stability_word(poles)
        self.controls.poles.content = (
            f"**Closed-loop poles (1/s):** {format_poles(poles)} — {word if word == 'stable' else f'**{word}**'}  \n"
            f"{(autopilot or ap.P).describe(p.k_p)}, sign follows K"
            + (f"; SOLAS servo gear, lag {gear_lag_s:g} s in place of T_m" if gear_lag_s else "") + "  \n"
            + nondimensional_text(p, vessel or self._vessel, speed_mps))

    def show_eso(self, eso, dt: float) -> None:
        l1, l2, l3, l4 = eso.gains
        self.controls.eso_gains.content = (
            f"**ESO gains:** l1 = {l1:.3g}, l2 = {l2:.3g}, l3 = {l3:.3g}, l4 = {l4:.3g}  \n"
            f"poles {format_poles(np.sort_complex(eso.poles))} 1/s, {eso.discretisation}, Δt = {dt:g} s")

    def release(self) -> None:
        """Drop references to the client's objects (the tab is gone)."""
        self.client = self.controls = self.scene = self.plots = self.validation = None
        self.observer = self.loop_view = self.ship_view = self.manoeuvre_view = self.tuning = None


def job_text(request) -> str:
    return f"Identifying {len(request.log)} samples of {escape_markdown(request.source)} with {request.method}…"
