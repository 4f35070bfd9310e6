"""What the two streamed loops share: :class:`LoopStream`.

The live loop streams either the Nomoto model (:class:`workbench.simulation.streaming.StepSimulator`)
or a 3-DOF hull (:class:`workbench.simulation.hull_stream.HullSimulator`) as the true ship. Both are
the same digital steering loop around a different ship, so the loop's bookkeeping lives here once:
the sample clock, the stability check on the loop as simulated (:attr:`plant` with the autopilot),
the closed-loop poles, the divergence flag, and the manoeuvre and environment setters. A subclass
says what its linear plant is (:meth:`LoopStream._plant_for`) and how it steps.
"""

from __future__ import annotations

import numpy as np

from workbench.errors import InvalidParametersError
from workbench.ship import autopilot as ap
from workbench.ship.environment import Environment, EnvironmentStream
from workbench.ship.gear import RudderLimits
from workbench.ship.vessels import NomotoParams


class LoopStream:
    """The steering loop's clock, stability and manoeuvre, whatever ship it streams."""

    def _start_loop(self, params: NomotoParams, dt: float, t0: float, excitation, closed_loop: bool,
                    autopilot: ap.Autopilot, limits: RudderLimits | None, environment: Environment,
                    allow_unstable: bool) -> None:
        if not (np.isfinite(dt) and dt > 0):
            raise InvalidParametersError(f"dt must be positive, got {dt!r}")
        self.allow_unstable = bool(allow_unstable)
        self.dt, self.t0 = float(dt), float(t0)
        self.limits, self.autopilot = limits, autopilot
        self._check(params, autopilot, limits)
        self._params = params
        self.excitation, self.closed_loop = excitation, bool(closed_loop)
        self._env = EnvironmentStream(environment, self.dt)

    def _plant_for(self, params: NomotoParams, limits: RudderLimits | None) -> NomotoParams:
        """The linear ship the loop would simulate with these vessel parameters and this gear."""
        raise NotImplementedError

    # ------------------------------------------------------------------ properties

    @property
    def params(self) -> NomotoParams:
        return self._params

    @property
    def plant(self) -> NomotoParams:
        """The linear loop's ship with the gear's lag: what :attr:`poles` and the stability check read."""
        return self._plant_for(self._params, self.limits)

    @property
    def environment(self) -> Environment:
        return self._env.environment

    @property
    def t(self) -> float:
        """Time of the next sample, s."""
        return self.t0 + self._k * self.dt

    @property
    def position(self) -> tuple[float, float]:
        """(north, east) of the last sample, m."""
        return self._pos

    @property
    def poles(self) -> np.ndarray:
        """Closed-loop poles of the simulated loop (ship, gear lag, autopilot; continuous, linearised), 1/s."""
        return ap.closed_loop_poles(self.plant, self.autopilot)

    @property
    def unstable(self) -> bool:
        return not self._stable

    @property
    def diverged(self) -> str | None:
        """Why the simulation stopped (a state left its physical range), or None."""
        return self._diverged

    # ------------------------------------------------------------------ setters

    def _check(self, params: NomotoParams, autopilot: ap.Autopilot, limits: RudderLimits | None,
               plant: NomotoParams | None = None) -> None:
        """Stability of the loop as simulated: an unstable one is refused with
        UnstableParametersError (nothing changes) unless ``allow_unstable``; ``plant``, if already
        known, is ``_plant_for(params, limits)``."""
        plant = self._plant_for(params, limits) if plant is None else plant
        if self.allow_unstable:
            self._stable = ap.is_stable(plant, autopilot)
        else:
            ap.require_stable(plant, autopilot)
            self._stable = True

    def set_excitation(self, excitation, closed_loop: bool | None = None) -> None:
        """Change the manoeuvre from the next sample on (a zigzag starts from the current heading)."""
        self.excitation = excitation
        if closed_loop is not None:
            self.closed_loop = bool(closed_loop)
        self._zigzag = None

    def set_environment(self, environment: Environment) -> None:
        """Change wind, gusts and waves from the next sample on (the random processes restart)."""
        self._env.set_environment(environment)
