"""Heading set-points and manoeuvres that excite the steering loop.

The article (Zhu et al. 2022, Section 4) drives the P autopilot of Eq. 5,
``δ_c = sign(K)·k_p·(ψ_set − ψ)``, with a sinusoidal heading set-point and
gives neither its amplitude nor its period. A single sinusoid is not
persistently exciting for four parameters once the start-up transient has
died out (method.md §7), so this module also offers a multisine spanning the
ship's time constants, random set-point steps, the IMO zigzag manoeuvre and
open-loop random rudder steps (logs as other simulators or sea trials give).

Every excitation is a small frozen dataclass with

* ``kind``: ``"heading"`` (a set-point for the autopilot), ``"rudder"`` (an
  open-loop rudder command) or ``"zigzag"`` (open-loop command switched by
  the heading, handled by the simulator);
* ``setpoint(t)``: the heading set-point ψ_set(t), rad (NaN when none);
* ``rudder_command(t)`` for ``kind == "rudder"``: δ_c(t), rad;
* ``describe()``: a human-readable line in degrees and seconds.

Signals are pure functions of absolute time, so the live app can evaluate
them chunk by chunk and get the same values as one long run.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import ClassVar

import numpy as np

from workbench.errors import InvalidParametersError
from workbench.ship.autopilot import closed_loop_poles
from workbench.ship.gear import RudderLimits  # noqa: F401  (re-exported: it lived here first)
from workbench.ship.gear import require_positive as _positive
from workbench.ship.vessels import NomotoParams

#: Length of the blocks of random signs behind :class:`Steps` and :class:`RudderSteps`.
_SIGN_BLOCK = 1024


def _random_signs(seed: int, index: np.ndarray) -> np.ndarray:
    """±1 for each hold-interval index, a pure function of (seed, index).

    The signs come in blocks generated from ``(seed, block)`` so any index can
    be evaluated without drawing every earlier one.
    """
    index = np.asarray(index, dtype=np.int64)
    out = np.empty(index.shape)
    blocks = np.floor_divide(index, _SIGN_BLOCK)
    for block in np.unique(blocks):
        rng = np.random.default_rng([int(seed), int(block) + 2**31])
        signs = rng.choice([-1.0, 1.0], size=_SIGN_BLOCK)
        mask = blocks == block
        out[mask] = signs[index[mask] - block * _SIGN_BLOCK]
    return out


@dataclass(frozen=True)
class Sinusoid:
    """ψ_set(t) = A·sin(2π·t/P + φ), the article's excitation."""

    amplitude_deg: float = 10.0
    period_s: float = 400.0
    phase_rad: float = 0.0
    kind: ClassVar[str] = "heading"

    def __post_init__(self):
        _positive("amplitude_deg", self.amplitude_deg)
        _positive("period_s", self.period_s)

    def setpoint(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return np.deg2rad(self.amplitude_deg) * np.sin(2 * np.pi * t / self.period_s + self.phase_rad)

    def describe(self) -> str:
        return f"sinusoidal heading set-point, amplitude {self.amplitude_deg:g}°, period {self.period_s:g} s"


@lru_cache(maxsize=64)
def _multisine_layout(n_sines: int, t_min: float, t_max: float, seed: int):
    """Angular frequencies, phases and unit-peak scale of a multisine."""
    periods = np.geomspace(t_max, t_min, n_sines)
    omega = 2 * np.pi / periods
    phases = np.random.default_rng(seed).uniform(0, 2 * np.pi, n_sines)
    # The peak of a sum of incommensurate sines is a property of the signal,
    # not of the grid a caller evaluates it on: estimate it once, over ten
    # of the longest periods.
    grid = np.linspace(0.0, 10 * t_max, 200_001)
    peak = np.max(np.abs(np.sin(np.outer(grid, omega) + phases).sum(axis=1)))
    return omega, phases, 1.0 / peak


@dataclass(frozen=True)
class Multisine:
    """Sum of ``n_sines`` sines with periods log-spaced over ``band_s``, random phases.

    Scaled so that the peak of ψ_set is ``amplitude_deg`` (estimated over ten
    of the longest periods).
    """

    amplitude_deg: float = 10.0
    n_sines: int = 4
    band_s: tuple[float, float] = (30.0, 400.0)
    seed: int = 0
    kind: ClassVar[str] = "heading"

    def __post_init__(self):
        _positive("amplitude_deg", self.amplitude_deg)
        if int(self.n_sines) != self.n_sines or self.n_sines < 1:
            raise InvalidParametersError(f"n_sines must be a positive integer, got {self.n_sines!r}")
        t_min, t_max = self.band_s
        _positive("band_s[0]", t_min)
        _positive("band_s[1]", t_max)
        if t_min > t_max:
            raise InvalidParametersError(f"band_s must be (shortest, longest) period, got {self.band_s!r}")
        object.__setattr__(self, "band_s", (float(t_min), float(t_max)))

    def setpoint(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        omega, phases, scale = _multisine_layout(int(self.n_sines), *self.band_s, int(self.seed))
        total = np.zeros_like(t)
        for w, ph in zip(omega, phases):
            total += np.sin(w * t + ph)
        return np.deg2rad(self.amplitude_deg) * scale * total

    def describe(self) -> str:
        t_min, t_max = self.band_s
        return (f"multisine heading set-point, {self.n_sines} sines with periods {t_min:.4g}–{t_max:.4g} s "
                f"(log-spaced, random phases, seed {self.seed}), peak {self.amplitude_deg:g}°")


@dataclass(frozen=True)
class Steps:
    """Random ±amplitude heading set-point, a new sign every ``hold_s`` (a PRBS)."""

    amplitude_deg: float = 10.0
    hold_s: float = 200.0
    seed: int = 0
    kind: ClassVar[str] = "heading"

    def __post_init__(self):
        _positive("amplitude_deg", self.amplitude_deg)
        _positive("hold_s", self.hold_s)

    def setpoint(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        index = np.floor(t / self.hold_s).astype(np.int64)
        return np.deg2rad(self.amplitude_deg) * _random_signs(self.seed, index)

    def describe(self) -> str:
        return (f"random heading set-point steps ±{self.amplitude_deg:g}°, "
                f"held {self.hold_s:g} s (seed {self.seed})")


@dataclass(frozen=True)
class Zigzag:
    """IMO zigzag: rudder ±``rudder_deg``, reversed when the heading passes ±``heading_deg``.

    Open loop: the first rudder turns the ship to increasing heading (the
    rudder sign follows sign(K)); the simulator reverses it each time the
    heading change from the initial heading reaches the opposite threshold.
    """

    rudder_deg: float = 10.0
    heading_deg: float = 10.0
    kind: ClassVar[str] = "zigzag"

    def __post_init__(self):
        _positive("rudder_deg", self.rudder_deg)
        _positive("heading_deg", self.heading_deg)

    def setpoint(self, t: np.ndarray) -> np.ndarray:
        return np.full(np.shape(t), np.nan)

    def describe(self) -> str:
        return f"{self.rudder_deg:g}°/{self.heading_deg:g}° zigzag (rudder / heading-change threshold)"


@dataclass(frozen=True)
class RudderSteps:
    """Open-loop random ±amplitude rudder command, a new sign every ``hold_s``."""

    amplitude_deg: float = 10.0
    hold_s: float = 50.0
    seed: int = 0
    kind: ClassVar[str] = "rudder"

    def __post_init__(self):
        _positive("amplitude_deg", self.amplitude_deg)
        _positive("hold_s", self.hold_s)

    def setpoint(self, t: np.ndarray) -> np.ndarray:
        return np.full(np.shape(t), np.nan)

    def rudder_command(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        index = np.floor(t / self.hold_s).astype(np.int64)
        return np.deg2rad(self.amplitude_deg) * _random_signs(self.seed + 7919, index)

    def describe(self) -> str:
        return (f"open-loop random rudder steps ±{self.amplitude_deg:g}°, "
                f"held {self.hold_s:g} s (seed {self.seed})")


Excitation = Sinusoid | Multisine | Steps | Zigzag | RudderSteps


def slowest_period(params: NomotoParams) -> float:
    """2π/|p| for the closed-loop pole of smallest magnitude, s."""
    return float(2 * np.pi / np.min(np.abs(closed_loop_poles(params))))


def fastest_period(params: NomotoParams) -> float:
    """2π/|p| for the closed-loop pole of largest magnitude, s."""
    return float(2 * np.pi / np.max(np.abs(closed_loop_poles(params))))


def _four_digits(x: float) -> float:
    """Rounded to 4 significant digits, so printed settings reproduce the run."""
    return float(f"{x:.4g}")


def article_sinusoid(params: NomotoParams, amplitude_deg: float = 10.0) -> Sinusoid:
    """The article's sinusoidal set-point, with the choices it leaves open made explicit.

    Amplitude 10° (a moderate course change that keeps the rudder far from
    its limits), period 2π/|p_slow| where p_slow is the slowest closed-loop
    pole (cargo 404.4 s, patrol 27.43 s): the heading then follows the
    set-point with a clearly visible lag and amplitude change, so the
    response carries information about the loop's dynamics.
    """
    return Sinusoid(amplitude_deg=amplitude_deg, period_s=_four_digits(slowest_period(params)))


def default_excitation(params: NomotoParams, amplitude_deg: float = 10.0, seed: int = 0) -> Multisine:
    """A 4-sine set-point with periods from 2π/|p_fast| to 2π/|p_slow| of the closed loop.

    Cargo: 30.54–404.4 s; patrol: 2.001–27.43 s. The band spans every time constant
    of the loop, which makes the data persistently exciting for K, T1, T2, T3.
    """
    band = (_four_digits(fastest_period(params)), _four_digits(slowest_period(params)))
    return Multisine(amplitude_deg=amplitude_deg, n_sines=4, band_s=band, seed=seed)


NAMES = ("sinusoid", "multisine", "steps", "zigzag", "rudder-steps")


def from_name(name: str, params: NomotoParams, amplitude_deg: float | None = None,
              period_s: float | None = None, seed: int = 0) -> Excitation:
    """An excitation by name, with defaults suited to ``params``.

    Parameters
    ----------
    name : one of ``NAMES``.
    amplitude_deg : set-point amplitude (sinusoid, multisine peak, steps),
        rudder amplitude (rudder-steps), or both zigzag angles (a "20/20"
        zigzag for 20). Default 10°.
    period_s : the sinusoid's period; the multisine's longest period (its
        shortest stays at the default unless that is longer); a full up/down
        cycle of the steps (hold = period/2). Ignored by the zigzag.
    seed : random phases / signs.
    """
    amplitude = 10.0 if amplitude_deg is None else float(amplitude_deg)
    key = name.lower().replace("_", "-")
    if key == "sinusoid":
        base = article_sinusoid(params, amplitude)
        return base if period_s is None else Sinusoid(amplitude, float(period_s))
    if key == "multisine":
        base = default_excitation(params, amplitude, seed)
        if period_s is None:
            return base
        t_min = base.band_s[0] if base.band_s[0] < period_s else period_s / 10
        return Multisine(amplitude, base.n_sines, (t_min, float(period_s)), seed)
    if key == "steps":
        hold = slowest_period(params) / 2 if period_s is None else period_s / 2
        return Steps(amplitude, _four_digits(hold), seed)
    if key == "zigzag":
        return Zigzag(amplitude, amplitude)
    if key == "rudder-steps":
        # Hold long enough for the yaw rate to settle after each step.
        hold = params.T1 + params.T2 if period_s is None else period_s / 2
        return RudderSteps(amplitude, _four_digits(hold), seed)
    raise InvalidParametersError(f"unknown excitation {name!r}; choose one of {', '.join(NAMES)}")
