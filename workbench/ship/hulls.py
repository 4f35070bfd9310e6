"""The 3-DOF hulls behind one small protocol: an approach speed and the accelerations at a state.

The streamed hull (:mod:`workbench.simulation.hull_stream`) and the
linearisation (:mod:`workbench.ship.linearised`) need only this of a
surge–sway–yaw model::

    hull.speed                       approach speed U0, m/s
    hull.length_m                    length between perpendiculars, m
    hull.accelerations(u, v, r, δ)   (u̇, v̇, ṙ), SI
    hull.at_speed(U0)                the same hull approaching at another speed

u is the surge velocity's change from U0 (the ship sails at U0 + u), v the
sway velocity (positive to starboard), r the yaw rate, δ the rudder (δ > 0
turns the ship to positive r). Two hulls have it:

* :class:`MarinerHull` — the Chislett & Strøm-Tejsen Mariner (:mod:`workbench.ship.mariner`);
* :class:`MMGHull` — an MMG hull (:mod:`workbench.ship.mmg`, the KVLCC2), its propeller held
  at the self-propulsion revolutions of U0 (:func:`workbench.ship.mmg.self_propulsion_revs`),
  so U0 is again the only choice.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

from workbench.errors import InvalidParametersError
from workbench.ship import mariner, mmg


class Hull(Protocol):
    speed: float
    length_m: float

    def accelerations(self, u: float, v: float, r: float, delta: float) -> tuple: ...

    def at_speed(self, speed: float) -> "Hull": ...


def _require_speed(speed: float) -> float:
    speed = float(speed)
    if not (math.isfinite(speed) and speed > 0):
        raise InvalidParametersError(f"the 3-DOF hull needs a forward speed > 0 m/s, got {speed!r}")
    return speed


@dataclass(frozen=True)
class MarinerHull:
    """The Mariner (Chislett & Strøm-Tejsen 1965) approaching at ``speed`` m/s."""

    speed: float = mariner.SPEED_MPS
    name: str = "Mariner (Chislett & Strøm-Tejsen)"
    length_m: float = mariner.LENGTH_M

    def __post_init__(self):
        object.__setattr__(self, "speed", _require_speed(self.speed))

    def accelerations(self, u, v, r, delta):
        return mariner.accelerations(u, v, r, delta, self.speed)

    def at_speed(self, speed: float) -> "MarinerHull":
        return replace(self, speed=speed)


def self_propulsion_revs(s: mmg.MMGShip, speed: float) -> float:
    """The propeller revolutions (1/s) of :func:`workbench.ship.mmg.self_propulsion_revs` in closed form.

    Straight ahead the wake is w_P0 and the rudder has no drag, so X = 0 is
    (1 − t_P)·ρ·D_P⁴·(k0·n² + k1·a·n + k2·a²) = R_0·½ρ·L·d·U² with a = U·(1 − w_P0)/D_P
    (Yasukawa & Yoshimura 2015, Eq. 9, 13–15): a quadratic in n. (No root finder: the page
    builds the KVLCC2 record at import, and scipy.optimize would cost it a second.)
    """
    a = speed * (1.0 - s.w_P0) / s.D_P
    resistance = s.R_0 * 0.5 * s.rho * s.L * s.d * speed * speed
    c = s.k2 * a * a - resistance / ((1.0 - s.t_P) * s.rho * s.D_P ** 4)
    return (-s.k1 * a + math.sqrt(s.k1 * s.k1 * a * a - 4.0 * s.k0 * c)) / (2.0 * s.k0)


@dataclass(frozen=True)
class MMGHull:
    """An MMG hull approaching at ``speed`` m/s, its propeller at that speed's self-propulsion revs."""

    ship: mmg.MMGShip
    speed: float
    revs: float = field(init=False)
    _inverse: tuple = field(init=False, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "speed", _require_speed(self.speed))
        object.__setattr__(self, "revs", self_propulsion_revs(self.ship, self.speed))
        # the mass matrix's inverse as nested floats: a 3×3 product by hand is several times
        # cheaper than numpy's on one state, and the stream calls this four times a sample
        inverse = np.linalg.inv(mmg._mass_matrix(self.ship))
        object.__setattr__(self, "_inverse", tuple(tuple(float(a) for a in row) for row in inverse))

    @property
    def name(self) -> str:
        return self.ship.name

    @property
    def length_m(self) -> float:
        return self.ship.L

    def accelerations(self, u, v, r, delta):
        s = self.ship
        uu = self.speed + u
        X, Y, N = mmg.forces(s, uu, v, r, delta, self.revs)
        half = 0.5 * s.rho * s.L * s.L * s.d
        m = s.mass
        fx = X + (m + s.m_y * half) * v * r + s.x_G * m * r * r
        fy = Y - (m + s.m_x * half) * uu * r
        fn = N - s.x_G * m * uu * r
        (a, b, c), (d, e, f), (g, h, i) = self._inverse
        return (a * fx + b * fy + c * fn, d * fx + e * fy + f * fn, g * fx + h * fy + i * fn)

    def at_speed(self, speed: float) -> "MMGHull":
        return MMGHull(self.ship, speed)


#: The full-scale KVLCC2's approach speed: the MARIN model's 1.179 m/s Froude-scaled by √45.7 (15.5 kn).
KVLCC2_SPEED_MPS = 1.179 * math.sqrt(45.7)


def kvlcc2(speed: float = KVLCC2_SPEED_MPS) -> MMGHull:
    """The full-scale KVLCC2 (L = 320 m, :data:`workbench.ship.mmg.KVLCC2`) approaching at ``speed``."""
    return MMGHull(mmg.KVLCC2, speed)


#: The presets that have a 3-DOF hull, and how to make it at an approach speed (m/s).
HULL_MAKERS = {"mariner": MarinerHull, "kvlcc2": kvlcc2}


def hull_for(key: str, speed: float | None = None) -> Hull:
    """The 3-DOF hull of preset ``key`` approaching at ``speed`` (None: the hull's own approach speed)."""
    try:
        make = HULL_MAKERS[key]
    except KeyError:
        raise InvalidParametersError(f"the preset {key!r} has no 3-DOF hull; those that do: "
                                     f"{', '.join(HULL_MAKERS)}") from None
    return make() if speed is None else make(speed)
