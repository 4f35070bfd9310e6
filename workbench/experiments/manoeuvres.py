"""Standard manoeuvres and their measures, beside the IMO criteria (MSC.137(76), MSC/Circ.1053).

* **Zigzag** x/y (10/10, 20/20), numbered as MSC.137(76) §4.2.6 numbers it:
  the rudder is put over to x° (the *first execute*, the initial order at
  t = 0); when the heading has changed y° from the original course it is
  reversed (the *second execute*), and again at y° the other way (the *third
  execute*). The simulator reverses at the interpolated instant of the
  crossing (:mod:`workbench.simulation.switching`). Measures: the first
  overshoot (the heading change beyond y° after the second execute), the
  second overshoot (after the third), the times of the second and third
  executes, and the distance run by the second execute (initial turning
  ability: the heading 10° off with 10° of rudder).
* **Turning circle**: the rudder at its limit (35°) from a straight course.
  Measures: advance (distance along the original course when the heading
  has changed 90°), transfer (sideways at 90°), tactical diameter
  (sideways at 180°) and the steady turning radius U/|r| of the settled turn.

IMO Standards for Ship Manoeuvrability (Res. MSC.137(76), 2002), with L/U
in seconds (length over speed):

* turning ability: advance ≤ 4.5·L, tactical diameter ≤ 5·L;
* initial turning: at most 2.5·L run by the time the heading has changed 10°
  with 10° of rudder (the 10/10 zigzag's second execute);
* 10/10 zigzag, first overshoot ≤ 10° (L/U < 10 s), 20° (L/U ≥ 30 s),
  5 + ½·L/U degrees in between; second overshoot ≤ 25°, 40°,
  17.5 + 0.75·L/U degrees in between (15° above the first limit at
  L/U = 10 s, 20° above it at 30 s);
* 20/20 zigzag, first overshoot ≤ 25°.

The Standards apply to ships of 100 m in length and over (and to chemical
tankers and gas carriers of any length, MSC.137(76) §1.2): for a shorter
ship, such as the 30 m patrol boat, :func:`applicability` says the verdicts
are for orientation only.

The linear Nomoto model carries K out to 35° of rudder and keeps the speed
constant: its hard-over turns are tighter than a real hull's (a steady
r' = K'·δ of 1.07 for the cargo preset, 2.36 for a linear mariner, where merchant
ships reach 0.3–0.6; the mariner preset's cubic term n3, fitted to its 3-DOF
hull, brings it to 0.31). Its missing drift angle matters much less (the track
follows the heading, :mod:`workbench.ship.kinematics`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from workbench.errors import InvalidParametersError
from workbench.experiments.excitation import Zigzag
from workbench.data.records import Trajectory
from workbench.ship.gear import RudderLimits
from workbench.simulation.streaming import StepSimulator
from workbench.ship.vessels import NomotoParams, Particulars

NAMES = ("zigzag10", "zigzag20", "turning")


@dataclass(frozen=True)
class ConstantRudder:
    """Open-loop rudder command held at ``rudder_deg`` from t = 0 (the turning-circle test)."""

    rudder_deg: float = 35.0
    kind: ClassVar[str] = "rudder"

    def setpoint(self, t):
        return np.full(np.shape(t), np.nan)

    def rudder_command(self, t):
        return np.full(np.shape(t), np.deg2rad(self.rudder_deg))

    def describe(self) -> str:
        return f"turning circle, rudder held at {self.rudder_deg:g}°"


@dataclass(frozen=True)
class Criterion:
    """One IMO criterion: the measured value, its limit, and whether it is met."""

    name: str
    value: float
    limit: float
    unit: str

    @property
    def passed(self) -> bool:
        return bool(np.isfinite(self.value) and self.value <= self.limit)

    def describe(self) -> str:
        verdict = "meets" if self.passed else "exceeds"
        return f"{self.name} {self.value:.3g} {self.unit} ({verdict} IMO ≤ {self.limit:.3g} {self.unit})"


@dataclass(frozen=True)
class ZigzagMeasures:
    """Zigzag measures in degrees, seconds and metres (NaN where the run was too short)."""

    rudder_deg: float
    heading_deg: float
    first_overshoot_deg: float
    second_overshoot_deg: float
    time_to_second_execute_s: float
    time_to_third_execute_s: float
    distance_to_second_execute_m: float
    criteria: tuple[Criterion, ...] = field(default_factory=tuple)

    @property
    def time_to_first_execute_s(self) -> float:
        """The first execute is the initial rudder order (MSC.137(76) §4.2.6.1): at the run's start."""
        return 0.0


@dataclass(frozen=True)
class TurningMeasures:
    """Turning-circle measures, m and s."""

    rudder_deg: float
    advance_m: float
    transfer_m: float
    tactical_diameter_m: float
    steady_radius_m: float
    time_to_90_s: float
    time_to_180_s: float
    criteria: tuple[Criterion, ...] = field(default_factory=tuple)


def _crossing_time(t, y, level) -> float:
    """First time y reaches ``level`` (linear interpolation between samples), or NaN."""
    above = np.flatnonzero(y >= level)
    if above.size == 0:
        return float("nan")
    k = int(above[0])
    if k == 0:
        return float(t[0])
    return float(t[k - 1] + (level - y[k - 1]) / (y[k] - y[k - 1]) * (t[k] - t[k - 1]))


def zigzag_measures(t, psi, rudder_deg: float, heading_deg: float, speed_mps: float = 0.0) -> ZigzagMeasures:
    """Measures of a zigzag run that started at t[0] on course psi[0] (first rudder: heading up).

    The first execute is the rudder order at t[0]; the second and third are where the heading
    change first reaches +y°, then −y° (the overshoots complete at the fourth, +y° again).
    """
    t = np.asarray(t, dtype=float)
    change = np.rad2deg(np.asarray(psi, dtype=float) - psi[0])
    y = float(heading_deg)
    first = _crossing_time(t, change, y)
    nan = float("nan")
    if np.isnan(first):
        return ZigzagMeasures(rudder_deg, heading_deg, nan, nan, nan, nan, nan)
    k1 = int(np.searchsorted(t, first))
    second = _crossing_time(t[k1:], -change[k1:], y)
    k2 = int(np.searchsorted(t, second)) if np.isfinite(second) else t.size
    third = _crossing_time(t[k2:], change[k2:], y) if k2 < t.size else nan
    k3 = int(np.searchsorted(t, third)) if np.isfinite(third) else t.size
    # An overshoot is complete once the heading has turned back through the threshold.
    overshoot1 = float(np.max(change[k1:k2]) - y) if np.isfinite(second) else nan
    overshoot2 = float(np.max(-change[k2:k3]) - y) if np.isfinite(third) else nan
    return ZigzagMeasures(rudder_deg, heading_deg, overshoot1, overshoot2, float(first - t[0]),
                          float(second - t[0]), float(speed_mps * (first - t[0])))


def zigzag_criteria(m: ZigzagMeasures, part: Particulars) -> tuple[Criterion, ...]:
    """The MSC.137(76) limits for a 10/10 or 20/20 zigzag of a ship of length L at speed U."""
    l_over_u = part.length_m / part.speed_mps
    if round(m.rudder_deg) == 10 and round(m.heading_deg) == 10:
        if l_over_u < 10:
            first, second = 10.0, 25.0
        elif l_over_u >= 30:
            first, second = 20.0, 40.0
        else:
            first, second = 5.0 + 0.5 * l_over_u, 17.5 + 0.75 * l_over_u
        return (Criterion("10/10 first overshoot", m.first_overshoot_deg, first, "°"),
                Criterion("10/10 second overshoot", m.second_overshoot_deg, second, "°"),
                Criterion("initial turning: distance run by the second execute", m.distance_to_second_execute_m,
                          2.5 * part.length_m, "m"))
    if round(m.rudder_deg) == 20 and round(m.heading_deg) == 20:
        return (Criterion("20/20 first overshoot", m.first_overshoot_deg, 25.0, "°"),)
    return ()


def turning_measures(t, psi, north, east, r, speed_mps: float, rudder_deg: float) -> TurningMeasures:
    """Measures of a turning circle started at t[0] from a straight course psi[0] (turning either way)."""
    t = np.asarray(t, dtype=float)
    turn = np.asarray(psi, dtype=float) - psi[0]
    sign = 1.0 if turn[-1] >= 0 else -1.0
    change = np.rad2deg(sign * turn)
    # Along and across the original course, positive across towards the turn.
    c, s = np.cos(psi[0]), np.sin(psi[0])
    along = (north - north[0]) * c + (east - east[0]) * s
    across = sign * (-(north - north[0]) * s + (east - east[0]) * c)
    t90, t180 = _crossing_time(t, change, 90.0), _crossing_time(t, change, 180.0)
    at = lambda series, when: float(np.interp(when, t, series)) if np.isfinite(when) else float("nan")  # noqa: E731
    settled = np.abs(r[-max(2, t.size // 20):])
    radius = speed_mps / float(np.mean(settled)) if np.mean(settled) > 0 else float("inf")
    return TurningMeasures(rudder_deg, at(along, t90), at(across, t90), at(across, t180), radius,
                           float(t90 - t[0]), float(t180 - t[0]))


#: Length from which MSC.137(76) applies (§1.2: ships of 100 m and over, any chemical tanker or gas carrier).
IMO_MIN_LENGTH_M = 100.0


def applicability(part: Particulars) -> str | None:
    """Why the IMO verdicts are for orientation only for this ship, or None when the Standards apply."""
    if part.length_m < IMO_MIN_LENGTH_M:
        return (f"MSC.137(76) applies to ships of {IMO_MIN_LENGTH_M:g} m and over: for this "
                f"{part.length_m:g} m ship the verdicts are for orientation only")
    return None


def turning_criteria(m: TurningMeasures, part: Particulars) -> tuple[Criterion, ...]:
    return (Criterion("advance", m.advance_m, 4.5 * part.length_m, "m"),
            Criterion("tactical diameter", m.tactical_diameter_m, 5.0 * part.length_m, "m"))


def excitation_for(name: str, limits: RudderLimits | None = None):
    """The excitation of a manoeuvre named in :data:`NAMES`."""
    key = name.lower().replace("/", "").replace("-", "").replace("_", "")
    if key in ("zigzag10", "zigzag1010"):
        return Zigzag(10.0, 10.0)
    if key in ("zigzag20", "zigzag2020"):
        return Zigzag(20.0, 20.0)
    if key == "turning":
        return ConstantRudder(limits.max_angle_deg if limits else 35.0)
    raise InvalidParametersError(f"unknown manoeuvre {name!r}; choose one of {', '.join(NAMES)}")


def duration_for(name: str, params: NomotoParams) -> float:
    """Long enough for the measures: three executes of a zigzag; for the turning circle the
    settling time 30·T plus two circles at the linear model's rate |K|·35°. A directionally
    unstable model (n1 < 0, as the KVLCC2's) has no first-order T: its rudder acts through
    T2 + T3 instead (the nearly neutral pole would ask for hours)."""
    t = max(params.T_first_order, params.T2) if params.n1 > 0 else params.T2 + params.T3
    if name == "turning":
        return float(30.0 * t + 2 * 2 * np.pi / (abs(params.K) * np.deg2rad(35.0)))
    return float(max(60.0, 20.0 * t))


def measure(name: str, traj: Trajectory, part: Particulars):
    """The measures (with their IMO criteria) of manoeuvre ``name`` simulated as ``traj`` from t[0]."""
    key = name.lower()
    if key.startswith("zigzag"):
        exc = excitation_for(key)
        m = zigzag_measures(traj.t, traj.psi, exc.rudder_deg, exc.heading_deg, part.speed_mps)
        return ZigzagMeasures(**{**m.__dict__, "criteria": zigzag_criteria(m, part)})
    if traj.north is None:
        raise InvalidParametersError("a turning circle needs the position: simulate with a speed")
    rudder = float(np.rad2deg(np.max(np.abs(traj.delta_cmd))))
    m = turning_measures(traj.t, traj.psi, traj.north, traj.east, traj.r, part.speed_mps, rudder)
    return TurningMeasures(**{**m.__dict__, "criteria": turning_criteria(m, part)})


def report_lines(m, part: Particulars | None = None) -> list[str]:
    """Measures and criteria as printable lines (with ``part``, the Standards' scope when it matters)."""
    if isinstance(m, ZigzagMeasures):
        lines = [f"{m.rudder_deg:g}/{m.heading_deg:g} zigzag: first overshoot {m.first_overshoot_deg:.3g}°, "
                 f"second overshoot {m.second_overshoot_deg:.3g}°, second execute (rudder reversed) at "
                 f"{m.time_to_second_execute_s:.4g} s ({m.distance_to_second_execute_m:.4g} m), third execute at "
                 f"{m.time_to_third_execute_s:.4g} s"]
    else:
        lines = [f"turning circle ({m.rudder_deg:g}° rudder): advance {m.advance_m:.4g} m, transfer "
                 f"{m.transfer_m:.4g} m, tactical diameter {m.tactical_diameter_m:.4g} m, steady turning "
                 f"radius {m.steady_radius_m:.4g} m"]
    scope = applicability(part) if part is not None and m.criteria else None
    return lines + ["  " + c.describe() for c in m.criteria] + ([f"  ({scope})"] if scope else [])


def run_manoeuvre(name: str, params: NomotoParams, part: Particulars, limits: RudderLimits | None,
                  dt: float = 0.05, duration_s: float | None = None) -> tuple[Trajectory, object]:
    """Simulate a manoeuvre from rest on course 0 and measure it (measures carry their criteria)."""
    exc = excitation_for(name, limits)
    duration = duration_for(name, params) if duration_s is None else float(duration_s)
    sim = StepSimulator(params, dt, excitation=exc, limits=limits, speed=part.speed_mps, allow_unstable=True)
    traj = sim.step(int(round(duration / dt)))
    return traj, measure(name, traj, part)
