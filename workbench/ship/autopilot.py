"""Heading autopilots: the article's P (Eq. 5), and PD / PID with derivative filter and anti-windup.

All three act on the heading error e = ψ_set − ψ_meas with the loop sign
s = sign(K) of Eq. 5 (:attr:`NomotoParams.loop_gain`)::

    P    δ_c = s·k_p·e                                   (k_p of the vessel)
    PD   δ_c = s·(k_p·e − k_d·ψ̇_f)
    PID  δ_c = s·(k_p·e − k_d·ψ̇_f) + I,   I' = s·k_i·e + (sat(δ_c) − δ_c)/T_t

ψ̇_f = s/(T_f·s + 1)·ψ_meas is the filtered derivative of the *measured
heading* (not of the error, so a set-point step gives no derivative kick;
the closed-loop poles are the same). The integral is in rudder units and
uses back-calculation anti-windup (Åström & Hägglund, *Advanced PID
Control*, 2006, §3.5): when the command exceeds the rudder angle limit the
integrator is driven back at the rate 1/T_t, T_t = √(T_i·T_d) (T_i = k_p/k_i,
T_d = k_d/k_p; T_t = T_i without derivative action).

The simulator runs the controller digitally, once per sample with the
command held over the step: the derivative filter by backward Euler,
the integrator by forward Euler. :func:`closed_loop_matrix` and
:func:`closed_loop_poles` are the continuous-time linear loop (no limits,
H linearised with slope n1), which the digital loop approaches as Δt → 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from workbench.ship import model
from workbench.errors import InvalidParametersError, UnstableParametersError
from workbench.ship.vessels import NomotoParams

KINDS = ("p", "pd", "pid")


@dataclass(frozen=True)
class Autopilot:
    """Controller choice and the gains beyond the vessel's k_p.

    Attributes
    ----------
    kind : ``"p"`` (the article's), ``"pd"`` or ``"pid"``
    k_d : derivative gain, s (rad of rudder per rad/s of yaw rate)
    k_i : integral gain, 1/s (rad of rudder per rad·s of heading error)
    T_f : derivative filter time constant, s
    tracking_s : anti-windup tracking time T_t, s (None: √(T_i·T_d), or T_i
        without derivative action; ``math.inf`` switches anti-windup off)
    """

    kind: str = "p"
    k_d: float = 0.0
    k_i: float = 0.0
    T_f: float = 1.0
    tracking_s: float | None = None

    def __post_init__(self):
        kind = str(self.kind).lower()
        if kind not in KINDS:
            raise InvalidParametersError(f"unknown controller {self.kind!r}; choose one of {', '.join(KINDS)}")
        object.__setattr__(self, "kind", kind)
        for name in ("k_d", "k_i"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise InvalidParametersError(f"{name} must be a finite gain ≥ 0, got {value!r}")
        if not (np.isfinite(self.T_f) and self.T_f > 0):
            raise InvalidParametersError(f"T_f must be a positive time constant in seconds, got {self.T_f!r}")
        if self.tracking_s is not None and not self.tracking_s > 0:
            raise InvalidParametersError(f"tracking_s must be a positive time in seconds, got {self.tracking_s!r}")

    @property
    def has_derivative(self) -> bool:
        return self.kind in ("pd", "pid")

    @property
    def has_integral(self) -> bool:
        return self.kind == "pid"

    def tracking_time(self, k_p: float) -> float:
        """Anti-windup tracking time T_t = √(T_i·T_d), or T_i without derivative action, s."""
        if not self.has_integral or self.k_i == 0:
            return math.inf
        if self.tracking_s is not None:
            return float(self.tracking_s)
        t_i = k_p / self.k_i if k_p > 0 else 1.0 / self.k_i
        if self.has_derivative and self.k_d > 0 and k_p > 0:
            return math.sqrt(t_i * self.k_d / k_p)
        return t_i

    def describe(self, k_p: float) -> str:
        text = f"{self.kind.upper()} autopilot, k_p {k_p:g}"
        if self.has_derivative:
            text += f", k_d {self.k_d:g} s, T_f {self.T_f:g} s"
        if self.has_integral:
            text += f", k_i {self.k_i:g} 1/s (back-calculation anti-windup)"
        return text


P = Autopilot()


def suggested(params: NomotoParams, kind: str, damping: float = 0.8) -> Autopilot:
    """Gains a course starts from, by pole placement on the first-order Nomoto model.

    With T·r' + r = K·δ (T = T1 + T2 − T3) and δ = s·(k_p·e − k_d·r) the heading
    loop is ``T·ψ'' + (1 + |K|·k_d)·ψ' + |K|·k_p·ψ = |K|·k_p·ψ_set``, so
    ω_n = √(|K|·k_p/T) and k_d = (2ζ·√(T·|K|·k_p) − 1)/|K| gives damping ζ
    (0 when the P loop is already that damped). k_i = k_p·ω_n/10 (an
    integral ten times slower than the loop), T_f = T2/5. The vessel's k_p stays.
    """
    kind = kind.lower()
    if kind == "p":
        return P
    t, k = max(params.T_first_order, params.T2), abs(params.K)
    omega_n = math.sqrt(k * params.k_p / t)
    k_d = max(0.0, (2 * damping * math.sqrt(t * k * params.k_p) - 1.0) / k)
    k_i = params.k_p * omega_n / 10.0 if kind == "pid" else 0.0
    return Autopilot(kind, k_d=k_d, k_i=k_i, T_f=params.T2 / 5.0)


def closed_loop_matrix(params: NomotoParams, autopilot: Autopilot = P) -> np.ndarray:
    """System matrix of the continuous linear loop, state [ψ, r, r', δ (, z_f) (, I)].

    z_f is the derivative filter's state (ψ̇_f = (ψ − z_f)/T_f), I the integral.
    """
    a, b_cmd, _ = model.plant_matrices(params)
    s = math.copysign(1.0, params.K)
    n = 4 + autopilot.has_derivative + autopilot.has_integral
    out = np.zeros((n, n))
    out[:4, :4] = a
    # δ_c = k_row · state
    k_row = np.zeros(n)
    k_row[0] = -s * params.k_p
    i = 4
    if autopilot.has_derivative:
        k_row[0] -= s * autopilot.k_d / autopilot.T_f
        k_row[i] = s * autopilot.k_d / autopilot.T_f
        out[i, 0] = 1.0 / autopilot.T_f
        out[i, i] = -1.0 / autopilot.T_f
        i += 1
    if autopilot.has_integral:
        k_row[i] = 1.0
        out[i, 0] = -s * autopilot.k_i
    out[:4] += np.outer(b_cmd, k_row)
    return out


def closed_loop_poles(params: NomotoParams, autopilot: Autopilot = P) -> np.ndarray:
    """Eigenvalues of :func:`closed_loop_matrix`, 1/s, sorted by real part."""
    poles = np.linalg.eigvals(closed_loop_matrix(params, autopilot))
    return poles[np.argsort(poles.real)]


def is_stable(params: NomotoParams, autopilot: Autopilot = P) -> bool:
    return bool(np.all(closed_loop_poles(params, autopilot).real < 0))


def require_stable(params: NomotoParams, autopilot: Autopilot = P) -> np.ndarray:
    """The poles, or :class:`UnstableParametersError` naming the unstable ones and the controller."""
    poles = closed_loop_poles(params, autopilot)
    bad = poles[poles.real >= 0]
    if bad.size:
        raise UnstableParametersError(
            f"closed loop of {params.name!r} with the {autopilot.kind.upper()} autopilot is unstable: "
            f"pole(s) {model.format_poles(bad)} 1/s in the right half plane "
            f"(all poles: {model.format_poles(poles)}); lower the gains or check K",
            poles=poles,
        )
    return poles
