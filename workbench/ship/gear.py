"""The steering gear: rudder angle and rate limits, and which gear law moves the rudder (Eq. 3).

Two gear laws, both limited the way a real gear is — the command clipped to
±``max_angle`` (the rudder stops, 35° on merchant ships) and the rudder moving
no faster than ±``max_rate``::

    δ_c,applied = clip(δ_c, −δ_max, δ_max),   δ' = clip((δ_c,applied − δ)/T, −δ'_max, δ'_max)

* **the article's gear** (Eq. 3, ``T_m·δ' = δ_c − δ``): T = the vessel's T_m
  (5 s on the cargo ship). In series with the rate limit it binds only while
  |δ_c − δ| > T_m·δ'_max (11.6° at 5 s and 2.32°/s), so a hard-over swing ends
  on the lag's exponential: 35° → 30° on the other side takes 29.4 s;
* **the rate-limited servo** (``servo_lag_s`` set): T = the servo's own small
  lag T_s (the proportional band of its follow-up loop is T_s·δ'_max, 1.16° at
  0.5 s), so the rudder ramps at the rate limit until it is within that band of
  the order: a swing from 35° to 30° on the other side takes 65°/δ'_max when
  T_s·δ'_max ≤ 5°, and a 10° order moves at the servo's rate too.

SOLAS II-1 Reg. 29.3.2 asks a main steering gear to go from 35° on one side
to 30° on the other in at most 28 s (65°/28 s = 2.32°/s); the presets that
cite it (cargo, mariner) have that rate and the servo, so they meet it with
equality: 65°/(65°/28 s) = 28 s. Each vessel's gear is in its record
(:data:`workbench.ship.fleet.FLEET`); :func:`gear_params` is the vessel the simulator integrates,
:func:`gear_meta` what a log says of its gear.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workbench.errors import InvalidParametersError
from workbench.ship.vessels import SOLAS_RATE_DEG_S, NomotoParams

#: Lag of the rate-limited servo of the SOLAS presets, s: a proportional band of 1.16° at 2.32°/s
#: (a follow-up loop that stops within about a degree of the order); any T_s ≤ 5°/δ'_max = 2.15 s
#: keeps the 35° → −30° swing on the ramp.
SERVO_LAG_S = 0.5


def require_positive(name: str, value: float) -> None:
    """InvalidParametersError unless ``value`` is a positive finite number."""
    if not (np.isfinite(value) and value > 0):
        raise InvalidParametersError(f"{name} must be a positive finite number, got {value!r}")


@dataclass(frozen=True)
class RudderLimits:
    """The limited steering gear (off unless passed to a simulator).

    The command is clipped to ±``max_angle_deg`` and the gear's rate to
    ±``max_rate_deg_s`` (65°/28 s = 2.32°/s is the SOLAS II-1 Reg. 29.3.2
    requirement: 35° to 30° on the other side in 28 s). ``servo_lag_s`` None
    keeps the article's gear (the vessel's T_m lag in series with the limits);
    a time constant makes the gear a rate-limited servo with that lag in place
    of T_m (see the module docstring).
    """

    max_angle_deg: float = 35.0
    max_rate_deg_s: float = SOLAS_RATE_DEG_S
    servo_lag_s: float | None = None

    def __post_init__(self):
        require_positive("max_angle_deg", self.max_angle_deg)
        require_positive("max_rate_deg_s", self.max_rate_deg_s)
        if self.servo_lag_s is not None:
            require_positive("servo_lag_s", self.servo_lag_s)

    @property
    def max_angle(self) -> float:
        """Angle limit, rad."""
        return float(np.deg2rad(self.max_angle_deg))

    @property
    def max_rate(self) -> float:
        """Rate limit, rad/s."""
        return float(np.deg2rad(self.max_rate_deg_s))

    @property
    def is_servo(self) -> bool:
        return self.servo_lag_s is not None

    def describe(self) -> str:
        gear = f", servo lag {self.servo_lag_s:g} s" if self.is_servo else ""
        return f"rudder limits ±{self.max_angle_deg:g}°, ±{self.max_rate_deg_s:.3g}°/s{gear}"


def gear_params(params: NomotoParams, limits: RudderLimits | None) -> NomotoParams:
    """The vessel the simulator integrates: ``params`` with T_m replaced by the servo's lag when the
    gear is the rate-limited servo, ``params`` itself otherwise (the article's Eq. 3)."""
    if limits is None or limits.servo_lag_s is None or limits.servo_lag_s == params.T_m:
        return params
    return params.with_(T_m=float(limits.servo_lag_s))


def gear_meta(limits: RudderLimits | None, lag_s: float) -> dict:
    """What a log states of the gear it ran (its ``meta``): the limits, in words and as numbers,
    and the lag ``T_m_s`` the rudder followed its command with (Identify models the same gear)."""
    return {"limits": limits.describe() if limits else "none",
            "gear_limits": None if limits is None else {"max_angle_deg": limits.max_angle_deg,
                                                      "max_rate_deg_s": limits.max_rate_deg_s},
            "T_m_s": float(lag_s)}


def swing_time(limits: RudderLimits, lag_s: float, start_deg: float = 35.0, end_deg: float = -30.0,
               order_deg: float | None = None) -> float:
    """Time for the limited gear to move the rudder from ``start_deg`` to ``end_deg`` on an order held at
    ``order_deg`` (default: hard over on ``end_deg``'s side, the SOLAS test), s.

    With lag T and rate limit ρ the rudder ramps at ρ while its error |δ_c − δ| exceeds T·ρ, then
    closes the error as e^(−t/T).
    """
    if order_deg is None:
        order_deg = math.copysign(limits.max_angle_deg, end_deg - start_deg)
    band = lag_s * limits.max_rate_deg_s          # error below which the lag, not the rate, governs
    error0, error1 = abs(order_deg - start_deg), abs(order_deg - end_deg)
    if not error1 < error0 or (end_deg - start_deg) * (order_deg - start_deg) <= 0:
        raise InvalidParametersError(f"the rudder never moves from {start_deg:g}° to {end_deg:g}° "
                                     f"on an order of {order_deg:g}°")
    if error1 >= band:
        return (error0 - error1) / limits.max_rate_deg_s
    ramp = max(error0 - band, 0.0) / limits.max_rate_deg_s
    return ramp + lag_s * math.log(min(band, error0) / error1)
