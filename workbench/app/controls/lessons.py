"""Session wiring of the Observer tab's ω0 and detail window, and of the scenario presets.

Functions of the :class:`~workbench.app.session.Session` they serve (its
``controls``, ``lock``, ``settings``, ``live``, ``observer_detail``,
``set_preset``, ``_apply_eso`` and ``poke``): the logarithmic ω0 slider sets
ω0 = 10^value and re-runs the ESO over the plotted window at once
(:meth:`~workbench.app.state.live.LiveLoop.rerun_eso`); a scenario
(:mod:`workbench.app.state.scenarios`) sets every control it names, then the
vessel preset, with the ship at rest, the gear, autopilot and sea at their
defaults; a manoeuvre scenario then records where its run starts
(``session.manoeuvre``) for :func:`workbench.app.views.manoeuvre.live_measures`.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from workbench.errors import InvalidParametersError
from workbench.observers.tuning import STATES, sweep_omega0
from workbench.app.controls.panel import omega0_text
from workbench.app.state.scenarios import SCENARIOS
from workbench.app.state.settings import ESO_MODES, LIMITS, Settings, clean_slider, updated
from workbench.app.controls.steering import PHYSICS_CONTROLS


#: ω0 values of a sweep, log-spaced over the slider's range.
SWEEP_POINTS = 28


def on_omega0(session) -> None:
    """The log-scale ω0 slider moved: ω0 = 10^value, re-run over the window at once."""
    if session._suspend:
        return
    handle = session.controls.omega0
    raw = handle.value
    lo, hi = (math.log10(limit) for limit in LIMITS["omega0"])
    # A client may send any number (NaN, 1e6): 10**1e6 would overflow, so clean the exponent.
    shown = clean_slider(raw, lo, hi, math.log10(session.settings.omega0))
    if shown != raw:
        handle.value = shown  # fires this callback again, with the clean value
        return
    with session.lock:
        session.settings = updated(session.settings, omega0=10.0 ** shown)
        session._apply_eso()
    session.poke()

def on_sweep(session) -> None:
    """Sweep ω0 over the slider's range on the plotted window; the page draws the curve."""
    with session.lock:
        n, _ = session.live.window_index(session.settings.window_s, 1)
        tail = session.live.history.tail(n)
        truth = np.column_stack([np.asarray(tail[k], dtype=float) for k in STATES])
        measured = np.asarray(tail["psi_meas"], dtype=float)
        discretisation = session.settings.discretisation
    omegas = np.logspace(*(math.log10(w) for w in LIMITS["omega0"]), SWEEP_POINTS)
    try:
        sweep = sweep_omega0(truth, measured, session.dt, omegas, discretisation)
    except InvalidParametersError as exc:
        session.controls.eso_gains.content = f"**No sweep:** {exc} (let it run a little longer)"
        return
    session.sweep_ready = sweep
    session.controls.use_best.disabled = False
    session.poke()

def use_best(session) -> None:
    """Set the ω0 slider to the last sweep's best ω0 for ψ'' (the lesson's state)."""
    sweep = session.page.tuning.sweep
    if sweep is not None:
        session.controls.omega0.value = round(math.log10(sweep.best("r_dot")[0]), 2)  # fires _on_omega0

def on_detail(session) -> None:
    session.observer_detail = bool(session.controls.detail.value)
    session.poke()

def show_lesson(session) -> None:
    scenario = SCENARIOS.get(session.controls.scenario.value)
    if scenario is not None:
        session.controls.scenario_text.content = scenario.lesson

def scenario_controls(session, sc, keep_vessel: bool = False) -> None:
    """Set the controls a scenario names (callbacks suspended; the caller applies them)."""
    c = session.controls
    session._suspend = True
    try:
        if not keep_vessel:
            c.preset.value = sc.vessel
        c.scenario.value = sc.name
        c.scenario_text.content = sc.lesson
        c.excitation.value = sc.excitation
        c.amplitude.value = sc.amplitude_deg
        c.heading_noise.value = sc.heading_noise_deg
        c.rudder_noise.value = sc.rudder_noise_deg
        c.outliers.value = sc.outliers_percent
        c.eso_mode.value = ESO_MODES[0]
        c.omega0.value = sc.log10_omega0
        c.omega0_value.content = omega0_text(sc.log10_omega0)
        c.detail.value = sc.detail
        if sc.method is not None and sc.method in c.method.options:
            c.method.value = sc.method
    finally:
        session._suspend = False
    session.observer_detail = sc.detail

def apply_scenario(session, name: str) -> None:
    """Every setting the scenario names, the vessel's sliders from its preset, the ship at rest."""
    sc = SCENARIOS[name]
    scenario_controls(session, sc)
    c = session.controls
    with session.lock:
        session.settings = updated(session.settings, excitation=sc.excitation, amplitude_deg=sc.amplitude_deg,
                                heading_noise_deg=sc.heading_noise_deg, rudder_noise_deg=sc.rudder_noise_deg,
                                outliers_percent=sc.outliers_percent, eso_mode=ESO_MODES[0],
                                omega0=c.omega0_rad_s, method=c.method.value)
        session.live.set_sensors(session.settings)
    with session.lock:
        # Gear, autopilot and sea back to the defaults (applied to the simulator by set_preset).
        calm = Settings.for_vessel(sc.vessel, session.settings.period_s)
        session.settings = replace(session.settings, **{f: getattr(calm, f) for f in PHYSICS_CONTROLS})
    session.set_preset(sc.vessel)  # sliders, pace, excitation, the ship at rest, history cleared
    with session.lock:
        session._apply_eso()
        if sc.period_s is not None:
            session.settings = updated(session.settings, period_s=sc.period_s)
            session.live.set_excitation(session.settings)
        s = session.settings
        session.manoeuvre = ((sc.manoeuvre, session.live.time_offset, (s.excitation, s.amplitude_deg, s.period_s))
                          if sc.manoeuvre else None)
        session.manoeuvre_cleared = not sc.manoeuvre  # the last lesson's measures leave the Ship tab
    if sc.period_s is not None:
        session._suspend = True
        try:
            c.period.value = session.settings.period_s
        finally:
            session._suspend = False
    if sc.warp is not None or sc.window_s is not None:
        session._suspend = True
        try:
            c.warp.value = sc.warp or c.warp.value
            c.window.value = sc.window_s or c.window.value
        finally:
            session._suspend = False
        with session.lock:
            session.settings = updated(session.settings, warp=c.warp.value, window_s=c.window.value)
    session.poke()

