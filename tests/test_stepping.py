"""Per-sample loop: integrator order, gear limits, instability you can watch, chunking, disturbance."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from workbench.ship import autopilot as ap
from workbench.ship import model
from workbench.ship.environment import Environment
from workbench.experiments.excitation import Steps
from workbench.simulation.stepping import run_chunk
from workbench.ship.gear import RudderLimits
from workbench.simulation.streaming import StepSimulator
from workbench.ship.vessels import CARGO, PATROL

UNSTABLE_SHIP = CARGO.with_(n1=-0.4, n3=600.0, name="unstable cargo")


def _open_loop_step(p, h, t_end, rudder, limits=None):
    n = int(round(t_end / h)) + 1
    zeros = np.zeros(n)
    return run_chunk(p, h, np.zeros(4), "rudder", np.full(n, rudder), zeros, zeros, limits)


def _reference(p, t, rudder):
    """Eq. 1 with H(r) and gear Eq. 3 for a constant command, by scipy's DOP853 at rtol 1e-12."""
    def rhs(_, x):
        rate = (rudder - x[3]) / p.T_m
        return [x[1], x[2], model.r_ddot(p, x[1], x[2], x[3], rate), rate]

    return solve_ivp(rhs, (0.0, t[-1]), np.zeros(4), method="DOP853", t_eval=t, rtol=1e-12, atol=1e-15).y


def test_cubic_term_error_is_second_order_in_the_step():
    """Truth: a high-order adaptive solver (independent of the stepper). The cubic residual is
    integrated by exponential Adams–Bashforth 2, so halving Δt divides the error by about 4."""
    p, t_end, rudder = UNSTABLE_SHIP, 120.0, np.deg2rad(15.0)
    errors = []
    for h in (0.4, 0.2, 0.1, 0.05):
        out = _open_loop_step(p, h, t_end, rudder)
        t = np.arange(out.states.shape[0]) * h
        ref = _reference(p, t, rudder)
        errors.append(np.max(np.abs(out.states[:, 1] - ref[1])))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 3.5) & (ratios < 4.6)), ratios
    assert errors[-1] < 1e-6 * np.max(np.abs(ref[1]))


def test_linear_term_with_any_slope_is_exact():
    """Truth: the same solver; with n3 = 0 the step is the matrix exponential, exact for any n1."""
    p = CARGO.with_(n1=-0.3, name="directionally unstable")
    out = _open_loop_step(p, 0.5, 80.0, np.deg2rad(5.0))
    ref = _reference(p, np.arange(out.states.shape[0]) * 0.5, np.deg2rad(5.0))
    np.testing.assert_allclose(out.states.T, ref, rtol=1e-9, atol=1e-13)


@pytest.mark.parametrize("p", [CARGO, UNSTABLE_SHIP], ids=["linear", "cubic"])
def test_rate_limited_step_is_a_ramp_of_exactly_the_limit_slope(p):
    """Truth: the limit itself, δ(t) = δ'_max·t while the gear's own rate (δ_c − δ)/T_m exceeds it."""
    limits = RudderLimits(35.0, 2.3)
    h = 0.05
    out = _open_loop_step(p, h, 12.0, np.deg2rad(20.0), limits)
    delta = out.states[:, 3]
    ramp = np.arange(delta.size) * h * limits.max_rate
    during = ramp < np.deg2rad(20.0) - p.T_m * limits.max_rate - limits.max_rate * h
    assert during.sum() > 50
    np.testing.assert_allclose(delta[during], ramp[during], rtol=0, atol=1e-13)
    assert out.rate_limited[during].all()
    assert np.max(delta) <= np.deg2rad(20.0) + 1e-15


def test_the_issue_case_stays_within_the_gear_limits():
    """k_p = 3 with 35° steps made the unlimited rudder reach ±242°; with the cargo gear the rudder
    stays within ±35°, moves at most 2.3°/s, and the yaw rate within the steady |K|·35°."""
    p = CARGO.with_(k_p=3.0)
    limits = RudderLimits(35.0, 2.3)
    sim = StepSimulator(p, 0.1, excitation=Steps(35.0, 300.0), limits=limits, allow_unstable=True)
    traj = sim.step(30000)
    assert np.max(np.abs(traj.delta)) <= limits.max_angle + 1e-12
    assert np.max(np.abs(traj.delta_dot)) <= limits.max_rate + 1e-12
    assert traj.saturated.any() and traj.rate_limited.any()
    assert np.max(np.abs(traj.r)) <= abs(p.K) * limits.max_angle * 1.001
    assert np.all(np.isfinite(traj.psi)) and not traj.diverged.any()


def test_unstable_loop_runs_on_into_a_limit_cycle_and_reset_recovers():
    """Truth: the closed-loop poles say unstable; the limited loop keeps oscillating with a bounded,
    non-decaying amplitude instead of freezing or blowing up."""
    p = CARGO.with_(k_p=10.0)
    limits = RudderLimits(35.0, 2.3)
    with pytest.raises(Exception, match="unstable"):
        StepSimulator(p, 0.1, limits=limits)
    sim = StepSimulator(p, 0.1, limits=limits, allow_unstable=True, x0=[np.deg2rad(5), 0, 0, 0])
    assert sim.unstable and np.max(sim.poles.real) > 0
    traj = sim.step(40000, psi_set=np.zeros(40000))
    late = np.abs(traj.psi[-10000:]).max()
    assert np.deg2rad(5) < late < np.deg2rad(90) and np.all(np.isfinite(traj.psi))
    sim.reset()
    assert sim.t == 0 and np.all(sim.state == 0)


def test_a_state_beyond_its_physical_range_stops_with_a_flag_not_nan():
    """Directionally unstable ship, no cubic term, no limits: r grows without bound; the loop stops."""
    p = CARGO.with_(n1=-1.0, k_p=0.0)
    sim = StepSimulator(p, 0.1, x0=[0, 0.001, 0, 0], allow_unstable=True)
    traj = sim.step(200000, psi_set=np.zeros(200000))
    assert sim.diverged and "physical range" in sim.diverged
    assert traj.diverged[-1] and not traj.diverged[0]
    assert np.all(np.isfinite(traj.r)) and np.max(np.abs(traj.r)) <= 1.0
    again = sim.step(10, psi_set=np.zeros(10))
    assert again.diverged.all() and np.all(again.r == traj.r[-1])
    sim.reset()
    assert sim.diverged is None


def test_chunks_with_every_option_equal_one_long_run():
    """Truth: one long run; nonlinear ship, PID, limits, disturbance, gusts and waves."""
    env = Environment(offset_deg=2.0, variation_deg=1.0, gust_deg=1.0, wave_std_deg=0.5, seed=4)
    kw = dict(excitation=Steps(10.0, 100.0), limits=RudderLimits(35.0, 2.3),
              autopilot=ap.suggested(CARGO, "pid"), environment=env)
    p = CARGO.with_(n1=0.8, n3=100.0)
    whole = StepSimulator(p, 0.05, **kw).step(4000, psi_noise=np.zeros(4000))
    sim = StepSimulator(p, 0.05, **kw)
    parts = [sim.step(n) for n in (1, 999, 1500, 1500)]
    for name in ("psi", "r", "delta", "delta_cmd", "wave_psi", "delta_env", "north", "east", "disturbance"):
        joined = np.concatenate([getattr(part, name) for part in parts])
        np.testing.assert_allclose(joined, getattr(whole, name), rtol=0, atol=1e-9, err_msg=name)


def test_lumped_disturbance_is_what_the_linear_rudder_model_leaves_over():
    """Truth: ψ''' − θ·[r', r, δ', δ] from the simulated states equals [K·δ_e + r − H(r)]/(T1·T2)."""
    env = Environment(offset_deg=3.0, gust_deg=1.0, seed=2)
    p = PATROL.with_(n1=0.5, n3=2.0)
    traj = StepSimulator(p, 0.02, excitation=Steps(10.0, 20.0), limits=RudderLimits(35.0, 10.0),
                         environment=env).step(3000)
    left = model.unexplained_yaw(p, traj.r_ddot, traj.r_dot, traj.r, traj.delta, traj.delta_dot)
    np.testing.assert_allclose(left, traj.disturbance, rtol=1e-9, atol=1e-12)
    assert np.std(traj.disturbance) > 0


def test_vectorised_chunks_inside_the_limits_equal_the_per_sample_loop():
    """Truth: the per-sample loop over the whole grid (run_chunk alone). The stream takes chunks
    whose gear stays inside its limits by the vectorised exact path, the others per sample."""
    p, h = CARGO, 0.05
    env = Environment(offset_deg=1.0, gust_deg=0.5, wave_std_deg=0.3, seed=8)
    limits = RudderLimits(35.0, 2.3)
    exc = Steps(90.0, 150.0, seed=3)
    sim = StepSimulator(p, h, excitation=exc, limits=limits, environment=env)
    sizes = [7, 193, 800] * 12
    chunks = [sim.step(k) for k in sizes if k]
    psi = np.concatenate([c.psi for c in chunks])
    t = np.arange(psi.size) * h
    delta_env, wave = _env_series(env, h, t)
    loop = run_chunk(p, h, np.zeros(4), "heading", exc.setpoint(t), wave, delta_env, limits)
    np.testing.assert_allclose(psi, loop.states[:, 0], rtol=0, atol=1e-10)
    flags = np.concatenate([c.rate_limited for c in chunks])
    assert flags.any() and not flags.all()


def _env_series(env, h, t):
    from workbench.ship.environment import EnvironmentStream

    return EnvironmentStream(env, h).take(t)
