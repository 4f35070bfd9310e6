"""The spiral tests (Dieudonné's spiral, Bech's reverse spiral) and the pull-out: the steady r–δ curve.

With the manoeuvring term of Eq. 1, H(r) = n1·r + n3·r³, a steady turn has
r' = r'' = 0 and δ' = 0, so its rudder is

    δ(r) = H(r)/K = (n1·r + n3·r³)/K

(Norrbin's steady-state curve). For a directionally unstable ship (n1 < 0)
δ(r) falls through r = 0 and the curve is an S.

* **Dieudonné's spiral** (direct): the rudder is held at a sequence of
  angles, from hard over on one side to the other and back, each until the
  turn is steady; the steady r against δ traces the stable branches of the
  S only, and an unstable ship shows the hysteresis loop: the turn keeps
  its sense until the rudder passes ±δ_h, where the branch ends, and jumps.
* **Bech's reverse spiral**: a yaw-rate controller holds the turn rate near
  a sequence of set-points and the mean rudder is recorded; with enough
  gain it holds the unstable branch as well, so the pairs trace the whole S.

* **Pull-out**: midships after a steady turn; a stable ship's turn decays
  (on e^(−t/T1) for the linear model), an unstable one keeps the residual
  turn ±√(−n1/n3) where H(r) = 0.

All run the workbench's own simulator (:mod:`workbench.simulation`), gear
included; the tests compare the recorded pairs with δ(r) above.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.errors import InvalidParametersError
from workbench.experiments.manoeuvres import ConstantRudder
from workbench.ship.gear import RudderLimits, gear_params
from workbench.ship.vessels import NomotoParams
from workbench.simulation.stepping import run_chunk
from workbench.simulation.streaming import StepSimulator


@dataclass(frozen=True)
class SpiralResult:
    """Steady (or held) pairs of rudder angle (rad) and yaw rate (rad/s), in the order run."""

    delta: np.ndarray
    r: np.ndarray
    settled: np.ndarray  # the turn rate changed by less than the tolerance over the last tenth of the hold


def dieudonne_sequence(max_deg: float = 15.0, steps_deg=(8.0, 4.0, 2.0, 0.5, 0.0)) -> np.ndarray:
    """Rudder angles, deg: from +max down to −max and back up (each |δ| in ``steps_deg`` on the way)."""
    down = [max_deg, *steps_deg, *(-s for s in reversed(steps_deg) if s > 0), -max_deg]
    return np.array(down + [-d for d in down[1:]])


def dieudonne(params: NomotoParams, rudders_deg, hold_s: float, dt: float = 0.2,
              limits: RudderLimits | None = None, tolerance: float = 1e-4) -> SpiralResult:
    """Dieudonné's spiral: each rudder of ``rudders_deg`` held ``hold_s`` s, the ship going on from the last."""
    if not (np.isfinite(hold_s) and hold_s > 10 * dt):
        raise InvalidParametersError(f"hold_s must be more than 10·dt, got {hold_s!r}")
    rudders = np.deg2rad(np.asarray(rudders_deg, dtype=float))
    sim = StepSimulator(params, dt, excitation=ConstantRudder(float(np.rad2deg(rudders[0]))), limits=limits,
                        allow_unstable=True, speed=0.0)
    n = int(round(hold_s / dt))
    out_r, settled = [], []
    for d in rudders:
        sim.set_excitation(ConstantRudder(float(np.rad2deg(d))))
        traj = sim.step(n)
        tail = traj.r[-max(2, n // 10):]
        out_r.append(float(traj.r[-1]))
        settled.append(bool(np.ptp(tail) <= tolerance * max(abs(float(traj.r[-1])), 1e-6)))
    return SpiralResult(rudders, np.array(out_r), np.array(settled))


def bech(params: NomotoParams, rates, hold_s: float, gain_s: float, dt: float = 0.2,
         limits: RudderLimits | None = None, tolerance: float = 1e-4) -> SpiralResult:
    """Bech's reverse spiral: δ_c = k_r·(r_set − r) per sample (``gain_s`` = k_r, rad per rad/s) for each
    yaw-rate set-point of ``rates`` (rad/s), ``hold_s`` s each; records the steady r and rudder δ."""
    if not (np.isfinite(gain_s) and gain_s > 0):
        raise InvalidParametersError(f"gain_s must be a positive gain, got {gain_s!r}")
    plant = gear_params(params, limits)
    n = int(round(hold_s / dt))
    x = np.zeros(4)
    residual = None
    out_r, out_d, settled = [], [], []
    zero = np.zeros(1)
    for r_set in np.asarray(rates, dtype=float):
        history = np.empty(n)
        for k in range(n):
            command = np.array([gain_s * np.sign(plant.K) * (r_set - x[1])])
            chunk = run_chunk(plant, dt, x, "rudder", command, zero, zero, limits, residual=residual)
            if chunk.diverged_reason:
                raise InvalidParametersError(f"the reverse spiral's loop diverged at r_set {r_set:g} rad/s: "
                                             "raise gain_s")
            x, residual = chunk.x_end, chunk.residual
            history[k] = x[1]
        tail = history[-max(2, n // 10):]
        out_r.append(float(x[1]))
        out_d.append(float(x[3]))
        settled.append(bool(np.ptp(tail) <= tolerance * max(abs(float(x[1])), 1e-6)))
    return SpiralResult(np.array(out_d), np.array(out_r), np.array(settled))


@dataclass(frozen=True)
class PullOut:
    """Pull-out test: the turn rate after the rudder returns to midships at ``t_release`` (arrays from it)."""

    t: np.ndarray
    r: np.ndarray
    r_steady_turn: float
    residual_r: float  # the turn rate left at the end: 0 for a directionally stable ship


def pull_out(params: NomotoParams, rudder_deg: float = 20.0, turn_s: float = 600.0, after_s: float = 900.0,
             dt: float = 0.2, limits: RudderLimits | None = None) -> PullOut:
    """Pull-out test: ``rudder_deg`` until the turn is steady, then midships; a stable ship's turn rate
    decays to 0, an unstable one keeps a residual turn (the δ = 0 roots ±√(−n1/n3) of H(r) = 0)."""
    sim = StepSimulator(params, dt, excitation=ConstantRudder(rudder_deg), limits=limits, allow_unstable=True,
                        speed=0.0)
    turn = sim.step(int(round(turn_s / dt)))
    sim.set_excitation(ConstantRudder(0.0))
    after = sim.step(int(round(after_s / dt)))
    return PullOut(after.t - after.t[0], after.r, float(turn.r[-1]), float(after.r[-1]))


def dieudonne_mariner(rudders_deg, hold_s: float, dt: float = 0.5,
                      limits: RudderLimits | None = None) -> SpiralResult:
    """Dieudonné's spiral of the 3-DOF Mariner (:mod:`workbench.ship.mariner`): each rudder held ``hold_s``
    s from the state the last one left, the steady r recorded (its speed falls in the tighter turns)."""
    from workbench.simulation import hull

    x, out_r, settled = None, [], []
    for d in np.asarray(rudders_deg, dtype=float):
        run = hull.simulate(hold_s, dt, rudder_deg=float(d), limits=limits, x0=x)
        x = [run.u[-1], run.v[-1], run.r[-1], run.north[-1], run.east[-1], run.psi[-1], run.delta[-1]]
        tail = run.r[-max(2, run.r.size // 10):]
        out_r.append(float(run.r[-1]))
        settled.append(bool(np.ptp(tail) <= 1e-3 * max(abs(float(run.r[-1])), 1e-5)))
    return SpiralResult(np.deg2rad(np.asarray(rudders_deg, dtype=float)), np.array(out_r), np.array(settled))
