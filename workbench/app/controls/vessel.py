"""The vessel sliders and the preset switch of one tab: what a change of ship rebuilds.

Functions of the :class:`~workbench.app.session.Session` (``self``) they serve:
a preset switch moves the sliders' ranges and values, the pace, the gear's
limits and, for PD/PID, the gains to the new ship; a slider change is
cleaned against the preset's range and becomes the simulated ship at once.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from workbench.errors import InvalidParametersError
from workbench.ship.fleet import vessel_named
from workbench.ship.vessels import NomotoParams
from workbench.app.controls.panel import VESSEL_FIELDS, pace, slider_range
from workbench.app.controls.steering import show_physics, show_true_ship, suggested_gains
from workbench.app.controls.speed import show_speed, shown_kn
from workbench.app.state.settings import clean_slider, true_ship_after


def switch_preset(session, name: str) -> None:
    """Switch vessel: sliders, pace and excitation follow the preset; the ship starts at rest."""
    from workbench.experiments import excitation

    ship = vessel_named(name)
    p = ship.params
    c = session.controls
    warp, window = pace(ship.key)
    period = round(excitation.slowest_period(p), 1)
    session._suspend = True
    try:
        for field, handle in c.vessel.items():
            lo, hi, step = slider_range(field, getattr(p, field), p.K)
            handle.min, handle.max, handle.step = lo, hi, step
            handle.value = getattr(p, field)
        c.warp.value, c.window.value, c.period.value = warp, window, period
    finally:
        session._suspend = False
    with session.lock:
        gear = ship.gear
        session.settings = replace(session.settings, warp=float(warp), window_s=float(window), period_s=float(period),
                                rudder_limit_deg=gear.max_angle_deg, rudder_rate_deg_s=gear.max_rate_deg_s,
                                speed_kn=shown_kn(ship),  # the new preset at its own service speed
                                true_ship=true_ship_after(session.vessel, ship, session.settings.true_ship))
        if session.settings.controller != "p":  # another ship's PD/PID gains would not suit this one
            session.settings = replace(session.settings, **suggested_gains(p, session.settings.controller))
        session.vessel = ship
        session.params = p
        session.held = None
        session.live.set_vessel(ship, p, session.settings)
    session._suspend = True
    try:
        show_physics(c, session.settings)  # the gear sliders show the new preset's limits
        show_speed(c, ship)
        show_true_ship(c, ship, session.settings.true_ship)
    finally:
        session._suspend = False
    session._show_poles(p)
    session._warn(None)
    session.poke()

def apply_vessel_sliders(session) -> None:
    values = {}
    for field, handle in session.controls.vessel.items():
        # The range is the preset's, kept here: a client can overwrite a slider's min and max too.
        lo, hi, _ = slider_range(field, getattr(session.vessel.base, field), session.vessel.base.K)
        value = clean_slider(handle.value, lo, hi, getattr(session.params, field))
        if value != handle.value:
            handle.value = value  # fires this callback again with the clean value
            return
        values[field] = value
    base = session.vessel.base
    same = all(np.isclose(values[f], getattr(base, f)) for f, _ in VESSEL_FIELDS)
    try:
        candidate = NomotoParams(**values, name=base.name if same else f"{base.name} (modified)")
    except InvalidParametersError as exc:
        session._hold(f"**Invalid parameters, simulation held.** {exc}")
        return
    session._show_poles(candidate)
    with session.lock:
        # An unstable loop is not refused: it runs on within the gear's limits (the frame warns).
        session.live.set_params(candidate)
        session.params = candidate
        session.held = None
    session.poke()
