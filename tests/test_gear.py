"""The steering gear: the SOLAS swing of the rate-limited servo and the article's lag, against the
analytic rate-limited ramp (ramp at the rate limit while the error exceeds T·ρ, then e^(−t/T))."""

import numpy as np
import pytest

from workbench.errors import InvalidParametersError
from workbench.experiments.manoeuvres import ConstantRudder
from workbench.ship.gear import SERVO_LAG_S, RudderLimits, gear_params, swing_time
from workbench.ship.vessels import CARGO, MARINER, PATROL, SOLAS_RATE_DEG_S
from workbench.simulation.streaming import StepSimulator
from workbench.ship.fleet import vessel_named


def analytic_rudder(t, start, order, lag, rate):
    """δ(t) of δ' = clip((order − δ)/lag, ±rate) from δ(0) = start (degrees, s): the independent truth."""
    error0 = abs(order - start)
    sign = np.sign(order - start)
    band = lag * rate
    t_ramp = max(error0 - band, 0.0) / rate
    error = np.where(t < t_ramp, error0 - rate * t, min(band, error0) * np.exp(-(t - t_ramp) / lag))
    return order - sign * error


def crossing(t, y, level):
    """First time y falls through ``level`` (linear interpolation)."""
    k = int(np.flatnonzero(y <= level)[0])
    return t[k - 1] + (level - y[k - 1]) / (y[k] - y[k - 1]) * (t[k] - t[k - 1])


def rudder_run(p, limits, start, order, duration, dt):
    sim = StepSimulator(p, dt, excitation=ConstantRudder(order), limits=limits,
                        x0=[0.0, 0.0, 0.0, np.deg2rad(start)], allow_unstable=True)
    traj = sim.step(int(round(duration / dt)))
    return traj.t, np.rad2deg(traj.delta)


@pytest.mark.parametrize("p", [CARGO, MARINER], ids=["cargo", "mariner"])
def test_hard_over_swing_of_the_solas_presets_takes_at_most_28_s(p):
    limits = vessel_named(p.name).gear
    assert limits.servo_lag_s == SERVO_LAG_S and limits.max_rate_deg_s == pytest.approx(65 / 28, rel=1e-12)
    t, delta = rudder_run(p, limits, 35.0, -35.0, 40.0, 0.02)
    swing = crossing(t, delta, -30.0)
    # The servo's band 0.5 s · 2.32°/s = 1.16° < 5°: −30° is reached on the ramp, 65° at 65°/28 s.
    assert swing == pytest.approx(28.0, abs=1e-9)
    assert swing <= 28.0 + 1e-9
    assert swing_time(limits, limits.servo_lag_s) == pytest.approx(swing, abs=1e-9)


def test_the_articles_gear_with_the_same_limits_misses_the_rule_as_the_ramp_and_lag_predict():
    limits = RudderLimits(35.0, SOLAS_RATE_DEG_S)  # no servo: the vessel's T_m = 5 s lag in series
    t, delta = rudder_run(CARGO, limits, 35.0, -35.0, 40.0, 0.01)
    expected = (70 - 5 * SOLAS_RATE_DEG_S) / SOLAS_RATE_DEG_S + 5 * np.log(5 * SOLAS_RATE_DEG_S / 5)
    assert expected == pytest.approx(29.36, abs=0.01)
    assert crossing(t, delta, -30.0) == pytest.approx(expected, abs=2e-3)
    assert swing_time(limits, CARGO.T_m) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("lag, start, order", [(SERVO_LAG_S, 0.0, 10.0), (SERVO_LAG_S, 35.0, -35.0),
                                               (5.0, 0.0, 10.0), (5.0, 20.0, -35.0)])
def test_the_simulated_rudder_follows_the_analytic_rate_limited_ramp(lag, start, order):
    limits = RudderLimits(35.0, SOLAS_RATE_DEG_S, servo_lag_s=lag)
    errors = []
    for dt in (0.04, 0.02):
        t, delta = rudder_run(CARGO, limits, start, order, 60.0, dt)
        errors.append(np.max(np.abs(delta - analytic_rudder(t, start, order, lag, SOLAS_RATE_DEG_S))))
    # Exact on the ramp and on the exponential; the switch between them falls on the sample grid,
    # where the rate is continuous: an O(Δt²) error, ρ·Δt²/(2T) at most.
    assert errors[1] <= SOLAS_RATE_DEG_S * 0.02 ** 2 / (2 * lag) + 1e-9
    assert errors[1] <= errors[0] / 3 + 1e-9 or errors[0] < 1e-9


def test_a_small_order_moves_at_the_servos_rate_and_slowly_through_the_articles_lag():
    servo, article = vessel_named("cargo").gear, RudderLimits(35.0, SOLAS_RATE_DEG_S)
    t, delta = rudder_run(CARGO, servo, 0.0, 10.0, 30.0, 0.01)
    fast = crossing(t, -delta, -9.0)
    assert fast == pytest.approx((10 - 0.5 * SOLAS_RATE_DEG_S) / SOLAS_RATE_DEG_S
                                 + 0.5 * np.log(0.5 * SOLAS_RATE_DEG_S), abs=2e-3)
    assert fast < 9.0 / SOLAS_RATE_DEG_S + 0.1  # within 0.1 s of the pure ramp's 3.88 s
    t, delta = rudder_run(CARGO, article, 0.0, 10.0, 30.0, 0.01)
    assert crossing(t, -delta, -9.0) == pytest.approx(5.0 * np.log(10.0), abs=2e-3)  # 11.5 s
    assert swing_time(servo, 0.5, 0.0, 9.0, 10.0) == pytest.approx(fast, abs=2e-3)


def test_the_servo_replaces_t_m_only_where_it_is_asked_for():
    assert gear_params(CARGO, None) is CARGO
    assert gear_params(CARGO, RudderLimits()) is CARGO
    assert gear_params(CARGO, vessel_named("cargo").gear).T_m == SERVO_LAG_S
    assert vessel_named("patrol").gear.servo_lag_s is None  # the fast craft keeps the article's T_m = 1 s gear
    assert gear_params(PATROL, vessel_named("patrol").gear) is PATROL
    sim = StepSimulator(CARGO, 0.1, limits=vessel_named("cargo").gear)
    assert sim.plant.T_m == SERVO_LAG_S and sim.params is CARGO
    sim.set_limits(None)
    assert sim.plant is CARGO
    with pytest.raises(InvalidParametersError, match="servo_lag_s"):
        RudderLimits(servo_lag_s=0.0)
    assert "2.32°/s" in vessel_named("cargo").gear.describe()
