"""The data that flow between the core's stages: true trajectories and measured logs.

Everything is SI (s, rad); degrees appear only at the edges (CSV files, GUI).
A :class:`Trajectory` is what the simulator knows (true states and their
derivatives); a :class:`Log` is what a ship's sensors record and what the
identifiers consume, whether it came from the simulator or from a CSV file.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .vessels import NomotoParams


@dataclass(frozen=True)
class Trajectory:
    """True closed- or open-loop trajectory on a uniform time grid.

    Attributes (all 1-D arrays of the same length n)
    ----------
    t : s
    psi : true heading ψ, rad, unwrapped (not limited to [0, 2π))
    r : yaw rate ψ', rad/s
    r_dot : yaw acceleration ψ'', rad/s²
    r_ddot : ψ''', rad/s³ (the regression target of Eq. 29)
    delta : rudder angle δ, rad
    delta_dot : rudder rate δ', rad/s
    delta_cmd : commanded rudder δ_c, rad
    psi_set : heading set-point ψ_set, rad (NaN where none, e.g. zigzag)
    params : the vessel that produced it
    """

    t: np.ndarray
    psi: np.ndarray
    r: np.ndarray
    r_dot: np.ndarray
    r_ddot: np.ndarray
    delta: np.ndarray
    delta_dot: np.ndarray
    delta_cmd: np.ndarray
    psi_set: np.ndarray
    params: NomotoParams

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    def __len__(self) -> int:
        return len(self.t)


@dataclass(frozen=True)
class Log:
    """A measured heading/rudder log, the input of every identifier.

    Attributes
    ----------
    t : s, strictly increasing (uniform for logs the simulator writes)
    heading : measured heading, rad, unwrapped (continuous across 0/360°)
    rudder : measured rudder angle, rad
    rudder_cmd : commanded rudder, rad, or None
    heading_set : heading set-point, rad, or None
    meta : free-form description (source, vessel, sensor settings)
    speed : ship speed through the water, m/s, or None
    """

    t: np.ndarray
    heading: np.ndarray
    rudder: np.ndarray
    rudder_cmd: np.ndarray | None = None
    heading_set: np.ndarray | None = None
    meta: dict = field(default_factory=dict)
    speed: np.ndarray | None = None

    @property
    def dt(self) -> float:
        """Median sample interval, s."""
        return float(np.median(np.diff(self.t)))

    def __len__(self) -> int:
        return len(self.t)

    def slice(self, start: int, stop: int) -> "Log":
        """Samples ``start:stop`` as a new log."""
        cut = lambda a: None if a is None else a[start:stop]  # noqa: E731
        return Log(self.t[start:stop], self.heading[start:stop], self.rudder[start:stop],
                   cut(self.rudder_cmd), cut(self.heading_set), dict(self.meta), cut(self.speed))


def split_index(n: int, train_fraction: float = 0.6) -> int:
    """Index of the first validation sample for the article's 60/40 split (Step 4)."""
    return int(round(n * train_fraction))
