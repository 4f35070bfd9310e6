"""Wind, current and waves acting on the heading loop.

Two kinds of outside influence, as in Fossen's *Handbook of Marine Craft
Hydrodynamics and Motion Control* (2011, §8.2 and §10.2):

* A **yaw disturbance** δ_e, expressed as the rudder angle whose yaw moment
  it equals (it enters Eq. 1 as δ0: ``T1·T2·r'' + (T1+T2)·r' + H(r) =
  K·(δ + δ_e + T3·δ')``): a constant offset (steady wind or current), a slow
  sinusoidal variation, and wind gusts — a first-order Gauss–Markov process
  ``b' = −b/T_g + w`` of standard deviation σ_g, sampled exactly
  (``b[k+1] = a·b[k] + √(1 − a²)·σ_g·ν``, a = e^{−Δt/T_g}).
* **First-order wave-induced yaw** ψ_w, added to the heading the compass
  measures (the ship's low-frequency heading ψ of Eq. 1 does not contain it),
  from the linear second-order wave response model (Fossen 2011, Eq. 8.96)::

      ψ_w = K_w·s / (s² + 2λω0·s + ω0²) · w,    w unit white noise

  with peak frequency ω0, damping λ and K_w = 2λω0σ_w. Its variance is
  ``(1/2π)∫|h(jω)|² dω = K_w²/(4λω0) = λω0σ_w²``; this module sets
  σ_w = σ_ψw/√(λω0) so that ``heading_std_deg`` is the heading's standard
  deviation. The two states are sampled exactly (discrete covariance by Van
  Loan's matrix exponential) and start from the stationary distribution.

:class:`EnvironmentStream` produces both chunk by chunk; with the same seed,
consecutive chunks equal one long run. Beyond a few samples a chunk is
filtered without a Python loop: the gust's AR(1) recursion and the wave's
complex mode (η[k+1] = μ·η[k] + g·ν[k], ψ_w = 2·Re(v·η)) are each one
first-order IIR filter, equal to the state recursion to rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.linalg
from scipy.signal import lfilter

from workbench.simulation.discrete import make_recursion, run, van_loan
from workbench.data import checks
from workbench.errors import InvalidParametersError


def _check(name: str, value: float, positive: bool = False) -> float:
    return checks.positive(name, value) if positive else checks.non_negative(name, value)


@dataclass(frozen=True)
class Environment:
    """Yaw disturbance and waves (degrees and seconds at this edge; SI inside).

    Attributes
    ----------
    offset_deg : constant rudder-equivalent yaw disturbance, deg (signed)
    variation_deg, variation_period_s : slow sinusoidal part of the disturbance
    gust_deg, gust_time_s : wind-gust standard deviation (deg) and correlation time (s)
    wave_std_deg : standard deviation of the wave-induced heading, deg (0: no waves)
    wave_frequency : peak frequency ω0 of the wave response, rad/s (Fossen: 0.3–1.3)
    wave_damping : relative damping λ (Fossen: 0.05–0.2)
    seed : random seed of the gusts and waves
    """

    offset_deg: float = 0.0
    variation_deg: float = 0.0
    variation_period_s: float = 600.0
    gust_deg: float = 0.0
    gust_time_s: float = 20.0
    wave_std_deg: float = 0.0
    wave_frequency: float = 0.8
    wave_damping: float = 0.1
    seed: int = 0

    def __post_init__(self):
        if not np.isfinite(self.offset_deg):
            raise InvalidParametersError(f"offset_deg must be finite, got {self.offset_deg!r}")
        for name in ("variation_deg", "gust_deg", "wave_std_deg"):
            _check(name, getattr(self, name))
        for name in ("variation_period_s", "gust_time_s", "wave_frequency", "wave_damping"):
            _check(name, getattr(self, name), positive=True)

    @property
    def is_calm(self) -> bool:
        return not (self.offset_deg or self.variation_deg or self.gust_deg or self.wave_std_deg)

    def describe(self) -> str:
        if self.is_calm:
            return "calm"
        parts = []
        if self.offset_deg or self.variation_deg:
            text = f"yaw disturbance {self.offset_deg:g}° rudder-equivalent"
            if self.variation_deg:
                text += f" ± {self.variation_deg:g}° over {self.variation_period_s:g} s"
            parts.append(text)
        if self.gust_deg:
            parts.append(f"gusts σ {self.gust_deg:g}° ({self.gust_time_s:g} s)")
        if self.wave_std_deg:
            parts.append(f"wave yaw σ {self.wave_std_deg:g}° at ω0 {self.wave_frequency:g} rad/s, "
                         f"λ {self.wave_damping:g}")
        return ", ".join(parts) + f" (seed {self.seed})"


CALM = Environment()


def wave_model(omega0: float, damping: float, heading_std: float):
    """(A, B, C) of the wave response ψ_w = K_w·s/(s² + 2λω0·s + ω0²)·w, state [ξ, ξ'], ψ_w = ξ'.

    ``heading_std`` is σ_ψw in rad; K_w = 2λω0σ_w with σ_w = σ_ψw/√(λω0).
    """
    sigma_w = heading_std / math.sqrt(damping * omega0)
    k_w = 2.0 * damping * omega0 * sigma_w
    a = np.array([[0.0, 1.0], [-omega0 ** 2, -2.0 * damping * omega0]])
    b = np.array([0.0, k_w])
    c = np.array([0.0, 1.0])
    return a, b, c


def wave_variance(omega0: float, damping: float, heading_std: float) -> float:
    """Analytic variance of ψ_w: K_w²/(4λω0), rad² (the spectrum integrated in closed form)."""
    sigma_w = heading_std / math.sqrt(damping * omega0)
    k_w = 2.0 * damping * omega0 * sigma_w
    return k_w ** 2 / (4.0 * damping * omega0)


def _wave_discrete(omega0: float, damping: float, heading_std: float, dt: float):
    """Φ, a square root L of the discrete noise covariance Qd, and the stationary covariance P∞."""
    a, b, _ = wave_model(omega0, damping, heading_std)
    phi, qd = van_loan(a, np.outer(b, b), dt)
    p_inf = scipy.linalg.solve_continuous_lyapunov(a, -np.outer(b, b))
    # Qd is positive semi-definite; an eigen square root tolerates its tiny eigenvalue.
    w, v = np.linalg.eigh(qd)
    root = v * np.sqrt(np.clip(w, 0.0, None))
    return phi, root, p_inf


#: Chunks up to this many samples are filtered by a plain loop (cheaper than set-up of a vectorised filter).
_SHORT = 24


@dataclass(frozen=True)
class _WaveMode:
    """The wave recursion x[k+1] = Φ·x[k] + L·ν[k] as its one complex mode (underdamped, λ < 1):
    η[k+1] = μ·η[k] + g·ν[k], ψ_w[k] = 2·Re(v·η[k]), η = first row of V⁻¹·x."""

    mu: complex
    g: np.ndarray       # 2 complex input weights
    out: complex        # v: the heading's entry of the mode's eigenvector
    back: np.ndarray    # the mode's eigenvector (x = 2·Re(back·η))
    to_mode: np.ndarray  # first row of V⁻¹


def _wave_mode(rec) -> _WaveMode | None:
    """The complex mode of the wave recursion, or None (real poles: λ ≥ 1, or a defective pair)."""
    modes = rec.modes
    if modes is None or np.all(modes.lam.imag == 0):
        return None
    i = int(np.argmax(modes.lam.imag))
    return _WaveMode(complex(modes.lam[i]), modes.b_modal[i].copy(), complex(modes.vecs[1, i]),
                     modes.vecs[:, i].copy(), modes.inv[i].copy())


@lru_cache(maxsize=32)
def _wave_parts(omega0: float, damping: float, heading_std: float, dt: float):
    """The wave recursion, its complex mode and the Cholesky factor of P∞ that draws its start
    (computed once per setting: a slider moved back and forth, or a new stream, reuses them)."""
    phi, root, p_inf = _wave_discrete(omega0, damping, heading_std, dt)
    rec = make_recursion(phi, root)
    return rec, _wave_mode(rec), np.linalg.cholesky(p_inf + 1e-30 * np.eye(2))


class EnvironmentStream:
    """Rudder-equivalent disturbance δ_e and wave heading ψ_w, chunk by chunk, rad."""

    def __init__(self, environment: Environment, dt: float):
        self.dt = float(dt)
        self.set_environment(environment)

    def set_environment(self, environment: Environment) -> None:
        """Change the environment; the gust and wave processes restart from their seeds."""
        self.environment = environment
        env = environment
        self._gust_a = math.exp(-self.dt / env.gust_time_s)
        if env.wave_std_deg:
            self._wave, self._wave_mode, self._wave_start = _wave_parts(
                env.wave_frequency, env.wave_damping, math.radians(env.wave_std_deg), self.dt)
        else:
            self._wave = self._wave_mode = None
        self.reset()

    def reset(self) -> None:
        env = self.environment
        self._rng_gust = np.random.default_rng([int(env.seed), 1])
        self._rng_wave = np.random.default_rng([int(env.seed), 2])
        sigma = math.radians(env.gust_deg)
        self._gust = sigma * float(self._rng_gust.standard_normal()) if sigma else 0.0
        if self._wave is not None:
            self._wave_state = self._wave_start @ self._rng_wave.standard_normal(2)
        else:
            self._wave_state = np.zeros(2)

    def take(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """δ_e and ψ_w at the sample times ``t`` (consecutive chunks continue the processes)."""
        env = self.environment
        t = np.asarray(t, dtype=float)
        n = t.size
        delta_e = np.full(n, math.radians(env.offset_deg))
        if env.variation_deg:
            delta_e += math.radians(env.variation_deg) * np.sin(2 * np.pi * t / env.variation_period_s)
        if env.gust_deg:
            a = self._gust_a
            drive = math.radians(env.gust_deg) * math.sqrt(1.0 - a * a) * self._rng_gust.standard_normal(n)
            # b[0] = current state; b[k+1] = a·b[k] + drive[k]
            if n > _SHORT:  # the AR(1) recursion as one IIR filter
                gust, _ = lfilter([0.0, 1.0], [1.0, -a], drive, zi=[self._gust])
                self._gust = a * gust[-1] + drive[-1]
            else:  # a live stream's few samples: a plain loop costs less than lfilter's set-up
                g, values = self._gust, []
                for w in drive.tolist():
                    values.append(g)
                    g = a * g + w
                self._gust, gust = g, np.array(values)
            delta_e += gust
        if self._wave is None:
            return delta_e, np.zeros(n)
        nu = self._rng_wave.standard_normal((n, 2))
        if n > _SHORT and self._wave_mode is not None:
            return delta_e, self._wave_filtered(nu)
        if n > _SHORT:
            xi, self._wave_state = run(self._wave, nu.T, self._wave_state)
            return delta_e, xi[1].copy()
        (p00, p01), (p10, p11) = self._wave.m.tolist()
        (l00, l01), (l10, l11) = self._wave.b.tolist()
        x0, x1 = self._wave_state.tolist()
        values = []
        for v0, v1 in nu.tolist():
            values.append(x1)
            x0, x1 = p00 * x0 + p01 * x1 + l00 * v0 + l01 * v1, p10 * x0 + p11 * x1 + l10 * v0 + l11 * v1
        self._wave_state = np.array([x0, x1])
        return delta_e, np.array(values)

    def _wave_filtered(self, nu: np.ndarray) -> np.ndarray:
        """ψ_w over a chunk by the complex mode's first-order IIR filter (the state recursion
        exactly, to rounding, without a Python loop)."""
        mode = self._wave_mode
        eta0 = complex(mode.to_mode @ self._wave_state)
        forcing = nu @ mode.g
        eta, _ = lfilter([0.0, 1.0], [1.0, -mode.mu], forcing, zi=[eta0])
        self._wave_state = 2.0 * (mode.back * (mode.mu * eta[-1] + forcing[-1])).real
        return 2.0 * (mode.out * eta).real
