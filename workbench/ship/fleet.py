"""The ships the workbench knows, each one :class:`Vessel` record built once.

A vessel is more than its Nomoto constants (:class:`~workbench.ship.vessels.NomotoParams`,
article Table 3): it has a length and a speed (:class:`~workbench.ship.vessels.Particulars`),
a steering gear with its SOLAS limits (:class:`~workbench.ship.gear.RudderLimits`) and a
look (which hull is drawn, at what size). The record carries all four, so code that
holds a vessel never looks one of them up again by name: :func:`vessel_named` is the only
lookup, at the edge (a CLI argument, a dropdown, a scenario).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from workbench.errors import InvalidParametersError
from workbench.ship import mmg
from workbench.ship.gear import SERVO_LAG_S, RudderLimits
from workbench.ship.hulls import KVLCC2_SPEED_MPS, kvlcc2
from workbench.ship.linearised import linearise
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

    ``key`` names the preset it came from (``cargo``, ``patrol``, ``mariner``, ``kvlcc2``); ``params``
    may be a modified copy of the preset's (:meth:`with_params`), the rest stays the preset's.
    ``hull_by_default``: the page simulates its 3-DOF hull unless told otherwise.
    """

    key: str
    params: NomotoParams
    particulars: Particulars
    gear: RudderLimits
    look: Look
    hull_by_default: bool = False

    @property
    def name(self) -> str:
        """Display name of the constants (``cargo``, or ``cargo (modified)``)."""
        return self.params.name

    @property
    def base(self) -> NomotoParams:
        """The preset's own constants (what sliders range around and "reset vessel" restores)."""
        return BASES[self.key]

    def with_params(self, params: NomotoParams) -> "Vessel":
        return replace(self, params=params)


def _gear(max_rate_deg_s: float, servo: bool) -> RudderLimits:
    return RudderLimits(RUDDER_LIMIT_DEG, max_rate_deg_s, SERVO_LAG_S if servo else None)


#: The KVLCC2 tanker (full scale, L = 320 m) as a Nomoto preset: its constants are its MMG hull's own
#: linearisation at 15.5 kn (:func:`workbench.ship.linearised.linearise`, central slopes). The hull is
#: very slightly unstable straight ahead, so they are in Norrbin's form with n1 = −1 (K 4.62 1/s,
#: T1 16 182 s, T2 13.9 s, T3 36.1 s: the same r/δ as a pole at +6.2e-5 1/s and one at −0.0718 1/s).
#: T_m = 5 s as the other large ships; k_p = 1 gives the P loop its best-damped slow pair short of
#: saturating the rudder (ζ ≈ 0.13; a P autopilot on a tanker this sluggish is poorly damped, ζ ≤ 0.17).
KVLCC2 = linearise(kvlcc2()).nomoto(T_m=5.0, k_p=1.0, name="kvlcc2")
KVLCC2_PARTICULARS = Particulars(
    mmg.KVLCC2.L, KVLCC2_SPEED_MPS, math.radians(RUDDER_LIMIT_DEG), math.radians(SOLAS_RATE_DEG_S),
    "L of the full-scale KVLCC2 (Yasukawa & Yoshimura 2015, 7.00 m model × 45.7); U the MARIN model's "
    "1.179 m/s Froude-scaled (15.5 kn); 35° and 65°/28 s from SOLAS II-1 Reg. 29")

#: Each preset's own constants (what "reset vessel" restores).
BASES: dict[str, NomotoParams] = {**PRESETS, "kvlcc2": KVLCC2}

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
    # The KVLCC2 tanker cites SOLAS too; it borrows the cargo meshes at its own 320 m, and the page
    # simulates its 3-DOF MMG hull by default (its Nomoto constants are that hull's linearisation).
    "kvlcc2": Vessel("kvlcc2", KVLCC2, KVLCC2_PARTICULARS, _gear(SOLAS_RATE_DEG_S, True),
                     Look("cargo", KVLCC2_PARTICULARS.length_m), hull_by_default=True),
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
