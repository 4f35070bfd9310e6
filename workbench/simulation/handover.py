"""Changing the true ship under way: the Nomoto stream and the 3-DOF hull stream hand over mid-run.

The new simulator starts at the old one's next sample, so a recording runs on
without a gap or a jump:

* Nomoto → hull: heading ψ, yaw rate r, rudder δ, time and position carry
  over; the hull sails at its approach speed (u = 0) with the sway v that
  gives it the Nomoto ship's yaw acceleration r' (found by chord steps on
  ṙ(v) with the slope a21 of its linear model, :func:`workbench.ship.linearised.linearise`),
  so r' is continuous too unless no sway within half the speed reaches it.
* hull → Nomoto: the state [ψ, r, r', δ] of Eq. 1 carries over exactly (r' the
  hull's own), with time and position; the Nomoto ship then sails at constant speed.

Both ways the autopilot's memory (integral, filtered derivative, last
measurement) and a zigzag under way carry over, so the rudder command does
not jump either.
"""

from __future__ import annotations

import math

from workbench.ship.linearised import linearise
from workbench.simulation.hull_stream import HullSimulator
from workbench.simulation.streaming import StepSimulator


def _memory(old, new) -> None:
    new._controller = old._controller
    new._zigzag = old._zigzag


def _sway_for(hull, r: float, delta: float, r_dot: float) -> float:
    """The sway v at which ``hull`` (u = 0) has yaw acceleration ``r_dot``; 0 if none is near."""
    slope = linearise(hull).A[1, 0]
    v = 0.0
    for _ in range(50):
        miss = hull.accelerations(0.0, v, r, delta)[2] - r_dot
        if abs(miss) <= 1e-12 * (abs(r_dot) + abs(slope) * hull.speed):
            break
        v -= miss / slope
        if not (math.isfinite(v) and abs(v) < 0.5 * hull.speed):
            return 0.0  # a Nomoto state the hull cannot reach by sway alone: start it without drift
    return v


def nomoto_to_hull(old: StepSimulator, hull, **options) -> HullSimulator:
    """A :class:`HullSimulator` of ``hull`` continuing ``old`` (``options``: its constructor's keywords
    but ``x0``, ``t0`` and ``hull``)."""
    psi, r, r_dot, delta = (float(v) for v in old.state)
    speed = options.get("speed")
    hull = hull if speed is None else hull.at_speed(speed)
    v = _sway_for(hull, r, delta, r_dot)
    north, east = old.next_position
    options = dict(options, speed=None)  # (the hull is at its speed already)
    new = HullSimulator(old.params, old.dt, x0=[0.0, v, r, north, east, psi, delta], t0=old.t, hull=hull, **options)
    _memory(old, new)
    return new


def hull_to_nomoto(old: HullSimulator, params, **options) -> StepSimulator:
    """A :class:`StepSimulator` of ``params`` continuing the hull stream ``old`` (``options`` as
    :func:`nomoto_to_hull`)."""
    new = StepSimulator(params, old.dt, x0=old.state, t0=old.t, **options)
    new.reset(old.state, position=old.position)
    _memory(old, new)
    return new
