"""The steering gear as the simulator runs it: the lag T_m·δ' = δ_c − δ (Eq. 3) with rate and angle limits.

The command is clipped to ±δ_max and the rudder moves no faster than ±δ'_max
(:mod:`workbench.ship.gear`). Step by step, as :mod:`workbench.simulation.stepping`
takes it: while |δ_c − δ| ≤ T_m·δ'_max at a step's start the rudder follows the
lag (exactly, for the command held over the step or linear between samples);
beyond it the rudder ramps at the rate limit over the whole step, stopping at
the command. A continuous autopilot's step into a limit is the held-command
step (the simulator takes it again so), and a command that changed between
two samples (a zigzag's execute) changes at its own instant within the step
(:func:`switch_fractions` finds the instants from the measured rudder).

The limits come from the log's metadata (:func:`limits_from_meta`: a
simulated log or a workbench recording says which gear it ran) or, for a log
that does not say, are detected: the rate limit is fitted when the plain lag
leaves a residual (:mod:`workbench.identification.heading.gear`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar


@dataclass(frozen=True)
class GearLimits:
    """Angle limit ``max_angle`` (rad) and rate limit ``max_rate`` (rad/s) of the gear; inf: none."""

    max_angle: float = math.inf
    max_rate: float = math.inf
    source: str = "none"

    @property
    def active(self) -> bool:
        return math.isfinite(self.max_angle) or math.isfinite(self.max_rate)

    def describe(self) -> str:
        if not self.active:
            return f"no limits ({self.source})"
        angle = f"±{math.degrees(self.max_angle):.4g}°" if math.isfinite(self.max_angle) else "no angle limit"
        rate = f"±{math.degrees(self.max_rate):.4g}°/s" if math.isfinite(self.max_rate) else "no rate limit"
        return f"{angle}, {rate} ({self.source})"


#: Share of samples at which a held command may change (a zigzag's or a step programme's executes).
HELD_SHARE = 0.05
#: The simulator's description of its gear (:meth:`workbench.ship.gear.RudderLimits.describe`).
_DESCRIBED = re.compile(r"rudder limits ±([\d.eE+-]+)°, ±([\d.eE+-]+)°/s")


def limits_from_meta(meta) -> GearLimits | None:
    """The gear limits a log's metadata states, GearLimits() when it states there are none, else None.

    Read in this order: ``gear_limits`` (``{"max_angle_deg", "max_rate_deg_s"}``, what
    :func:`workbench.simulation.run.run` and the workbench's recordings write), then the
    ``limits`` description (its rate has three significant digits only).
    """
    if not isinstance(meta, dict):
        return None
    given = meta.get("gear_limits")
    if isinstance(given, dict) and "max_rate_deg_s" in given:
        return GearLimits(math.radians(float(given.get("max_angle_deg", math.inf))),
                          math.radians(float(given["max_rate_deg_s"])), "log metadata")
    text = meta.get("limits")
    if isinstance(text, str):
        if text.strip().lower() == "none":
            return GearLimits(source="log metadata")
        match = _DESCRIBED.search(text)
        if match:
            return GearLimits(math.radians(float(match.group(1))), math.radians(float(match.group(2))),
                              "log metadata (rounded description)")
    return None


def _part(d: float, c: float, duration: float, T_m: float, max_rate: float) -> float:
    """The rudder after ``duration`` s from ``d`` with the command ``c`` held (lag or ramp, as the simulator)."""
    if -max_rate <= (c - d) / T_m <= max_rate:  # the simulator's own test, to the last digit
        return c + (d - c) * math.exp(-duration / T_m)
    d1 = d + math.copysign(max_rate, c - d) * duration
    return c if (d1 - c) * (d - c) < 0 else d1


def _plain_lag(cmd: np.ndarray, T_m: float, h: float, hold: str, start: float) -> np.ndarray:
    """:func:`limited_lag` without limits or changes between samples, as one linear filter."""
    from scipy.signal import lfilter

    from workbench.identification.models.response import lag

    if cmd.size == 0:
        return cmd.copy()
    a = math.exp(-h / T_m)
    if hold == "foh":
        forced = lag(cmd, T_m, h)
    else:
        forced = lfilter([0.0, 1.0 - a], [1.0, -a], cmd - cmd[0])
    return cmd[0] + forced + (start - cmd[0]) * a ** np.arange(cmd.size)


def limited_lag(cmd: np.ndarray, T_m: float, h: float, hold: str, limits: GearLimits, start: float,
                switches: dict | None = None) -> np.ndarray:
    """The limited gear's rudder from ``start`` under the command samples ``cmd`` (see the module docstring).

    ``hold``: ``"foh"`` (a continuous autopilot: the command linear between samples while
    inside the limits) or ``"zoh"`` (held). ``switches`` maps a sample index j to the
    fraction s of the step j−1 → j at which the command changed to ``cmd[j]``.
    """
    if not switches:
        plain = _plain_lag(np.asarray(cmd, dtype=float), T_m, h, hold, float(start))
        if not limits.active:
            return plain
        # limits that never bind change nothing: the plain lag, as one filter
        c = np.asarray(cmd, dtype=float)
        if (np.all(np.abs(c) <= limits.max_angle)
                and np.all(np.abs(c - plain) <= limits.max_rate * T_m * (1.0 - 1e-12))):
            return plain
    c = np.clip(np.asarray(cmd, dtype=float), -limits.max_angle, limits.max_angle)
    clipped = (c != np.asarray(cmd, dtype=float)).tolist()
    n = c.size
    rate = limits.max_rate
    a = math.exp(-h / T_m)
    beta = 1.0 - T_m * (1.0 - a) / h
    foh = hold == "foh"
    switches = switches or {}
    cs = c.tolist()
    out = [0.0] * n
    d = float(start)
    for k in range(n):
        out[k] = d
        if k + 1 == n:
            break
        ck = cs[k]
        if switches and k + 1 in switches:
            s = switches[k + 1]
            d = _part(_part(d, ck, s * h, T_m, rate), cs[k + 1], (1.0 - s) * h, T_m, rate)
        elif not -rate <= (ck - d) / T_m <= rate:
            d1 = d + (rate if ck > d else -rate) * h
            d = ck if (d1 - ck) * (d - ck) < 0 else d1
        elif foh and not clipped[k]:
            c1 = cs[k + 1]
            d_new = a * d + beta * c1 + (1.0 - a - beta) * ck
            # entering a limit at k+1: the simulator takes this step again with the command held
            d = d_new if not clipped[k + 1] and abs(c1 - d_new) <= rate * T_m else ck + (d - ck) * a
        else:
            d = ck + (d - ck) * a
    return np.array(out)


def command_jumps(cmd: np.ndarray, limits: GearLimits) -> np.ndarray:
    """Indices j where a held command changed (by more than a millionth of its range) from sample j−1
    (none for a command that changes at more than ``HELD_SHARE`` of the samples)."""
    c = np.clip(np.asarray(cmd, dtype=float), -limits.max_angle, limits.max_angle)
    step = np.abs(np.diff(c))
    scale = float(np.max(np.abs(c))) if c.size else 0.0
    jumps = np.flatnonzero(step > 1e-6 * max(scale, 1e-300)) + 1
    # a command that moves at most samples is a continuous one, not held between changes
    return jumps if jumps.size <= HELD_SHARE * c.size else jumps[:0]


def switch_fractions(delta: np.ndarray, cmd: np.ndarray, T_m: float, h: float, limits: GearLimits,
                     start: float, level: float, horizon: int = 25) -> dict:
    """{j: s}: the instant within each held command's step j−1 → j at which it changed, from ``delta``.

    Each s ∈ [0, 1] is the least-squares fit of the gear's rudder over the ``horizon`` samples
    after the change (fewer if the command changes again) to the measured rudder less ``level``.
    """
    delta = np.asarray(delta, dtype=float) - level
    cmd = np.asarray(cmd, dtype=float)
    jumps = command_jumps(cmd, limits)
    fractions: dict = {}
    origin, d_origin, s_origin = 0, float(start), None  # the state is known at sample ``origin``
    for i, j in enumerate(jumps):
        if j >= delta.size:
            break
        # the rudder at j − 1, from the last known state through the fractions found so far
        first = {1: s_origin} if s_origin is not None else None
        d0 = float(limited_lag(cmd[origin:j], T_m, h, "zoh", limits, d_origin, first)[-1])
        end = min(delta.size, j + horizon, jumps[i + 1] if i + 1 < jumps.size else delta.size)
        seg = slice(j - 1, end)

        def cost(s, seg=seg, d0=d0):
            run = limited_lag(cmd[seg], T_m, h, "zoh", limits, d0, {1: float(s)})
            return float(np.sum((run - delta[seg]) ** 2))
        sol = minimize_scalar(cost, bounds=(0.0, 1.0), method="bounded", options={"xatol": 1e-10})
        fractions[int(j)] = float(sol.x)
        origin, d_origin, s_origin = int(j) - 1, d0, float(sol.x)
    return fractions
