"""What one tab asked for: a frozen snapshot of every control value, and the rules that clean it.

The page's controls are only an edge. A GUI callback reads its handle once,
cleans the value (:func:`clean`) and swaps in a new :class:`Settings` with
``dataclasses.replace``; the simulation loop reads nothing but
``session.settings``, never a handle. Cleaning is needed because viser's
sliders and number boxes enforce nothing on the server: a client can send
``scene_hz = 0``, ``warp = 1e6``, NaN or a dropdown option that does not
exist. The rule is the same for every field:

* not a finite number (NaN, ±inf, a string) → the previous value is kept;
* outside the field's range in :data:`LIMITS` → clamped to the range;
* a choice that is not one of :data:`CHOICES` → the previous value is kept.

The caller writes the cleaned value back to the handle, so the page always
shows what the loop uses.

Fields (units in the name; the app-UI builds its controls from
:data:`LIMITS` and :data:`CHOICES`):

``warp``               simulated seconds per wall second (time warp), 1–200
``window_s``           plot window, s of simulated time, 10–1800
``scene_hz``           3D view updates per second, 1–25
``excitation``         set-point / manoeuvre name, one of ``excitation.NAMES``
``amplitude_deg``      set-point amplitude, or rudder angle for zigzag / rudder steps, deg, 1–35
``period_s``           sinusoid period; longest multisine period; steps cycle, s, 1–5000
``heading_noise_deg``  σ of the gyro-compass noise, deg, 0–2
``rudder_noise_deg``   σ of the rudder-indicator noise, deg, 0–2
``outliers_percent``   share of heading samples hit by a 5–20° spike, %, 0–10
``eso_mode``           ``"bandwidth ω0"`` (all four ESO poles at −ω0) or ``"four poles"``
``omega0``             ESO bandwidth ω0, rad/s, 0.01–200 (article Eq. 18–20)
``eso_poles``          four ESO poles, 1/s, each in [−1000, −0.001] (used in ``"four poles"`` mode)
``discretisation``     ESO discretisation, ``"tustin"`` or the article's ``"euler"``
``show_ekf``           draw the Kalman-filter estimate over the plotted window
``method``             identification method name (``identification.methods()``)
``source``             data Identify uses, one of ``SOURCES``

Steering physics (the simulator's options, :mod:`workbench.simulation.streaming`):

``gear_limits``                rudder angle and rate limits on (the default) or off (the article's gear)
``gear_law``                   ``"article gear"`` (Eq. 3, the T_m slider's lag within the limits) or
                               ``"SOLAS servo"`` (:mod:`workbench.ship.gear`: a rate-limited servo whose
                               lag ``servo_lag_s``, default 0.5 s, stands in for T_m)
``rudder_limit_deg``           rudder angle limit ±, deg, 1–90 (preset default 35°)
``rudder_rate_deg_s``          steering-gear rate limit ±, deg/s, 0.1–100 (preset default, SOLAS 2.3°/s)
``controller``                 ``"p"`` (the article's Eq. 5), ``"pd"`` or ``"pid"`` (:mod:`workbench.ship.autopilot`)
``k_d``                        derivative gain, s, 0–1000 (PD, PID)
``k_i``                        integral gain, 1/s, 0–10 (PID)
``T_f``                        derivative filter time constant, s, 0.01–100
``disturbance_deg``            constant yaw disturbance as a rudder-equivalent angle δ_e, deg, −35–35
``disturbance_variation_deg``  amplitude of its slow sinusoidal part, deg, 0–35
``disturbance_period_s``       period of that part, s, 10–10 000
``gust_deg``                   wind-gust σ (rudder-equivalent), deg, 0–20
``gust_time_s``                gust correlation time, s, 0.5–1000
``wave_std_deg``               σ of the first-order wave-induced yaw the compass sees, deg, 0–10
``wave_frequency``             wave peak frequency ω_w, rad/s, 0.1–3
``wave_damping``               wave response damping λ, 0.01–1

The hull's speed (:mod:`workbench.app.state.speed`):

``speed_kn``                   forward speed, kn, 1–40 (None: the preset's service speed); K and
                               T1, T2, T3 follow through K′ = K·L/U, T′ = T·U/L (:mod:`workbench.ship.speed`)

The true ship:

``true_ship``                  ``"Nomoto model"`` or ``"3-DOF hull"``: for the mariner and kvlcc2 presets the
                               simulated ship is then the surge–sway–yaw hull
                               (:mod:`workbench.simulation.hull_stream`); other presets stay Nomoto.
                               The default: :func:`default_true_ship` (the hull for the KVLCC2)

Every numeric field has its range in :data:`LIMITS`; a control named like a
field in ``controls.Controls`` is bound to it by the session automatically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from workbench.experiments import excitation
from workbench.ship.autopilot import KINDS, Autopilot
from workbench.ship.environment import Environment
from workbench.ship.gear import SERVO_LAG_S, RudderLimits
from workbench.ship.hulls import HULL_MAKERS
from workbench.ship.sensors import SensorModel
from workbench.ship.vessels import RUDDER_LIMIT_DEG, SOLAS_RATE_DEG_S
from workbench.identification import DEFAULT_METHOD, methods
from workbench.observers import DISCRETISATIONS
from workbench.ship.fleet import Vessel, vessel_named

#: Which data Identify uses (the dropdown's choices, in its order).
SOURCES = ("recording since last change", "whole recording", "uploaded file")

#: Default time warp and plot window per preset: the cargo ship is slow.
PACE = {"cargo": (50, 600.0), "mariner": (100, 900.0), "patrol": (5, 60.0), "kvlcc2": (50, 900.0)}


def pace(vessel: str) -> tuple[int, float]:
    """(time warp, plot window in s) a tab starts with for the preset ``vessel``."""
    return PACE.get(vessel, PACE["cargo"])


#: The gear laws the page offers: the article's Eq. 3 (the page's default), the SOLAS servo.
GEAR_LAWS = ("article gear", "SOLAS servo")

#: What the live loop simulates as the ship: the Nomoto model (default) or, for the presets in
#: :data:`HULL_PRESETS`, the 3-DOF hull.
TRUE_SHIPS = ("Nomoto model", "3-DOF hull")
HULL_PRESETS = tuple(HULL_MAKERS)

def default_true_ship(vessel: "str | Vessel") -> str:
    """The true ship a tab with ``vessel`` starts with: the Nomoto model for the article's presets and
    the Mariner, the 3-DOF hull for a vessel that has it by default (the KVLCC2)."""
    return TRUE_SHIPS[1] if vessel_named(vessel).hull_by_default else TRUE_SHIPS[0]


def true_ship_after(previous: "str | Vessel", vessel: "str | Vessel", chosen: str) -> str:
    """The true ship after switching from preset ``previous`` (true ship ``chosen``) to ``vessel``: a
    vessel whose default is its hull starts on it, leaving one returns to the Nomoto model, and the
    user's choice carries between the others."""
    if vessel_named(vessel).hull_by_default:
        return TRUE_SHIPS[1]
    return TRUE_SHIPS[0] if vessel_named(previous).hull_by_default else chosen


#: Bandwidth mode names of the ESO (Eq. 18–20: all poles at −ω0; or four free poles).
ESO_MODES = ("bandwidth ω0", "four poles")

#: (lowest, highest) accepted value of every numeric field, in the field's units.
LIMITS: dict[str, tuple[float, float]] = {
    "warp": (1.0, 200.0),
    "window_s": (10.0, 1800.0),
    "scene_hz": (1.0, 25.0),
    "amplitude_deg": (1.0, 35.0),
    "period_s": (1.0, 5000.0),
    "heading_noise_deg": (0.0, 2.0),
    "rudder_noise_deg": (0.0, 2.0),
    "outliers_percent": (0.0, 10.0),
    "omega0": (0.01, 200.0),
    "eso_poles": (-1000.0, -0.001),
    "rudder_limit_deg": (1.0, 90.0),
    "rudder_rate_deg_s": (0.1, 100.0),
    "k_d": (0.0, 1000.0),
    "k_i": (0.0, 10.0),
    "T_f": (0.01, 100.0),
    "disturbance_deg": (-35.0, 35.0),
    "disturbance_variation_deg": (0.0, 35.0),
    "disturbance_period_s": (10.0, 10_000.0),
    "gust_deg": (0.0, 20.0),
    "gust_time_s": (0.5, 1000.0),
    "wave_std_deg": (0.0, 10.0),
    "wave_frequency": (0.1, 3.0),
    "wave_damping": (0.01, 1.0),
    "speed_kn": (1.0, 40.0),
}

#: Allowed values of every choice field.
CHOICES: dict[str, tuple] = {
    "excitation": tuple(excitation.NAMES),
    "eso_mode": ESO_MODES,
    "discretisation": DISCRETISATIONS,
    "source": tuple(SOURCES),
    "controller": KINDS,
    "gear_law": GEAR_LAWS,
    "true_ship": TRUE_SHIPS,
}


@dataclass(frozen=True)
class Settings:
    """Every value the user set in one tab (see the module docstring for units and ranges)."""

    warp: float = 50.0
    window_s: float = 600.0
    scene_hz: float = 10.0
    excitation: str = "multisine"
    amplitude_deg: float = 10.0
    period_s: float = 400.0
    heading_noise_deg: float = 0.0
    rudder_noise_deg: float = 0.0
    outliers_percent: float = 0.0
    eso_mode: str = ESO_MODES[0]
    omega0: float = 45.0
    eso_poles: tuple = (-45.0, -45.0, -45.0, -45.0)
    discretisation: str = "tustin"
    show_ekf: bool = False
    method: str = DEFAULT_METHOD
    source: str = SOURCES[0]
    gear_limits: bool = True
    rudder_limit_deg: float = RUDDER_LIMIT_DEG
    rudder_rate_deg_s: float = SOLAS_RATE_DEG_S
    # the SOLAS servo's lag when ``gear_law`` chooses it (None: SERVO_LAG_S); the article's gear
    # (the page's default, which its sliders and teaching views describe) uses the T_m slider's
    servo_lag_s: float | None = None
    controller: str = "p"
    k_d: float = 0.0
    k_i: float = 0.0
    T_f: float = 1.0
    disturbance_deg: float = 0.0
    disturbance_variation_deg: float = 0.0
    disturbance_period_s: float = 600.0
    gust_deg: float = 0.0
    gust_time_s: float = 20.0
    wave_std_deg: float = 0.0
    wave_frequency: float = 0.8
    wave_damping: float = 0.1
    gear_law: str = GEAR_LAWS[0]
    speed_kn: float | None = None  # None: the preset's service speed
    true_ship: str = TRUE_SHIPS[0]

    @classmethod
    def for_vessel(cls, vessel: "str | Vessel", period_s: float, scene_hz: float = 10.0) -> "Settings":
        """Defaults for a tab that starts with ``vessel`` (pace as in :func:`pace`, its own gear's limits)."""
        ship = vessel_named(vessel)
        warp, window = pace(ship.key)
        gear = ship.gear
        return cls(warp=float(warp), window_s=float(window), scene_hz=float(scene_hz), period_s=float(period_s),
                   rudder_limit_deg=gear.max_angle_deg, rudder_rate_deg_s=gear.max_rate_deg_s,
                   true_ship=default_true_ship(ship))

    @property
    def eso_bandwidth_mode(self) -> bool:
        return self.eso_mode == ESO_MODES[0]

    def limits(self) -> RudderLimits | None:
        """The steering gear's limits, or None when they are switched off."""
        if not self.gear_limits:
            return None
        servo = self.gear_law == GEAR_LAWS[1]
        lag = (SERVO_LAG_S if self.servo_lag_s is None else self.servo_lag_s) if servo else None
        return RudderLimits(self.rudder_limit_deg, self.rudder_rate_deg_s, servo_lag_s=lag)

    def uses_hull(self, vessel: str) -> bool:
        """Whether the ship simulated for preset ``vessel`` is the 3-DOF hull."""
        return self.true_ship == TRUE_SHIPS[1] and vessel in HULL_PRESETS

    def autopilot(self) -> Autopilot:
        return Autopilot(self.controller, k_d=self.k_d, k_i=self.k_i, T_f=self.T_f)

    def environment(self) -> Environment:
        return Environment(offset_deg=self.disturbance_deg, variation_deg=self.disturbance_variation_deg,
                           variation_period_s=self.disturbance_period_s, gust_deg=self.gust_deg,
                           gust_time_s=self.gust_time_s, wave_std_deg=self.wave_std_deg,
                           wave_frequency=self.wave_frequency, wave_damping=self.wave_damping)

    def sensor(self, seed: int = 0) -> SensorModel:
        """The sensors these settings describe, drawing block ``seed``."""
        return SensorModel(heading_sigma_deg=self.heading_noise_deg, rudder_sigma_deg=self.rudder_noise_deg,
                           outlier_fraction=self.outliers_percent / 100.0, seed=seed)


FIELD_NAMES = tuple(f.name for f in fields(Settings))
BOOLEAN_FIELDS = ("show_ekf", "gear_limits")
#: Fields that configure the simulator's gear, autopilot and environment.
GEAR_FIELDS = ("gear_limits", "gear_law", "rudder_limit_deg", "rudder_rate_deg_s")
AUTOPILOT_FIELDS = ("controller", "k_d", "k_i", "T_f")
ENVIRONMENT_FIELDS = ("disturbance_deg", "disturbance_variation_deg", "disturbance_period_s", "gust_deg",
                      "gust_time_s", "wave_std_deg", "wave_frequency", "wave_damping")


def _number(value) -> float | None:
    try:
        number = float(value)
    except (TypeError, ValueError, OverflowError):
        return None
    return number if math.isfinite(number) else None


def clean(name: str, value, previous):
    """The value the loop may use for field ``name`` when a client sent ``value``.

    Never raises for client input: see the module docstring for the rule.
    """
    if name not in FIELD_NAMES:
        raise KeyError(f"no setting named {name!r}")
    if name in BOOLEAN_FIELDS:
        return value if isinstance(value, bool) else previous
    if name == "method":
        return value if isinstance(value, str) and value in methods() else previous
    if name in CHOICES:
        return value if isinstance(value, str) and value in CHOICES[name] else previous
    if name == "eso_poles":
        try:
            poles = tuple(value)
        except TypeError:
            return previous
        if len(poles) != len(previous):
            return previous
        return tuple(clean_number("eso_poles", v, p) for v, p in zip(poles, previous))
    return clean_number(name, value, previous)


def clean_number(name: str, value, previous: float) -> float:
    """``value`` as a finite float clamped into ``LIMITS[name]``; ``previous`` when not a finite number."""
    number = _number(value)
    if number is None:
        return previous
    lo, hi = LIMITS[name]
    return min(max(number, lo), hi)


def clean_slider(value, lo: float, hi: float, previous: float) -> float:
    """A slider's value as a finite float within [lo, hi]; ``previous`` if not a finite number."""
    number = _number(value)
    return previous if number is None else min(max(number, lo), hi)


def updated(settings: Settings, **changes) -> Settings:
    """``settings`` with ``changes`` cleaned and applied (unchanged fields keep their values)."""
    return replace(settings, **{k: clean(k, v, getattr(settings, k)) for k, v in changes.items()})
