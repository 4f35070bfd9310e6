"""Manoeuvres: steady turn of the linear model, zigzag overshoots against python-control, IMO limits."""

import control
import numpy as np
import pytest

from workbench.experiments import manoeuvres as mn
from workbench.ship import model
from workbench.ship.gear import RudderLimits
from workbench.simulation.streaming import StepSimulator
from workbench.ship.vessels import CARGO, PARTICULARS, PATROL, Particulars


@pytest.mark.parametrize("p", [CARGO, PATROL], ids=lambda p: p.name)
def test_steady_turn_has_r_equal_k_delta_and_radius_u_over_r(p):
    """Truth: Eq. 1 at rest, r = K·δ, and a circle of radius U/r traced by the track."""
    part = PARTICULARS[p.name]
    traj, m = mn.run_manoeuvre("turning", p, part, RudderLimits(35.0, np.rad2deg(part.rudder_rate_limit)))
    r_steady = p.K * np.deg2rad(35.0)
    assert traj.r[-1] == pytest.approx(r_steady, rel=1e-6)
    radius = part.speed_mps / abs(r_steady)
    assert m.steady_radius_m == pytest.approx(radius, rel=1e-5)
    # The last full circle of the track: every point at U/r from its centre.
    period = 2 * np.pi / abs(r_steady)
    last = traj.t > traj.t[-1] - period
    centre = np.array([traj.north[last].mean(), traj.east[last].mean()])
    distance = np.hypot(traj.north[last] - centre[0], traj.east[last] - centre[1])
    np.testing.assert_allclose(distance, radius, rtol=2e-3)
    assert m.advance_m > 0 and m.tactical_diameter_m > 2 * radius * 0.9


@pytest.mark.parametrize("p", [CARGO, PATROL], ids=lambda p: p.name)
def test_zigzag_overshoots_match_python_control_with_bisected_switching(p):
    """Truth: python-control's forced_response of the linear, unlimited plant + gear, each
    execute found by bisection on the continuous response (no sampling of the switching)."""
    rudder = threshold = np.deg2rad(10.0)
    sys = model.open_loop(p)
    # Reference overshoots: after execute k the heading keeps turning; its extreme before the
    # next execute minus the threshold.
    x = np.zeros(4)
    sign, overshoots = 1.0, []
    for k in range(3):
        cmd = sign * rudder * np.sign(p.K)
        grid = np.arange(0.0, 20 * (p.T1 + p.T2), (p.T1 + p.T2) / 1000)
        u = np.vstack([np.full(grid.size, cmd), np.zeros(grid.size)])
        res = control.forced_response(sys, T=grid, U=u, X0=x, return_x=True)
        psi = res.outputs[0]
        if k:
            # the heading still moves the old way after the execute: its extreme is the overshoot
            back = np.flatnonzero(sign * psi >= threshold)
            overshoots.append(np.rad2deg(np.max(-sign * psi[: back[0]]) - threshold))
        crossed = np.flatnonzero(sign * psi >= threshold)[0]
        lo, hi = grid[crossed - 1], grid[crossed]
        for _ in range(24):
            mid = 0.5 * (lo + hi)
            out = control.forced_response(sys, T=np.array([0.0, mid]), U=np.array([[cmd, cmd], [0, 0]]), X0=x)
            lo, hi = (lo, mid) if sign * out.outputs[0, -1] >= threshold else (mid, hi)
        x = control.forced_response(sys, T=np.array([0.0, hi]), U=np.array([[cmd, cmd], [0, 0]]), X0=x,
                                    return_x=True).states[:, -1]
        sign = -sign
    dt = 0.005 if p is PATROL else 0.01
    traj = StepSimulator(p, dt, excitation=mn.excitation_for("zigzag10")).step(
        int(mn.duration_for("zigzag10", p) / dt))
    ours = mn.zigzag_measures(traj.t, traj.psi, 10.0, 10.0)
    tolerance = np.rad2deg(abs(p.K) * rudder * dt) * 2
    assert ours.first_overshoot_deg == pytest.approx(overshoots[0], abs=tolerance)
    assert ours.second_overshoot_deg == pytest.approx(overshoots[1], abs=tolerance)


def test_imo_limits_follow_length_over_speed():
    """Truth: MSC.137(76) by hand, for L/U below 10 s, between, and above 30 s."""
    m = mn.ZigzagMeasures(10.0, 10.0, 12.0, 30.0, 30.0, 90.0, 300.0)
    short = {c.name: c.limit for c in mn.zigzag_criteria(m, Particulars(50.0, 10.0, 0.6, 0.04))}
    middle = {c.name: c.limit for c in mn.zigzag_criteria(m, Particulars(200.0, 10.0, 0.6, 0.04))}
    long = {c.name: c.limit for c in mn.zigzag_criteria(m, Particulars(400.0, 10.0, 0.6, 0.04))}
    assert short["10/10 first overshoot"] == 10 and short["10/10 second overshoot"] == 25
    assert middle["10/10 first overshoot"] == 15 and middle["10/10 second overshoot"] == 32.5
    assert long["10/10 first overshoot"] == 20 and long["10/10 second overshoot"] == 40
    assert middle["initial turning: distance run by the second execute"] == 500
    twenty = mn.zigzag_criteria(mn.ZigzagMeasures(20.0, 20.0, 26.0, 1, 1, 1, 1), PARTICULARS["cargo"])
    assert [c.passed for c in twenty] == [False] and twenty[0].limit == 25
    turning = mn.turning_criteria(mn.TurningMeasures(35.0, 600.0, 300.0, 800.0, 200.0, 1, 1),
                                  PARTICULARS["cargo"])
    assert [c.passed for c in turning] == [True, False]
    # L/U = 20 s: the second-overshoot limit is 17.5 + 0.75·20 = 32.5°, 17.5° above the first (not 15°).
    assert middle["10/10 second overshoot"] - middle["10/10 first overshoot"] == 17.5


def test_the_standards_scope_is_stated_for_ships_under_100_m():
    """Truth: MSC.137(76) §1.2 — ships of 100 m in length and over."""
    assert mn.applicability(PARTICULARS["cargo"]) is None and mn.applicability(PARTICULARS["mariner"]) is None
    note = mn.applicability(PARTICULARS["patrol"])
    assert "100 m" in note and "30 m" in note and "orientation" in note
    _, m = mn.run_manoeuvre("zigzag10", PATROL, PARTICULARS["patrol"], None, dt=0.05)
    assert mn.report_lines(m, PARTICULARS["patrol"])[-1] == f"  ({note})"
    assert all("orientation" not in line for line in mn.report_lines(m))


@pytest.mark.parametrize("name", ["cargo", "patrol", "mariner"])
@pytest.mark.parametrize("manoeuvre", ["zigzag10", "zigzag20"])
def test_zigzag_measures_do_not_depend_on_the_sample_interval(name, manoeuvre):
    """Executes at the interpolated crossing: Δt 0.05 s and 0.01 s agree within 0.02° (the issue's target)."""
    from workbench.ship.fleet import vessel_named


    runs = [mn.run_manoeuvre(manoeuvre, vessel_named(name).params, PARTICULARS[name], vessel_named(name).gear, dt=dt)[1]
            for dt in (0.05, 0.01)]
    for field in ("first_overshoot_deg", "second_overshoot_deg"):
        assert getattr(runs[0], field) == pytest.approx(getattr(runs[1], field), abs=0.02), field
    # The mariner's strong cubic term (n3 = 2.9e4 s²) is integrated at O(Δt²): its 20/20 third
    # execute moves 0.012 s of 141 s between the two steps, the linear presets' less than 0.01 s.
    for field in ("time_to_second_execute_s", "time_to_third_execute_s"):
        assert getattr(runs[0], field) == pytest.approx(getattr(runs[1], field),
                                                        abs=0.02 if name == "mariner" else 0.01), field


def _reference_zigzag(p, limits, rudder_deg, heading_deg, executes=3):
    """Overshoots and execute times by scipy's solve_ivp (DOP853, rtol 1e-11) with the gear
    δ' = clip((δ_c − δ)/T, ±ρ) and each execute an event on ψ = ±ψz: an integration of its own."""
    from scipy.integrate import solve_ivp

    from workbench.ship.gear import gear_params

    q = gear_params(p, limits)
    rho, tt = limits.max_rate, q.T1 * q.T2
    rudder, threshold = np.deg2rad(rudder_deg) * np.sign(q.K), np.deg2rad(heading_deg)

    def rhs(t, x, cmd):
        psi, r, rd, d = x
        dd = np.clip((cmd - d) / q.T_m, -rho, rho)
        return [r, rd, (q.K * (d + q.T3 * dd) - q.n1 * r - (q.T1 + q.T2) * rd) / tt, dd]

    x, t0, sign, times, extremes = np.zeros(4), 0.0, 1.0, [], []
    for _ in range(executes):
        event = lambda t, x, cmd, s=sign: s * x[0] - threshold  # noqa: E731
        event.terminal, event.direction = True, 1.0
        sol = solve_ivp(rhs, (t0, t0 + 2000.0), x, args=(sign * rudder,), method="DOP853", rtol=1e-11,
                        atol=1e-13, events=event, dense_output=True)
        tt_ = np.linspace(t0, sol.t_events[0][0], 20001)
        extremes.append(np.max(-sign * sol.sol(tt_)[0]))  # the previous overshoot lies on this leg
        t0, x, sign = float(sol.t_events[0][0]), sol.y_events[0][0], -sign
        times.append(t0)
    overshoots = [np.rad2deg(e - threshold) for e in extremes[1:]]
    return overshoots, times


@pytest.mark.parametrize("name, dt", [("cargo", 0.05), ("patrol", 0.02)])
def test_zigzag_matches_an_independent_integration_with_event_switching(name, dt):
    from workbench.ship.fleet import vessel_named


    p, limits = vessel_named(name).params, vessel_named(name).gear
    (first, second), times = _reference_zigzag(p, limits, 10.0, 10.0)
    _, m = mn.run_manoeuvre("zigzag10", p, PARTICULARS[name], limits, dt=dt)
    assert m.first_overshoot_deg == pytest.approx(first, abs=2e-3)
    assert m.second_overshoot_deg == pytest.approx(second, abs=2e-3)
    assert m.time_to_first_execute_s == 0.0  # MSC.137(76) §4.2.6.1: the initial rudder order
    assert m.time_to_second_execute_s == pytest.approx(times[0], abs=2e-3)
    assert m.time_to_third_execute_s == pytest.approx(times[1], abs=2e-3)


def test_a_chunked_zigzag_equals_one_run():
    from workbench.ship.fleet import vessel_named

    exc = mn.excitation_for("zigzag10")
    one = StepSimulator(PATROL, 0.05, excitation=exc, limits=vessel_named("patrol").gear).step(1200)
    sim = StepSimulator(PATROL, 0.05, excitation=exc, limits=vessel_named("patrol").gear)
    parts = [sim.step(n) for n in [7, 13, 380, 1, 799]]
    np.testing.assert_allclose(np.concatenate([t.psi for t in parts]), one.psi, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(np.concatenate([t.delta_cmd for t in parts]), one.delta_cmd)
