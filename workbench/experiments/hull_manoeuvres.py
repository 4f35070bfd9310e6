"""Standard manoeuvres of the 3-DOF hull (:mod:`workbench.ship.mmg`): zigzag and turning circle.

The rudder follows its order through a rate-limited gear (SOLAS II-1
Reg. 29's 65°/28 s at full scale, √λ faster at model scale λ); the zigzag
reverses the order when the heading passes ±amplitude (MSC.137(76) §4.2.6
and MSC/Circ.1053: the first execute is the initial order). Measures:
overshoots (the heading beyond ±amplitude after each reversal), and the
turning circle's advance, transfer and tactical diameter in ship lengths,
with the speed and drift angle of the steady turn — the quantities a
Nomoto model cannot give (speed loss, drift) beside the heading it can.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workbench.errors import InvalidParametersError
from workbench.ship import mmg

#: SOLAS II-1 Reg. 29.3.2: 35° to 30° on the other side in 28 s, full scale.
SOLAS_RATE = math.radians(65.0 / 28.0)


def gear_rate(ship: mmg.MMGShip, full_scale_length: float = 320.0) -> float:
    """The SOLAS rudder rate at the ship's scale, rad/s (Froude: time scales with √λ)."""
    return SOLAS_RATE * math.sqrt(full_scale_length / ship.L)


@dataclass(frozen=True)
class Zigzag3DOF:
    """A zigzag run of the 3-DOF hull and its measures (angles in degrees, times in s)."""

    run: mmg.MMGRun
    order: np.ndarray          # rudder order, rad
    overshoots_deg: tuple      # first, second, …
    reversals_s: tuple         # times of the executes after the initial order


def zigzag(ship: mmg.MMGShip, amplitude_deg: float, speed: float, *, duration_s: float,
           dt: float = 0.02, rate: float | None = None, first: int = 1) -> Zigzag3DOF:
    """An ``amplitude``/``amplitude`` zigzag from a straight run at ``speed`` (m/s), rudder first to
    starboard (``first`` = 1) or port (−1). The order is decided per sample; the rudder moves at
    most ``rate`` rad/s (default :func:`gear_rate`)."""
    if not (math.isfinite(amplitude_deg) and 0 < amplitude_deg <= 35):
        raise InvalidParametersError(f"amplitude must be in (0, 35]°, got {amplitude_deg!r}")
    rate = gear_rate(ship) if rate is None else float(rate)
    amp = math.radians(amplitude_deg)
    t = np.arange(0.0, duration_s + dt / 2, dt)
    order = np.zeros_like(t)
    delta = np.zeros_like(t)
    sign = float(first)
    reversals = []
    # The rudder is decided from the heading one sample at a time, so the run is stepped here,
    # one RK4 step of the ship per sample with the rudder linear over it.
    n = mmg.self_propulsion_revs(ship, speed)
    inverse = np.linalg.inv(mmg._mass_matrix(ship))
    states = np.zeros((t.size, 6))
    x = np.array([speed, 0.0, 0.0, 0.0, 0.0, 0.0])
    states[0] = x
    for k in range(t.size - 1):
        psi = x[3]
        if sign * psi >= amp:
            sign = -sign
            reversals.append(float(t[k]))
        order[k] = sign * amp
        delta[k + 1] = delta[k] + float(np.clip(order[k] - delta[k], -rate * dt, rate * dt))
        x = mmg.rk4_step(ship, inverse, x, delta[k], delta[k + 1], n, dt)
        states[k + 1] = x
    order[-1] = sign * amp
    run = mmg.MMGRun(t, *states.T[[0, 1, 2, 3]], states[:, 4], states[:, 5], delta)
    return Zigzag3DOF(run, order, tuple(overshoots(t, run.psi, amp, reversals)), tuple(reversals))


def overshoots(t, psi, amplitude: float, reversals) -> list[float]:
    """Overshoot after each reversal, degrees: the heading's excursion past ±amplitude until the next."""
    out = []
    edges = list(reversals) + [float(t[-1]) + 1.0]
    for start, stop in zip(edges[:-1], edges[1:]):
        part = (t >= start) & (t < stop)
        if not part.any() or stop > t[-1]:
            break
        seg = psi[part]
        peak = seg.max() if seg[0] > 0 else -seg.min()
        out.append(math.degrees(peak - amplitude))
    return out


@dataclass(frozen=True)
class TurningCircle3DOF:
    """Turning-circle measures in ship lengths, with the steady turn's speed ratio and drift."""

    advance_L: float
    transfer_L: float
    tactical_diameter_L: float
    steady_r_prime: float     # r·L/U of the steady turn
    speed_ratio: float        # steady U / approach U
    drift_deg: float          # steady drift angle β


def turning_circle(ship: mmg.MMGShip, rudder_deg: float, speed: float, *, duration_s: float | None = None,
                   dt: float = 0.05, rate: float | None = None) -> TurningCircle3DOF:
    """The turning circle at ``rudder_deg`` (positive: starboard) from a straight run at ``speed``."""
    rate = gear_rate(ship) if rate is None else float(rate)
    duration = 60.0 * ship.L / speed if duration_s is None else float(duration_s)
    t = np.arange(0.0, duration, dt)
    target = math.radians(rudder_deg)
    delta = np.sign(target) * np.minimum(rate * t, abs(target))
    run = mmg.simulate(ship, t, delta, speed)
    turned = np.abs(run.psi)
    if turned[-1] < math.pi:
        raise InvalidParametersError(f"the ship turned only {math.degrees(turned[-1]):.0f}° in {duration:g} s")
    i90, i180 = int(np.argmax(turned >= math.pi / 2)), int(np.argmax(turned >= math.pi))
    return TurningCircle3DOF(
        advance_L=float(run.north[i90] / ship.L), transfer_L=float(abs(run.east[i90]) / ship.L),
        tactical_diameter_L=float(abs(run.east[i180]) / ship.L),
        steady_r_prime=float(abs(run.r[-1]) * ship.L / run.speed[-1]),
        speed_ratio=float(run.speed[-1] / speed), drift_deg=float(math.degrees(abs(run.drift_angle[-1]))))
