"""One tick of a session as plain data: the plot windows, scene pose, status and warning lines.

Built by the loop thread under the session lock (:func:`build_frame`, copies
only) and pushed by :meth:`workbench.app.views.page.Page.push` after the lock is
released. The warning line is derived state (:func:`warning_text`): invalid
input that holds the loop, an unstable closed loop running on within the
rudder limits (its poles), a loop stopped because a state left its
physical range, or the last refused change.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from workbench.ship.fleet import Vessel
from workbench.ship.model import format_poles
from workbench.observers.tuning import detail_span
from workbench.simulation.stepping import DELTA_MAX, PSI_MAX, R_DOT_MAX, R_MAX
from workbench.app.state.manoeuvre import live_measures


class TrackSnapshot:
    """The parts of a :class:`~workbench.app.views.scene.Track` the scene draws, copied."""

    def __init__(self, track):
        self.position = np.array(track.position, dtype=float)
        self.revision = track.revision
        self.serial = track.serial
        self._trail = track.trail()

    def trail(self) -> np.ndarray:
        return self._trail


def gear_text(saturated: bool, rate_limited: bool, limits) -> str:
    """The steering-gear readout: which limit the rudder is on right now."""
    if limits is None:
        return "Gear limits **off** (the article's unlimited gear)"
    if saturated:
        return f"**Rudder saturated** at ±{limits.max_angle_deg:g}°"
    if rate_limited:
        return f"**Rudder rate-limited** at ±{limits.max_rate_deg_s:.3g}°/s"
    return f"Rudder within its limits (±{limits.max_angle_deg:g}°, ±{limits.max_rate_deg_s:.3g}°/s)"


@dataclass
class Frame:
    """One tick's worth of page content, computed under the session lock."""

    window: dict | None  # decimated plot window (copies), SI, or None: unchanged since the last push
    window_s: float
    vessel: Vessel
    scene: dict | None  # psi, delta, psi_set (rad) and track (TrackSnapshot), or None: not this tick
    status: str | None  # Markdown of the status line, or None: not this tick
    job: tuple | None  # IdentifyJob.poll()
    observer: dict | None = None  # the observer tab's window (copies, SI), or None: not this tick
    omega0: float | None = None  # ESO bandwidth in bandwidth mode, rad/s
    detail: bool = False  # observer charts on the short detail window
    warning: str | None = None  # the warning line ('' for none), or None: leave it as it is
    gear: str | None = None  # the steering-gear readout, or None: not this tick
    manoeuvre: object = None  # ManoeuvreReport of the running manoeuvre, or None: not this tick
    params: object = None  # NomotoParams of the plant now (the ESO's disturbance is read with them)
    sweep: object = None  # a finished ω0 sweep (Omega0Sweep) to draw, or None
    urgent: bool = False  # the first frame, or one after a control change: sent without viser's window delay


def status_markdown(sim_t: float, state: str, warp: float, history, record, dt: float) -> str:
    """The one-line status: time, run state, warp, heading, rudder, recording length.

    The recording's length counts every sample since it began (or was cleared), those kept
    in memory and the oldest ones moved to disk, so the part on disk is never more than it.
    """
    parts = [f"**t {sim_t:,.0f} s** {state} {warp:g}×"]
    if len(history):
        psi = np.rad2deg(history.last("psi")) % 360
        parts.append(f"ψ {psi:.1f}° δ {np.rad2deg(history.last('delta')):+.1f}°")
    spilled = getattr(record, "dropped", 0)
    total = (spilled + len(record)) * dt / 60
    parts.append(f"rec {total:.1f} min" + (f" ({spilled * dt / 60:.1f} min of it on disk)" if spilled else ""))
    return " · ".join(parts)


#: Reruns of the Kalman filter over the plotted window per second, when shown.
EKF_HZ = 4.0
#: Updates per second of the status line, the Estimates tab and the manoeuvre measures (the Motion
#: charts follow every tick, the scene its own rate); a control change updates all of them at once.
STATUS_HZ, OBSERVER_HZ, MANOEUVRE_HZ = 2.5, 5.0, 1.0


#: The 3D view is not updated for this long after a control change, s.
SCENE_HOLD_S = 1.0


def scene_hold_ticks(push_hz: float) -> int:
    """Ticks of a loop at ``push_hz`` without a scene update after a control change."""
    return int(np.ceil(SCENE_HOLD_S * push_hz))


def due(tick: int, hz: float, push_hz: float) -> bool:
    """Whether tick number ``tick`` of a loop at ``push_hz`` carries a view updated ``hz`` times a
    second: the ticks where ``tick·hz/push_hz`` passes a whole number (every tick if hz ≥ push_hz)."""
    return hz >= push_hz or int(tick * hz / push_hz) != int((tick - 1) * hz / push_hz)


def build_frame(session, s) -> Frame:
    """This tick's page content (under the lock; copies only)."""
    live = session.live
    urgent, session.urgent = session.urgent, False
    # A paused tab pushes nothing that has not changed: a view is stale after the loop moved or
    # a control changed, and drawn once at its next due tick.
    if urgent:
        session.mark_stale()
    n, idx = live.window_index(s.window_s, session.page.plots.max_points)
    every = max(1, round(session.push_hz / EKF_HZ))
    # The charts of a chart tab the page does not show stay stale, and are drawn once it is shown.
    motion, estimates = session.page.shows(session.page.plots), session.page.shows(session.page.observer)
    charts_stale = ("plots" in session.stale and motion) or ("observer" in session.stale and estimates)
    extra = live.ekf_columns(n, session.ticks, every) if s.show_ekf and n > 10 and charts_stale else {}
    window = None
    if "plots" in session.stale and motion:
        window = live.window(s.window_s, session.page.plots.max_points, extra, keys=session.page.plots.keys)
        session.stale.discard("plots")
    scene = None
    # While controls are moving, the 3D view waits: each scene batch makes the browser render
    # continuously for a quarter of a second, which under software WebGL holds up the charts
    # that show what the control did.
    # (A new preset's ship is drawn at once.)
    calm = (session.changed_tick is None or session.ticks - session.changed_tick >= scene_hold_ticks(session.push_hz)
            or session.vessel != session.page.vessel_shown)
    if len(live.history) and calm and "scene" in session.stale and due(session.ticks, s.scene_hz, session.push_hz):
        scene = dict(live.latest(), track=TrackSnapshot(live.track))
        session.stale.discard("scene")
    job = session.job.poll()
    status = gear = manoeuvre = None
    if urgent or job is not None or due(session.ticks, STATUS_HZ, session.push_hz):
        state = run_state(session)
        r = live.record
        status = status_markdown(live.sim.t, state, s.warp, live.history, r, session.dt)
        flags = live.history.tail(max(2, int(s.warp * session.tick_s * 6 / session.dt)))
        saturated = bool(len(flags["t"]) and np.nanmax(flags["saturated"]) > 0)
        rate_limited = bool(len(flags["t"]) and np.nanmax(flags["rate_limited"]) > 0)
        if saturated:
            status += " · **rudder at its angle limit**"
        elif rate_limited:
            status += " · rudder at its rate limit"
        gear = gear_text(saturated, rate_limited, s.limits())
    observer = None
    if "observer" in session.stale and estimates and (urgent or due(session.ticks, OBSERVER_HZ, session.push_hz)):
        session.stale.discard("observer")  # (4 charts: the push's largest part)
        span = s.window_s
        if session.observer_detail and s.eso_bandwidth_mode:
            span = detail_span(s.omega0, s.window_s)
        observer = live.window(span, session.page.observer.max_points, extra if span == s.window_s else None)
    if due(session.ticks, MANOEUVRE_HZ, session.push_hz):
        manoeuvre = live_measures(session)
    return Frame(window, s.window_s, session.vessel, scene, status, job, observer,
                 s.omega0 if s.eso_bandwidth_mode else None, session.observer_detail, session.warning_text(),
                 gear, manoeuvre, params=live.plant, sweep=_take_sweep(session), urgent=urgent)


def _take_sweep(session):
    """A finished ω0 sweep, handed to the page once."""
    sweep, session.sweep_ready = getattr(session, "sweep_ready", None), None
    return sweep


def run_state(session) -> str:
    """The status line's word for the loop: held, stopped (a state left its range), running, paused."""
    if session.held:
        return "held"
    if session.live.sim.diverged is not None:
        return "**stopped**"
    return "running" if session.running else "paused"


#: The simulator's stop reason lists the state at the sample that left its range (SI units).
_STOP_STATE = re.compile(r"ψ (\S+) rad, r (\S+) rad/s, r' (\S+) rad/s², δ (\S+)°")
#: (name, symbol, SI → shown factor, unit shown, physical range in SI) of each state, in its order there.
_STATES = (("heading", "ψ", np.rad2deg(1.0), "°", PSI_MAX), ("yaw rate", "r", np.rad2deg(1.0), "°/s", R_MAX),
           ("yaw acceleration", "r'", np.rad2deg(1.0), "°/s²", R_DOT_MAX),
           ("rudder angle", "δ", 1.0, "°", np.rad2deg(DELTA_MAX)))


def stopped_text(reason: str, t: float) -> str:
    """One sentence for a loop stopped by the simulator: which state left its range, in its unit."""
    match = _STOP_STATE.search(reason or "")
    what = "a state left its physical range"
    if match:
        values = [float(v) for v in match.groups()]  # ψ, r, r' in SI; δ already in degrees
        ratios = [abs(v) / limit if np.isfinite(v) else np.inf for v, (*_, limit) in zip(values, _STATES)]
        i = int(np.argmax(ratios))
        name, symbol, factor, unit, limit = _STATES[i]
        shown = values[i] * factor
        what = (f"the {name} {symbol} reached {shown:+.4g}{unit}, outside its physical range "
                f"±{limit * factor:.3g}{unit}") if np.isfinite(shown) else f"the {name} {symbol} is not finite"
    return (f"**Simulation stopped at t = {t:,.0f} s:** {what}; the closed loop is unstable. "
            f"Press **Reset** to start again.")


def warning_text(session) -> str:
    """What the warning line says now ('' for nothing): invalid input, an unstable or stopped
    loop (with its poles), or the last refused change (call under the lock)."""
    if session.held:
        return session.held
    condition = session.live.condition
    if condition is not None and condition.startswith("stopped"):
        return stopped_text(session.live.sim.diverged, session.live.sim.t)
    if condition == "unstable":
        poles = format_poles(session.live.sim.poles)
        limits = session.settings.limits()
        bounded = (f"it runs on within the rudder limits (±{limits.max_angle_deg:g}°, "
                   f"±{limits.max_rate_deg_s:.3g}°/s), so the oscillation grows into a limit cycle"
                   if limits else "without rudder limits it grows until a state leaves its physical "
                   "range, then stops")
        return (f"**Unstable closed loop:** poles {poles} 1/s; {bounded}. Lower k_p or change the "
                f"controller, then **Reset**.")
    return session.notice or ""
