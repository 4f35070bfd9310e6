"""Steering-gear limits: rudder angle and rate (the physical side of Eq. 3).

The gear of Eq. 3, ``T_m·δ' = δ_c − δ``, is limited in two ways a real one is:
the command is clipped to ±``max_angle`` (the rudder stops, 35° on merchant
ships) and the rudder moves no faster than ±``max_rate``::

    δ_c,applied = clip(δ_c, −δ_max, δ_max),   δ' = clip((δ_c,applied − δ)/T_m, −δ'_max, δ'_max)

SOLAS II-1 Reg. 29.3.2 asks a main steering gear to go from 35° on one side
to 30° on the other in at most 28 s (65°/28 s ≈ 2.3°/s); the per-vessel
defaults and their sources are in :data:`workbench.ship.vessels.PARTICULARS`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.errors import InvalidParametersError
from workbench.ship.vessels import particulars


def require_positive(name: str, value: float) -> None:
    """InvalidParametersError unless ``value`` is a positive finite number."""
    if not (np.isfinite(value) and value > 0):
        raise InvalidParametersError(f"{name} must be a positive finite number, got {value!r}")


@dataclass(frozen=True)
class RudderLimits:
    """Rudder angle and rate limits of the steering gear (off unless passed to a simulator).

    The command is clipped to ±``max_angle_deg`` and the gear's rate to
    ±``max_rate_deg_s`` (2.3°/s is the classic IMO requirement: 35° to 30°
    on the other side in 28 s).
    """

    max_angle_deg: float = 35.0
    max_rate_deg_s: float = 2.3

    def __post_init__(self):
        require_positive("max_angle_deg", self.max_angle_deg)
        require_positive("max_rate_deg_s", self.max_rate_deg_s)

    @property
    def max_angle(self) -> float:
        """Angle limit, rad."""
        return float(np.deg2rad(self.max_angle_deg))

    @property
    def max_rate(self) -> float:
        """Rate limit, rad/s."""
        return float(np.deg2rad(self.max_rate_deg_s))

    def describe(self) -> str:
        return f"rudder limits ±{self.max_angle_deg:g}°, ±{self.max_rate_deg_s:g}°/s"


def vessel_limits(vessel_name: str) -> RudderLimits:
    """The gear limits of a preset (``cargo``, ``patrol``, ``mariner``; a modified preset keeps its base's)."""
    part = particulars(vessel_name)
    return RudderLimits(float(np.rad2deg(part.rudder_limit)), float(np.rad2deg(part.rudder_rate_limit)))
