"""The data that flow between the core's stages: true trajectories and measured logs.

Everything is SI (s, rad); degrees appear only at the edges (CSV files, GUI).
A :class:`Trajectory` is what the simulator knows (true states and their
derivatives); a :class:`Log` is what a ship's sensors record and what the
identifiers consume, whether it came from the simulator or from a CSV file.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from workbench.ship.vessels import NomotoParams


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

    Optional (None when the simulator that made it does not model them):

    delta_env : rudder-equivalent yaw disturbance δ_e acting in Eq. 1 (wind,
        current, gusts and any rudder bias δ0), rad
    disturbance : the true lumped disturbance, rad/s³: the part of ψ''' the
        linear rudder model does not explain,
        ``ψ''' − (θ1·r' + θ2·r + θ3·δ' + θ4·δ) = [K·δ_e + r − H(r)]/(T1·T2)``
        (:func:`workbench.ship.model.unexplained_yaw`). The ESO's fourth state z4
        estimates ψ''' itself; z4 − θ·[z3, z2, δ', δ] estimates this.
    wave_psi : first-order wave-induced heading ψ_w, rad; the compass
        measures ψ + ψ_w (the ship's ψ above does not contain it)
    north, east : position, m (from heading and forward speed)
    saturated : the rudder command was clipped at the angle limit
    rate_limited : the rudder moved at the rate limit
    diverged : the simulation stopped because a state left its physical range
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
    delta_env: np.ndarray | None = None
    disturbance: np.ndarray | None = None
    wave_psi: np.ndarray | None = None
    north: np.ndarray | None = None
    east: np.ndarray | None = None
    saturated: np.ndarray | None = None
    rate_limited: np.ndarray | None = None
    diverged: np.ndarray | None = None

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


def true_columns(traj: Trajectory) -> dict[str, np.ndarray]:
    """The simulator's truth as extra log columns, in degrees (this edge) and metres.

    ``true_heading_deg`` etc. are the ship's states (without wave yaw or sensor
    error), ``delta_env_deg`` the rudder-equivalent disturbance, ``disturbance_deg_s3``
    the lumped disturbance, ``wave_heading_deg`` ψ_w, ``north_m``/``east_m`` the
    position and ``saturated``/``rate_limited`` the gear flags (0/1). Columns
    the trajectory does not carry are left out.
    """
    deg = np.rad2deg
    out = {"true_heading_deg": deg(traj.psi), "true_yaw_rate_deg_s": deg(traj.r),
           "true_yaw_accel_deg_s2": deg(traj.r_dot), "true_yaw_jerk_deg_s3": deg(traj.r_ddot),
           "true_rudder_deg": deg(traj.delta), "true_rudder_rate_deg_s": deg(traj.delta_dot)}
    optional = {"delta_env_deg": (traj.delta_env, deg), "disturbance_deg_s3": (traj.disturbance, deg),
                "wave_heading_deg": (traj.wave_psi, deg), "north_m": (traj.north, None),
                "east_m": (traj.east, None), "saturated": (traj.saturated, None),
                "rate_limited": (traj.rate_limited, None)}
    for name, (values, convert) in optional.items():
        if values is not None:
            out[name] = convert(values) if convert else np.asarray(values, dtype=float)
    return out
