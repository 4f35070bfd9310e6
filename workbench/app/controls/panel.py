"""The control panel of one session: every handle, laid out as the page shows it.

Only layout and ranges live here; :mod:`workbench.app.session` attaches the
callbacks. Every label names the quantity and its unit. Slider ranges
follow the selected preset (see :func:`slider_range`), so the cargo ship's
T1 = 45 s and the patrol boat's T1 = 2.0875 s are both comfortable to tune
and shown unrounded. Five short tabs without icons fit one row of the
panel; the charts they move are in the chart panel (:mod:`workbench.app.views.layout`).
The steering gear and autopilot folders sit in the Vessel tab, sea and wind
with the sensors in the Sensors tab (:mod:`workbench.app.controls.steering`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import viser

from workbench.experiments import excitation
from workbench.identification import DEFAULT_METHOD, methods
from workbench.observers import DISCRETISATIONS
from workbench.ship.fleet import FLEET, Vessel
from workbench.app.state.scenarios import DEFAULT_SCENARIO, SCENARIOS
from workbench.app.state.settings import LIMITS, SOURCES, pace  # noqa: F401  (re-exported for the shell)
from workbench.app.controls.steering import build_physics_controls
from workbench.app.controls.speed import build_speed_controls
from workbench.app.controls.batch_identify import build_batch_controls

#: (field, label) of the vessel sliders.
VESSEL_FIELDS = (
    ("K", "K, rudder → yaw-rate gain (1/s)"),
    ("T1", "T1, slow time constant (s)"),
    ("T2", "T2, fast time constant (s)"),
    ("T3", "T3, zero time constant (s)"),
    ("T_m", "T_m, steering-gear time constant (s)"),
    ("k_p", "k_p, autopilot gain (rad rudder / rad error)"),
    ("n1", "n1, Norrbin linear term of H(r) (1: linear ship; < 0: directionally unstable)"),
    ("n3", "n3, Norrbin cubic term of H(r) (s²; 0: linear ship)"),
)

#: Rudder angle whose steady turn sets the n3 slider's scale (a 10° turn).
_N3_TURN_RAD = math.radians(10.0)

#: Where Identify takes its data from.
#: ESO bandwidth slider: log10 ω0 over 0.01 … 316 rad/s (the cargo ship under noise wants
#: about 0.2 rad/s, the noise-free patrol boat about 100).
LOG_OMEGA0 = (-2.0, 2.5)


def _nice_step(span: float) -> float:
    return 10.0 ** math.floor(math.log10(span) - 3)


def exact_step(value: float, digits: int = 5) -> float:
    """The largest power-of-ten step on whose grid ``value`` lies (to ``digits`` significant digits).

    A number box rounds to its step, so the patrol boat's T1 = 2.0875 s
    needs 1e-4 (a step of 0.01 would show 2.09).
    """
    if value == 0:
        return 1.0
    top = math.floor(math.log10(abs(value)))
    for exponent in range(top, top - digits, -1):
        step = 10.0 ** exponent
        if abs(round(value / step) * step - value) <= 1e-9 * abs(value):
            return step
    return 10.0 ** (top - digits + 1)


def slider_range(field: str, value: float, K: float | None = None) -> tuple[float, float, float]:
    """(min, max, step) around a preset value: a tenth to five times it; k_p from 0 (open loop).

    The step is fine enough that the preset value itself lies on the grid.
    The Norrbin terms of H(r) = n1·r + n3·r³ have ranges of their own: n1
    from −1 (directionally unstable) to 1.5, and n3 from 0 to where the
    cubic term is five times the linear one in a 10° rudder turn,
    r = K·10° (``K`` is the preset's gain), or to five times a preset's own
    n3 (the mariner's, fitted to its 3-DOF hull, is beyond the first).
    """
    if field == "n1":
        return -1.0, 1.5, 0.05
    if field == "n3":
        r_turn = abs(K if K else 0.1) * _N3_TURN_RAD
        hi = float(f"{max(5.0 / r_turn ** 2, 5.0 * value):.1g}")
        return 0.0, hi, hi / 200
    if field == "k_p":
        hi = max(80 * value, 1.0)
        return 0.0, hi, min(_nice_step(hi), exact_step(value))
    lo, hi = _round_out(*sorted((value / 10, value * 5)))
    step = min(_nice_step(abs(hi)), exact_step(value))
    return float(f"{round(lo / step) * step:.12g}") or step * math.copysign(1, value), hi, step


def _round_out(lo: float, hi: float) -> tuple[float, float]:
    """The range widened to ends that read well under the slider (one significant digit below,
    two above): the patrol boat's T1 range is 0.2 … 11 s, not 0.20875 … 10.4375."""
    def out(x: float, digits: int, up: bool) -> float:
        if x == 0:
            return 0.0
        unit = 10.0 ** (math.floor(math.log10(abs(x))) - digits + 1)
        return float(f"{(math.ceil if up else math.floor)(x / unit - 1e-9 * (1 if up else -1)) * unit:.12g}")
    return out(lo, 1, False), out(hi, 2, True)


def omega0_text(log10_omega0: float) -> str:
    """The readout beside the logarithmic ω0 slider."""
    w = 10.0 ** float(log10_omega0)
    return (f"ω0 = **{w:.3g} rad/s**; the ψ''' estimate lags by 4/ω0 = {4 / w:.3g} s; all four observer"
            f" poles at −ω0, and the charts re-run over the whole window at once")


@dataclass
class Controls:
    """Handles of the control panel (attribute names say what each controls)."""

    status: object
    warning: object
    scenario: object
    apply_scenario: object
    scenario_text: object
    run: object
    reset: object
    warp: object
    window: object
    camera: object
    scene_rate: object
    preset: object
    reset_vessel: object
    vessel: dict
    poles: object
    excitation: object
    amplitude: object
    period: object
    heading_noise: object
    rudder_noise: object
    outliers: object
    eso_mode: object
    omega0: object  # log10 of ω0 in rad/s
    omega0_value: object
    eso_poles: list
    discretisation: object
    detail: object
    eso_gains: object
    ekf: object
    method: object
    source: object
    identify: object
    progress: object
    identify_status: object
    download_log: object
    download_results: object
    upload: object
    upload_status: object
    # Steering physics (:mod:`workbench.app.controls.steering`), named like their settings fields.
    gear_limits: object = None
    rudder_limit_deg: object = None
    rudder_rate_deg_s: object = None
    gear_state: object = None
    controller: object = None
    k_d: object = None
    k_i: object = None
    T_f: object = None
    disturbance_deg: object = None
    disturbance_variation_deg: object = None
    disturbance_period_s: object = None
    gust_deg: object = None
    gust_time_s: object = None
    wave_std_deg: object = None
    wave_frequency: object = None
    wave_damping: object = None
    # The ω0 tuning curve (:mod:`workbench.app.views.tuning`).
    sweep: object = None
    use_best: object = None
    # The gear law (:mod:`workbench.app.controls.steering`) and the hull's speed (:mod:`workbench.app.controls.speed`).
    gear_law: object = None
    speed_kn: object = None
    true_ship: object = None
    speed_text: object = None
    # Many uploaded logs, one table (:mod:`workbench.app.controls.batch_identify`).
    batch: object = None

    @property
    def omega0_rad_s(self) -> float:
        return float(10.0 ** self.omega0.value)


def build_controls(gui: viser.GuiApi, ship: Vessel, scene_hz: float = 10.0,
                   omega0: float = 45.0, later=None) -> Controls:
    """Add the whole panel to ``gui`` for a session that starts with ``ship``.

    ``later``: called with each tab after the first (Run) as it is made, before anything is put in
    it; a staged session holds back their contents until the Run tab is drawn
    (:class:`~workbench.app.controls.staging.LaterMessages`).
    """
    later = later or (lambda _tab: None)
    params = ship.params
    warp0, window0 = pace(ship.key)
    status = gui.add_markdown("Starting…")
    warning = gui.add_markdown("", visible=False)
    tabs = gui.add_tab_group()
    with tabs.add_tab("Run"):
        scenario = gui.add_dropdown("Scenario (one lesson each)", options=tuple(SCENARIOS),
                                    initial_value=DEFAULT_SCENARIO)
        apply_scenario = gui.add_button("Set up / reset to scenario", icon=viser.Icon.REFRESH_DOT,
                                        hint="Every setting back to the scenario's values; the ship starts at rest")
        scenario_text = gui.add_markdown(SCENARIOS[DEFAULT_SCENARIO].lesson)
        run = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE, hint="Pause or resume the simulation")
        reset = gui.add_button("Reset simulation", icon=viser.Icon.REFRESH,
                               hint="Back to rest at t = 0; the recording is kept")
        warp = gui.add_slider("Time warp (× real time)", min=1, max=200, step=1, initial_value=warp0)
        window = gui.add_slider("Plot window (s of simulated time)", min=10.0, max=1800.0, step=10.0,
                                initial_value=window0)
        excitation_choice = gui.add_dropdown("Excitation", options=excitation.NAMES, initial_value="multisine")
        amplitude = gui.add_slider("Amplitude (deg: set-point, or rudder for zigzag/rudder steps)",
                                   min=LIMITS["amplitude_deg"][0], max=LIMITS["amplitude_deg"][1], step=0.5,
                                   initial_value=10.0)
        period = gui.add_slider("Period (s: sinusoid; longest for multisine; steps cycle)",
                                min=LIMITS["period_s"][0], max=LIMITS["period_s"][1], step=0.5,
                                initial_value=round(excitation.slowest_period(params), 1))
        camera = gui.add_button("Reset camera", icon=viser.Icon.CAMERA)
        scene_rate = gui.add_slider("3D view updates per second (lower it without a GPU)", min=1, max=25, step=1,
                                    initial_value=scene_hz)
    vessel_tab = tabs.add_tab("Vessel")
    later(vessel_tab)
    with vessel_tab:
        preset = gui.add_dropdown("Vessel preset", options=tuple(FLEET), initial_value=ship.key)
        reset_vessel = gui.add_button("Reset K … n3 to the preset", icon=viser.Icon.ARROW_BACK_UP,
                                      hint="Every slider below back to the preset's value; the ship starts at rest")
        vessel = {}
        for field, label in VESSEL_FIELDS:
            value = getattr(params, field)
            lo, hi, step = slider_range(field, value, params.K)
            vessel[field] = gui.add_slider(label, min=lo, max=hi, step=step, initial_value=value)
        poles = gui.add_markdown("")
        speed = build_speed_controls(gui, ship)
    sea_tab = tabs.add_tab("Sensors")
    later(sea_tab)
    with sea_tab:
        heading_noise = gui.add_slider("Heading noise σ (deg)", *LIMITS["heading_noise_deg"], step=0.01,
                                       initial_value=0.0)
        rudder_noise = gui.add_slider("Rudder noise σ (deg)", *LIMITS["rudder_noise_deg"], step=0.01,
                                      initial_value=0.0)
        outliers = gui.add_slider("Heading outliers (% of samples, 5–20° spikes)", min=0.0, max=10.0,
                                  step=0.1, initial_value=0.0)

    physics = build_physics_controls(gui, ship, vessel_tab, sea_tab)
    observer_tab = tabs.add_tab("Observer")
    later(observer_tab)
    with observer_tab:
        omega0_slider = gui.add_slider(
            "ESO bandwidth, log10(ω0 in rad/s)", min=LOG_OMEGA0[0], max=LOG_OMEGA0[1], step=0.01,
            initial_value=round(math.log10(omega0), 2),
            # No hint: its tooltip stayed over the status line while the box was typed in;
            # the readout below says the same.
            marks=((-2.0, "0.01"), (-1.0, "0.1"), (0.0, "1"), (1.0, "10"), (2.0, "100")))
        omega0_value = gui.add_markdown(omega0_text(omega0_slider.value))
        sweep = gui.add_button("Sweep ω0 over the plotted window", icon=viser.Icon.CHART_LINE)
        use_best = gui.add_button("Use the best ω0 for ψ''", icon=viser.Icon.CHECK, disabled=True)
        detail = gui.add_checkbox("Detail window: the last 30·(4/ω0) s", initial_value=False,
                                  hint="Zoom the observer charts in time so the 4/ω0 lag is visible")
        eso_mode = gui.add_dropdown("ESO poles from", options=("bandwidth ω0", "four poles"),
                                    initial_value="bandwidth ω0")
        eso_poles = [gui.add_number(f"ESO pole λ{i + 1} (1/s, < 0)", initial_value=-omega0, step=0.001,
                                    max=-0.001, visible=False) for i in range(4)]
        discretisation = gui.add_dropdown("ESO discretisation", options=DISCRETISATIONS,
                                          initial_value="tustin")
        eso_gains = gui.add_markdown("")
        ekf = gui.add_checkbox("Show EKF estimate (known model)", initial_value=False)
    identify_tab = tabs.add_tab("Identify")
    later(identify_tab)
    with identify_tab:
        names = tuple(methods())
        method = gui.add_dropdown("Identification method", options=names,
                                  initial_value=DEFAULT_METHOD if DEFAULT_METHOD in names else names[0])
        source = gui.add_dropdown("Identify from", options=SOURCES, initial_value=SOURCES[0])
        identify = gui.add_button("Identify", icon=viser.Icon.SEARCH,
                                  hint="Fit K, T1, T2, T3 on the first 60 %, validate on the last 40 %")
        progress = gui.add_progress_bar(0.0, visible=False, animated=True)
        identify_status = gui.add_markdown("Record some data, then press **Identify**; the result is in "
                                           "the chart panel's **Validation** tab.")
        with gui.add_folder("Data in and out", expand_by_default=True):
            download_log = gui.add_button("Download log CSV", icon=viser.Icon.DOWNLOAD,
                                          hint="The recording (as chosen in 'Identify from') in the identify CSV schema")
            download_results = gui.add_button("Download results JSON", icon=viser.Icon.DOWNLOAD, disabled=True)
            upload = gui.add_upload_button("Upload log CSV", icon=viser.Icon.UPLOAD, mime_type="text/csv")
            upload_status = gui.add_markdown("CSV columns: `time_s`, `heading_deg`, `rudder_deg` "
                                             "(optional `rudder_cmd_deg`, `heading_set_deg`).")
        batch = build_batch_controls(gui)
    return Controls(status, warning, scenario, apply_scenario, scenario_text, run, reset, warp, window, camera,
                    scene_rate, preset, reset_vessel, vessel, poles, excitation_choice, amplitude, period, heading_noise,
                    rudder_noise, outliers, eso_mode, omega0_slider, omega0_value, eso_poles, discretisation,
                    detail, eso_gains, ekf, method, source, identify, progress, identify_status, download_log,
                    download_results, upload, upload_status, **physics, **speed, sweep=sweep, use_best=use_best,
                    batch=batch)
