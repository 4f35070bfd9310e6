"""The identification's steering gear is the simulator's own: lag with rate and angle limits.

Truths: the simulator (:func:`workbench.simulation.run.run`) that made each
noise-free log, with the patrol boat's parameters and the gear it ran; the
model is driven by the logged command through the gear (the measured rudder
is not used), so a rate-limited log must be identified as exactly as one
whose limits never bind.
"""

import dataclasses
import math

import numpy as np
import pytest

from workbench.experiments import excitation
from workbench.identification import IdentifyOptions, OutputErrorOptions, identify
from workbench.identification.heading.gear import select_input
from workbench.identification.heading.gear_limits import GearLimits, limited_lag, limits_from_meta
from workbench.ship.gear import RudderLimits
from workbench.ship.vessels import PATROL
from workbench.simulation import run as simulation

#: 9°/s: the hard-over swing's ramps do not end on a sample exactly at the lag's band (a tie the
#: simulator breaks by rounding); Δt = 0.01 s keeps the plant's sampling error below 0.01 %.
GEAR = RudderLimits(35.0, 9.0)
COMMAND = IdentifyOptions(output_error=OutputErrorOptions(input="command"))
NAMES = ("K", "T1", "T2", "T3")


def _zigzag():
    return simulation.run(PATROL, excitation.from_name("zigzag", PATROL, amplitude_deg=35.0), 300.0, 0.01,
                          limits=GEAR)


def _errors(result):
    return {k: result.params()[k] / getattr(PATROL, k) - 1.0 for k in NAMES}


def test_a_rate_limited_hard_over_zigzag_is_identified_exactly_through_the_command():
    traj, log = _zigzag()
    assert traj.rate_limited.mean() > 0.2  # the swings ramp at the limit a fifth of the time
    result = identify(log, "output-error", COMMAND)
    assert "rudder_cmd through gear" in result.settings["input"] and "±9°/s" in result.settings["input"]
    errors = _errors(result)
    assert all(abs(e) < 1e-4 for e in errors.values()), errors


def test_the_closed_loop_without_active_limits_is_identified_exactly_through_the_command():
    traj, log = simulation.run(PATROL, excitation.from_name("multisine", PATROL), 300.0, 0.02, limits=GEAR)
    assert not traj.rate_limited.any() and not traj.saturated.any()
    result = identify(log, "output-error", COMMAND)
    assert "rudder_cmd through gear" in result.settings["input"]
    errors = _errors(result)
    assert all(abs(e) < 1e-4 for e in errors.values()), errors


def test_a_log_that_does_not_say_its_gear_has_the_rate_limit_and_the_executes_found():
    traj, log = _zigzag()
    bare = dataclasses.replace(log, meta={k: v for k, v in log.meta.items() if k not in ("limits", "gear_limits")})
    assert limits_from_meta(bare.meta) is None
    n_train = int(0.6 * len(log))
    rudder, label, fit, warnings = select_input(bare, log.rudder, n_train, log.dt, 0.0, COMMAND)
    assert "rate limit fitted" in label and not warnings
    assert math.degrees(fit.limits.max_rate) == pytest.approx(9.0, rel=1e-6)
    assert fit.T_m == pytest.approx(PATROL.T_m, rel=1e-6)
    gear_rudder = fit.rudder(np.asarray(log.rudder_cmd, dtype=float), log.dt)
    assert np.max(np.abs(np.rad2deg(gear_rudder - traj.delta))) < 1e-6  # the simulator's rudder, every sample
    # the model's samples differ only where the command changed within a step (the kink's share)
    assert np.max(np.abs(np.rad2deg(rudder - traj.delta))) < 0.05


def test_the_gear_a_log_states_is_read_from_its_metadata():
    exact = limits_from_meta({"gear_limits": {"max_angle_deg": 30.0, "max_rate_deg_s": 65.0 / 28.0}})
    assert exact.max_angle == pytest.approx(math.radians(30.0)) and exact.max_rate == math.radians(65.0 / 28.0)
    described = limits_from_meta({"limits": RudderLimits(35.0, 65.0 / 28.0).describe()})
    assert described.max_rate == pytest.approx(math.radians(65.0 / 28.0), rel=3e-3)  # three digits only
    assert not limits_from_meta({"limits": "none"}).active
    assert limits_from_meta({"source": "file.csv"}) is None


def test_the_limited_gear_ramps_at_the_rate_and_stops_at_the_angle_limit():
    """A 50° order from rest: clipped to 35°, a ramp of 9°/s while 35° − δ > T_m·9°/s, then the lag."""
    h, T_m = 0.01, 1.0
    limits = GearLimits(math.radians(35.0), math.radians(9.0))
    rudder = np.rad2deg(limited_lag(np.full(1000, math.radians(50.0)), T_m, h, "zoh", limits, 0.0))
    ramp = int(np.ceil((35.0 - 9.0 * T_m) / (9.0 * h)))  # samples until the band is reached
    assert rudder[:ramp] == pytest.approx(9.0 * h * np.arange(ramp), abs=1e-9)
    tail = rudder[ramp:]
    assert tail == pytest.approx(35.0 + (tail[0] - 35.0) * np.exp(-h * np.arange(tail.size) / T_m), abs=1e-9)
    assert rudder.max() < 35.0
