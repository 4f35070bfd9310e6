"""The identified model structures, each able to simulate itself (article Eq. 1, corrected; Norrbin).

* :class:`FirstOrderModel` — ``T·r' + r = K·(δ + δ0)``, stored as
  g = K/T and a = 1/T: ``r' = g·(δ + δ0) − a·r``. Regular through the pure
  integrator a = 0 (only K/T is then determined) and for a directionally
  unstable ship (a < 0, T < 0).
* :class:`SecondOrderModel` — Eq. 1, ``T1·T2·r'' + (T1 + T2)·r' + r = K·(δ + δ0 + T3·δ')``.
* :class:`NonlinearModel` — Norrbin's ``T·r' + n1·r + n3·r³ = K·(δ + δ0)``
  with n1 = ±1 (−1: directionally unstable), stored as g = K/T,
  a1 = n1/T, a3 = n3/T: ``r' = g·(δ + δ0) − a1·r − a3·r³``.
* :class:`NonlinearSecondOrderModel` — the second-order Norrbin model of the
  simulator's Eq. 1, ``T1·T2·r'' + (T1 + T2)·r' + r + n3·r³ = K·(δ + δ0 + T3·δ')``;
  at r = 0 it is Eq. 1, so its K, T1, T2, T3 are the linearisation.

Every model gives ``heading(t, rudder, psi0, r0, r_dot0)`` (rad, SI), its
``params()`` as the second-order K, T1, T2, T3 it is equivalent to (or
linearises to, at r = 0), and ``to_control()`` a python-control transfer
function δ → ψ (the linearisation for the nonlinear model).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from workbench.ship.model import yaw_rate_polynomials
from workbench.identification.models.response import (first_order_columns, heading_runs, hold_corrected, integral,
                                                       simulate_heading)
from workbench.ship.vessels import first_order_T

if TYPE_CHECKING:  # python-control loads matplotlib: only a caller of to_control() pays for it
    import control

#: Structure names, simplest first.
FIRST, NONLINEAR, SECOND = "first-order", "nonlinear", "second-order"
NONLINEAR_SECOND = "nonlinear-second-order"


def _ratio(num: float, den: float) -> float:
    return num / den if den != 0 else math.copysign(math.inf, num) if num != 0 else math.nan


@dataclass(frozen=True)
class FirstOrderModel:
    K_over_T: float
    inv_T: float
    rudder_offset: float = 0.0
    structure = FIRST
    n_params = 3

    @property
    def K(self) -> float:
        return _ratio(self.K_over_T, self.inv_T)

    @property
    def T(self) -> float:
        return _ratio(1.0, self.inv_T)

    def params(self) -> dict:
        return {"K": self.K, "T1": self.T, "T2": 0.0, "T3": 0.0}

    def heading(self, t, rudder, psi0: float, r0: float, r_dot0: float = 0.0) -> np.ndarray:
        return self.free_runs(t, rudder)(psi0, r0, r_dot0, self.rudder_offset)

    def free_runs(self, t, rudder):
        """``run(psi0, r0, r_dot0, rudder_offset)``: the heading from any start and offset, the
        rudder's columns filtered once (each run equal to :meth:`heading` of that model, bit for bit)."""
        t = np.asarray(t, dtype=float)
        h = float(t[1] - t[0])
        cols = first_order_columns(hold_corrected(np.asarray(rudder, dtype=float)), h, self.inv_T)
        g = self.K_over_T
        return lambda psi0, r0, r_dot0, offset: cols @ np.array([g, g * offset, psi0, r0])

    def to_control(self) -> control.TransferFunction:
        import control

        return control.tf([self.K_over_T], [1.0, self.inv_T, 0.0], inputs="delta", outputs="psi",
                          name="first_order_nomoto")


class _Eq1Parameters:
    """What a model with the fields K, T1, T2, T3 of Eq. 1 derives from them (the linear second-order
    model and its Norrbin extension, whose linearisation they are)."""

    @property
    def T(self) -> float:
        return first_order_T(self.T1, self.T2, self.T3)

    @property
    def K_over_T(self) -> float:
        """K/T1, 1/s² (the combination the integrator limit determines; same name in every structure)."""
        return self.K / self.T1

    def params(self) -> dict:
        return {"K": self.K, "T1": self.T1, "T2": self.T2, "T3": self.T3}


def _steady_rate(a1: float, a3: float, drive: float) -> float:
    """An upper bound of the largest r ≥ 0 with ``a1·r + a3·r³ = drive`` (drive ≥ 0): the steady turn
    rate of ``r' = drive − a1·r − a3·r³``; inf where neither term bounds it (a3 ≤ 0 and a1 ≤ 0).

    For a3 > 0 the cubic f(r) = a3·r³ + a1·r − drive is convex for r > 0, so Newton's method
    started above the root stays above it: every iterate is a bound, each closer than the last.
    """
    if not a3 > 0:
        return drive / a1 if a1 > 0 else math.inf
    r = (drive / a3) ** (1.0 / 3.0)  # f ≥ 0 here when a1 ≥ 0; a1 < 0 needs √(|a1|/a3) more
    if a1 > 0:
        r = min(r, drive / a1)
    else:
        r += math.sqrt(-a1 / a3)
    for _ in range(4):
        slope = 3.0 * a3 * r * r + a1
        if not slope > 0:
            break
        r -= (a3 * r * r * r + a1 * r - drive) / slope
    return r


def _rate_bound(a1: float, a3: float, gain: float, rudder: np.ndarray, offset: float, r0: float) -> float:
    """A bound of |r| for the nonlinear models' RK4 step count, at most 1 rad/s: |r0| plus the steady
    rate of ``a1·r + a3·r³ = |gain|·(max |δ| + |δ0|)`` (the cubic, where it damps, caps the turn: a
    linearisation with a huge K, whose turn the cubic alone limits, would otherwise ask for the most
    substeps on every run)."""
    drive = abs(gain) * (float(np.max(np.abs(rudder))) + abs(offset))
    r_max = abs(r0) + _steady_rate(a1, a3, drive)
    return min(r_max, 1.0) if math.isfinite(r_max) else 1.0


@dataclass(frozen=True)
class SecondOrderModel(_Eq1Parameters):
    K: float
    T1: float
    T2: float
    T3: float
    rudder_offset: float = 0.0
    structure = SECOND
    n_params = 5

    def heading(self, t, rudder, psi0: float, r0: float, r_dot0: float = 0.0) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return simulate_heading(self.K, self.T1, self.T2, self.T3, rudder, float(t[1] - t[0]), psi0=psi0,
                                delta_bias=self.rudder_offset, r0=r0, r_dot0=r_dot0)

    def free_runs(self, t, rudder):
        """``run(psi0, r0, r_dot0, rudder_offset)``: the heading from any start and offset, the
        rudder's columns filtered once (each run equal to :meth:`heading` of that model, bit for bit)."""
        t = np.asarray(t, dtype=float)
        return heading_runs(self.K, self.T1, self.T2, self.T3, rudder, float(t[1] - t[0]))

    def to_control(self) -> control.TransferFunction:
        import control

        num, den = yaw_rate_polynomials(self.K, self.T1, self.T2, self.T3)
        return control.tf(num, np.append(den, 0.0), inputs="delta", outputs="psi", name="second_order_nomoto")


def nonlinear_rate(delta: np.ndarray, h: float, g: float, c: float, a1: float, a3: float, r0: float,
                   substeps: int = 1) -> np.ndarray:
    """Yaw rate of ``r' = g·δ + c − a1·r − a3·r³`` (c = g·δ0), classical RK4, δ linear between samples.

    A plain loop over floats (the ODE is scalar); ``substeps`` RK4 steps per sample.
    """
    # Python floats: the parameters often arrive as numpy scalars (from an optimiser's x), whose
    # arithmetic is ten times slower in a scalar loop; the rounding is the same
    h, g, c, a1, a3 = float(h), float(g), float(c), float(a1), float(a3)
    d = np.asarray(delta, dtype=float).tolist()
    n = len(d)
    out = [0.0] * n
    r = float(r0)
    out[0] = r
    k = h / substeps
    half = 0.5 * k
    limit = 1e6
    if substeps == 1:  # the common case, the same arithmetic without the inner loop
        for i in range(n - 1):
            u0 = d[i]
            du = d[i + 1] - u0
            ua = g * u0 + c
            um = ua + 0.5 * g * du
            ub = ua + g * du
            k1 = ua - a1 * r - a3 * r * r * r
            x = r + half * k1
            k2 = um - a1 * x - a3 * x * x * x
            x = r + half * k2
            k3 = um - a1 * x - a3 * x * x * x
            x = r + k * k3
            k4 = ub - a1 * x - a3 * x * x * x
            r += k * (k1 + 2.0 * (k2 + k3) + k4) / 6.0
            if not -limit < r < limit:
                r = math.copysign(limit, r) if r == r else limit
            out[i + 1] = r
        return np.array(out)
    for i in range(n - 1):
        u0, u1 = d[i], d[i + 1]
        du = (u1 - u0) / substeps
        for j in range(substeps):
            ua = g * (u0 + j * du) + c
            um = ua + 0.5 * g * du
            ub = ua + g * du
            k1 = ua - a1 * r - a3 * r * r * r
            x = r + half * k1
            k2 = um - a1 * x - a3 * x * x * x
            x = r + half * k2
            k3 = um - a1 * x - a3 * x * x * x
            x = r + k * k3
            k4 = ub - a1 * x - a3 * x * x * x
            r += k * (k1 + 2.0 * (k2 + k3) + k4) / 6.0
        if not -limit < r < limit:  # a diverging trial (unstable cubic): hold the bound, never overflow
            r = math.copysign(limit, r) if r == r else limit
        out[i + 1] = r
    return np.array(out)


def _run_with_checked_step(run, substeps, h: float, r_max: float, checked: bool):
    """``run(steps)`` → (result, largest |r|) at the RK4 steps ``substeps(h, r_max)`` asks for.

    With ``checked``, ``r_max`` was an a priori bound: the run's own peak is checked against it, and
    a faster turn than the bound allowed sets the step for a second run.
    """
    steps = substeps(h, r_max)
    result, peak = run(steps)
    if checked:
        more = substeps(h, min(peak, 1.0)) if peak == peak else 50
        if more > steps:
            result, _ = run(more)
    return result


@dataclass(frozen=True)
class NonlinearModel:
    K_over_T: float
    n1_over_T: float
    n3_over_T: float
    rudder_offset: float = 0.0
    structure = NONLINEAR
    n_params = 4

    @property
    def T(self) -> float:
        return _ratio(1.0, abs(self.n1_over_T))

    @property
    def n1(self) -> float:
        return 1.0 if self.n1_over_T >= 0 else -1.0

    @property
    def n3(self) -> float:
        return _ratio(self.n3_over_T, abs(self.n1_over_T))

    @property
    def K(self) -> float:
        return _ratio(self.K_over_T, abs(self.n1_over_T))

    @property
    def directionally_unstable(self) -> bool:
        return self.n1_over_T < 0

    def linearised(self) -> FirstOrderModel:
        """The model at r = 0: T·r' + n1·r = K·(δ + δ0)."""
        return FirstOrderModel(self.K_over_T, self.n1_over_T, self.rudder_offset)

    def params(self) -> dict:
        return {"K": self.n1 * self.K, "T1": self.n1 * self.T, "T2": 0.0, "T3": 0.0}

    def substeps(self, h: float, r_max: float) -> int:
        """RK4 steps per sample so that the fastest local time constant spans ≥ 4 steps."""
        rate = abs(self.n1_over_T) + 3.0 * abs(self.n3_over_T) * r_max * r_max
        return int(min(max(math.ceil(4.0 * rate * h), 1), 50))

    def heading(self, t, rudder, psi0: float, r0: float, r_dot0: float = 0.0, r_max: float | None = None):
        t = np.asarray(t, dtype=float)
        h = float(t[1] - t[0])
        rudder = np.asarray(rudder, dtype=float)
        bound = r_max is None
        if bound:
            r_max = _rate_bound(self.n1_over_T, self.n3_over_T, self.K_over_T, rudder, self.rudder_offset, r0)

        def run(steps):
            r = nonlinear_rate(rudder, h, self.K_over_T, self.K_over_T * self.rudder_offset, self.n1_over_T,
                               self.n3_over_T, r0, steps)
            return r, float(np.max(np.abs(r)))

        return psi0 + integral(_run_with_checked_step(run, self.substeps, h, r_max, bound), h)

    def to_control(self) -> control.TransferFunction:
        return self.linearised().to_control()


def nonlinear_second_heading(delta, h, K, T1, T2, T3, n3, delta0, psi0, r0, r_dot0, substeps=1) -> np.ndarray:
    """Heading of ``T1·T2·r'' + (T1+T2)·r' + r + n3·r³ = K·(δ + δ0 + T3·δ')`` by classical RK4.

    States ψ, r and z = T1·T2·r' − K·T3·δ (so δ' never has to be formed):
    ψ' = r, r' = (z + K·T3·δ)/(T1·T2), z' = K·(δ + δ0) − (T1 + T2)·r' − r − n3·r³;
    δ linear between samples, ``substeps`` RK4 steps per sample.
    """
    return _nonlinear_second_run(delta, h, K, T1, T2, T3, n3, delta0, psi0, r0, r_dot0, substeps)[0]


def _nonlinear_second_run(delta, h, K, T1, T2, T3, n3, delta0, psi0, r0, r_dot0, substeps=1):
    """(:func:`nonlinear_second_heading`, the largest |r| at the samples)."""
    # Python floats, as in nonlinear_rate: numpy scalars would slow the scalar loop tenfold
    h, K, T1, T2, T3, n3, delta0 = (float(v) for v in (h, K, T1, T2, T3, n3, delta0))
    d = np.asarray(delta, dtype=float).tolist()
    n = len(d)
    p, s, kt3 = T1 * T2, T1 + T2, K * T3
    psi, r, z = float(psi0), float(r0), p * float(r_dot0) - kt3 * d[0]
    out = [0.0] * n
    out[0] = psi
    peak = abs(r)
    k = h / substeps
    limit = 1e6

    for i in range(n - 1):
        u0, du = d[i], (d[i + 1] - d[i]) / substeps
        for j in range(substeps):
            ua = u0 + j * du
            um, ub = ua + 0.5 * du, ua + du
            # the four RK4 stages of f(r, z, u) = (r, rd, K·(u + δ0) − s·rd − r − n3·r³), rd = (z + K·T3·u)/p,
            # written out: a call per stage costs as much as its arithmetic
            b1 = (z + kt3 * ua) / p
            c1 = K * (ua + delta0) - s * b1 - r - n3 * r * r * r
            x = r + 0.5 * k * b1
            b2 = (z + 0.5 * k * c1 + kt3 * um) / p
            c2 = K * (um + delta0) - s * b2 - x - n3 * x * x * x
            a2 = x
            x = r + 0.5 * k * b2
            b3 = (z + 0.5 * k * c2 + kt3 * um) / p
            c3 = K * (um + delta0) - s * b3 - x - n3 * x * x * x
            a3 = x
            x = r + k * b3
            b4 = (z + k * c3 + kt3 * ub) / p
            c4 = K * (ub + delta0) - s * b4 - x - n3 * x * x * x
            psi += k * (r + 2.0 * (a2 + a3) + x) / 6.0
            r += k * (b1 + 2.0 * (b2 + b3) + b4) / 6.0
            z += k * (c1 + 2.0 * (c2 + c3) + c4) / 6.0
        if not (-limit < r < limit and -limit < z < limit):  # a diverging trial: hold the bound
            r = math.copysign(limit, r) if r == r else limit
            z = math.copysign(limit, z) if z == z else limit
        out[i + 1] = psi
        if not -peak <= r <= peak:
            peak = abs(r) if r == r else math.inf
    return np.array(out), peak


@dataclass(frozen=True)
class NonlinearSecondOrderModel(_Eq1Parameters):
    K: float
    T1: float
    T2: float
    T3: float
    n3: float
    rudder_offset: float = 0.0
    structure = NONLINEAR_SECOND
    n_params = 6

    def linearised(self) -> SecondOrderModel:
        """The model at r = 0: Eq. 1 with the same K, T1, T2, T3."""
        return SecondOrderModel(self.K, self.T1, self.T2, self.T3, self.rudder_offset)

    def substeps(self, h: float, r_max: float) -> int:
        """RK4 steps per sample so that the fastest local time constant spans ≥ 4 steps."""
        fast = 1.0 / max(min(abs(self.T1), abs(self.T2)), 1e-9)
        stiff = (1.0 + 3.0 * abs(self.n3) * r_max * r_max) / max(abs(self.T1 + self.T2), 1e-9)
        return int(min(max(math.ceil(4.0 * max(fast, stiff) * h), 1), 50))

    def heading(self, t, rudder, psi0: float, r0: float, r_dot0: float = 0.0, r_max: float | None = None):
        t = np.asarray(t, dtype=float)
        h = float(t[1] - t[0])
        rudder = np.asarray(rudder, dtype=float)
        bound = r_max is None
        if bound:
            r_max = _rate_bound(1.0, self.n3, self.K, rudder, self.rudder_offset, r0)
        # the samples pre-corrected as for the linear models (their piecewise-linear interpolant
        # integrates like the smooth rudder), so that at n3 = 0 this is Eq. 1 to RK4's O(Δt⁴)
        held = hold_corrected(rudder)

        def run(steps):
            return _nonlinear_second_run(held, h, self.K, self.T1, self.T2, self.T3, self.n3, self.rudder_offset,
                                         psi0, r0, r_dot0, steps)

        return _run_with_checked_step(run, self.substeps, h, r_max, bound)

    def to_control(self) -> control.TransferFunction:
        return self.linearised().to_control()


NomotoModel = FirstOrderModel | SecondOrderModel | NonlinearModel | NonlinearSecondOrderModel
