"""The streamed 3-DOF Mariner (:mod:`workbench.simulation.hull_stream`). Truths: the offline run of
:func:`workbench.simulation.hull.simulate` (RK4, itself checked against DOP853 in tests/test_mariner.py)
and scipy's DOP853 at rtol 1e-10 on the hull's equations (for the zigzag, with exact switching
events); one long chunk for the chunked stream."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from workbench.experiments.excitation import Zigzag
from workbench.experiments.manoeuvres import zigzag_measures
from workbench.ship import mariner as m3
from workbench.ship.autopilot import Autopilot
from workbench.ship.environment import Environment
from workbench.ship.fleet import vessel_named
from workbench.ship.gear import RudderLimits
from workbench.simulation import hull
from workbench.simulation.hull_stream import HullSimulator

MARINER = vessel_named("mariner")


class HeldRudder:
    """An open-loop rudder command held at ``deg`` (the excitation interface the stream reads)."""

    kind = "rudder"

    def __init__(self, deg: float):
        self.command = math.radians(deg)

    def rudder_command(self, t):
        return np.full(np.shape(t), self.command)


@pytest.mark.parametrize("rudder, limits", [(20.0, RudderLimits(35.0, 2.32)), (-35.0, None)])
def test_a_held_rudder_streams_the_offline_run(rudder, limits):
    offline = hull.simulate(300.0, 0.02, rudder_deg=rudder, limits=limits)
    sim = HullSimulator(MARINER.params, 0.02, excitation=HeldRudder(rudder), limits=limits)
    traj = np.concatenate([sim.step(n).psi for n in (7000, 1, 7999)])
    assert np.max(np.abs(traj - offline.psi)) < 1e-9
    assert abs(offline.speed[-1] - math.hypot(m3.SPEED_MPS + offline.u[-1], offline.v[-1])) < 1e-12
    assert sim.speed == pytest.approx(float(np.hypot(*(m3.SPEED_MPS + offline.u[-1], offline.v[-1]))), rel=1e-6)


def test_the_stream_matches_dop853_on_the_hulls_equations():
    limits = MARINER.gear  # the SOLAS servo: 0.5 s lag, 2.32°/s
    sim = HullSimulator(MARINER.params, 0.02, excitation=HeldRudder(35.0), limits=limits)
    traj = sim.step(15_000)  # 300 s
    lag = limits.servo_lag_s
    sol = solve_ivp(lambda t, x: m3.derivative(x, math.radians(35.0), lag, limits), (0.0, 300.0), np.zeros(7),
                    method="DOP853", rtol=1e-10, atol=1e-10, dense_output=True)
    ref = sol.sol(traj.t)
    # RK4 at 0.02 s: O(Δt⁴), spoilt a little where the rate limit starts and stops binding
    assert np.max(np.abs(traj.psi - ref[5])) < 1e-6
    assert np.max(np.hypot(traj.north - ref[3], traj.east - ref[4])) < 1e-3
    # a hard-over turn costs the Mariner speed: U falls well below its 15 kn approach
    assert sim.speed < 0.8 * m3.SPEED_MPS


def _chunked(sizes):
    sim = HullSimulator(MARINER.params, 0.02, limits=MARINER.gear, allow_unstable=True,
                        autopilot=Autopilot("pid", k_d=30.0, k_i=0.0005, T_f=2.0),
                        environment=Environment(offset_deg=2.0, gust_deg=1.0))  # (wave yaw: chunked to rounding only)
    rng = np.random.default_rng(3)
    noise = rng.normal(0.0, 0.002, sum(sizes))
    out, k = [], 0
    for n in sizes:
        out.append(sim.step(n, psi_set=lambda t: np.deg2rad(30.0) * np.sign(np.sin(t / 60.0)), psi_noise=noise[k:k + n]))
        k += n
    return out


def test_chunks_continue_exactly():
    whole = _chunked([3000])[0]
    parts = _chunked([100] * 30)
    for name in ("psi", "r", "r_dot", "r_ddot", "delta", "delta_cmd", "delta_dot", "north", "east", "saturated"):
        assert np.array_equal(getattr(whole, name), np.concatenate([getattr(p, name) for p in parts])), name
    # the loop did steer towards its 30°, the gear at its rate limit on the way (the chunks cross it)
    assert np.max(np.abs(whole.psi)) > np.deg2rad(5.0) and whole.rate_limited.any()


def test_a_new_approach_speed_keeps_the_ships_velocity():
    sim = HullSimulator(MARINER.params, 0.02, excitation=HeldRudder(10.0))
    sim.step(500)
    before = sim.speed
    sim.speed = 5.0
    assert sim.speed == pytest.approx(before, rel=1e-12)


def _zigzag_by_events(rudder_deg, heading_deg, limits, duration):
    """The Mariner's zigzag by DOP853 at rtol 1e-11, each reversal at an exact event ψ − ψ0 = ±ψz, the
    heading's extremes at the events r = 0: (execute times, overshoots in degrees)."""
    lag, command, threshold, sign = limits.servo_lag_s, math.radians(rudder_deg), math.radians(heading_deg), 1.0
    t, x, executes, turns = 0.0, np.zeros(7), [], []
    while True:
        def crossing(_, y, s=sign):
            return y[5] - s * threshold
        crossing.terminal, crossing.direction = True, sign

        def turn(_, y):
            return y[2]
        sol = solve_ivp(lambda _, y, s=sign: m3.derivative(y, s * command, lag, limits), (t, duration), x,
                        method="DOP853", rtol=1e-11, atol=1e-12, events=(crossing, turn))
        turns += [(float(when), float(y[5])) for when, y in zip(sol.t_events[1], sol.y_events[1])]
        if sol.status != 1:
            break
        t, x, sign = float(sol.t_events[0][0]), sol.y_events[0][0].copy(), -sign
        executes.append(t)
    first = max(psi for when, psi in turns if executes[0] < when < executes[1]) - threshold
    second = max(-psi for when, psi in turns if executes[1] < when < executes[2]) - threshold
    return executes, (math.degrees(first), math.degrees(second))


@pytest.mark.parametrize("angle, duration", [(10.0, 230.0), (20.0, 280.0)])
def test_the_zigzag_reverses_at_the_crossing_instant(angle, duration):
    """Truth: the event-switched DOP853 run above. Reversals at the sample past the threshold were
    0–Δt late (overshoots 0.014° and the third execute 0.036 s off at Δt 0.05 s); at the interpolated
    crossing both Δt agree with it within 1e-3° and 1e-3 s (measured: ≤ 2e-5), so within 0.002 of each other."""
    executes, overshoots = _zigzag_by_events(angle, angle, MARINER.gear, duration)
    for dt in (0.05, 0.01):
        sim = HullSimulator(MARINER.params, dt, excitation=Zigzag(angle, angle), limits=MARINER.gear)
        n = int(round(duration / dt))
        traj = [sim.step(m) for m in (n // 3, n - n // 3)]  # the run crosses a chunk boundary
        t, psi = np.concatenate([tr.t for tr in traj]), np.concatenate([tr.psi for tr in traj])
        m = zigzag_measures(t, psi, angle, angle)
        assert abs(m.first_overshoot_deg - overshoots[0]) < 1e-3, dt
        assert abs(m.second_overshoot_deg - overshoots[1]) < 1e-3, dt
        assert abs(m.time_to_second_execute_s - executes[0]) < 1e-3, dt
        assert abs(m.time_to_third_execute_s - executes[1]) < 1e-3, dt


def test_a_chunked_zigzag_continues_exactly():
    def run(sizes):
        sim = HullSimulator(MARINER.params, 0.05, excitation=Zigzag(10.0, 10.0), limits=MARINER.gear,
                            environment=Environment(offset_deg=1.0, gust_deg=1.0, seed=4))
        return np.concatenate([sim.step(n).psi for n in sizes])

    whole, parts = run([5000]), run([617, 1, 1900, 2482])
    assert np.array_equal(whole, parts)
    assert np.max(whole) > math.radians(10.0) and np.min(whole) < -math.radians(10.0)  # two reversals at least
