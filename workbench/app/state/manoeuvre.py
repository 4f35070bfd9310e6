"""The running manoeuvre's measures beside the IMO MSC.137(76) criteria, as plain data (drawn by
:mod:`workbench.app.views.manoeuvre` in the Ship tab).

A manoeuvre scenario (:mod:`workbench.app.state.scenarios`: 10/10 and 20/20
zigzag, turning circle) starts the ship at rest on course 0; from then on
the live run itself is measured: :func:`live_measures` hands the plot
history since the scenario started (t, ψ, r, δc, north, east) to
:func:`workbench.experiments.manoeuvres.measure`, which finds the executes, overshoots,
advance and tactical diameter and sets them beside the criteria for the
ship's length and speed (the vessel record, :mod:`workbench.ship.fleet`). The report names
the true ship (:func:`true_ship_label`): the Nomoto constants of the sliders, or, when the
3-DOF hull is sailed, the hull and the constants of its own linearisation
(:attr:`workbench.simulation.hull_stream.HullSimulator.plant`), since the sliders do not
steer it. Measures
not reached yet read "running"; a changed excitation ends the measurement.
Finished measures stay in the view until the next set-up, whatever the warp
and window: the plot history they were read from rolls on (at 200× its
36 min pass in 11 s), so the finished report is kept, not measured again.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from types import SimpleNamespace

import numpy as np

from workbench.experiments import manoeuvres
from workbench.errors import InvalidParametersError
from workbench.ship.fleet import Vessel
from workbench.simulation.hull_stream import HullSimulator


TITLES = {"zigzag10": "10/10 zigzag", "zigzag20": "20/20 zigzag", "turning": "Turning circle"}
COLUMNS = ("t", "psi", "r", "delta_cmd", "north", "east", "delta")


@dataclass(frozen=True)
class ManoeuvreReport:
    """What the view shows: Markdown, and the measures object (None before any)."""

    markdown: str
    measures: object = None
    done: bool = False
    name: str | None = None
    vessel: Vessel | None = None  # the ship measured
    run: dict | None = None  # the measured samples (SI copies, t from the start): the plots' data
    label: str = ""  # the vessel and its parameters, naming a kept zigzag


def _value(x: float, unit: str) -> str:
    return f"{x:.3g} {unit}" if math.isfinite(x) else "running…"


def _constants(p) -> str:
    return f"K {p.K:.3g} 1/s, T1 {p.T1:.3g} T2 {p.T2:.3g} T3 {p.T3:.3g} s" + (", n1 −1" if p.n1 < 0 else "")


def true_ship_label(live) -> str:
    """The ship ``live`` (:class:`~workbench.app.state.live.LiveLoop`) sails, as a kept zigzag is named:
    the Nomoto constants of the sliders, or the 3-DOF hull and its linearised constants."""
    if isinstance(live.sim, HullSimulator):
        return f"{live.vessel.name}, 3-DOF hull (linearised {_constants(live.plant)})"
    return f"{live.params.name}, {_constants(live.params)}"


def hull_note(live) -> str | None:
    """Which hull is the true ship and its linearisation, in words (None for the Nomoto model)."""
    sim = live.sim
    if not isinstance(sim, HullSimulator):
        return None
    return (f"True ship: the 3-DOF hull {sim.hull.name} (surge, sway and yaw: it loses speed and drifts "
            f"in the turn), not the Nomoto constants of the sliders. Its own linear model about "
            f"straight-ahead at {sim.u0:.3g} m/s: {_constants(live.plant)}.")


def measures_markdown(name: str, m, elapsed_s: float, duration_s: float, scope: str | None = None,
                      hull: str | None = None) -> str:
    """Measures and criteria as a table, with the run's progress; ``hull``: the :func:`hull_note` of
    a 3-DOF true ship (in place of the note on the linear model's hard-over turns)."""
    done = elapsed_s >= duration_s - 1e-6
    head = (f"**{TITLES[name]}** measured on this run ({elapsed_s:.0f} s of {duration_s:.0f} s"
            f"{', done' if done else ''})")
    rows = ["| measure | value |", "|---|---|"]
    if isinstance(m, manoeuvres.ZigzagMeasures):
        rows += [f"| first overshoot | {_value(m.first_overshoot_deg, '°')} |",
                 f"| second overshoot | {_value(m.second_overshoot_deg, '°')} |",
                 f"| time to 2nd execute (1st reversal) | {_value(m.time_to_second_execute_s, 's')} |",
                 f"| time to 3rd execute | {_value(m.time_to_third_execute_s, 's')} |"]
    else:
        rows += [f"| advance | {_value(m.advance_m, 'm')} |",
                 f"| transfer | {_value(m.transfer_m, 'm')} |",
                 f"| tactical diameter | {_value(m.tactical_diameter_m, 'm')} |",
                 f"| steady turning radius | {_value(m.steady_radius_m, 'm') if done else 'running…'} |"]
    crit = ["| IMO MSC.137(76) criterion | value | limit | verdict |", "|---|---|---|---|"]
    for c in m.criteria:
        verdict = ("**meets**" if c.passed else "**exceeds**") if math.isfinite(c.value) else "running…"
        crit.append(f"| {c.name} | {_value(c.value, c.unit)} | ≤ {c.limit:.3g} {c.unit} | {verdict} |")
    note = hull or ("The linear Nomoto model carries K out to hard-over rudder at constant speed, so its turns "
                    "are tighter than a real hull's (no speed loss, no stall of the turn rate): the criteria "
                    "are for orientation.")
    if scope:
        note += f" {scope[0].upper()}{scope[1:]}."
    return "\n".join([head, "", *rows, "", *crit, "", note])


def measure_history(name: str, columns: dict, vessel: Vessel, duration_s: float,
                    speed_mps: float | None = None, hull: str | None = None) -> ManoeuvreReport:
    """Measure manoeuvre ``name`` on the history ``columns`` (SI arrays from its start); ``speed_mps``:
    the speed sailed when it is not the preset's (the criteria's L/U and the distance run use it);
    ``hull``: the :func:`hull_note` when the true ship is a 3-DOF hull."""
    t = np.asarray(columns["t"], dtype=float)
    if t.size < 3:
        return ManoeuvreReport(f"**{TITLES[name]}**: waiting for the first samples…")
    traj = SimpleNamespace(**{k: np.array(columns[k], dtype=float) for k in COLUMNS[1:] if k in columns},
                           t=t - t[0])
    part = vessel.particulars
    if speed_mps is not None:
        part = replace(part, speed_mps=float(speed_mps))
    try:
        m = manoeuvres.measure(name, traj, part)
    except (InvalidParametersError, ValueError, IndexError) as exc:
        return ManoeuvreReport(f"**{TITLES[name]}**: not measured ({exc})")
    elapsed = float(traj.t[-1])
    done = elapsed >= duration_s - 1e-6
    return ManoeuvreReport(measures_markdown(name, m, elapsed, duration_s, manoeuvres.applicability(part), hull),
                           m, done, name, vessel, dict(traj.__dict__))


def live_measures(session) -> ManoeuvreReport | None:
    """The running manoeuvre's report (under the session lock), or None when none runs."""
    running = getattr(session, "manoeuvre", None)
    if running is None:
        if getattr(session, "manoeuvre_cleared", False):  # a set-up without a manoeuvre
            session.manoeuvre_cleared = False
            return ManoeuvreReport("")
        return None
    name, start_t, settings_key = running
    s = session.settings
    if (s.excitation, s.amplitude_deg, s.period_s) != settings_key:
        session.manoeuvre = None
        return ManoeuvreReport(f"**{TITLES[name]}** stopped: the excitation was changed. "
                               "Set up the scenario again to measure it.")
    h = session.live.history
    if not len(h):
        return ManoeuvreReport(f"**{TITLES[name]}**: waiting for the first samples…")
    t = h.column("t")
    if session.live.time_offset != start_t or t[0] > start_t + 1.5 * session.dt:
        session.manoeuvre = None
        return ManoeuvreReport(f"**{TITLES[name]}** not measured: the simulation was reset or its start "
                               "left the plot history. Set up the scenario again.")
    duration = manoeuvres.duration_for(name, session.live.params)  # the hull at the speed sailed
    # Measured over the manoeuvre's own duration: what the run does after it (a later rudder
    # step, say) is not part of it, so the finished measures stay put.
    end = int(np.searchsorted(t, start_t + duration + session.dt, side="right"))
    columns = {k: h.column(k, 0, end) for k in COLUMNS}
    live = session.live
    report = measure_history(name, columns, session.vessel, duration, live.sim.speed, hull_note(live))
    report = replace(report, label=true_ship_label(live))
    if report.done:
        session.manoeuvre = None  # finished: the view keeps this report until the next set-up
    return report
