"""Controls → settings: which handle sets which field, and what a change rebuilds.

A callback reads its handle once, cleans the value
(:func:`workbench.app.state.settings.clean`: a client's value is never trusted),
writes the cleaned value back when cleaning changed it, and swaps in a new
frozen :class:`~workbench.app.state.settings.Settings`; then it rebuilds the part
of the live loop the field feeds (excitation, sensors, observer, gear,
autopilot, environment, the true ship). :func:`configure` does the same for changes made
in code (scenarios, tests).
"""

from __future__ import annotations

from dataclasses import replace

from workbench.errors import InvalidParametersError
from workbench.app.state.settings import (AUTOPILOT_FIELDS, ENVIRONMENT_FIELDS, FIELD_NAMES, GEAR_FIELDS, Settings, clean)
from workbench.app.state.text import escape_markdown
from workbench.app.controls.steering import show_gain, show_gain_boxes, suggested_gains
from workbench.app.controls.speed import apply_speed

#: Settings fields whose change rebuilds part of the live loop.
EXCITATION_FIELDS = ("excitation", "amplitude_deg", "period_s")
SENSOR_FIELDS = ("heading_noise_deg", "rudder_noise_deg", "outliers_percent")
ESO_FIELDS = ("eso_mode", "omega0", "eso_poles", "discretisation")
PHYSICS_FIELDS = GEAR_FIELDS + AUTOPILOT_FIELDS + ENVIRONMENT_FIELDS
SPEED_FIELDS = ("speed_kn",)
SHIP_FIELDS = ("true_ship",)


def bindings(c) -> dict:
    """Settings field → the handle that sets it (``eso_poles`` has four, and ω0 its log slider:
    both bound separately). A ``Controls`` attribute named like a physics field is bound too."""
    out = {"warp": c.warp, "window_s": c.window, "scene_hz": c.scene_rate, "excitation": c.excitation,
           "amplitude_deg": c.amplitude, "period_s": c.period, "heading_noise_deg": c.heading_noise,
           "rudder_noise_deg": c.rudder_noise, "outliers_percent": c.outliers, "eso_mode": c.eso_mode,
           "discretisation": c.discretisation, "show_ekf": c.ekf, "method": c.method, "source": c.source}
    for field in PHYSICS_FIELDS + SPEED_FIELDS + SHIP_FIELDS:
        handle = getattr(c, field, None)
        if handle is not None:
            out[field] = handle
    return out


def read_settings(c, vessel) -> Settings:
    """The settings the freshly built controls show (read once, at start)."""
    base = Settings.for_vessel(vessel, c.period.value, c.scene_rate.value)
    values = {name: handle.value for name, handle in bindings(c).items()}
    values["eso_poles"] = tuple(h.value for h in c.eso_poles)
    values["omega0"] = c.omega0_rad_s
    return replace(base, **{k: clean(k, v, getattr(base, k)) for k, v in values.items()})


def on_setting(session, field: str, handle, index: int | None = None) -> None:
    """A control changed: clean the value, write it back if cleaning changed it, apply it."""
    if session._suspend:
        return
    raw = handle.value
    with session.lock:
        previous = getattr(session.settings, field)
        if index is None:
            value = shown = clean(field, raw, previous)
        else:
            value = clean(field, previous[:index] + (raw,) + previous[index + 1:], previous)
            shown = value[index]
    if shown != raw:
        handle.value = shown  # fires this callback again, with the clean value
        return
    with session.lock:
        if value == previous:
            return
        session.settings = replace(session.settings, **{field: value})
        apply_setting(session, field)
    session.poke()


def configure(session, **changes) -> Settings:
    """Apply ``changes`` (field=value, cleaned like a client's) as if the controls had made them."""
    unknown = set(changes) - set(FIELD_NAMES)
    if unknown:
        raise KeyError(f"no settings named {', '.join(sorted(unknown))}")
    with session.lock:
        for field, value in changes.items():
            cleaned = clean(field, value, getattr(session.settings, field))
            if cleaned != getattr(session.settings, field):
                session.settings = replace(session.settings, **{field: cleaned})
                apply_setting(session, field)
        settings = session.settings
    handles = bindings(session.controls)
    session._suspend = True
    try:
        for field in changes:
            if field in handles and handles[field].value != getattr(settings, field):
                handles[field].value = getattr(settings, field)
    finally:
        session._suspend = False
    session.poke()
    return settings


def apply_setting(session, field: str) -> None:
    """Rebuild what ``field`` feeds (called under the session lock)."""
    s = session.settings
    live = session.live
    if field in EXCITATION_FIELDS:
        _apply_or_warn(session, "Excitation", live.set_excitation, s)
    elif field in SENSOR_FIELDS:
        live.set_sensors(s)
    elif field in ESO_FIELDS:
        session._apply_eso()
    elif field in PHYSICS_FIELDS:
        if field == "controller":
            show_gain_boxes(session.controls, s.controller)
            if s.controller != "p":
                # On every switch (PD → PID too, whose k_i would stay 0), the gains a course
                # starts from (pole placement on the first-order model), not zeros.
                session.settings = s = replace(s, **suggested_gains(session.params, s.controller))
                show_gains(session)
        if _apply_or_warn(session, "Steering", live.set_physics, s):
            session._show_poles(session.params)
    elif field in SPEED_FIELDS:
        apply_speed(session)
    elif field in SHIP_FIELDS:
        live.set_true_ship(s)
        session._show_poles(session.params)


def _apply_or_warn(session, what: str, change, settings) -> bool:
    """``change(settings)``; a refusal (nothing changed) is said in the warning line, a success
    clears it. Returns whether it was applied."""
    try:
        change(settings)
    except InvalidParametersError as exc:
        session._warn(f"**{what} not changed:** {escape_markdown(exc)}")
        return False
    session._warn(None)
    return True


def show_gains(session) -> None:
    """Write the autopilot's gains into their number boxes (callbacks suspended)."""
    suspended, session._suspend = session._suspend, True
    try:
        for field in ("k_d", "k_i", "T_f"):
            handle = getattr(session.controls, field, None)
            if handle is not None:
                show_gain(handle, getattr(session.settings, field))
    finally:
        session._suspend = suspended
