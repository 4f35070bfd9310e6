"""The digital autopilot and the zigzag switch of the per-sample loops, in one place.

:class:`SampledController` is the law that both per-sample loops run — the
Nomoto loop of :mod:`workbench.simulation.stepping` and the 3-DOF hull stream
of :mod:`workbench.simulation.hull_stream` — for one chunk: at sample k it
reads the heading the autopilot sees, ψ_m[k] = ψ[k] + n[k], and gives the
command δ_c[k] held over the step.

* heading, P (Eq. 5): u = sgn K·k_p·(ψ_set − ψ_m);
* PD: minus sgn K·k_d·ψ̇_f, the derivative filtered with T_f (backward
  Euler): ψ̇_f[k] = (T_f·ψ̇_f[k−1] + ψ_m[k] − ψ_m[k−1]) / (T_f + Δt);
* PID: plus the integral I, advanced with back-calculation anti-windup:
  I[k+1] = I[k] + Δt·(sgn K·k_i·(ψ_set − ψ_m) + (δ_c − u)/T_t);
* rudder: the given command; zigzag: ±δz, its sign flipped where the seen
  heading change reaches ±ψz.

δ_c is u clipped to the angle limit (saturated where they differ). The
zigzag also reverses within a step: :meth:`SampledController.switch` tells
the loop when the step just taken carried the seen heading through its
threshold, and the loop takes that step again in two parts
(:mod:`workbench.simulation.switching`).

The law is built as closures over locals, so a loop pays one call per sample
and no attribute look-ups. :func:`digital_law_map` is the same digital law
inside the limits written as matrices, for the vectorised stretches of
:mod:`workbench.simulation.stretch`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from workbench.ship.autopilot import Autopilot
from workbench.ship.vessels import NomotoParams


@dataclass(frozen=True)
class ControllerState:
    """Digital autopilot memory: integral I (rad), filtered derivative ψ̇_f (rad/s), last ψ_meas."""

    integral: float = 0.0
    derivative: float = 0.0
    last_meas: float | None = None


@dataclass(frozen=True)
class Zigzag:
    """Zigzag switching memory: rudder sign, initial heading, rudder and threshold (rad)."""

    sign: float
    psi0: float
    rudder: float
    threshold: float


class SampledController:
    """The per-sample law of one chunk (see the module docstring).

    ``p`` gives k_p and the sign of K, ``kind`` is ``"heading"``, ``"rudder"`` or ``"zigzag"``,
    ``max_angle`` the gear's angle limit (rad, ``math.inf`` for none); ``controller`` and ``zigzag``
    the memory the previous chunk left (:meth:`memory` gives it back after this one).

    * ``command(drive, meas) -> (δ_c, u)``: the command at a sample, after and before the angle
      limit; ``drive`` is ψ_set (heading) or δ_c (rudder), ignored by the zigzag.
    * ``switch(psi, seen) -> None | (level, direction, new command)``: after the step to ``psi``
      (``seen`` the error held over it), whether the zigzag reversed within the step; if so the
      heading ``level`` the reversal happens at, the ``direction`` it was crossed in (+1 up, −1
      down) and the reversed command, limited. The controller takes the reversal.
    """

    __slots__ = ("command", "switch", "_memory")

    def __init__(self, p: NomotoParams, h: float, autopilot: Autopilot, kind: str, max_angle: float,
                 controller: ControllerState = ControllerState(), zigzag: Zigzag | None = None):
        if kind not in ("heading", "rudder", "zigzag"):
            raise ValueError(f"kind must be 'heading', 'rudder' or 'zigzag', got {kind!r}")
        sign_k = math.copysign(1.0, p.K)
        gain = sign_k * p.k_p
        use_d, use_i = autopilot.has_derivative, autopilot.has_integral
        k_d, k_i, t_f = autopilot.k_d, autopilot.k_i, autopilot.T_f
        t_t = autopilot.tracking_time(p.k_p)
        integral, deriv, last_meas = controller.integral, controller.derivative, controller.last_meas
        zig = zigzag or Zigzag(1.0, 0.0, 0.0, 0.0)
        zig_sign, zig_psi0, zig_threshold, zig_rudder = zig.sign, zig.psi0, zig.threshold, zig.rudder * sign_k

        def proportional(drive, meas):
            nonlocal last_meas
            u = gain * (drive - meas)
            last_meas = meas
            return (max_angle if u > max_angle else -max_angle if u < -max_angle else u), u

        def digital(drive, meas):
            nonlocal integral, deriv, last_meas
            u = gain * (drive - meas)
            if use_d:
                if last_meas is not None:
                    deriv = (t_f * deriv + (meas - last_meas)) / (t_f + h)
                u -= sign_k * k_d * deriv
            last_meas = meas
            if use_i:
                u += integral
            c = max_angle if u > max_angle else -max_angle if u < -max_angle else u
            if use_i:
                integral += h * (sign_k * k_i * (drive - meas) + (c - u) / t_t)
            return c, u

        def rudder(drive, meas):
            return (max_angle if drive > max_angle else -max_angle if drive < -max_angle else drive), drive

        def zigzag_command(drive, meas):
            nonlocal zig_sign
            change = meas - zig_psi0
            if zig_sign > 0 and change >= zig_threshold:
                zig_sign = -1.0
            elif zig_sign < 0 and change <= -zig_threshold:
                zig_sign = 1.0
            u = zig_sign * zig_rudder
            return (max_angle if u > max_angle else -max_angle if u < -max_angle else u), u

        def switch(psi, seen):
            nonlocal zig_sign
            level = zig_psi0 - seen + zig_sign * zig_threshold  # ψ where the seen change reaches ±ψz
            if (psi - level) * zig_sign < 0.0:
                return None
            direction = zig_sign
            zig_sign = -zig_sign
            new = zig_sign * zig_rudder
            return level, direction, max_angle if new > max_angle else -max_angle if new < -max_angle else new

        def memory():
            return (ControllerState(integral, deriv, last_meas),
                    replace(zigzag, sign=zig_sign) if zigzag is not None else None)

        if kind == "heading":
            self.command = digital if use_d or use_i else proportional
        else:
            self.command = rudder if kind == "rudder" else zigzag_command
        self.switch = switch
        self._memory = memory

    def memory(self) -> tuple[ControllerState, Zigzag | None]:
        """The autopilot's and the zigzag's memory now (the zigzag None if none was given)."""
        return self._memory()


def digital_law_map(p: NomotoParams, h: float, autopilot: Autopilot):
    """:class:`SampledController`'s heading law inside the limits, as a linear map.

    On the loop state z = [ψ, r, r', δ, ψ̇_f, I, ψ_m,prev] and the inputs w = [ψ_set, n, δ_e, N, N̂]
    (ψ_m = ψ + n the heading the autopilot sees; δ_e, N, N̂ only reach the plant): the command
    δ_c = u_z·z + u_w·w, and the controller's rows of the next state, [ψ̇_f, I, ψ_m][k+1] =
    m·z[k] + b·w[k] — the backward-Euler derivative, the forward-Euler integral (its
    anti-windup term is zero inside the limits) and the measurement kept for the next
    difference. Returns (m 3×7, b 3×5, u_z, u_w).
    """
    sign_k = math.copysign(1.0, p.K)
    gain = sign_k * p.k_p
    m, b = np.zeros((3, 7)), np.zeros((3, 5))
    if autopilot.has_derivative:  # ψ̇_f' = α·ψ̇_f + β·(ψ + n − ψ_m,prev)
        alpha, beta = autopilot.T_f / (autopilot.T_f + h), 1.0 / (autopilot.T_f + h)
        m[0, [0, 4, 6]] = beta, alpha, -beta
        b[0, 1] = beta
    else:
        m[0, 4] = 1.0
    u_z, u_w = np.zeros(7), np.zeros(5)
    u_z[0], u_w[0], u_w[1] = -gain, gain, -gain
    if autopilot.has_derivative:
        u_z -= sign_k * autopilot.k_d * m[0]
        u_w -= sign_k * autopilot.k_d * b[0]
    m[1, 5] = 1.0
    if autopilot.has_integral:
        u_z[5] = 1.0
        step = h * sign_k * autopilot.k_i
        m[1, 0], b[1, 0], b[1, 1] = -step, step, -step
    m[2, 0], b[2, 1] = 1.0, 1.0
    return m, b, u_z, u_w
