"""The Nomoto model at another forward speed, through the non-dimensional constants K′ and T′.

A ship's manoeuvring constants scale with length L and speed U (Nomoto 1957;
Fossen 2021, §7.1): the non-dimensional K′ = K·L/U and T′ = T·U/L stay
(nearly) constant over the usual speed range, so at a speed U₁ instead of the
preset's U₀::

    K₁ = K′·U₁/L = K·U₁/U₀,        T₁ = T′·L/U₁ = T·U₀/U₁   (T1, T2, T3)

and the cubic term of H(r) = n1·r + n3·r³, whose non-dimensional form is
n3′ = n3·(U/L)², scales as n3₁ = n3·(U₀/U₁)². The steering gear (T_m, the
rate limit) and the autopilot gain are the ship's machinery, not its hull:
they stay. A consequence the tests check: the linear steady turning radius
U/(K·δ) = L/(K′·δ) does not depend on the speed, and the turn takes L/U's
time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.errors import InvalidParametersError
from workbench.ship.vessels import NomotoParams, Particulars
from workbench.ship.fleet import vessel_named

#: Slowest speed the scaling is offered for, m/s (below it the rudder loses its grip on a real hull
#: and K′, T′ are no longer constant).
MIN_SPEED_MPS = 0.5


@dataclass(frozen=True)
class SpeedScaling:
    """The vessel at ``speed_mps`` and the scaling that took it there from ``base`` (at ``base_speed_mps``)."""

    base: NomotoParams
    params: NomotoParams
    base_speed_mps: float
    speed_mps: float
    length_m: float

    @property
    def ratio(self) -> float:
        """U₁/U₀."""
        return self.speed_mps / self.base_speed_mps

    def describe(self) -> str:
        b, p = self.base, self.params
        nd = Particulars(self.length_m, self.speed_mps, 1.0, 1.0).nondimensional(p)
        k_nd, t_nd = nd["K'"], nd["T'"]
        return (f"at {self.speed_mps:.4g} m/s (U/U0 = {self.ratio:.4g}): K {b.K:.4g} → {p.K:.4g} 1/s, "
                f"T1 {b.T1:.4g} → {p.T1:.4g} s, T2 {b.T2:.4g} → {p.T2:.4g} s, T3 {b.T3:.4g} → {p.T3:.4g} s "
                f"(K' = {k_nd:.4g}, T' = {t_nd:.4g} held; L = {self.length_m:g} m)")


def at_speed(params: NomotoParams, speed_mps: float, part: Particulars | None = None) -> SpeedScaling:
    """``params`` (valid at the speed of ``part``, default the preset's particulars) rescaled to
    ``speed_mps`` with K′ = K·L/U and T′ = T·U/L held (see the module docstring)."""
    part = vessel_named(params.name).particulars if part is None else part
    if not (np.isfinite(speed_mps) and speed_mps >= MIN_SPEED_MPS):
        raise InvalidParametersError(f"speed must be at least {MIN_SPEED_MPS:g} m/s for the K', T' scaling, "
                                     f"got {speed_mps!r}")
    ratio = float(speed_mps) / part.speed_mps
    if ratio == 1.0:
        return SpeedScaling(params, params, part.speed_mps, float(speed_mps), part.length_m)
    base_name = params.name.split(" (")[0]
    scaled = params.with_(K=params.K * ratio, T1=params.T1 / ratio, T2=params.T2 / ratio, T3=params.T3 / ratio,
                          n3=params.n3 / ratio ** 2, name=f"{base_name} (at {speed_mps:.4g} m/s)")
    return SpeedScaling(params, scaled, part.speed_mps, float(speed_mps), part.length_m)
