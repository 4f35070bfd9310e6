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

The rudder is computed run by run (:class:`_Runs`): between events — entering or
leaving the rate limit, a clipped command, a change between samples — it is a
closed form over many steps (the lag's linear recursion as one filter, the ramp a
running sum), each run checked against the step rule as a whole, so only the event
steps are taken one at a time; the result is the step-by-step one to rounding.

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
    clipped = c != np.asarray(cmd, dtype=float)
    if c.size > _Runs.FIRST:
        return _Runs(c, clipped, T_m, h, hold == "foh", limits.max_rate, switches or {}).rudder(float(start))
    # too short for runs to pay: step by step
    a = math.exp(-h / T_m)
    beta = 1.0 - T_m * (1.0 - a) / h
    cs, cl, switches = c.tolist(), clipped.tolist(), switches or {}
    out, d = [], float(start)
    for k in range(c.size):
        out.append(d)
        if k + 1 < c.size:
            d = _step(d, cs[k], cs[k + 1], cl[k], cl[k + 1], switches.get(k + 1), T_m, h, limits.max_rate, a,
                      beta, hold == "foh")
    return np.array(out)


def _step(d, ck, c1, clipped_k, clipped_1, switch, T_m, h, rate, a, beta, foh) -> float:
    """The rudder one step on from ``d`` under the command ``ck`` → ``c1`` (changing at the fraction
    ``switch`` of the step, or None), by the rule as the simulator takes it."""
    if switch is not None:
        return _part(_part(d, ck, switch * h, T_m, rate), c1, (1.0 - switch) * h, T_m, rate)
    if not -rate <= (ck - d) / T_m <= rate:
        d1 = d + (rate if ck > d else -rate) * h
        return ck if (d1 - ck) * (d - ck) < 0 else d1
    if foh and not clipped_k:
        d_new = a * d + beta * c1 + (1.0 - a - beta) * ck
        # entering a limit at k+1: the simulator takes this step again with the command held
        return d_new if not clipped_1 and abs(c1 - d_new) <= rate * T_m else ck + (d - ck) * a
    return ck + (d - ck) * a


class _Runs:
    """The limited gear taken run by run: between events (entering or leaving the rate limit, a
    clipped command, a change between samples) the rudder is a closed form over many steps — the
    lag's linear recursion (one ``lfilter``) or the ramp d + k·δ'_max·Δt (a running sum) — checked
    against the step-by-step rule as a whole; only the event steps are taken one by one."""

    #: Steps tried at once (doubling while a run lasts, back to the first after an event; at least up
    #: to the held command's next change).
    FIRST, LONGEST = 32, 8192

    def __init__(self, c, clipped, T_m, h, foh, rate, switches):
        self.c, self.clipped, self.T_m, self.h, self.foh, self.rate = c, clipped, T_m, h, foh, rate
        self.a = math.exp(-h / T_m)
        self.beta = 1.0 - T_m * (1.0 - self.a) / h
        self.switches = switches
        self.special = np.zeros(c.size, dtype=bool)  # steps j → j+1 with a change inside them
        for j in switches:
            if 1 <= j < c.size:
                self.special[j - 1] = True
        # where the command changes: a held command's runs end there (a run is tried up to it at once)
        self.changes = np.flatnonzero(c[1:] != c[:-1]) + 1

    def rudder(self, start: float) -> np.ndarray:
        n = self.c.size
        out = np.empty(n)
        d, k, width = start, 0, self.FIRST
        while True:
            out[k] = d
            if k + 1 == n:
                return out
            ck = float(self.c[k])
            taken = 0
            if not self.special[k]:
                i = int(np.searchsorted(self.changes, k, side="right"))
                held = int(self.changes[i]) - k if i < self.changes.size else n - 1 - k
                span = min(max(width, held), self.LONGEST)
                if -self.rate <= (ck - d) / self.T_m <= self.rate:
                    taken = self._lag_run(out, k, d, span)
                else:
                    taken = self._ramp_run(out, k, d, span)
            if taken:
                width = min(2 * width, self.LONGEST) if taken == min(span, n - 1 - k) else self.FIRST
                k += taken
                d = float(out[k])
                continue
            d = self._step(k, d)
            k += 1
            width = self.FIRST

    def _step(self, k: int, d: float) -> float:
        c, clipped = self.c, self.clipped
        return _step(d, float(c[k]), float(c[k + 1]), bool(clipped[k]), bool(clipped[k + 1]),
                     self.switches[k + 1] if self.special[k] else None, self.T_m, self.h, self.rate, self.a,
                     self.beta, self.foh)

    def _end(self, k: int, width: int, foh_run: bool) -> int:
        """The last sample a run from k may reach: before the next change within a step and, for the
        linear-command lag, before a clipped sample (held steps, the step into a limit)."""
        stop = min(self.c.size - 1, k + width)
        blocked = self.special[k:stop]
        if self.foh:
            clip = self.clipped[k:stop + 1]
            if foh_run:
                blocked = blocked | clip[:-1] | clip[1:]
            else:
                blocked = blocked | ~clip[:-1]
        hit = np.flatnonzero(blocked)
        return k + int(hit[0]) if hit.size else stop

    def _lag_run(self, out, k: int, d: float, width: int) -> int:
        """Steps taken from k on the lag (the rate limit not reached at any step's start)."""
        from scipy.signal import lfilter

        foh_run = self.foh and not self.clipped[k]
        end = self._end(k, width, foh_run)
        if end <= k:
            return 0
        x = self.c[k:end + 1]
        a = self.a
        if foh_run:
            b = [self.beta, 1.0 - a - self.beta]
            y = lfilter(b, [1.0, -a], x, zi=[d - self.beta * x[0]])[0]
        else:
            y = lfilter([0.0, 1.0 - a], [1.0, -a], x, zi=[d])[0]
        gap = (x - y) / self.T_m
        inside = (-self.rate <= gap) & (gap <= self.rate)
        if foh_run:  # the step j → j+1 also needs the rudder within the band at j+1 (else held)
            inside = inside[:-1] & (np.abs(x[1:] - y[1:]) <= self.rate * self.T_m)
        else:
            inside = inside[:-1]
        bad = np.flatnonzero(~inside)
        taken = int(bad[0]) if bad.size else end - k
        out[k + 1:k + 1 + taken] = y[1:1 + taken]
        return taken

    def _ramp_run(self, out, k: int, d: float, width: int) -> int:
        """Steps taken from k at the rate limit (beyond the lag's band at every step's start, no overshoot)."""
        end = min(self.c.size - 1, k + width)
        special = np.flatnonzero(self.special[k:end])
        if special.size:
            end = k + int(special[0])
        if end <= k:
            return 0
        x = self.c[k:end + 1]
        sign = 1.0 if x[0] > d else -1.0
        y = np.cumsum(np.concatenate(([d], np.full(end - k, sign * self.rate * self.h))))
        gap = (x - y) / self.T_m
        outside = ~((-self.rate <= gap) & (gap <= self.rate)) & ((x > y) == (sign > 0))
        ok = outside[:-1] & ((y[1:] - x[:-1]) * (y[:-1] - x[:-1]) >= 0)
        bad = np.flatnonzero(~ok)
        taken = int(bad[0]) if bad.size else end - k
        out[k + 1:k + 1 + taken] = y[1:1 + taken]
        return taken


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


def _slope(d: float, c: float, T_m: float, max_rate: float) -> float:
    """δ' of the gear at δ = ``d`` under the command ``c``: the lag's, or the rate limit beyond its band."""
    lag_rate = (c - d) / T_m
    return lag_rate if abs(lag_rate) <= max_rate else math.copysign(max_rate, lag_rate)


def switch_kinks(rudder: np.ndarray, cmd: np.ndarray, T_m: float, h: float, limits: GearLimits,
                 switches: dict, level: float = 0.0) -> dict:
    """{j: (s, J)}: each change of the held command within the step j−1 → j, at the fraction s, and the
    jump J of the rudder's rate δ' it makes there (rad/s), from the gear's rudder samples ``rudder``."""
    c = np.clip(np.asarray(cmd, dtype=float), -limits.max_angle, limits.max_angle)
    out = {}
    for j, s in switches.items():
        if 1 <= j < c.size:
            d = _part(float(rudder[j - 1]) - level, float(c[j - 1]), s * h, T_m, limits.max_rate)
            out[int(j)] = (float(s), _slope(d, float(c[j]), T_m, limits.max_rate)
                           - _slope(d, float(c[j - 1]), T_m, limits.max_rate))
    return out


def kink_corrected(delta: np.ndarray, h: float, kinks: dict) -> np.ndarray:
    """Rudder samples whose :func:`~workbench.identification.models.response.hold_corrected` integrates
    like the gear's rudder with the kinks ``kinks`` ({j: (s, J)}, :func:`switch_kinks`) inside steps.

    ``hold_corrected`` subtracts Δ²δ/12, the h²δ''/12 of a smooth rudder. A kink of δ' by J at
    t_{j−1} + s·h is not smooth: there Δ²δ is of order J·h (not h²), and the first-order hold
    between δ_{j−1} and δ_j misses the area J·h²·s(1−s)/2 — an error of order h² in the heading
    at every change of the command, which a zigzag's T3 shows (patrol boat, Δt = 0.02 s: −0.04 %).
    The filters see the right input when the two nodes of the step carry the kink's projection on
    their hat functions, −J·h·s(1−s)(2−s)/6 at j−1 and −J·h·s(1−s)(1+s)/6 at j (their sum over the
    two steps is the missed area), and the smooth curvature of their outer side only. Those target
    values are reached through ``hold_corrected`` by solving its tridiagonal operator
    (I − Δ²/12, end samples kept) for the change of the samples, which decays by 0.07 per sample.
    """
    from scipy.linalg import solve_banded

    from workbench.identification.models.response import hold_corrected

    delta = np.asarray(delta, dtype=float)
    n = delta.size
    if not kinks or n < 5:
        return delta.copy()
    held = hold_corrected(delta)
    target = held.copy()
    second = np.zeros(n)
    second[1:-1] = delta[2:] - 2.0 * delta[1:-1] + delta[:-2]
    for j, (s, J) in kinks.items():
        if not 2 <= j <= n - 3:
            continue
        target[j - 1] = delta[j - 1] - second[j - 2] / 12.0 - J * h * s * (1.0 - s) * (2.0 - s) / 6.0
        target[j] = delta[j] - second[j + 1] / 12.0 - J * h * s * (1.0 - s) * (1.0 + s) / 6.0
    r = target - held
    # (I − Δ²/12) x = r on the interior, x = r at the ends
    bands = np.zeros((3, n))
    bands[1] = 1.0 + 2.0 / 12.0
    bands[0, 2:] = bands[2, :-2] = -1.0 / 12.0
    bands[1, 0] = bands[1, -1] = 1.0
    bands[0, 1] = bands[2, -2] = 0.0
    return delta + solve_banded((1, 1), bands, r)
