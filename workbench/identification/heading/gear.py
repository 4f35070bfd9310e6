"""Steering gear fitted to a log's rudder command (article Eq. 3, corrected: T_m·δ' = δ_c − δ).

When a log records the rudder command δ_c (the autopilot's exact output),
the gear's response to it is a noise-free rudder signal; driving the plant
model with it instead of the noisy measured rudder removes the
errors-in-variables random walk that rudder-sensor noise puts into the
heading. :func:`select_input` decides which rudder the output-error fit
uses, and says why. The gear is the simulator's own: the lag with its rate
and angle limits (:mod:`workbench.identification.heading.gear_limits`), the
limits read from the log's metadata or, when the plain lag does not explain
the measured rudder, the rate limit fitted — so a rate-limited log is no misfit.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import minimize_scalar
from scipy.signal import lfilter

from workbench.errors import NotIdentifiableError
from workbench.data.records import Log
from workbench.identification.options import IdentifyOptions
from workbench.identification.models.response import lag
from workbench.identification.heading.gear_limits import (GearLimits, command_jumps, kink_corrected, limited_lag,
                                                          limits_from_meta, switch_fractions, switch_kinks)
from workbench.identification.heading.rudder_kinks import exact_rudder, measured_model_rudder

#: Gear-model residual accepted: RMS excess over the rudder noise at most this share of σδ ...
GEAR_EXCESS = 0.5
#: ... plus this share of the rudder's standard deviation (the floor for noise-free logs).
GEAR_FLOOR = 1e-5
#: The measured rudder drives the model when its noise's heading random walk is below this share
#: of the heading noise (:func:`rudder_is_exact_enough`).
RANDOM_WALK_SHARE = 0.05
#: Most training samples the gear is fitted to (each trial T_m costs one filter over them).
GEAR_SAMPLES = 30_000
#: Range of T_m searched when it is fitted, in sample steps (lower) and log durations (upper).
GEAR_RANGE = (0.05, 0.2)
#: Most samples the limited gear's T_m is fitted to (its per-sample loop costs about 1 µs a sample).
LIMITED_SAMPLES = 10_000


def gear_lag(cmd: np.ndarray, T_m: float, h: float, hold: str = "foh") -> np.ndarray:
    """Response of the steering gear 1/(1 + T_m·s) (Eq. 3) to ``cmd − cmd[0]`` from rest.

    ``hold`` says how the command moves between samples: ``"foh"`` linearly
    (a continuous autopilot, the exact closed-loop simulation), ``"zoh"``
    held (a digital autopilot or open-loop steps).
    """
    if hold == "foh":
        return lag(cmd, T_m, h)
    a = np.exp(-h / T_m)
    return lfilter([0.0, 1.0 - a], [1.0, -a], cmd - cmd[0])


@dataclass(frozen=True)
class GearFit:
    """Steering gear fitted to measured rudder δ vs command δ_c (Eq. 3, T_m·δ' = δ_c − δ).

    The model rudder is ``gear_lag(δ_c) + level + decay·exp(−t/T_m)``:
    ``level`` holds δ_c[0] and any offset of the rudder indicator,
    ``decay`` the gear's initial state. ``rms_residual`` is the RMS of
    measured minus model rudder, ``sigma_T_m`` the Gauss–Newton standard
    error of T_m (0 when T_m was given). With ``limits`` the model rudder is the limited
    gear's (:func:`~workbench.identification.heading.gear_limits.limited_lag`) from the true
    rudder ``start``, plus ``level``; ``switches`` are the instants within a step at which
    a held command changed ({sample: fraction of the step before it}).
    """

    T_m: float
    hold: str
    level: float
    decay: float
    rms_residual: float
    sigma_T_m: float
    T_m_source: str
    limits: GearLimits | None = None
    start: float = 0.0
    switches: dict | None = None

    def rudder(self, cmd: np.ndarray, h: float) -> np.ndarray:
        if self.limits is not None:
            return limited_lag(cmd, self.T_m, h, self.hold, self.limits, self.start, self.switches) + self.level
        t = h * np.arange(cmd.size)
        return gear_lag(cmd, self.T_m, h, self.hold) + self.level + self.decay * np.exp(-t / self.T_m)

    def model_rudder(self, cmd: np.ndarray, h: float) -> np.ndarray:
        """:meth:`rudder` as the plant model's samples: with the command's changes within a step
        folded in for the first-order hold (:func:`~workbench.identification.heading.gear_limits.kink_corrected`)."""
        rudder = self.rudder(cmd, h)
        if self.limits is None or not self.switches:
            return rudder
        kinks = switch_kinks(rudder, cmd, self.T_m, h, self.limits, self.switches, self.level)
        return kink_corrected(rudder, h, kinks)

    def rudder_sensitivity(self, cmd: np.ndarray, h: float) -> np.ndarray:
        """∂(model rudder)/∂T_m (central difference; level and decay held)."""
        step = 1e-4 * self.T_m
        up = replace(self, T_m=self.T_m + step).rudder(cmd, h)
        down = replace(self, T_m=self.T_m - step).rudder(cmd, h)
        return (up - down) / (2.0 * step)


def _gear_projection(delta, cmd, h, T_m, hold):
    """(residual sum of squares, [level, decay]) of the gear with T_m, linear part by least squares."""
    g = gear_lag(cmd, T_m, h, hold)
    decay = np.exp(-h * np.arange(delta.size) / T_m)
    y = delta - g
    # 2×2 normal equations: the two columns are well separated (a constant and a decay)
    A = np.array([[delta.size, decay.sum()], [decay.sum(), decay @ decay]])
    b = np.array([y.sum(), decay @ y])
    try:
        coef = np.linalg.solve(A, b)
    except np.linalg.LinAlgError:
        coef = np.array([y.mean(), 0.0])
    r = y - coef[0] - coef[1] * decay
    return float(r @ r), coef


def fit_gear(delta: np.ndarray, cmd: np.ndarray, h: float, T_m: float | None = None) -> GearFit:
    """Fit the steering gear (T_m unless given, hold, level, initial state) to measured ``delta``.

    T_m: a coarse logarithmic grid, then a bounded Brent search in log T_m
    around the best grid point, for each hold; the hold with the smaller
    residual wins.
    """
    delta = np.asarray(delta, dtype=float)
    cmd = np.asarray(cmd, dtype=float)
    lo, hi = GEAR_RANGE[0] * h, max(GEAR_RANGE[1] * delta.size * h, 10 * h)
    best = None
    for hold in ("foh", "zoh"):
        if T_m is not None:
            T = float(T_m)
        else:
            cost = lambda logT: _gear_projection(delta, cmd, h, float(np.exp(logT)), hold)[0]  # noqa: E731
            grid = np.linspace(np.log(lo), np.log(hi), 13)
            i = int(np.argmin([cost(v) for v in grid]))
            sol = minimize_scalar(cost, bounds=(grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]),
                                  method="bounded", options={"xatol": 1e-7})
            T = float(np.exp(sol.x))
        sse, coef = _gear_projection(delta, cmd, h, T, hold)
        if best is None or sse < best[0]:
            best = (sse, hold, T, coef)
    sse, hold, T, coef = best
    rms_res = float(np.sqrt(sse / delta.size))
    sigma_T = 0.0
    if T_m is None:
        fit = GearFit(T, hold, float(coef[0]), float(coef[1]), rms_res, 0.0, "fitted")
        d = fit.rudder_sensitivity(cmd, h)
        d = d - d.mean()  # the level is fitted alongside
        sigma_T = float(rms_res / max(np.linalg.norm(d), 1e-300))
    return GearFit(T, hold, float(coef[0]), float(coef[1]), rms_res, sigma_T,
                   "fitted" if T_m is None else "options")


def _start(delta, cmd, h, T_m, hold, limits, level) -> float:
    """The true rudder at sample 0 that leads to the measured one at sample 1 (less ``level``).

    Read back through the gear's first step rather than from sample 0 itself, which an
    outlier filter may have replaced (a rudder starting to move looks like a spike there).
    """
    if delta.size < 2:
        return float(delta[0]) - level
    d1 = float(delta[1]) - level
    c0 = float(np.clip(cmd[0], -limits.max_angle, limits.max_angle))
    c1 = float(np.clip(cmd[1], -limits.max_angle, limits.max_angle))
    a = float(np.exp(-h / T_m))
    if hold == "foh" and c0 == cmd[0]:
        beta = 1.0 - T_m * (1.0 - a) / h
        lagged = (d1 - beta * c1 - (1.0 - a - beta) * c0) / a
    else:
        lagged = c0 + (d1 - c0) / a
    if -limits.max_rate <= (c0 - lagged) / T_m <= limits.max_rate:
        return lagged
    return d1 - np.copysign(limits.max_rate * h, c0 - d1)  # it was ramping towards the command


def _limited_cost(delta, cmd, h, T_m, hold, limits, switches=None):
    """(residual sum of squares from sample 1 on, level, start) of the limited gear with T_m: the
    level by least squares, the start read back from sample 1 (:func:`_start`)."""
    level = 0.0
    for _ in range(2):  # the level moves the start a little: once more with it
        start = _start(delta, cmd, h, T_m, hold, limits, level)
        run = limited_lag(cmd, T_m, h, hold, limits, start, switches)
        shift = float(np.mean(delta[1:] - run[1:] - level))
        level += shift
        if abs(shift) <= 1e-12 * max(float(np.std(delta)), 1e-300):
            break
    r = delta[1:] - run[1:] - level
    return float(r @ r), level, start


def fit_limited_gear(delta: np.ndarray, cmd: np.ndarray, h: float, limits: GearLimits,
                     T_m: float | None = None, fit_samples: int = LIMITED_SAMPLES) -> GearFit:
    """The limited steering gear fitted to measured ``delta`` (T_m unless given, hold, level, start).

    T_m as in :func:`fit_gear`, on the first ``fit_samples`` samples (and the reported residual
    is theirs); with a held command
    whose changes fall between samples, the instants of the changes are fitted
    (:func:`~workbench.identification.heading.gear_limits.switch_fractions`) and T_m again with them.
    """
    delta = np.asarray(delta, dtype=float)
    cmd = np.asarray(cmd, dtype=float)
    m = max(2, min(delta.size, fit_samples))
    d, c = delta[:m], cmd[:m]
    lo, hi = GEAR_RANGE[0] * h, max(GEAR_RANGE[1] * m * h, 10 * h)

    jumps = command_jumps(c, limits).size > 0

    def switches_for(T, hold, delta_part, cmd_part):
        """The instants of a held command's changes for this T_m (None: no such changes)."""
        if hold != "zoh" or not jumps:
            return None
        # the instants with no indicator offset, then again with the offset they leave
        switches = switch_fractions(delta_part, cmd_part, T, h, limits,
                                    _start(delta_part, cmd_part, h, T, hold, limits, 0.0), 0.0)
        _, level, start = _limited_cost(delta_part, cmd_part, h, T, hold, limits, switches)
        if abs(level) <= 1e-12 * max(float(np.std(delta_part)), 1e-300):
            return switches
        return switch_fractions(delta_part, cmd_part, T, h, limits, start, level)

    def cost(logT, hold, refit):
        T = float(np.exp(logT))
        return _limited_cost(d, c, h, T, hold, limits, switches_for(T, hold, d, c) if refit else None)[0]

    best = None
    for hold in ("foh", "zoh"):
        if T_m is not None:
            T = float(T_m)
        else:
            # a coarse grid with the changes at the samples, then Brent with their instants refitted
            grid = np.linspace(np.log(lo), np.log(hi), 13)
            i = int(np.argmin([cost(v, hold, False) for v in grid]))
            sol = minimize_scalar(cost, bounds=(grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]),
                                  args=(hold, True), method="bounded", options={"xatol": 1e-9})
            T = float(np.exp(sol.x))
        sse = cost(np.log(T), hold, True)
        if best is None or sse < best[0]:
            best = (sse, hold, T)
    _, hold, T = best
    switches = switches_for(T, hold, delta, cmd)  # every change of the log
    sse, level, start = _limited_cost(d, c, h, T, hold, limits, switches)
    fit = GearFit(T, hold, level, 0.0, float(np.sqrt(sse / (m - 1))), 0.0,
                  "fitted" if T_m is None else "options", limits, start, switches)
    if T_m is None:
        sens = fit.rudder_sensitivity(c, h)
        sens = sens - sens.mean()
        fit = replace(fit, sigma_T_m=float(fit.rms_residual / max(np.linalg.norm(sens), 1e-300)))
    return fit


def rate_limit_guess(delta: np.ndarray, h: float) -> float | None:
    """The rudder's steepest smoothed slope, rad/s (a rate-limited rudder spends a share of its time on
    its limit), or None for a log too short to tell."""
    delta = np.asarray(delta, dtype=float)
    w = max(1, int(round(0.1 / h)))
    if delta.size <= 4 * w:
        return None
    guess = float(np.percentile(np.abs(delta[w:] - delta[:-w]) / (w * h), 99.5))
    return guess if guess > 0 else None


def refined_rate_limit(delta, cmd, h: float, T_m: float, hold: str, guess: float, span: float = 0.3,
                       switches: dict | None = None) -> float:
    """The rate limit (rad/s) within ±``span`` of ``guess`` that fits the limited gear with T_m (and the
    instants of the command's changes) held best."""
    cost = lambda rate: _limited_cost(delta, cmd, h, T_m, hold, GearLimits(max_rate=float(rate)),  # noqa: E731
                                      switches)[0]
    sol = minimize_scalar(cost, bounds=((1 - span) * guess, (1 + span) * guess), method="bounded",
                          options={"xatol": 1e-12 * guess})
    return float(sol.x)


def gear_agrees(fit: GearFit, sigma_rudder: float, delta: np.ndarray) -> tuple[bool, float]:
    """(model rudder explains the measured one up to its noise, RMS excess over the noise in rad)."""
    excess = float(np.sqrt(max(fit.rms_residual ** 2 - sigma_rudder ** 2, 0.0)))
    return excess <= GEAR_EXCESS * sigma_rudder + GEAR_FLOOR * float(np.std(delta)), excess


def _rough_gain(psi: np.ndarray, delta: np.ndarray, h: float) -> float:
    """|K|, 1/s, to within a factor of a few: ψ ≈ K·∫δ − K·T·δ + a·t + b by least squares.

    Only sizes the rudder-noise random walk for :func:`rudder_is_exact_enough`; the
    fits never use it.
    """
    from workbench.identification.models.response import integral

    t = h * np.arange(psi.size)
    A = np.column_stack([integral(delta, h), delta, t, np.ones_like(t)])
    scale = np.linalg.norm(A, axis=0)
    scale[scale == 0] = 1.0
    coef = np.linalg.lstsq(A / scale, psi, rcond=None)[0] / scale
    return float(abs(coef[0])) if np.isfinite(coef[0]) else 0.0


def rudder_is_exact_enough(log: Log, delta_meas: np.ndarray, n_train: int, h: float, sigma_rudder: float,
                           options: IdentifyOptions) -> tuple[bool, str]:
    """(the measured rudder can drive the model as well as the command could, why).

    The command through a gear model is worth its model error only when the rudder
    sensor's noise matters: white rudder noise σδ integrates through K/s into a heading
    random walk of σ = |K|·σδ·√(Δt·D) over the D seconds of training data. Where that is
    below ``RANDOM_WALK_SHARE`` of the heading noise σψ (an exact rudder channel:
    σδ = 0, or a rudder sensor much finer than the compass), the measured rudder is the
    plant's own input and no gear model can do better.
    """
    s_psi = options.sigma_heading
    if s_psi is None:
        from workbench.identification.quality.noise import sensor_sigma

        s_psi = sensor_sigma(np.asarray(log.heading, dtype=float)[:n_train])
    if exact_rudder(delta_meas[:n_train], sigma_rudder):
        return True, "exact: no rudder-sensor noise"
    psi = np.asarray(log.heading, dtype=float)[:n_train]
    walk = _rough_gain(np.unwrap(psi), delta_meas[:n_train], h) * sigma_rudder * np.sqrt(h * n_train * h)
    if walk <= RANDOM_WALK_SHARE * s_psi:
        return True, (f"its noise adds a heading random walk of {np.rad2deg(walk):.2g}° over the training "
                      f"data, below {RANDOM_WALK_SHARE:g} of the heading noise {np.rad2deg(s_psi):.2g}°")
    return False, ""


def _detected_gear(fit: GearFit, log: Log, delta_meas, cmd, h: float, m: int, options, sigma_rudder) -> GearFit:
    """The plain lag refitted as the simulator's gear when that explains the measured rudder better:
    first with the command's changes at their own instants, then with a fitted rate limit."""
    best = fit_limited_gear(delta_meas, cmd, h, GearLimits(source="none detected"), options.T_m, m)
    if gear_agrees(best, sigma_rudder, delta_meas[:m])[0]:
        return best
    guess = rate_limit_guess(delta_meas[:m], h)
    if guess is not None:
        trial = fit_limited_gear(delta_meas, cmd, h, GearLimits(max_rate=guess, source="rate limit fitted"),
                                 options.T_m, m)
        if trial.rms_residual < best.rms_residual:
            best = trial
        for span in (0.1, 0.01):  # the rate with T_m held, T_m with the rate, once more closer
            rate = refined_rate_limit(delta_meas[:m], cmd[:m], h, best.T_m, best.hold, guess, span,
                                      best.switches)
            trial = fit_limited_gear(delta_meas, cmd, h, GearLimits(max_rate=rate, source="rate limit fitted"),
                                     options.T_m, m)
            if trial.rms_residual < best.rms_residual:
                best, guess = trial, rate
    return best if best.rms_residual < fit.rms_residual else fit


def select_input(log: Log, delta_meas: np.ndarray, n_train: int, h: float, sigma_rudder: float,
                 options: IdentifyOptions):
    """The rudder that drives the model: the command through the fitted gear, or the measured one.

    Returns (rudder over the whole log, label, GearFit or None, warnings); the command's rudder is
    :meth:`GearFit.model_rudder` (the samples the plant model's first-order hold needs).
    ``options.output_error.input``: ``"auto"`` (the measured rudder when its noise
    does not matter, :func:`rudder_is_exact_enough`; else the command when logged and
    the gear explains the measured rudder), ``"measured"``, ``"command"``.
    """
    mode = options.output_error.input
    cmd = log.rudder_cmd
    if mode == "measured" or (cmd is None and mode == "auto"):
        return measured_model_rudder(log, delta_meas, h, sigma_rudder), "measured rudder", None, []
    if mode == "auto":
        exact, why = rudder_is_exact_enough(log, delta_meas, n_train, h, sigma_rudder, options)
        if exact:
            return (measured_model_rudder(log, delta_meas, h, sigma_rudder), f"measured rudder ({why})",
                    None, [])
    if cmd is None:
        raise NotIdentifiableError("output_error.input = 'command' but the log has no rudder_cmd")
    cmd = np.asarray(cmd, dtype=float)
    if cmd.shape != delta_meas.shape or not np.all(np.isfinite(cmd)):
        msg = f"rudder_cmd has {cmd.size} samples or non-finite values (rudder has {delta_meas.size})"
        if mode == "command":
            raise NotIdentifiableError(msg)
        return delta_meas, "measured rudder", None, [msg + ": using the measured rudder"]
    if options.T_m is not None and not options.T_m > 0:
        raise NotIdentifiableError(f"options.T_m must be positive, got {options.T_m!r}")
    # T_m from at most GEAR_SAMPLES samples: its error then stays far below the plant's
    m = min(n_train, GEAR_SAMPLES)
    limits = limits_from_meta(log.meta)
    if limits is not None:  # the gear the log says it ran, limits or none
        fit = fit_limited_gear(delta_meas, cmd, h, limits, options.T_m, min(m, LIMITED_SAMPLES))
    else:
        fit = fit_gear(delta_meas[:m], cmd[:m], h, options.T_m)
        if not gear_agrees(fit, sigma_rudder, delta_meas[:m])[0]:
            fit = _detected_gear(fit, log, delta_meas, cmd, h, min(m, LIMITED_SAMPLES), options, sigma_rudder)
    ok, excess = gear_agrees(fit, sigma_rudder, delta_meas[:m])
    source = fit.T_m_source
    if source == "options" and isinstance(log.meta, dict) and log.meta.get("T_m_s") == options.T_m:
        source = "as the log states"  # (identify takes a stated lag as its option)
    label = f"rudder_cmd through gear (T_m={fit.T_m:.4g} s, {source}, {fit.hold} command"
    label += f"; {fit.limits.describe()})" if fit.limits is not None and fit.limits.active else ")"
    if ok:
        return fit.model_rudder(cmd, h), label, fit, []
    why = (f"the steering-gear model T_m·δ' = δ_c − δ (T_m = {fit.T_m:.4g} s) leaves a rudder residual "
           f"{np.rad2deg(fit.rms_residual):.3g}° RMS, {np.rad2deg(excess):.3g}° above the rudder noise "
           f"{np.rad2deg(sigma_rudder):.3g}° (rate limit, saturation, or rudder_cmd is not the gear's input)")
    if mode == "command":
        return fit.model_rudder(cmd, h), label, fit, [why + "; using the command anyway (output_error.input = 'command')"]
    return delta_meas, "measured rudder", fit, [why + ": using the measured rudder"]
