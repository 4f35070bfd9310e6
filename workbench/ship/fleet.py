"""The ships the workbench knows, each one :class:`Vessel` record built once.

A vessel is more than its Nomoto constants (:class:`~workbench.ship.vessels.NomotoParams`,
article Table 3): it has a length and a speed (:class:`~workbench.ship.vessels.Particulars`),
a steering gear with its SOLAS limits (:class:`~workbench.ship.gear.RudderLimits`) and a
look (which hull is drawn, at what size). The record carries all four, so code that
holds a vessel never looks one of them up again by name: :func:`vessel_named` is the only
lookup, at the edge (a CLI argument, a dropdown, a scenario).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from workbench.errors import InvalidParametersError
from workbench.ship.gear import SERVO_LAG_S, RudderLimits
from workbench.ship.vessels import (PARTICULARS, PRESETS, RUDDER_LIMIT_DEG, SOLAS_RATE_DEG_S, NomotoParams,
                                    Particulars)


@dataclass(frozen=True)
class Look:
    """How a vessel is drawn: its mesh set (``assets/``) and the length the view is scaled to, m."""

    mesh: str
    length_m: float


@dataclass(frozen=True)
class Vessel:
    """One ship: Nomoto constants, particulars, steering gear and look.

    ``key`` names the preset it came from (``cargo``, ``patrol``, ``mariner``); ``params`` may be
    a modified copy of the preset's (:meth:`with_params`), the rest stays the preset's.
    """

    key: str
    params: NomotoParams
    particulars: Particulars
    gear: RudderLimits
    look: Look

    @property
    def name(self) -> str:
        """Display name of the constants (``cargo``, or ``cargo (modified)``)."""
        return self.params.name

    @property
    def base(self) -> NomotoParams:
        """The preset's own constants (what sliders range around and "reset vessel" restores)."""
        return PRESETS[self.key]

    def with_params(self, params: NomotoParams) -> "Vessel":
        return replace(self, params=params)


def _gear(max_rate_deg_s: float, servo: bool) -> RudderLimits:
    return RudderLimits(RUDDER_LIMIT_DEG, max_rate_deg_s, SERVO_LAG_S if servo else None)


#: Every preset, built once. The cargo ship and the Mariner cite SOLAS II-1 Reg. 29.3.2, so their gear
#: is the rate-limited servo (35° → 30° other side in 28 s); the patrol boat is a fast craft outside
#: SOLAS (10°/s, the article's T_m = 1 s lag). The Mariner is a large cargo ship: it borrows the
#: cargo meshes.
FLEET: dict[str, Vessel] = {
    "cargo": Vessel("cargo", PRESETS["cargo"], PARTICULARS["cargo"], _gear(SOLAS_RATE_DEG_S, True),
                    Look("cargo", 150.0)),
    "patrol": Vessel("patrol", PRESETS["patrol"], PARTICULARS["patrol"], _gear(10.0, False),
                     Look("patrol", 30.0)),
    "mariner": Vessel("mariner", PRESETS["mariner"], PARTICULARS["mariner"], _gear(SOLAS_RATE_DEG_S, True),
                      Look("cargo", 150.0)),
}


def vessel_named(name: str | Vessel) -> Vessel:
    """The vessel called ``name`` (a preset name; ``"cargo (modified)"`` is the cargo ship; a
    :class:`Vessel` is returned as it is)."""
    if isinstance(name, Vessel):
        return name
    key = str(name).lower().split(" (")[0]
    try:
        return FLEET[key]
    except KeyError:
        raise InvalidParametersError(f"unknown vessel {str(name)[:80]!r}; choose one of {', '.join(FLEET)}") from None
