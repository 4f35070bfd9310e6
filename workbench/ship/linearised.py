"""A 3-DOF hull's own linear steering model: sway–yaw linearised about straight-ahead.

At the approach speed U0 (u = v = r = δ = 0) the surge decouples to first
order (X is even in v, r and δ), so the small-signal steering of the hull
is the two-state model

    [v̇]   [a11 a12] [v]   [b1]
    [ṙ] = [a21 a22] [r] + [b2] δ,

A and b the Jacobian of the hull's accelerations (:mod:`workbench.ship.hulls`)
by central differences. Its rudder-to-yaw-rate transfer function is exactly
second order, the Nomoto form of article Eq. 1 (Nomoto et al. 1957)::

    r/δ = (b2·s + a21·b1 − a11·b2) / (s² − tr A·s + det A) = K·(1 + T3·s) / ((1 + T1·s)(1 + T2·s))

so K = (a21·b1 − a11·b2)/det A, T3 = b2/(a21·b1 − a11·b2) and −1/T1, −1/T2
are the eigenvalues of A (T1 ≥ T2). A directionally unstable hull has
det A < 0 and one eigenvalue > 0; its r/δ is then written with the slope
n1 = −1 of Eq. 1's H(r) (Norrbin's form, :mod:`workbench.ship.model`),

    r/δ = K·(1 + T3·s) / (T1·T2·s² + (T1 + T2)·s − 1),   T1·T2 = −1/det A,  T1 + T2 = tr A/det A,

so that T1, T2 stay positive time constants and K > 0 keeps the high-frequency
gain K·T3/(T1·T2) = b2: the same transfer function, the form the Nomoto
presets (:class:`~workbench.ship.vessels.NomotoParams`) can hold.

Where a hull's forces switch with the sign of the drift (the MMG rudder's
flow straightening γ_R, :mod:`workbench.ship.mmg`) the central difference
is the mean of the two one-sided slopes: the model of a course-keeping loop,
whose drift changes sign. ``side=+1`` (−1) takes the one-sided slopes of a
turn to starboard (port) instead, the model of one rudder step: for the
KVLCC2 the two differ by about a quarter in r after a step.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.errors import InvalidParametersError
from workbench.ship.gear import RudderLimits, gear_params
from workbench.ship.vessels import NomotoParams

#: Relative step of the central differences (their error is O(step²) on a smooth hull).
STEP = 1e-6


@dataclass(frozen=True)
class LinearHull:
    """The sway–yaw state-space (x = [v, r], input δ) and its Nomoto constants at ``speed`` m/s."""

    A: np.ndarray
    B: np.ndarray
    speed: float
    K: float
    T1: float
    T2: float
    T3: float
    n1: float = 1.0  # −1 for a directionally unstable hull (module docstring)

    @property
    def stable(self) -> bool:
        return bool(np.all(np.linalg.eigvals(self.A).real < 0))

    @property
    def poles(self) -> np.ndarray:
        """The eigenvalues of A, 1/s (the poles of r/δ)."""
        return np.linalg.eigvals(self.A)

    def transfer_function(self) -> tuple[np.ndarray, np.ndarray]:
        """(numerator, denominator) of r/δ in descending powers of s."""
        (a11, _), (a21, _) = self.A
        b1, b2 = self.B
        return np.array([b2, a21 * b1 - a11 * b2]), np.array([1.0, -np.trace(self.A), np.linalg.det(self.A)])

    def nomoto(self, T_m: float, k_p: float, name: str) -> NomotoParams:
        """The linear Nomoto model (n3 = 0) with gear lag ``T_m`` and autopilot gain ``k_p``."""
        return NomotoParams(K=self.K, T1=self.T1, T2=self.T2, T3=self.T3, T_m=T_m, k_p=k_p, name=name, n1=self.n1)


def _at(hull, j, h):
    x = [0.0, 0.0, 0.0]
    x[j] = h
    out = hull.accelerations(0.0, *x)
    return np.array([out[1], out[2]])


def jacobian(hull, side: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(A, b): ∂(v̇, ṙ)/∂(v, r) and ∂(v̇, ṙ)/∂δ of ``hull`` at straight-ahead: central differences
    (``side`` 0), or the second-order one-sided ones of a turn to starboard (+1) or port (−1)."""
    steps = (STEP * hull.speed, STEP * hull.speed / hull.length_m, STEP)  # v (m/s), r (rad/s), δ (rad)
    # a turn to starboard (δ, r > 0) sways the hull to port (v < 0)
    directions = (-side, side, side)
    columns = []
    for j, (h, d) in enumerate(zip(steps, directions)):
        if d == 0:
            columns.append((_at(hull, j, h) - _at(hull, j, -h)) / (2 * h))
        else:
            h = d * h
            columns.append((4 * _at(hull, j, h) - _at(hull, j, 2 * h) - 3 * _at(hull, j, 0.0)) / (2 * h))
    columns = np.array(columns).T  # rows v̇, ṙ; columns v, r, δ
    return columns[:, :2], columns[:, 2]


def linearise(hull, side: int = 0) -> LinearHull:
    """The hull's linear sway–yaw model and its exact Nomoto constants K, T1, T2, T3, n1 (module docstring;
    ``side`` as in :func:`jacobian`)."""
    A, b = jacobian(hull, side)
    (a11, _), (a21, _) = A
    det, trace = float(np.linalg.det(A)), float(np.trace(A))
    zero = float(a21 * b[0] - a11 * b[1])
    if det == 0 or zero == 0:
        raise InvalidParametersError("the hull's linear sway–yaw model has a pole or zero at s = 0")
    n1 = 1.0 if det > 0 else -1.0
    product, total = n1 / det, -n1 * trace / det  # T1·T2 and T1 + T2 of the n1 form
    spread = total * total - 4.0 * product
    if product <= 0 or total <= 0 or spread < 0:
        raise InvalidParametersError(
            f"the hull's linear sway–yaw model (poles {np.linalg.eigvals(A)} 1/s) has no real positive "
            "T1, T2 in Nomoto's form")
    T1 = 0.5 * (total + np.sqrt(spread))
    return LinearHull(A=A, B=b, speed=float(hull.speed), K=n1 * zero / det, T1=float(T1), T2=float(product / T1),
                      T3=float(b[1]) / zero, n1=n1)


def hull_plant(hull, params: NomotoParams, limits: RudderLimits | None = None) -> NomotoParams:
    """The linear loop a streamed hull runs: its own Nomoto model at its approach speed (central slopes),
    with the gear's lag (the servo's in place of T_m, :func:`workbench.ship.gear.gear_params`) and the
    autopilot gain k_p of ``params``."""
    lag = gear_params(params, limits).T_m
    return _linear_at(hull).nomoto(T_m=lag, k_p=params.k_p, name=f"{hull.name} linearised at {hull.speed:.4g} m/s")


_CACHE: dict = {}


def _linear_at(hull) -> LinearHull:
    """:func:`linearise` of ``hull``, remembered (hulls are frozen; a tab asks at every frame)."""
    if hull not in _CACHE:
        if len(_CACHE) > 256:
            _CACHE.clear()
        _CACHE[hull] = linearise(hull)
    return _CACHE[hull]
