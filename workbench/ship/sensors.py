"""Sensor model: what a gyro compass and a rudder angle indicator record.

The compass sees the ship's heading plus any wave-induced yaw
(:mod:`workbench.ship.environment`). White Gaussian noise on heading and rudder (σ in degrees, the article's
"simulated disturbances using a Gaussian distribution", §4.1) and optional
heading outlier spikes, all seeded. The same heading error is fed to the
autopilot (Eq. 5 uses the *measured* heading) and written to the log.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from workbench.errors import InvalidParametersError
from workbench.data.records import Log, Trajectory


@dataclass(frozen=True)
class SensorModel:
    """Heading and rudder sensors: white Gaussian noise plus heading outlier spikes.

    Attributes
    ----------
    heading_sigma_deg, rudder_sigma_deg : noise standard deviations, degrees.
    outlier_fraction : share of heading samples hit by a spike (exactly
        round(fraction·n) samples, at random positions).
    outlier_size_deg : (min, max) spike size, degrees; random sign.
    seed : random generator seed.
    wrap_heading : the log's file should store heading mod 360° (the Log
        itself stays unwrapped; this is a flag in ``Log.meta``).
    """

    heading_sigma_deg: float = 0.0
    rudder_sigma_deg: float = 0.0
    outlier_fraction: float = 0.0
    outlier_size_deg: tuple[float, float] = (5.0, 20.0)
    seed: int = 0
    wrap_heading: bool = False

    def __post_init__(self):
        for name in ("heading_sigma_deg", "rudder_sigma_deg"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise InvalidParametersError(f"{name} must be a finite number ≥ 0, got {value!r}")
        if not 0 <= self.outlier_fraction < 1:
            raise InvalidParametersError(f"outlier_fraction must be in [0, 1), got {self.outlier_fraction!r}")
        lo, hi = self.outlier_size_deg
        if not 0 <= lo <= hi < np.inf:
            raise InvalidParametersError(f"outlier_size_deg must be (min, max) with 0 ≤ min ≤ max, "
                                         f"got {self.outlier_size_deg!r}")
        object.__setattr__(self, "outlier_size_deg", (float(lo), float(hi)))

    def draw(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Heading and rudder errors for n samples, rad (same seed → same errors)."""
        rng = np.random.default_rng(self.seed)
        heading = np.deg2rad(self.heading_sigma_deg) * rng.standard_normal(n)
        rudder = np.deg2rad(self.rudder_sigma_deg) * rng.standard_normal(n)
        n_out = int(round(self.outlier_fraction * n))
        if n_out:
            where = rng.choice(n, size=n_out, replace=False)
            size = rng.uniform(*self.outlier_size_deg, n_out) * rng.choice([-1.0, 1.0], n_out)
            heading[where] += np.deg2rad(size)
        return heading, rudder

    def describe(self) -> str:
        text = f"heading noise σ {self.heading_sigma_deg:g}°, rudder noise σ {self.rudder_sigma_deg:g}°"
        if self.outlier_fraction:
            lo, hi = self.outlier_size_deg
            text += f", {100 * self.outlier_fraction:g} % heading outliers of {lo:g}–{hi:g}°"
        return text + f" (seed {self.seed})"


def sensor_readings(traj: Trajectory, heading_err, rudder_err) -> tuple[np.ndarray, np.ndarray]:
    """(heading, rudder) the sensors read along ``traj`` with these errors, rad, without a log's
    metadata (what a live loop needs every chunk). The compass measures the ship's heading plus
    the wave-induced yaw ψ_w."""
    heading = traj.psi if traj.wave_psi is None else traj.psi + traj.wave_psi
    return heading + heading_err, traj.delta + rudder_err


def measure(traj: Trajectory, sensor: SensorModel, errors=None) -> Log:
    """The log the sensors record along ``traj``.

    ``errors`` = (heading error, rudder error) in rad, as from
    ``sensor.draw(len(traj))``; drawn here when None. Pass the same heading
    error that the autopilot saw (``psi_noise``) so the log and the loop agree.
    """
    heading_err, rudder_err = sensor.draw(len(traj)) if errors is None else errors
    heading, rudder = sensor_readings(traj, heading_err, rudder_err)
    has_set = not np.all(np.isnan(traj.psi_set))
    meta = {"source": "simulation", "vessel": traj.params.name, "params": traj.params.as_dict(),
            "sensor": asdict(sensor), "sensor_description": sensor.describe(),
            "heading_wrapped": bool(sensor.wrap_heading),
            # A live chunk may hold one sample, which has no interval of its own.
            "dt": traj.dt if len(traj) > 1 else None}
    return Log(t=traj.t, heading=heading, rudder=rudder,
               rudder_cmd=traj.delta_cmd.copy(), heading_set=traj.psi_set.copy() if has_set else None,
               meta=meta)
