"""Vessel parameter sets: the second-order Nomoto model with steering gear and autopilot.

Symbols follow the article (Zhu et al. 2022, Eq. 1, 3, 5 and Table 3):

* Eq. 1 (corrected): ``T1·T2·r'' + (T1+T2)·r' + H(r) = K·(δ + T3·δ')`` with r = ψ'
  and H(r) = n1·r + n3·r³ (linear, the article's model: n1 = 1, n3 = 0; the
  Norrbin/Bech manoeuvring term otherwise, see :mod:`workbench.ship.model`).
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

from workbench.errors import InvalidParametersError


def first_order_T(T1, T2, T3):
    """Nomoto's first-order time constant T = T1 + T2 − T3, s: the one home of the reduction
    (the low-frequency expansion of Eq. 1; :func:`workbench.ship.model.first_order_approximation`
    gives it with n1)."""
    return T1 + T2 - T3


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
    n1 : float
        Linear coefficient of the manoeuvring term H(r) = n1·r + n3·r³
        (dimensionless; 1 for the linear model, < 0 for a directionally
        unstable ship).
    n3 : float
        Cubic coefficient of H(r), s² (≥ 0; 0 for the linear model).
    """

    K: float
    T1: float
    T2: float
    T3: float
    T_m: float
    k_p: float
    name: str = "custom"
    n1: float = 1.0
    n3: float = 0.0

    def __post_init__(self):
        for field in ("K", "T1", "T2", "T3", "T_m", "k_p", "n1", "n3"):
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
        if self.n3 < 0:
            raise InvalidParametersError(
                f"n3 must be ≥ 0 s² (a negative cubic term makes every large turn diverge), got {self.n3!r}"
            )

    @property
    def is_linear(self) -> bool:
        """True for the article's linear model, H(r) = r."""
        return self.n1 == 1.0 and self.n3 == 0.0

    @property
    def loop_gain(self) -> float:
        """Signed autopilot gain ``sign(K)·k_p`` actually applied in Eq. 5."""
        return float(np.sign(self.K) * self.k_p)

    @property
    def T_first_order(self) -> float:
        """First-order Nomoto time constant T = T1 + T2 − T3, s (:func:`first_order_T`)."""
        return first_order_T(self.T1, self.T2, self.T3)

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
#: n3 = 2.9e4 s² (n3′ = n3·(U/L)² = 67) is the Norrbin cubic term fitted so that the preset's 35°
#: turning circle has the advance and tactical diameter of the 3-DOF Chislett & Strøm-Tejsen model
#: (:mod:`workbench.ship.mariner`) run with the same gear: 594 m and 1028 m there, within 1 % here
#: (least squares on the log ratios; tests/test_mariner_calibration.py). Without it the linear K
#: carries the turn to r′ = K′·35° = 2.36 and a 350 m tactical diameter; with it the steady r
#: r + n3·r³ = K·δ is within 20 % of the 3-DOF hull's from 5° to 20° of rudder. The small-signal
#: model (K, T1, T2, T3, the poles) is unchanged; the speed stays constant (no speed loss).
MARINER = NomotoParams(K=0.185, T1=118.0, T2=7.8, T3=18.5, T_m=5.0, k_p=0.1, name="mariner", n3=2.9e4)

PRESETS: dict[str, NomotoParams] = {p.name: p for p in (CARGO, PATROL, MARINER)}


@dataclass(frozen=True)
class Particulars:
    """What a preset is besides its Nomoto constants: size, speed and steering gear.

    Attributes (SI)
    ----------
    length_m : length between perpendiculars L, m
    speed_mps : forward speed U, m/s (constant: the Nomoto model assumes it)
    rudder_limit : rudder angle limit, rad (±)
    rudder_rate_limit : steering-gear rate limit, rad/s (±)
    source : where each value comes from
    """

    length_m: float
    speed_mps: float
    rudder_limit: float
    rudder_rate_limit: float
    source: str = ""

    def __post_init__(self):
        for field in ("length_m", "speed_mps", "rudder_limit", "rudder_rate_limit"):
            value = getattr(self, field)
            if not (np.isfinite(value) and value > 0):
                raise InvalidParametersError(f"{field} must be a positive finite number, got {value!r}")

    def nondimensional(self, p: NomotoParams) -> dict:
        """K' = K·L/U and T' = T·U/L for T1, T2, T3 and T = T1 + T2 − T3 (the ship-length scaling)."""
        scale = self.speed_mps / self.length_m
        return {"K'": p.K / scale, "T1'": p.T1 * scale, "T2'": p.T2 * scale, "T3'": p.T3 * scale,
                "T'": p.T_first_order * scale}


#: SOLAS II-1 Reg. 29.3.2: the main steering gear must put the rudder from 35°
#: on one side to 30° on the other in at most 28 s, i.e. 65°/28 s ≈ 2.3°/s.
SOLAS_RATE_DEG_S = 65.0 / 28.0
#: Hard-over angle of a conventional rudder (SOLAS II-1 Reg. 29.3.2's 35°).
RUDDER_LIMIT_DEG = 35.0

PARTICULARS: dict[str, Particulars] = {
    # The article (and Nomoto & Taguchi 1957) give no size or speed for the
    # cargo ship; 150 m at 15 kn is a typical general cargo ship and gives
    # K' = 1.75, T' = 2.1, inside the usual range for cargo ships (K' 1–3, T' 1–4).
    "cargo": Particulars(150.0, 15 * 0.5144, np.deg2rad(RUDDER_LIMIT_DEG), np.deg2rad(SOLAS_RATE_DEG_S),
                         "L, U assumed (typical general cargo ship, 15 kn); 35° and 65°/28 s from SOLAS II-1 Reg. 29"),
    # Carrillo & Contreras (2018) give no particulars in the article's use;
    # a 30 m river patrol boat at 25 kn. High-speed craft are outside SOLAS
    # II-1 Reg. 29 (the HSC Code sets no rate); 10°/s, hard over to hard over
    # in 7 s, is a fast electro-hydraulic gear and lets the article's T_m = 1 s
    # gear move freely for commands under 10°.
    "patrol": Particulars(30.0, 25 * 0.5144, np.deg2rad(RUDDER_LIMIT_DEG), np.deg2rad(10.0),
                          "L, U assumed (30 m river patrol boat, 25 kn); 35°; 10°/s assumed fast-craft gear"),
    # Fossen's handbook / MSS mariner.m (Chislett & Strøm-Tejsen 1965):
    # L = 160.93 m, U = 15 kn = 7.7175 m/s.
    "mariner": Particulars(160.93, 7.7175, np.deg2rad(RUDDER_LIMIT_DEG), np.deg2rad(SOLAS_RATE_DEG_S),
                           "L, U of the Mariner class ship (Fossen's handbook); 35° and 65°/28 s "
                           "from SOLAS II-1 Reg. 29"),
}
