"""Controls of the steering physics: steering gear, autopilot, sea and wind.

Every handle is named like its :class:`~workbench.app.state.settings.Settings`
field, so :func:`workbench.app.controls.binding.bindings` binds it to the session
without further wiring. Ranges come from :data:`~workbench.app.state.settings.LIMITS`,
defaults from the preset (the vessel record, :data:`workbench.ship.fleet.FLEET`) and from
:class:`~workbench.app.state.settings.Settings`. Degrees at this edge; the
simulator works in radians (:mod:`workbench.simulation.streaming`).
"""

from __future__ import annotations

import math

from typing import TYPE_CHECKING

if TYPE_CHECKING:  # (type hints only: the tab state imports this module without a GUI)
    import viser

from dataclasses import replace

from workbench.ship.autopilot import KINDS, suggested
from workbench.ship.vessels import NomotoParams
from workbench.app.state.settings import (ENVIRONMENT_FIELDS, GEAR_FIELDS, GEAR_LAWS, AUTOPILOT_FIELDS, HULL_PRESETS,
                                          LIMITS, TRUE_SHIPS, Settings)
from workbench.ship.fleet import Vessel

#: Every physics field that has a control (the order they appear in the page).
PHYSICS_CONTROLS = GEAR_FIELDS + AUTOPILOT_FIELDS + ENVIRONMENT_FIELDS

#: field → (label, slider step). Gains span decades between presets, so they are number boxes.
SLIDERS = {
    "rudder_limit_deg": ("Rudder angle limit ± (deg)", 0.5),
    "rudder_rate_deg_s": ("Rudder rate limit ± (deg/s; SOLAS 65°/28 s ≈ 2.32)", 0.01),
    "disturbance_deg": ("Wind/current offset, rudder-equivalent (deg)", 0.5),
    "disturbance_variation_deg": ("Slow variation of the offset, amplitude (deg)", 0.5),
    "disturbance_period_s": ("Period of that variation (s)", 10.0),
    "gust_deg": ("Wind gusts σ, rudder-equivalent (deg)", 0.1),
    "gust_time_s": ("Gust correlation time (s)", 0.5),
    "wave_std_deg": ("Wave-induced yaw σ on the compass (deg)", 0.05),
    "wave_frequency": ("Wave peak frequency ω_w (rad/s)", 0.01),
    "wave_damping": ("Wave response damping λ", 0.01),
}
NUMBERS = {
    "k_d": "k_d, derivative gain (s)",
    "k_i": "k_i, integral gain (1/s)",
    "T_f": "T_f, derivative filter time constant (s)",
}


def _slider(gui: viser.GuiApi, field: str, value: float):
    label, step = SLIDERS[field]
    lo, hi = LIMITS[field]
    handle = gui.add_slider(label, min=lo, max=hi, step=step, initial_value=float(value))
    # The box shows the step's decimals: SOLAS 65°/28 s reads 2.32, not a cut-off 2.3214286.
    handle.precision = max(0, -math.floor(math.log10(step)))
    return handle


def build_physics_controls(gui: viser.GuiApi, vessel: Vessel, vessel_tab, sea_tab) -> dict:
    """Add the "Steering gear" and "Autopilot" folders to ``vessel_tab`` and "Sea and wind" to
    ``sea_tab``; returns field → handle."""
    s = Settings.for_vessel(vessel, 1.0)
    h = {}
    with vessel_tab:
        h["true_ship"] = gui.add_dropdown(
            "True ship", options=TRUE_SHIPS, initial_value=s.true_ship, visible=vessel.key in HULL_PRESETS,
            hint="3-DOF hull: surge, sway and yaw (the Mariner: Chislett & Strøm-Tejsen; the KVLCC2: the MMG "
                 "method): it slows and drifts in a turn; the sliders then set only the autopilot's k_p and "
                 "the gear's lag, and the Loop tab shows the hull's own linearisation")
        with gui.add_folder("Steering gear", expand_by_default=True):
            h["gear_limits"] = gui.add_checkbox("Rudder angle and rate limits on", initial_value=s.gear_limits,
                                                hint="Off: the article's unlimited gear")
            h["gear_law"] = gui.add_dropdown(
                "Gear law", options=GEAR_LAWS, initial_value=s.gear_law,
                hint="article gear: the T_m slider's lag within the rate limit (Eq. 3; 35° → −30° in 29.4 s "
                     "at 2.32°/s); SOLAS servo: a 0.5 s servo in place of T_m, ramping at the rate limit "
                     "(65°/2.32°/s = 28 s)")
            for field in ("rudder_limit_deg", "rudder_rate_deg_s"):
                h[field] = _slider(gui, field, getattr(s, field))
            h["gear_state"] = gui.add_markdown("Rudder within its limits")
        with gui.add_folder("Autopilot", expand_by_default=True):
            h["controller"] = gui.add_dropdown("Controller (p: the article's Eq. 5)", options=KINDS,
                                               initial_value=s.controller,
                                               hint="PD and PID start from pole-placement gains (ζ = 0.8)")
            for field, label in NUMBERS.items():
                lo, hi = LIMITS[field]
                h[field] = gui.add_number(label, initial_value=getattr(s, field), min=lo, max=hi, step=1e-5,
                                          visible=field in GAINS_USED[s.controller])
    with sea_tab:
        with gui.add_folder("Sea and wind", expand_by_default=True):
            for field in ENVIRONMENT_FIELDS:
                h[field] = _slider(gui, field, getattr(s, field))
    return h


#: The gains each controller uses (the others' boxes are hidden).
GAINS_USED = {"p": (), "pd": ("k_d", "T_f"), "pid": ("k_d", "k_i", "T_f")}


#: Significant digits of a suggested gain: pole placement on a first-order model is no finer.
GAIN_DIGITS = 3


def three_digits(value: float) -> float:
    """``value`` to :data:`GAIN_DIGITS` significant digits (0 stays 0)."""
    return float(f"{value:.{GAIN_DIGITS}g}") if value else 0.0


def suggested_gains(params: NomotoParams, controller: str) -> dict:
    """k_d, k_i, T_f a course starts from for ``controller`` (:func:`workbench.ship.autopilot.suggested`,
    pole placement on the first-order model), to three significant digits as the boxes show them."""
    gains = suggested(params, controller)
    return {"k_d": three_digits(gains.k_d), "k_i": three_digits(gains.k_i), "T_f": three_digits(gains.T_f)}


def show_gain(handle, value: float) -> None:
    """Write a gain into its number box with the decimals its three significant digits need
    (a box shows at most its ``precision`` decimals: 0.000195 needs six)."""
    decimals = GAIN_DIGITS - 1 - math.floor(math.log10(abs(value))) if value else 0
    decimals = min(max(decimals, 0), 7)
    if decimals > getattr(handle, "precision", decimals):
        handle.precision = decimals
    if handle.value != value:
        handle.value = value


def show_physics(controls, settings: Settings) -> None:
    """Write ``settings``' physics values into their handles (the caller suspends the callbacks)."""
    for field in PHYSICS_CONTROLS:
        handle = getattr(controls, field, None)
        if handle is None:
            continue
        if field in NUMBERS:
            show_gain(handle, getattr(settings, field))
        elif handle.value != getattr(settings, field):
            handle.value = getattr(settings, field)
    show_gain_boxes(controls, settings.controller)


def show_true_ship(controls, vessel: Vessel, true_ship: str | None = None) -> None:
    """The true-ship choice is shown only for a preset that has a 3-DOF hull (the others are Nomoto),
    on ``true_ship`` if given (the caller suspends the callbacks)."""
    handle = getattr(controls, "true_ship", None)
    if handle is not None:
        handle.visible = vessel.key in HULL_PRESETS
        if true_ship is not None and handle.value != true_ship:
            handle.value = true_ship


def show_gain_boxes(controls, controller: str) -> None:
    """Only the gain boxes the chosen controller reads are shown (none for the article's P)."""
    for field in NUMBERS:
        handle = getattr(controls, field, None)
        if handle is not None:
            handle.visible = field in GAINS_USED.get(controller, tuple(NUMBERS))


def nondimensional_text(p: NomotoParams, vessel: Vessel, speed_mps: float | None = None) -> str:
    """K' = K·L/U and T' = T·U/L of constants ``p`` at ``vessel``'s particulars L, U (``speed_mps`` the
    speed ``p`` is for, default the preset's), for the Vessel tab."""
    part = vessel.particulars
    if speed_mps is not None:
        part = replace(part, speed_mps=float(speed_mps))
    nd = part.nondimensional(p)
    k, t, t1, t2, t3 = (nd[key] for key in ("K'", "T'", "T1'", "T2'", "T3'"))
    return (f"**Nondimensional** (L = {part.length_m:.4g} m, U = {part.speed_mps:.3g} m/s): "
            f"K' = K·L/U = **{k:.3g}**, T' = T·U/L = **{t:.3g}** (T1' {t1:.3g}, T2' {t2:.3g}, T3' {t3:.3g})")
