"""Tests of workbench.simulation.run against RK4, python-control, analytic responses and DC gains."""

import dataclasses

import control
import numpy as np
import pytest

from workbench.simulation import discrete
from workbench.simulation import exact
from workbench.ship import model
from workbench.simulation import run as sim
from workbench.errors import InvalidParametersError, UnstableParametersError
from workbench.experiments.excitation import Multisine, RudderLimits, RudderSteps, Steps, Zigzag, default_excitation
from workbench.ship.vessels import CARGO, PATROL

DT = 0.02


def rk4_closed_loop(p, t, psi_set, x0, substeps=4):
    """Fine-step RK4 of x' = A·x + B·u with u linear between the samples (the FOH input)."""
    sys = model.closed_loop(p)
    a, b = np.asarray(sys.A), np.asarray(sys.B)[:, 0]
    h = (t[1] - t[0]) / substeps
    x = np.array(x0, dtype=float)
    out = [x[0]]
    for k in range(len(t) - 1):
        u0, u1 = psi_set[k], psi_set[k + 1]
        for j in range(substeps):
            ua = u0 + (u1 - u0) * j / substeps
            um = u0 + (u1 - u0) * (j + 0.5) / substeps
            ub = u0 + (u1 - u0) * (j + 1) / substeps
            k1 = a @ x + b * ua
            k2 = a @ (x + h / 2 * k1) + b * um
            k3 = a @ (x + h / 2 * k2) + b * um
            k4 = a @ (x + h * k3) + b * ub
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        out.append(x[0])
    return np.array(out)


def test_exact_matches_fine_rk4_patrol():
    t = np.arange(2500) * DT
    psi_set = default_excitation(PATROL).setpoint(t)
    x0 = [0.05, 0.01, 0.0, -0.02]
    truth = rk4_closed_loop(PATROL, t, psi_set, x0)
    psi = sim.simulate_exact(PATROL, t, psi_set, x0=x0).psi
    # RK4 at h = 0.005 s with the fastest pole at −3.1 1/s: global error ~1e-11
    assert np.max(np.abs(psi - truth)) < 1e-9


def test_exact_matches_forced_response_with_every_input():
    t = np.arange(30_000) * DT
    rng = np.random.default_rng(1)
    u = np.vstack([Multisine(band_s=(30.0, 400.0)).setpoint(t), 1e-3 * rng.standard_normal(t.size),
                   np.full(t.size, 0.01)])
    x0 = [0.1, -0.002, 1e-4, 0.03]
    ref = control.forced_response(model.closed_loop(CARGO), T=t, U=u, X0=x0)
    traj = sim.simulate_exact(CARGO, t, u[0], u[1], u[2], x0=x0)
    assert np.max(np.abs(traj.psi - ref.outputs[0])) < 1e-9
    for i, name in enumerate(model.OUTPUTS):
        scale = np.max(np.abs(ref.outputs[i]))
        assert np.max(np.abs(getattr(traj, name) - ref.outputs[i])) < 1e-8 * scale, name


def test_r_ddot_satisfies_the_regression_form():
    """Eq. 29: ψ''' = θ1·ψ'' + θ2·ψ' + θ3·δ' + θ4·δ on the closed loop's own outputs."""
    t = np.arange(20_000) * DT
    traj = sim.simulate_exact(PATROL, t, default_excitation(PATROL).setpoint(t))
    th = PATROL.theta
    rhs = th[0] * traj.r_dot + th[1] * traj.r + th[2] * traj.delta_dot + th[3] * traj.delta
    assert np.max(np.abs(traj.r_ddot - rhs)) < 1e-12 * np.max(np.abs(traj.r_ddot)) + 1e-15


@pytest.mark.parametrize("p", [CARGO, PATROL])
def test_constant_setpoint_steady_state_is_the_dc_gain(p):
    """P loop: ψ → ψ_set + δ0/(sign(K)·k_p) (rudder cancels the bias), r → 0."""
    slowest = np.min(np.abs(model.closed_loop(p).poles().real))
    t = np.arange(int(40 / slowest / DT)) * DT
    psi_set, bias = np.deg2rad(15.0), np.deg2rad(1.0)
    traj = sim.simulate_exact(p, t, psi_set, delta_bias=bias)
    assert traj.psi[-1] == pytest.approx(psi_set + bias / p.loop_gain, abs=1e-9)
    assert abs(traj.r[-1]) < 1e-11 and traj.delta[-1] == pytest.approx(-bias, abs=1e-9)


def nomoto_step(p, t, d):
    """Partial fractions of K·(1+T3·s)/(s·(1+T1·s)(1+T2·s)) for a rudder step d."""
    c1, c2 = (p.T1 - p.T3) / (p.T1 - p.T2), (p.T2 - p.T3) / (p.T2 - p.T1)
    e1, e2 = np.exp(-t / p.T1), np.exp(-t / p.T2)
    r = p.K * d * (1 - c1 * e1 - c2 * e2)
    psi = p.K * d * (t - c1 * p.T1 * (1 - e1) - c2 * p.T2 * (1 - e2))
    return psi, r


@pytest.mark.parametrize("p", [CARGO, PATROL])
def test_plant_response_is_the_analytic_step_response(p):
    t = np.arange(int(20 * p.T1 / DT)) * DT
    d = np.deg2rad(5.0)
    # x0 is the state just after the step: r' jumps by K·T3·d/(T1·T2)
    x0 = [0.0, 0.0, p.K * p.T3 * d / (p.T1 * p.T2)]
    psi, r, _, _ = sim.plant_response(p, t, np.full(t.size, d), x0=x0)
    psi_true, r_true = nomoto_step(p, t, d)
    assert np.max(np.abs(r - r_true)) < 1e-12
    assert np.max(np.abs(psi - psi_true)) < 1e-10 * max(1.0, np.max(np.abs(psi_true)))


def test_plant_response_with_a_double_pole_uses_the_fallback():
    """T1 = T2 = T: r = K·d·[1 − e^{−t/T}(1 + t/T) + T3·t·e^{−t/T}/T²]."""
    p = CARGO.with_(T1=20.0, T2=20.0)
    t = np.arange(20_000) * DT
    d = np.deg2rad(3.0)
    x0 = [0.0, 0.0, p.K * p.T3 * d / (p.T1 * p.T2)]
    _, r, _, _ = sim.plant_response(p, t, np.full(t.size, d), x0=x0)
    e = np.exp(-t / 20.0)
    r_true = p.K * d * (1 - e * (1 + t / 20.0) + p.T3 * t * e / 400.0)
    assert np.max(np.abs(r - r_true)) < 1e-12


def test_plant_response_reproduces_the_closed_loop_heading():
    """The closed loop's own δ fed to Eq. 1 gives back its ψ (δ is only piecewise linear to O(Δt²))."""
    t = np.arange(50_000) * DT
    traj = sim.simulate_exact(CARGO, t, default_excitation(CARGO).setpoint(t), x0=[0, 0, 0, 0.01])
    psi, r, r_dot, r_ddot = sim.plant_response(CARGO, t, traj.delta, x0=[0, 0, traj.r_dot[0]])
    assert np.max(np.abs(psi - traj.psi)) < 1e-6
    assert np.max(np.abs(r_ddot[1:-1] - traj.r_ddot[1:-1])) < 1e-3 * np.max(np.abs(traj.r_ddot))


def test_block_fallback_equals_modal_filter():
    disc, _, _ = exact._closed_loop_foh(CARGO, DT)
    t = np.arange(10_007) * DT
    u = np.vstack([default_excitation(CARGO).setpoint(t), np.zeros_like(t), np.full(t.size, 0.01)])
    x_modal, end_modal = discrete.propagate(disc, u, np.array([0.1, 0, 0, 0]))
    assert disc.recursion.modes is not None
    blocked = dataclasses.replace(disc, recursion=dataclasses.replace(disc.recursion, modes=None))
    x_block, end_block = discrete.propagate(blocked, u, np.array([0.1, 0, 0, 0]))
    assert np.max(np.abs(x_modal - x_block)) < 1e-12
    assert np.max(np.abs(end_modal - end_block)) < 1e-12


def test_unstable_and_bad_grids_raise():
    t = np.arange(100) * DT
    with pytest.raises(UnstableParametersError, match="unstable"):
        sim.simulate_exact(CARGO.with_(k_p=5.0), t, 0.1)
    with pytest.raises(InvalidParametersError, match="uniform"):
        sim.simulate_exact(CARGO, np.r_[t, 5.0], 0.1)
    with pytest.raises(InvalidParametersError, match="psi_set"):
        sim.simulate_exact(CARGO, t, np.zeros(99))


def test_step_simulator_chunks_equal_one_long_run():
    t = np.arange(6000) * DT
    exc = default_excitation(PATROL)
    noise = 1e-3 * np.random.default_rng(0).standard_normal(t.size)
    full = sim.simulate_exact(PATROL, t, exc.setpoint(t), noise, 0.002, x0=[0.1, 0, 0, 0])
    stepper = sim.StepSimulator(PATROL, DT, excitation=exc, x0=[0.1, 0, 0, 0])
    parts, k = [], 0
    for n in (1, 2, 997, 3000, 2000):
        psi_set = exc.setpoint if n != 997 else exc.setpoint(t[k:k + n])  # function or array
        parts.append(stepper.step(n, psi_set, noise[k:k + n], 0.002))
        k += n
    for name in ("psi", "r", "delta", "r_ddot", "delta_cmd"):
        joined = np.concatenate([getattr(c, name) for c in parts])
        assert np.max(np.abs(joined - getattr(full, name))) < 1e-12, name
    assert stepper.t == pytest.approx(t[-1] + DT)


def test_step_simulator_rejects_unstable_params_and_keeps_state():
    t = np.arange(4000) * DT
    exc = default_excitation(CARGO)
    full = sim.simulate_exact(CARGO, t, exc.setpoint(t))
    stepper = sim.StepSimulator(CARGO, DT, excitation=exc)
    first = stepper.step(1500)
    before = stepper.state.copy()
    with pytest.raises(UnstableParametersError):
        stepper.set_params(CARGO.with_(k_p=5.0))
    assert stepper.params == CARGO and np.array_equal(stepper.state, before)
    second = stepper.step(2500)
    assert np.max(np.abs(np.r_[first.psi, second.psi] - full.psi)) < 1e-12


def test_step_simulator_parameter_change_continues_from_the_state():
    """After set_params the chunk is the new loop's exact run from the old loop's state at that sample."""
    t = np.arange(3000) * DT
    exc = default_excitation(CARGO)
    old = sim.simulate_exact(CARGO, t, exc.setpoint(t))
    stepper = sim.StepSimulator(CARGO, DT, excitation=exc)
    stepper.step(1000)
    new_params = CARGO.with_(K=0.12, k_p=0.2)
    stepper.set_params(new_params)
    chunk = stepper.step(2000)
    x_switch = [old.psi[1000], old.r[1000], old.r_dot[1000], old.delta[1000]]
    ref = sim.simulate_exact(new_params, t[1000:], exc.setpoint(t[1000:]), x0=x_switch)
    assert np.max(np.abs(chunk.psi - ref.psi)) < 1e-12
    assert np.max(np.abs(chunk.delta - ref.delta)) < 1e-12


@pytest.mark.parametrize("excitation,limits", [(Zigzag(), None), (Steps(20.0, 60.0), RudderLimits(20, 2.0)),
                                               (RudderSteps(10.0, 40.0), RudderLimits())])
def test_step_simulator_per_sample_path_chunks_equal_one_long_run(excitation, limits):
    t = np.arange(5000) * DT
    full = sim.simulate_nonlinear(CARGO, t, excitation, limits)
    stepper = sim.StepSimulator(CARGO, DT, excitation=excitation, limits=limits)
    joined = np.concatenate([stepper.step(n).psi for n in (700, 1300, 3000)])
    assert np.max(np.abs(joined - full.psi)) < 1e-14


@pytest.mark.parametrize("p", [CARGO, PATROL])
def test_zigzag_switches_at_the_heading_thresholds(p):
    t = np.arange(int(1500 / DT)) * DT
    traj = sim.simulate_nonlinear(p, t, Zigzag(10.0, 10.0))
    change = np.rad2deg(traj.psi - traj.psi[0])
    cmd = np.rad2deg(traj.delta_cmd)
    switches = np.flatnonzero(np.diff(np.sign(cmd)) != 0) + 1
    # the first rudder turns the ship to increasing heading, whatever the sign of K
    assert len(switches) >= 3 and cmd[0] == pytest.approx(10.0 * np.sign(p.K))
    for i, k in enumerate(switches[:4]):
        threshold = 10.0 if i % 2 == 0 else -10.0
        # the command flips at the first sample past the threshold, not before
        assert np.sign(threshold) * change[k] >= 10.0 > np.sign(threshold) * change[k - 1]
    # the ship keeps turning after the rudder reverses: cargo (T1 = 45 s) by degrees
    first_overshoot = change[switches[0]:switches[1]].max() - 10.0
    assert first_overshoot > (0.5 if p is CARGO else 0.0)


def test_zigzag_steps_are_exact_for_the_held_command():
    """Between executes the unsaturated per-sample steps equal python-control's ZOH discretisation of
    the open loop (each execute's own step switches at the crossing, tests/test_manoeuvres.py)."""
    t = np.arange(int(600 / DT)) * DT
    traj = sim.simulate_nonlinear(PATROL, t, Zigzag(10.0, 10.0))
    disc = control.c2d(model.open_loop(PATROL), DT, method="zoh")
    reversals = np.flatnonzero(np.diff(traj.delta_cmd)) + 1  # first sample after each execute's step
    assert reversals.size >= 5
    states = np.vstack([traj.psi, traj.r, traj.r_dot, traj.delta])
    for start, stop in zip(np.r_[0, reversals], np.r_[reversals, t.size]):
        leg = slice(start, stop)
        ref = control.forced_response(disc, T=np.arange(stop - start) * DT, U=np.vstack([traj.delta_cmd[leg], 0 * t[leg]]),
                                      X0=states[:, start])
        assert np.max(np.abs(traj.psi[leg] - ref.outputs[0])) < 1e-10
        assert np.max(np.abs(traj.delta[leg] - ref.outputs[3])) < 1e-12


def test_rudder_rate_and_angle_limits_are_respected():
    t = np.arange(int(1200 / DT)) * DT
    limits = RudderLimits(max_angle_deg=15.0, max_rate_deg_s=1.5)
    traj = sim.simulate_nonlinear(CARGO, t, Steps(90.0, 150.0, seed=2), limits=limits)
    rate = np.rad2deg(np.diff(traj.delta)) / DT
    assert np.max(np.abs(rate)) <= 1.5 + 1e-9
    assert np.max(np.abs(np.rad2deg(traj.delta))) <= 15.0 + 1e-9
    assert np.sum(np.abs(rate) > 1.5 - 1e-9) > 300  # the rate limit was active (> 6 s of it)
    # a 180° heading error asks for 21.6°: the command is clipped and the rudder settles on the limit
    assert np.max(np.abs(np.rad2deg(traj.delta_cmd))) == pytest.approx(15.0, abs=1e-12)
    assert np.max(np.abs(np.rad2deg(traj.delta))) > 14.9


def test_rate_limited_rudder_ramp_gives_the_analytic_ramp_response():
    """δ = R·t from rest: r is R times the integral of the step response (partial fractions)."""
    limits = RudderLimits(max_angle_deg=35.0, max_rate_deg_s=1.0)
    t = np.arange(int(20 / DT)) * DT
    traj = sim.simulate_nonlinear(CARGO, t, RudderSteps(10.0, 100.0), limits=limits)
    rate = np.sign(traj.delta_cmd[0]) * np.deg2rad(1.0)
    ramp = t <= 5.0  # (δ_c − δ)/T_m > R while |δ| < 10° − 1°/s·5 s
    np.testing.assert_allclose(traj.delta[ramp], rate * t[ramp], atol=1e-15)
    r_true = rate * nomoto_step(CARGO, t, 1.0)[0]
    assert np.max(np.abs(traj.r[ramp] - r_true[ramp])) < 1e-13
    assert np.all(np.abs(traj.delta_dot[ramp][:-1]) == pytest.approx(np.deg2rad(1.0)))
    assert np.all(np.abs(traj.delta_dot[t > 5.1]) < np.deg2rad(1.0))


@pytest.mark.parametrize("p", [CARGO, PATROL], ids=lambda p: p.name)
def test_limits_that_never_bind_change_nothing(p):
    """Truth: the exact FOH loop; inside its limits the P loop is stepped by the same recursion,
    in one run or in chunks (the limit check must not depend on the chunking)."""
    exc = default_excitation(p)
    t = np.arange(20000) * DT
    exact = sim.simulate_exact(p, t, exc.setpoint(t))
    limited = sim.simulate_nonlinear(p, t, exc, limits=RudderLimits(90.0, 90.0))
    assert np.max(np.abs(limited.psi - exact.psi)) < 1e-12
    assert np.max(np.abs(limited.delta - exact.delta)) < 1e-12
    stream = sim.StepSimulator(p, DT, excitation=exc, limits=RudderLimits(90.0, 90.0))
    chunks = np.concatenate([stream.step(n).psi for n in (1, 4999, 7000, 8000)])
    assert np.max(np.abs(chunks - exact.psi)) < 1e-12


def test_a_limit_reached_within_an_analog_step_is_taken_again_held_whatever_the_chunking():
    """A 180° set-point jump inside one sample: the rate limit holds at every step, and chunks
    that split the jump's samples equal one long run."""
    t = np.arange(int(400 / DT)) * DT
    exc = Steps(90.0, 150.0, seed=2)
    limits = RudderLimits(max_angle_deg=15.0, max_rate_deg_s=1.5)
    whole = sim.simulate_nonlinear(CARGO, t, exc, limits=limits)
    jumps = np.flatnonzero(np.diff(exc.setpoint(t)) != 0)
    stream = sim.StepSimulator(CARGO, DT, excitation=exc, limits=limits)
    sizes = np.diff(np.concatenate([[0], jumps + 1, [t.size]]))
    chunked = np.concatenate([stream.step(int(n)).delta for n in sizes if n])
    np.testing.assert_allclose(chunked, whole.delta, rtol=0, atol=1e-13)
    assert np.max(np.abs(np.diff(whole.delta))) <= np.deg2rad(1.5) * DT * (1 + 1e-9)


def test_sensor_noise_statistics_and_seed():
    n = 200_000
    s = sim.SensorModel(heading_sigma_deg=0.5, rudder_sigma_deg=0.2, seed=5)
    h, r = s.draw(n)
    # std of a std estimate is σ/√(2n) ≈ 0.16 %: 1 % is > 6 of them
    assert np.rad2deg(h.std()) == pytest.approx(0.5, rel=0.01)
    assert np.rad2deg(r.std()) == pytest.approx(0.2, rel=0.01)
    assert np.array_equal(s.draw(n)[0], h)
    assert not np.array_equal(sim.SensorModel(0.5, 0.2, seed=6).draw(n)[0], h)


def test_sensor_outliers_fraction_and_size():
    n = 100_000
    h, _ = sim.SensorModel(heading_sigma_deg=0.05, outlier_fraction=0.03, outlier_size_deg=(5, 20)).draw(n)
    spikes = np.abs(np.rad2deg(h)) > 1.0  # 20 σ: only outliers
    assert spikes.sum() == 3000
    size = np.abs(np.rad2deg(h[spikes]))
    assert size.min() > 4.7 and size.max() < 20.3
    assert 0.45 < np.mean(h[spikes] > 0) < 0.55


def test_run_records_the_noise_the_autopilot_saw():
    sensor = sim.SensorModel(heading_sigma_deg=0.2, rudder_sigma_deg=0.1, outlier_fraction=0.01,
                             seed=3, wrap_heading=True)
    exc = default_excitation(PATROL)
    traj, log = sim.run(PATROL, exc, 200.0, sensor=sensor)
    assert len(log) == 10_000 and log.meta["heading_wrapped"] is True
    replay = sim.simulate_exact(PATROL, traj.t, exc.setpoint(traj.t), psi_noise=log.heading - traj.psi)
    assert np.max(np.abs(replay.psi - traj.psi)) < 1e-12
    np.testing.assert_allclose(log.heading_set, exc.setpoint(traj.t))
    assert log.meta["excitation"] == exc.describe() and log.meta["vessel"] == "patrol"
    _, zig_log = sim.run(CARGO, Zigzag(), 100.0)
    assert zig_log.heading_set is None and zig_log.rudder_cmd is not None


def test_bench_cases_agree():
    from workbench.bench.cases import simulation_cases

    cases = simulation_cases(CARGO, duration_s=200.0)
    assert np.max(np.abs(cases["exact"]() - cases["forced_response"]())) < 1e-9


def test_sensors_measure_a_one_sample_chunk_as_the_longer_run_does():
    """The live loop may step one sample at a time; its log must equal the same samples measured at once."""
    from workbench.ship.sensors import SensorModel, measure

    stream = sim.StepSimulator(CARGO, dt=0.02, excitation=default_excitation(CARGO))
    whole = stream.step(3)
    sensor = SensorModel(heading_sigma_deg=0.0, rudder_sigma_deg=0.0)
    first = measure(dataclasses.replace(whole, **{f.name: getattr(whole, f.name)[:1]
                                                  for f in dataclasses.fields(whole)
                                                  if isinstance(getattr(whole, f.name), np.ndarray)}), sensor)
    assert first.meta["dt"] is None
    assert first.heading[0] == measure(whole, sensor).heading[0]
