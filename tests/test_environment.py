"""Environment: wave-yaw variance from its spectrum, gust statistics, chunking, what the compass sees,
and the ESO following a step disturbance with the lag its poles predict."""

import math

import numpy as np
import pytest
from scipy import integrate, signal

from workbench.ship import environment as envmod
from workbench.ship import model
from workbench.simulation import run as simulation
from workbench.ship.environment import Environment, EnvironmentStream
from workbench.errors import InvalidParametersError
from workbench.experiments.excitation import Multisine
from workbench.observers.eso import ExtendedStateObserver
from workbench.ship.sensors import SensorModel
from workbench.simulation.streaming import StepSimulator
from workbench.ship.vessels import CARGO


@pytest.mark.parametrize("omega0, damping", [(0.8, 0.1), (0.4, 0.05), (1.2, 0.2)])
def test_wave_variance_is_the_spectrum_integrated(omega0, damping):
    """Truth: (1/2π)∫|h(jω)|² dω by quadrature, the closed form K_w²/(4λω0), and the Lyapunov
    solution of the discrete sampler all equal σ_ψw²."""
    sigma = np.deg2rad(1.5)
    a, b, c = envmod.wave_model(omega0, damping, sigma)
    k_w = b[1]

    def spectrum(w):
        return (k_w * w) ** 2 / ((omega0 ** 2 - w ** 2) ** 2 + (2 * damping * omega0 * w) ** 2)

    numeric = (integrate.quad(spectrum, 0, 2 * omega0, points=[omega0], limit=400)[0]
               + integrate.quad(spectrum, 2 * omega0, np.inf, limit=400)[0]) / np.pi
    assert numeric == pytest.approx(sigma ** 2, rel=1e-6)
    assert envmod.wave_variance(omega0, damping, sigma) == pytest.approx(sigma ** 2, rel=1e-12)
    phi, root, p_inf = envmod._wave_discrete(omega0, damping, sigma, 0.1)
    stationary = phi @ p_inf @ phi.T + root @ root.T
    np.testing.assert_allclose(stationary, p_inf, rtol=1e-9, atol=1e-14)


def test_wave_and_gust_samples_have_their_statistics():
    """Truth: σ_ψw² and σ_g² within Monte-Carlo error; gust autocorrelation e^{-τ/T_g} at τ = T_g."""
    env = Environment(gust_deg=2.0, gust_time_s=5.0, wave_std_deg=1.0, seed=3)
    stream = EnvironmentStream(env, 0.1)
    delta_e, wave = stream.take(np.arange(400_000) * 0.1)
    assert np.rad2deg(np.std(wave)) == pytest.approx(1.0, rel=0.03)
    assert np.rad2deg(np.std(delta_e)) == pytest.approx(2.0, rel=0.03)
    lag = 50
    corr = np.corrcoef(delta_e[:-lag], delta_e[lag:])[0, 1]
    assert corr == pytest.approx(math.exp(-1.0), abs=0.02)


def test_environment_chunks_equal_one_long_run_and_reset_repeats():
    env = Environment(offset_deg=1.0, variation_deg=2.0, variation_period_s=50.0, gust_deg=1.0,
                      wave_std_deg=0.7, seed=9)
    t = np.arange(5000) * 0.05
    stream = EnvironmentStream(env, 0.05)
    whole = stream.take(t)
    stream.reset()
    parts = [stream.take(t[:1]), stream.take(t[1:2000]), stream.take(t[2000:])]
    for i in range(2):
        np.testing.assert_allclose(np.concatenate([p[i] for p in parts]), whole[i], rtol=0, atol=1e-15)
    expected_mean = np.deg2rad(1.0 + 2.0 * np.sin(2 * np.pi * t / 50.0))
    assert np.max(np.abs(whole[0] - expected_mean)) < np.deg2rad(5.0)


def test_the_compass_and_the_autopilot_see_the_waves():
    """Truth: log heading − ψ − sensor error = ψ_w exactly; the ship's ψ has no wave-frequency part."""
    env = Environment(wave_std_deg=2.0, seed=1)
    sensor = SensorModel(heading_sigma_deg=0.1, seed=5)
    traj, log = simulation.run(CARGO, Multisine(), 600.0, dt=0.1, sensor=sensor, environment=env)
    noise = sensor.draw(len(traj))[0]
    np.testing.assert_allclose(log.heading - traj.psi - noise, traj.wave_psi, atol=1e-12)
    assert np.rad2deg(np.std(traj.wave_psi)) > 1.0
    assert "wave yaw" in log.meta["environment"]


def test_bad_environment_values_are_rejected():
    with pytest.raises(InvalidParametersError, match="wave_frequency"):
        Environment(wave_frequency=0.0)
    with pytest.raises(InvalidParametersError, match="gust_deg"):
        Environment(gust_deg=-1.0)


def test_eso_follows_a_step_disturbance_with_the_lag_its_poles_predict():
    """Truth: with all four poles at −ω0 the ESO's z4 is ψ''' through ω0⁴/(s + ω0)⁴ (Eq. 7–9 are a
    linear filter of ψ_meas); a step in the yaw disturbance reaches half its size after the median
    of an Erlang(4, ω0) delay, 3.672/ω0 s."""
    omega0, dt, t_step = 5.0, 0.005, 20.0
    n = int(60.0 / dt)
    t = np.arange(n) * dt
    step = np.where(t >= t_step, np.deg2rad(3.0), 0.0)
    sim = StepSimulator(CARGO, dt)
    traj = sim.step(n, psi_set=np.zeros(n), delta_bias=step)
    z = ExtendedStateObserver(omega0, dt, "tustin").run(traj.psi)
    lowpass = signal.lti([omega0 ** 4], np.poly(np.full(4, -omega0)))
    predicted = signal.lsim(lowpass, traj.r_ddot, t)[1]
    after = t > t_step + 2.0
    size = np.max(np.abs(traj.disturbance))
    assert np.max(np.abs(z[after, 3] - predicted[after])) < 0.02 * size
    estimate = model.unexplained_yaw(CARGO, z[:, 3], z[:, 2], z[:, 1], traj.delta, traj.delta_dot)
    half = t[np.argmax(estimate > 0.5 * traj.disturbance[-1])] - t_step
    assert half == pytest.approx(3.672 / omega0, abs=0.08)



def test_the_live_loops_sensor_readings_are_what_the_compass_and_rudder_sensor_see():
    """A live chunk's readings (no log metadata built): heading = ψ + ψ_w + error, rudder = δ + error,
    and the same columns ``measure`` logs."""
    from workbench.ship.sensors import measure, sensor_readings

    traj = StepSimulator(CARGO, 0.02, environment=Environment(wave_std_deg=1.0, seed=2)).step(400)
    assert traj.wave_psi is not None and np.max(np.abs(traj.wave_psi)) > 1e-3  # the waves are in it
    sensor = SensorModel(heading_sigma_deg=0.3, rudder_sigma_deg=0.2, seed=4)
    heading_err, rudder_err = sensor.draw(len(traj))
    heading, rudder = sensor_readings(traj, heading_err, rudder_err)
    np.testing.assert_allclose(heading, traj.psi + traj.wave_psi + heading_err, rtol=0, atol=1e-15)
    np.testing.assert_allclose(rudder, traj.delta + rudder_err, rtol=0, atol=1e-15)
    log = measure(traj, sensor, (heading_err, rudder_err))
    np.testing.assert_array_equal(log.heading, heading)
    np.testing.assert_array_equal(log.rudder, rudder)
