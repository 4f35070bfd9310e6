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
``amplitude_deg``      set-point amplitude, or rudder angle for zigzag / rudder steps, deg
``period_s``           sinusoid period; longest multisine period; steps cycle, s
``heading_noise_deg``  σ of the gyro-compass noise, deg, 0–5
``rudder_noise_deg``   σ of the rudder-indicator noise, deg, 0–5
``outliers_percent``   share of heading samples hit by a 5–20° spike, %, 0–10
``eso_mode``           ``"bandwidth ω0"`` (all four ESO poles at −ω0) or ``"four poles"``
``omega0``             ESO bandwidth ω0, rad/s, 0.01–200 (article Eq. 18–20)
``eso_poles``          four ESO poles, 1/s, each in [−1000, −0.001] (used in ``"four poles"`` mode)
``discretisation``     ESO discretisation, ``"tustin"`` or the article's ``"euler"``
``show_ekf``           draw the Kalman-filter estimate over the plotted window
``method``             identification method name (``identification.methods()``)
``source``             data Identify uses, one of ``controls.SOURCES``
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

from .. import excitation
from ..identification import DEFAULT_METHOD, methods
from .controls import SOURCES, pace

#: Bandwidth mode names of the ESO (Eq. 18–20: all poles at −ω0; or four free poles).
ESO_MODES = ("bandwidth ω0", "four poles")

#: (lowest, highest) accepted value of every numeric field, in the field's units.
LIMITS: dict[str, tuple[float, float]] = {
    "warp": (1.0, 200.0),
    "window_s": (10.0, 1800.0),
    "scene_hz": (1.0, 25.0),
    "amplitude_deg": (0.5, 35.0),
    "period_s": (1.0, 5000.0),
    "heading_noise_deg": (0.0, 5.0),
    "rudder_noise_deg": (0.0, 5.0),
    "outliers_percent": (0.0, 10.0),
    "omega0": (0.01, 200.0),
    "eso_poles": (-1000.0, -0.001),
}

#: Allowed values of every choice field.
CHOICES: dict[str, tuple] = {
    "excitation": tuple(excitation.NAMES),
    "eso_mode": ESO_MODES,
    "discretisation": ("tustin", "euler"),
    "source": tuple(SOURCES),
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

    @classmethod
    def for_vessel(cls, vessel: str, period_s: float, scene_hz: float = 10.0) -> "Settings":
        """Defaults for a tab that starts with preset ``vessel`` (pace as in ``controls.pace``)."""
        warp, window = pace(vessel)
        return cls(warp=float(warp), window_s=float(window), scene_hz=float(scene_hz), period_s=float(period_s))

    @property
    def eso_bandwidth_mode(self) -> bool:
        return self.eso_mode == ESO_MODES[0]


FIELD_NAMES = tuple(f.name for f in fields(Settings))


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
    if name == "show_ekf":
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
