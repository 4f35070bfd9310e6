"""The Kalman estimate of the heading states against independent truths.

Truths: the matrix exponential and a quadrature of the noise integral, the
time-varying textbook filter (its converged gain, its output at the steady
gain), and the simulator's true states with known sensor noise.
"""

import numpy as np
import pytest
import scipy.linalg
from scipy.integrate import quad_vec

from workbench.simulation import run as simulation
from workbench.errors import InvalidParametersError, LogFormatError
from workbench.experiments.excitation import default_excitation
from workbench.ship.model import open_loop
from workbench.observers.ekf import DEFAULT_NOISE, HeadingEKF, ekf_estimate, kalman_model, steady_state_gain
from workbench.data.records import Log
from workbench.ship.vessels import CARGO, PATROL

DT = 0.02


def _noisy_run(params, duration, seed=4):
    sensor = simulation.SensorModel(heading_sigma_deg=0.05, rudder_sigma_deg=0.1, seed=seed)
    return simulation.run(params, default_excitation(params), duration, dt=DT, sensor=sensor)


def test_discrete_model_matches_matrix_exponential_and_noise_integral():
    m = kalman_model(PATROL, DT, q=1e-6, q_delta=1e-5)
    a = np.asarray(open_loop(PATROL).A)
    np.testing.assert_allclose(m.phi, scipy.linalg.expm(a * DT), rtol=1e-12, atol=1e-15)
    # Qd = ∫0^Δt e^{Aτ} G Qc Gᵀ e^{Aᵀτ} dτ, G feeding r'' and δ'
    g = np.zeros((4, 2))
    g[2, 0] = g[3, 1] = 1.0
    qc = np.diag([1e-6, 1e-5])
    integrand = lambda tau: scipy.linalg.expm(a * tau) @ g @ qc @ g.T @ scipy.linalg.expm(a.T * tau)  # noqa: E731
    qd, _ = quad_vec(integrand, 0.0, DT, epsabs=1e-20, epsrel=1e-12)
    np.testing.assert_allclose(m.qd, qd, rtol=1e-8, atol=1e-22)
    # FOH input: a constant command gives Γ0 + Γ1 = ∫ e^{Aτ} B dτ
    b = np.asarray(open_loop(PATROL).B)[:, 0]
    zoh, _ = quad_vec(lambda tau: scipy.linalg.expm(a * tau) @ b, 0.0, DT, epsrel=1e-12)
    np.testing.assert_allclose(m.gamma0 + m.gamma1, zoh, rtol=1e-9, atol=1e-16)


@pytest.mark.parametrize("with_command", [True, False])
def test_steady_state_gain_is_the_limit_of_the_textbook_recursion(with_command):
    m = kalman_model(PATROL, DT, with_command=with_command, q=1e-4, q_delta=1e-2)
    n = m.phi.shape[0]
    ekf = HeadingEKF(m, np.zeros(n), np.eye(n) * 1e-2)
    previous = None
    for _ in range(20000):
        ekf.predict()
        ekf.update(np.zeros(2))
        if previous is not None and np.abs(ekf.K - previous).max() < 1e-14:
            break
        previous = ekf.K.copy()
    k, p_prior = steady_state_gain(m)
    np.testing.assert_allclose(ekf.K, k, rtol=1e-7, atol=1e-12)
    # P⁻ solves the DARE: P = ΦPΦᵀ − ΦPHᵀ(HPHᵀ+R)⁻¹HPΦᵀ + Q
    s = m.h @ p_prior @ m.h.T + m.r
    rhs = m.phi @ p_prior @ m.phi.T - m.phi @ p_prior @ m.h.T @ np.linalg.solve(s, m.h @ p_prior @ m.phi.T) + m.qd
    np.testing.assert_allclose(p_prior, rhs, rtol=0, atol=1e-9 * np.abs(p_prior).max())


@pytest.mark.parametrize("with_command", [True, False])
def test_fast_filter_equals_textbook_loop_at_the_steady_gain(with_command):
    truth, log = _noisy_run(PATROL, 60.0)
    if not with_command:
        log = Log(log.t, log.heading, log.rudder)
    fast = ekf_estimate(log, PATROL)
    m = kalman_model(PATROL, DT, with_command=with_command,
                     q_delta=fast.settings["q_delta"])
    k, p_prior = steady_state_gain(m)
    n = m.phi.shape[0]
    x0 = np.zeros(n)
    x0[0], x0[3] = log.heading[0], log.rudder[0]
    # Started at the Riccati fixed point, the time-varying filter keeps the steady gain.
    ekf = HeadingEKF(m, x0, p_prior)
    u = log.rudder_cmd if with_command else np.zeros(len(log))
    states = []
    for i in range(len(log)):
        if i:
            ekf.predict(u[i - 1], u[i])
        ekf.update([log.heading[i], log.rudder[i]])
        states.append(ekf.x.copy())
    states = np.array(states)
    np.testing.assert_allclose(ekf.K, k, rtol=1e-6, atol=1e-9 * np.abs(k).max())
    for j, name in enumerate(("psi", "r", "r_dot", "delta")):
        scale = np.abs(states[:, j]).max()
        assert np.abs(getattr(fast, name) - states[:, j]).max() < 1e-10 * scale, name


@pytest.mark.parametrize("params, duration", [(CARGO, 1200.0), (PATROL, 300.0)])
def test_estimates_beat_the_raw_sensors_on_a_noisy_run(params, duration):
    truth, log = _noisy_run(params, duration)
    sigma_psi, sigma_delta = np.deg2rad(0.05), np.deg2rad(0.1)
    late = slice(int(60 / DT), None)          # after the filter's start-up
    rmse = lambda a, b: np.sqrt(np.mean((a[late] - b[late]) ** 2))  # noqa: E731
    r2 = lambda a, b: 1 - np.mean((a[late] - b[late]) ** 2) / np.var(a[late])  # noqa: E731
    for source in (log, Log(log.t, log.heading, log.rudder)):
        est = ekf_estimate(source, params)
        assert rmse(truth.psi, est.psi) < 0.3 * sigma_psi
        assert rmse(truth.delta, est.delta) < sigma_delta
        assert r2(truth.r, est.r) > 0.99
    est = ekf_estimate(log, params)
    assert est.settings["mode"] == "gear"
    assert r2(truth.r_ddot, est.r_ddot) > 0.99
    assert r2(truth.r_dot, est.r_dot) > 0.99


def test_time_varying_filter_converges_to_the_steady_state_estimate():
    truth, log = _noisy_run(PATROL, 40.0)
    steady = ekf_estimate(log, PATROL, q=1e-4, q_delta=1e-4)
    varying = ekf_estimate(log, PATROL, q=1e-4, q_delta=1e-4, steady_state=False)
    np.testing.assert_allclose(varying.gain, steady.gain, rtol=1e-6)
    end = slice(-100, None)
    assert np.abs(varying.psi[end] - steady.psi[end]).max() < 1e-9


def test_bad_noise_and_logs_are_rejected():
    truth, log = _noisy_run(PATROL, 2.0)
    with pytest.raises(InvalidParametersError, match="r_psi"):
        ekf_estimate(log, PATROL, r_psi=0.0)
    with pytest.raises(InvalidParametersError, match="q"):
        ekf_estimate(log, PATROL, q=-1.0)
    heading = log.heading.copy()
    heading[7] = np.nan
    with pytest.raises(LogFormatError, match="sample 7"):
        ekf_estimate(Log(log.t, heading, log.rudder), PATROL)
    assert DEFAULT_NOISE["r_psi"] == pytest.approx(np.deg2rad(0.05) ** 2)
