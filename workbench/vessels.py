"""Vessel parameter sets: the second-order Nomoto model with steering gear and autopilot.

Symbols follow the article (Zhu et al. 2022, Eq. 1, 3, 5 and Table 3):

* Eq. 1 (corrected): ``T1·T2·r'' + (T1+T2)·r' + r = K·(δ + T3·δ')`` with r = ψ'.
* Eq. 3 (corrected sign): steering gear ``T_m·δ' = δ_c − δ``.
* Eq. 5: autopilot ``δ_c = s·k_p·(ψ_set − ψ_measured)`` where ``s = sign(K)``.

The loop sign ``s`` is this project's correction: the article prints the
patrol vessel with K < 0 and δ_c = +k_p·e, which puts a closed-loop pole at
+0.0917 1/s. Making the autopilot's sign follow sign(K) (a helmsman steers
the opposite way on a ship that turns the opposite way) keeps every preset
stable and leaves the cargo ship exactly as printed.

All values are SI: seconds, radians, 1/s.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from .errors import InvalidParametersError


@dataclass(frozen=True)
class NomotoParams:
    """One vessel: plant, steering gear and P autopilot.

    Attributes
    ----------
    K : float
        Rudder-to-yaw-rate gain, 1/s (may be negative).
    T1, T2, T3 : float
        Nomoto time constants, s. T1 ≥ T2 > 0 are the poles' time constants,
        T3 > 0 the zero's.
    T_m : float
        Steering-gear time constant, s.
    k_p : float
        Autopilot proportional gain magnitude, rad of rudder per rad of
        heading error; the applied gain is ``sign(K)·k_p``.
    name : str
        Display name.
    """

    K: float
    T1: float
    T2: float
    T3: float
    T_m: float
    k_p: float
    name: str = "custom"

    def __post_init__(self):
        for field in ("K", "T1", "T2", "T3", "T_m", "k_p"):
            value = getattr(self, field)
            if not np.isfinite(value):
                raise InvalidParametersError(f"{field} must be a finite number, got {value!r}")
        for field in ("T1", "T2", "T3", "T_m"):
            if getattr(self, field) <= 0:
                raise InvalidParametersError(
                    f"{field} must be a positive time constant in seconds, got {getattr(self, field)!r}"
                )
        if self.K == 0:
            raise InvalidParametersError("K must be non-zero: a ship with K = 0 does not turn")
        if self.k_p < 0:
            raise InvalidParametersError(
                f"k_p is a gain magnitude (the loop sign follows sign(K)); got {self.k_p!r}"
            )

    @property
    def loop_gain(self) -> float:
        """Signed autopilot gain ``sign(K)·k_p`` actually applied in Eq. 5."""
        return float(np.sign(self.K) * self.k_p)

    @property
    def T_first_order(self) -> float:
        """First-order Nomoto time constant T = T1 + T2 − T3, s."""
        return self.T1 + self.T2 - self.T3

    @property
    def theta(self) -> np.ndarray:
        """Regression coefficients of Eq. 29 (method.md §2).

        ``ψ''' = θ1·ψ'' + θ2·ψ' + θ3·δ' + θ4·δ`` with
        θ = [−(1/T1 + 1/T2), −1/(T1·T2), K·T3/(T1·T2), K/(T1·T2)].
        """
        p = self.T1 * self.T2
        return np.array([-(1 / self.T1 + 1 / self.T2), -1 / p, self.K * self.T3 / p, self.K / p])

    def with_(self, **changes) -> "NomotoParams":
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    def as_dict(self) -> dict:
        return asdict(self)


#: Article Table 3, cargo vessel.
CARGO = NomotoParams(K=0.09, T1=45.0, T2=6.0, T3=10.0, T_m=5.0, k_p=0.12, name="cargo")

#: Article Table 3, patrol vessel (K < 0; the loop sign follows sign(K)).
PATROL = NomotoParams(K=-0.1724, T1=2.0875, T2=0.3179, T3=0.1830, T_m=1.0, k_p=0.7, name="patrol")

#: The Mariner class cargo ship's linearised Nomoto constants (Fossen's
#: handbook values K 0.185 1/s, T1 118 s, T2 7.8 s, T3 18.5 s). T_m = 5 s is a
#: typical electro-hydraulic gear (about 2.3°/s for a 10° step), like the
#: cargo preset's; k_p = 0.1 keeps the slow heading pair reasonably damped
#: (poles −0.204, −0.124, −0.0048 ± 0.0117j 1/s, ζ ≈ 0.38; a P autopilot on a
#: ship this sluggish gets less damped as k_p grows: ζ ≈ 0.26 at k_p = 0.3).
MARINER = NomotoParams(K=0.185, T1=118.0, T2=7.8, T3=18.5, T_m=5.0, k_p=0.1, name="mariner")

PRESETS: dict[str, NomotoParams] = {p.name: p for p in (CARGO, PATROL, MARINER)}


def preset(name: str) -> NomotoParams:
    """The preset called ``name`` (``cargo``, ``patrol``, ``mariner``)."""
    try:
        return PRESETS[name.lower()]
    except KeyError:
        raise InvalidParametersError(
            f"unknown vessel {name!r}; choose one of {', '.join(PRESETS)}"
        ) from None
