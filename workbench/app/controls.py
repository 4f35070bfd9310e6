"""The control panel of one session: every handle, laid out as the page shows it.

Only layout and ranges live here; :mod:`workbench.app.session` attaches the
callbacks. Every label names the quantity and its unit. Slider ranges
follow the selected preset (see :func:`slider_range`), so the cargo ship's
T1 = 45 s and the patrol boat's T1 = 2.09 s are both comfortable to tune.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import viser

from .. import excitation
from ..identification import DEFAULT_METHOD, methods
from ..vessels import PRESETS, NomotoParams

#: (field, label) of the vessel sliders.
VESSEL_FIELDS = (
    ("K", "K, rudder → yaw-rate gain (1/s)"),
    ("T1", "T1, slow time constant (s)"),
    ("T2", "T2, fast time constant (s)"),
    ("T3", "T3, zero time constant (s)"),
    ("T_m", "T_m, steering-gear time constant (s)"),
    ("k_p", "k_p, autopilot gain (rad rudder / rad error)"),
)

#: Where Identify takes its data from.
SOURCES = ("recording since last change", "whole recording", "uploaded file")

#: Default time warp and plot window per preset: the cargo ship is slow.
PACE = {"cargo": (50, 600.0), "mariner": (100, 900.0), "patrol": (5, 60.0)}


def pace(vessel: str) -> tuple[int, float]:
    return PACE.get(vessel, PACE["cargo"])


def _nice_step(span: float) -> float:
    return 10.0 ** math.floor(math.log10(span) - 3)


def slider_range(field: str, value: float) -> tuple[float, float, float]:
    """(min, max, step) around a preset value: a tenth to five times it; k_p from 0 (open loop)."""
    if field == "k_p":
        hi = max(80 * value, 1.0)
        return 0.0, hi, _nice_step(hi)
    lo, hi = sorted((value / 10, value * 5))
    step = _nice_step(abs(hi))
    return round(lo / step) * step or step * math.copysign(1, value), hi, step


@dataclass
class Controls:
    """Handles of the control panel (attribute names say what each controls)."""

    status: object
    warning: object
    run: object
    reset: object
    warp: object
    window: object
    camera: object
    scene_rate: object
    preset: object
    vessel: dict
    poles: object
    excitation: object
    amplitude: object
    period: object
    heading_noise: object
    rudder_noise: object
    outliers: object
    eso_mode: object
    omega0: object
    eso_poles: list
    discretisation: object
    eso_gains: object
    ekf: object
    method: object
    source: object
    identify: object
    progress: object
    identify_status: object
    results: object
    validation_folder: object
    download_log: object
    download_results: object
    upload: object
    upload_status: object
    plots_folder: object


def build_controls(gui: viser.GuiApi, params: NomotoParams, scene_hz: float = 10.0) -> Controls:
    """Add the whole panel to ``gui`` for a session that starts with ``params``."""
    warp0, window0 = pace(params.name)
    status = gui.add_markdown("Starting…")
    warning = gui.add_markdown("", visible=False)
    tabs = gui.add_tab_group()
    with tabs.add_tab("Run", icon=viser.Icon.PLAYER_PLAY):
        run = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE, hint="Pause or resume the simulation")
        reset = gui.add_button("Reset simulation", icon=viser.Icon.REFRESH,
                               hint="Back to rest at t = 0; the recording is kept")
        warp = gui.add_slider("Time warp (× real time)", min=1, max=200, step=1, initial_value=warp0)
        window = gui.add_slider("Plot window (s of simulated time)", min=10.0, max=1800.0, step=10.0,
                                initial_value=window0)
        camera = gui.add_button("Reset camera", icon=viser.Icon.CAMERA)
        scene_rate = gui.add_slider("3D view updates per second (lower it without a GPU)", min=1, max=25, step=1,
                                    initial_value=scene_hz)
        excitation_choice = gui.add_dropdown("Excitation", options=excitation.NAMES, initial_value="multisine")
        amplitude = gui.add_slider("Amplitude (deg: set-point, or rudder for zigzag/rudder steps)",
                                   min=1.0, max=35.0, step=0.5, initial_value=10.0)
        period = gui.add_slider("Period (s: sinusoid; longest for multisine; steps cycle)",
                                min=1.0, max=2000.0, step=0.5,
                                initial_value=round(excitation.slowest_period(params), 1))
    with tabs.add_tab("Vessel", icon=viser.Icon.SHIP):
        preset = gui.add_dropdown("Vessel preset", options=tuple(PRESETS), initial_value=params.name)
        vessel = {}
        for field, label in VESSEL_FIELDS:
            value = getattr(params, field)
            lo, hi, step = slider_range(field, value)
            vessel[field] = gui.add_slider(label, min=lo, max=hi, step=step, initial_value=value)
        poles = gui.add_markdown("")
    with tabs.add_tab("Sensors", icon=viser.Icon.ANTENNA):
        heading_noise = gui.add_slider("Heading noise σ (deg)", min=0.0, max=2.0, step=0.01, initial_value=0.0)
        rudder_noise = gui.add_slider("Rudder noise σ (deg)", min=0.0, max=2.0, step=0.01, initial_value=0.0)
        outliers = gui.add_slider("Heading outliers (% of samples, 5–20° spikes)", min=0.0, max=10.0,
                                  step=0.1, initial_value=0.0)
    with tabs.add_tab("Observer", icon=viser.Icon.EYE):
        eso_mode = gui.add_dropdown("ESO poles from", options=("bandwidth ω0", "four poles"),
                                    initial_value="bandwidth ω0")
        omega0 = gui.add_slider("ESO bandwidth ω0 (rad/s, all poles at −ω0)", min=0.1, max=100.0, step=0.1,
                                initial_value=45.0)
        eso_poles = [gui.add_number(f"ESO pole λ{i + 1} (1/s, < 0)", initial_value=-45.0, step=0.1,
                                    max=-0.01, visible=False) for i in range(4)]
        discretisation = gui.add_dropdown("ESO discretisation", options=("tustin", "euler"),
                                          initial_value="tustin")
        eso_gains = gui.add_markdown("")
        ekf = gui.add_checkbox("Show EKF estimate (known model)", initial_value=False)
    with tabs.add_tab("Identify", icon=viser.Icon.CHART_LINE):
        names = tuple(methods())
        method = gui.add_dropdown("Identification method", options=names,
                                  initial_value=DEFAULT_METHOD if DEFAULT_METHOD in names else names[0])
        source = gui.add_dropdown("Identify from", options=SOURCES, initial_value=SOURCES[0])
        identify = gui.add_button("Identify", icon=viser.Icon.SEARCH,
                                  hint="Fit K, T1, T2, T3 on the first 60 %, validate on the last 40 %")
        progress = gui.add_progress_bar(0.0, visible=False, animated=True)
        identify_status = gui.add_markdown("Record some data, then press **Identify**.")
        results = gui.add_markdown("")
        validation_folder = gui.add_folder("Validation overlays", expand_by_default=True)
    with tabs.add_tab("Data", icon=viser.Icon.DATABASE):
        download_log = gui.add_button("Download log CSV", icon=viser.Icon.DOWNLOAD,
                                      hint="The recording (as chosen in 'Identify from') in the identify CSV schema")
        download_results = gui.add_button("Download results JSON", icon=viser.Icon.DOWNLOAD, disabled=True)
        upload = gui.add_upload_button("Upload log CSV", icon=viser.Icon.UPLOAD, mime_type="text/csv")
        upload_status = gui.add_markdown("CSV columns: `time_s`, `heading_deg`, `rudder_deg` "
                                         "(optional `rudder_cmd_deg`, `heading_set_deg`).")
    plots_folder = gui.add_folder("Live plots", expand_by_default=True)
    return Controls(status, warning, run, reset, warp, window, camera, scene_rate, preset, vessel, poles,
                    excitation_choice, amplitude, period, heading_noise, rudder_noise, outliers, eso_mode,
                    omega0, eso_poles, discretisation, eso_gains, ekf, method, source, identify, progress,
                    identify_status, results, validation_folder, download_log, download_results, upload,
                    upload_status, plots_folder)
