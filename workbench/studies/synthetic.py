"""Realistic simulated zigzag logs of a nonlinear ship, for the tests and the benchmark.

The ship is Norrbin's nonlinear Nomoto model ``T·r' + n1·r + n3·r³ = K·(δ + δ0)``
whose coefficients follow the speed U through the non-dimensional ones
(K = K'·U/L, T = T'·L/U, n3 = n3'·(L/U)²), so that in the form the
identifiers fit, ``r' = g·(δ + δ0) − a1·r − a3·r³``, g ∝ U², a1 ∝ U and
a3 ∝ 1/U. The speed falls in turns, ``τ_U·U' = U0/(1 + c_U·(r·L/U0)²) − U``.
The rudder follows a Z-manoeuvre (IMO zigzag: reverse to ∓δz when the
heading passes ±ψz from the initial course) through a rate-limited gear.
Measured: heading with wave-induced oscillation (three components around
the encounter period) and white noise, quantised; rudder with white noise,
quantised; speed. Integration by RK4 at a fine step, sampled at ``dt``.

The truth returned is the ship linearised at r = 0 at the mean speed of the
training part: g = K/T, a1 = n1/T (and T = n1/a1... as 1/a1 when n1 = ±1), a3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workbench.data.records import Log, split_index


@dataclass(frozen=True)
class NonlinearShip:
    """Non-dimensional Norrbin ship: K', T' (> 0), n1 (±1 or any real), n3' ≥ 0, length L (m), speed U0 (m/s)."""

    K_prime: float = 2.0
    T_prime: float = 2.5
    n1: float = 0.2
    n3_prime: float = 8.0
    length_m: float = 100.0
    speed_mps: float = 6.0
    speed_loss: float = 2.0      # c_U of the speed law
    speed_lag_s: float = 40.0    # τ_U

    def coefficients(self, U: float) -> tuple[float, float, float]:
        """(g, a1, a3) of r' = g·δ − a1·r − a3·r³ at speed U."""
        L = self.length_m
        K, T = self.K_prime * U / L, self.T_prime * L / U
        n3 = self.n3_prime * (L / U) ** 2
        return K / T, self.n1 / T, n3 / T


def zigzag_log(ship: NonlinearShip, angle_deg: float = 10.0, duration_s: float = 600.0, dt: float = 0.1,
               rate_limit_deg_s: float = 2.5, rudder_offset_deg: float = 0.3, wave_deg: float = 0.3,
               heading_noise_deg: float = 0.05, rudder_noise_deg: float = 0.1, quantum_deg: float = 0.1,
               seed: int = 0, fine_steps: int = 5, train_fraction: float = 0.6):
    """(Log with speed, truth dict) of a zigzag ``angle_deg``/``angle_deg`` (module docstring)."""
    rng = np.random.default_rng(seed)
    n = int(round(duration_s / dt)) + 1
    h = dt / fine_steps
    dz, psi_z = math.radians(angle_deg), math.radians(angle_deg)
    rate = math.radians(rate_limit_deg_s)
    d0 = math.radians(rudder_offset_deg)
    U0, L = ship.speed_mps, ship.length_m
    psi = r = 0.0
    U = U0
    delta = 0.0
    cmd = dz
    out = np.empty((n, 4))
    for k in range(n):
        out[k] = (psi, r, delta, U)
        for _ in range(fine_steps):
            if cmd > 0 and psi >= psi_z:
                cmd = -dz
            elif cmd < 0 and psi <= -psi_z:
                cmd = dz
            delta += max(-rate * h, min(rate * h, cmd - delta))
            g, a1, a3 = ship.coefficients(U)
            u = g * (delta + d0)

            def f(x):
                return u - a1 * x - a3 * x * x * x

            k1 = f(r)
            k2 = f(r + 0.5 * h * k1)
            k3 = f(r + 0.5 * h * k2)
            k4 = f(r + h * k3)
            r_new = r + h * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0
            psi += 0.5 * h * (r + r_new)
            r = r_new
            U += h * (U0 / (1.0 + ship.speed_loss * (r * L / U0) ** 2) - U) / ship.speed_lag_s
    t = dt * np.arange(n)
    # wave-induced heading oscillation: three components around an 8 s encounter period
    waves = sum(math.radians(wave_deg) / math.sqrt(3) * np.sin(2 * np.pi * t / p + rng.uniform(0, 2 * np.pi))
                for p in rng.uniform(6.0, 10.0, 3))
    q = math.radians(quantum_deg)
    heading = out[:, 0] + waves + math.radians(heading_noise_deg) * rng.standard_normal(n)
    rudder = out[:, 2] + math.radians(rudder_noise_deg) * rng.standard_normal(n)
    if q > 0:
        heading, rudder = q * np.round(heading / q), q * np.round(rudder / q)
    speed = out[:, 3] + 0.01 * rng.standard_normal(n)
    n_train = split_index(n, train_fraction)
    U_mean = float(np.mean(out[:n_train, 3]))
    g, a1, a3 = ship.coefficients(U_mean)
    truth = {"K_over_T": g, "n1_over_T": a1, "n3_over_T": a3, "T": 1.0 / a1 if a1 != 0 else math.inf,
             "speed_mean_mps": U_mean, "speed_drop": 1.0 - float(np.min(out[:, 3])) / U0,
             "rudder_offset": d0}
    log = Log(t, heading, rudder, meta={"source": "synthetic nonlinear zigzag", "zigzag_deg": angle_deg},
              speed=speed)
    return log, truth
