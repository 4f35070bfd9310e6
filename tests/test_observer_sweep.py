"""The ω0 tuning curve (:func:`workbench.observers.tuning.sweep_omega0`) on a simulated patrol-boat run.

Truths: the simulated states themselves; with σψ = 0.1° the ψ'' error must
fall with ω0 at first (lag, ∝ 1/ω0) and rise again at the top (noise), so its
minimum is interior; noise-free, the error only falls as ω0 grows; and each
point equals an ESO run written out by hand at that ω0.
"""

from __future__ import annotations

import numpy as np
import pytest

from workbench.experiments import excitation
from workbench.observers.eso import ExtendedStateObserver
from workbench.observers.tuning import estimation_errors, sweep_omega0
from workbench.ship.vessels import PATROL
from workbench.simulation.run import StepSimulator


def _run(sigma_deg: float, seconds: float = 120.0, dt: float = 0.02):
    exc = excitation.from_name("multisine", PATROL, amplitude_deg=20.0, period_s=None, seed=0)
    sim = StepSimulator(PATROL, dt, excitation=exc)
    n = int(seconds / dt)
    noise = np.random.default_rng(1).normal(0.0, np.deg2rad(sigma_deg), n) if sigma_deg else np.zeros(n)
    traj = sim.step(n, psi_noise=noise)
    truth = np.column_stack([traj.psi, traj.r, traj.r_dot, traj.r_ddot])
    return truth[n // 4:], (traj.psi + noise)[n // 4:], dt


OMEGAS = np.logspace(-1, 2, 16)


def test_the_psi_ddot_minimum_is_interior_at_sigma_0_1_deg():
    truth, meas, dt = _run(0.1)
    sweep = sweep_omega0(truth, meas, dt, OMEGAS)
    assert sweep.interior("r_dot"), sweep.rms[:, 2]
    best, share = sweep.best("r_dot")
    assert OMEGAS[0] < best < OMEGAS[-1] and 0 < share < 1.5
    # Each point is an ESO run from the true start, scored over the whole window.
    i = 7
    eso = ExtendedStateObserver(float(OMEGAS[i]), dt)
    eso.reset(z0=truth[0])
    expected = estimation_errors(truth, eso.run(meas)).rms
    np.testing.assert_allclose(sweep.rms[i], expected, rtol=1e-12)


def test_noise_free_the_error_only_falls_with_omega0():
    truth, meas, dt = _run(0.0)
    sweep = sweep_omega0(truth, meas, dt, OMEGAS[:10])
    assert np.all(np.diff(sweep.rms[:, 2]) < 0)  # lag only: a faster observer is always better
    assert not sweep.poor("r")


def test_bad_sweeps_are_refused():
    from workbench.errors import InvalidParametersError

    with pytest.raises(InvalidParametersError):
        sweep_omega0(np.zeros((5, 4)), np.zeros(5), 0.02, OMEGAS)
    with pytest.raises(InvalidParametersError):
        sweep_omega0(np.zeros((50, 4)), np.zeros(50), 0.02, [1.0, 0.5, 2.0])
