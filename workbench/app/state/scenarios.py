"""Scenario presets: every setting of the page for one lesson, and the chart that shows it.

A scenario is plain data (no GUI): the vessel preset, the excitation, the
sensors, the observer bandwidth and the pace; the steering gear, autopilot
and sea go back to the preset's defaults (gear limits on, P autopilot, calm).
A manoeuvre scenario names the standard manoeuvre whose measures the Ship
tab reads off the live run (:mod:`workbench.app.views.manoeuvre`). The session applies one in a
single step and "Set up / reset to scenario" restores it, so a lecturer can
bring every tab back to a known state.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Scenario:
    """Settings for one lesson (degrees and seconds, as the controls show them)."""

    name: str
    lesson: str
    vessel: str
    excitation: str
    amplitude_deg: float
    period_s: float | None = None   # None: the excitation's default for the vessel
    heading_noise_deg: float = 0.0
    rudder_noise_deg: float = 0.0
    outliers_percent: float = 0.0
    log10_omega0: float = 0.0
    detail: bool = False
    warp: int | None = None         # None: the vessel's default pace
    window_s: float | None = None
    method: str | None = None       # identification method to select (None: leave it)
    charts: str = "Motion"          # the chart-panel tab the lesson is read in
    manoeuvre: str | None = None    # a standard manoeuvre (manoeuvres.NAMES) measured on the live run


SCENARIOS = {s.name: s for s in (
    Scenario("identify under noise",
             "**Identify under noise.** The cargo ship follows a 30° multisine with a gyro-compass "
             "σψ = 0.2° and rudder indicator σδ = 0.1°. Let it record for ten minutes of ship time, "
             "then press **Identify**: the Validation tab shows K, T1, T2, T3 against the truth with "
             "95 % intervals, and the heading fit beside the best fit any model could reach at this noise.",
             "cargo", "multisine", 30.0, heading_noise_deg=0.2, rudder_noise_deg=0.1, log10_omega0=-0.5,
             method="output-error", charts="Validation"),
    Scenario("20° heading step",
             "**20° heading steps.** The autopilot turns the cargo ship to ±20° and holds it (Motion tab). "
             "The Loop tab reads the overshoot and the settling time off the closed-loop step, beside the "
             "modes (ζ, ωn); "
             "raise k_p in the Vessel tab and watch the pair lose damping, then cross into the right half-plane.",
             "cargo", "steps", 20.0, log10_omega0=0.0, charts="Loop"),
    Scenario("10/10 zigzag",
             "**10/10 zigzag** (IMO MSC.137(76)). Open-loop rudder ±10°, reversed each time the heading "
             "passes ±10°, the steering gear at its limits. The chart panel's **Ship** tab measures the "
             "first and second overshoots on this run and sets them beside the IMO criteria for the ship's "
             "length and speed; raise T1 in the Vessel tab for a ship that answers its rudder later.",
             "cargo", "zigzag", 10.0, log10_omega0=0.0, charts="Ship", manoeuvre="zigzag10"),
    Scenario("20/20 zigzag",
             "**20/20 zigzag** (IMO MSC.137(76)). Rudder ±20°, reversed at ±20° of heading. The **Ship** "
             "tab shows the first overshoot against the IMO limit of 25°.",
             "cargo", "zigzag", 20.0, log10_omega0=0.0, charts="Ship", manoeuvre="zigzag20"),
    Scenario("turning circle",
             "**Turning circle** (IMO MSC.137(76)). The rudder hard over at 35° from a straight course; the "
             "3D view draws the track. The **Ship** tab measures advance and tactical diameter (IMO: at "
             "most 4.5 and 5 ship lengths) and the steady turning radius U/r once the turn has settled "
             "(about 25 min of ship time, half a minute at 50×).",
             "cargo", "rudder-steps", 35.0, period_s=5000.0, log10_omega0=0.0, charts="Ship",
             manoeuvre="turning"),
    Scenario("observer lag vs noise",
             "**Observer lag vs noise.** The patrol boat with σψ = 0.1°. In the Observer tab, move ω0 and watch the Estimates charts: too "
             "low and the estimates lag the truth by about 4/ω0; too high and the noise, amplified ~ω0² in "
             "ψ'', swamps them. Find the ω0 with the smallest RMS ψ'' error.",
             "patrol", "multisine", 20.0, heading_noise_deg=0.1, log10_omega0=1.0, detail=False,
             charts="Estimates"),
    Scenario("article experiment",
             "**The article's experiment.** Cargo ship, noise-free, one 10° sinusoid at the period of the "
             "slowest closed-loop pole, ESO at ω0 = 45 rad/s and the article's RW-LSSVR (Zhu et al. 2022, "
             "§4). Identify after ten minutes of ship time.",
             "cargo", "sinusoid", 10.0, log10_omega0=1.653, method="rw-lssvr", charts="Validation"),
)}

#: What a new tab starts with: realistic noise and an excitation that visibly turns the ship.
DEFAULT_SCENARIO = "identify under noise"
