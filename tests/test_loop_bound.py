"""Exact closed-loop Cramér–Rao bound (workbench.identification.quality.loop_bound) against a dense truth."""

import numpy as np
import pytest

from workbench.experiments import excitation
from workbench.errors import InvalidParametersError
from workbench.identification.quality.loop_bound import NAMES, crb_closed_loop_exact, fisher_closed_loop
from workbench.identification.quality.uncertainty import crb_closed_loop
from workbench.simulation.run import simulate_exact
from workbench.ship.vessels import CARGO, PATROL

SIGMA_PSI, SIGMA_DELTA = np.deg2rad(0.1), np.deg2rad(0.2)


def _dense_fisher(p, h, s, sigma_psi, sigma_delta):
    """Truth: the Gaussian Fisher information ∂mᵀΣ⁻¹∂m + ½tr(Σ⁻¹∂ΣΣ⁻¹∂Σ) of the stacked log [ψ_m; δ_m],
    with the mean and the noise-to-log matrix built column by column from the simulator itself
    (heading error fed to the autopilot), θ-derivatives by central differences."""
    n = s.size
    t = np.arange(n) * h

    def mean_and_noise_map(q):
        run = simulate_exact(q, t, s)
        cols = np.empty((2 * n, n))
        for j in range(n):
            e = np.zeros(n)
            e[j] = 1.0
            r = simulate_exact(q, t, 0.0, psi_noise=e)
            cols[:, j] = np.concatenate([r.psi + e, r.delta])
        return np.concatenate([run.psi, run.delta]), cols

    m0, L0 = mean_and_noise_map(p)
    cov = sigma_psi ** 2 * L0 @ L0.T
    cov[n:, n:] += sigma_delta ** 2 * np.eye(n)
    inv = np.linalg.inv(cov)
    dm, dcov = [], []
    for name in NAMES:
        v = getattr(p, name)
        step = 1e-5 * abs(v)
        (mp, Lp), (mm, Lm) = mean_and_noise_map(p.with_(**{name: v + step})), \
            mean_and_noise_map(p.with_(**{name: v - step}))
        dm.append((mp - mm) / (2 * step))
        dL = (Lp - Lm) / (2 * step)
        dcov.append(sigma_psi ** 2 * (dL @ L0.T + L0 @ dL.T))
    return np.array([[dm[i] @ inv @ dm[j] + 0.5 * np.trace(inv @ dcov[i] @ inv @ dcov[j])
                      for j in range(4)] for i in range(4)])


def _relative(F, truth):
    return np.max(np.abs(F - truth) / np.sqrt(np.outer(np.diag(truth), np.diag(truth))))


@pytest.mark.parametrize("p, h", [(PATROL, 0.05), (CARGO, 0.5)])
def test_fisher_matches_the_dense_gaussian_likelihood_of_the_simulator(p, h):
    n = 200
    s = excitation.default_excitation(p, 10.0, seed=1).setpoint(np.arange(n) * h)
    truth = _dense_fisher(p, h, s, SIGMA_PSI, SIGMA_DELTA)
    F = fisher_closed_loop(p, h, s, SIGMA_PSI, SIGMA_DELTA)
    # the one difference: the simulator starts its inputs' ramps at sample 0, the Toeplitz form one
    # sample earlier; measured, the discrepancy times n stays below 0.7 from n = 100 to 400
    assert _relative(F, truth) < 1.0 / n
    std, std_truth = np.sqrt(np.diag(np.linalg.inv(F))), np.sqrt(np.diag(np.linalg.inv(truth)))
    np.testing.assert_allclose(std, std_truth, rtol=1.0 / n)
    # the noise-driven information alone (zero set-point), where the first sample weighs most
    quiet = np.zeros(n)
    assert _relative(fisher_closed_loop(p, h, quiet, SIGMA_PSI, SIGMA_DELTA),
                     _dense_fisher(p, h, quiet, SIGMA_PSI, SIGMA_DELTA)) < 3.0 / n


def test_noise_outside_the_loop_is_a_different_and_optimistic_bound():
    # method.md §7 experiment on the patrol boat: 4 sines of 2.5° over 0.5–3× the loop bandwidth (0.187 rad/s)
    h = 0.02
    t = np.arange(int(900 / h)) * h
    omega = 0.1865 * np.geomspace(0.5, 3.0, 4)
    s = np.deg2rad(2.5) * np.sin(np.outer(t, omega) + np.arange(4)).sum(axis=1)
    exact = crb_closed_loop_exact(PATROL, t, s, np.deg2rad(0.05), np.deg2rad(0.1), train_fraction=1.0)
    outside = crb_closed_loop(PATROL, t, s, np.deg2rad(0.05), np.deg2rad(0.1), train_fraction=1.0)
    for k in ("T1", "T2", "T3"):
        assert 1.05 < exact[k] / outside[k] < 1.4, (k, exact[k], outside[k])


def test_bound_uses_only_the_training_fraction():
    # truth: the Fisher information of the first 60 % is what the bound inverts
    h = 0.05
    t = np.arange(4000) * h
    s = excitation.default_excitation(PATROL, 10.0, seed=2).setpoint(t)
    part = crb_closed_loop_exact(PATROL, t, s, SIGMA_PSI, SIGMA_DELTA, train_fraction=0.6)
    F = fisher_closed_loop(PATROL, h, s[:2400], SIGMA_PSI, SIGMA_DELTA)
    std = np.sqrt(np.diag(np.linalg.inv(F)))
    for i, k in enumerate(NAMES):
        assert part[k] == pytest.approx(std[i], rel=1e-6)
    whole = crb_closed_loop_exact(PATROL, t, s, SIGMA_PSI, SIGMA_DELTA, train_fraction=1.0)
    assert all(whole[k] < part[k] for k in NAMES)


def test_bound_refuses_noise_free_sensors():
    t = np.arange(100) * 0.05
    with pytest.raises(InvalidParametersError, match="noise"):
        crb_closed_loop_exact(PATROL, t, np.zeros(100), 0.0, SIGMA_DELTA)


def test_maximum_likelihood_on_the_recorded_command_reaches_the_bound():
    # second truth, Monte Carlo: with k_p and T_m known the recorded command is a known input, so
    # least squares of the measured heading on the gear + plant response to it is (up to the
    # rudder sensor and the inter-sample path) the exact ML estimate; its spread over 40 logs
    # must match the bound to the sampling error of 40 runs (±11 % at 1σ, so 0.7–1.35) for K and T1,
    # whose bounds are small enough for the estimate to be linear in the noise
    from scipy.optimize import least_squares

    from workbench.ship import model
    from workbench.simulation import run as simulation
    from workbench.simulation.discrete import foh, propagate
    from workbench.ship.sensors import SensorModel

    h, duration, sigma = 0.05, 300.0, np.deg2rad(0.1)
    exc = excitation.default_excitation(PATROL, 10.0, seed=4)
    truth = np.array([getattr(PATROL, k) for k in NAMES])

    def heading(theta, cmd):
        sys = model.open_loop(PATROL.with_(**dict(zip(NAMES, theta))))
        disc = foh(np.asarray(sys.A), np.asarray(sys.B), h)
        u = np.vstack([cmd, np.zeros_like(cmd)])
        return propagate(disc, u, -disc.gamma1 @ u[:, 0])[0][0]

    estimates = []
    for seed in range(40):
        traj, log = simulation.run(PATROL, exc, duration, h, sensor=SensorModel(0.1, 0.1, seed=700 + seed))
        fit = least_squares(lambda u: (log.heading - heading(truth * np.exp(u), log.rudder_cmd)) / sigma,
                            np.zeros(4), diff_step=1e-6)
        estimates.append(truth * np.exp(fit.x))
    spread = np.std(np.array(estimates), axis=0, ddof=1)
    bound = crb_closed_loop_exact(PATROL, traj.t, traj.psi_set, sigma, sigma, train_fraction=1.0)
    ratio = spread / np.array([bound[k] for k in NAMES])
    outside = crb_closed_loop(PATROL, traj.t, traj.psi_set, sigma, sigma, train_fraction=1.0)
    over_outside = spread / [outside[k] for k in NAMES]
    print("Monte Carlo std / exact bound", ratio, "/ noise-outside bound", over_outside)
    assert np.all((ratio[:2] > 0.7) & (ratio[:2] < 1.35)), ratio
    # the bound that keeps the noise out of the loop is beaten by 45 % on K here (1.45 measured)
    assert over_outside[0] > 1.25, over_outside
