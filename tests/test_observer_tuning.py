"""Observer tuning numbers (workbench.observers.tuning).

Truths: a re-run split in two equals one run (the observer continues
exactly); the ψ''' estimate of a slow sinusoid is the truth delayed by
4/ω0; hand-computed RMS; and the simulated truth of the cargo ship under
σψ = 0.1°, for which the RMS ψ'' error has a minimum strictly inside the
ω0 range (lag below it, noise above it).
"""

from __future__ import annotations

import numpy as np
import pytest

from workbench.experiments import excitation
from workbench.simulation import run as simulation
from workbench.errors import InvalidParametersError
from workbench.observers.tuning import estimation_errors, lag_s, rerun, rms_over_omega0
from workbench.ship.sensors import SensorModel
from workbench.ship.vessels import CARGO


def test_rerun_continues_exactly_from_its_end():
    dt = 0.02
    t = np.arange(3000) * dt
    psi = 0.1 * np.sin(0.05 * t) + 0.01 * np.sin(0.7 * t)
    whole, _ = rerun(psi, dt, 2.0)
    first, observer = rerun(psi[:1000], dt, 2.0)
    rest = observer.run(psi[1000:])
    assert np.max(np.abs(np.vstack([first, rest]) - whole)) < 1e-12 * np.max(np.abs(whole))


def test_third_derivative_estimate_lags_by_four_over_omega0():
    dt, w, omega0 = 0.01, 0.05, 2.0
    t = np.arange(int(400 / dt)) * dt
    z, _ = rerun(np.sin(w * t), dt, omega0)
    true_jerk = lambda tt: -w ** 3 * np.cos(w * tt)  # noqa: E731
    late = t > 100
    delayed = np.max(np.abs(z[late, 3] - true_jerk(t[late] - lag_s(omega0))))
    undelayed = np.max(np.abs(z[late, 3] - true_jerk(t[late])))
    assert delayed < 0.01 * w ** 3 and undelayed > 5 * delayed


def test_rms_by_hand_and_nan_rows_skipped():
    truth = np.zeros((4, 2))
    est = np.array([[1.0, 0.0], [-1.0, 2.0], [np.nan, 5.0], [1.0, 0.0]])
    e = estimation_errors(truth, est)
    assert e.rms == pytest.approx([1.0, np.sqrt(4 / 3)])
    with pytest.raises(InvalidParametersError):
        estimation_errors(truth, est[:, :1])


def test_psi_ddot_error_has_an_interior_minimum_over_omega0_at_0p1_degree_noise():
    p, dt = CARGO, 0.02
    exc = excitation.from_name("multisine", p, amplitude_deg=20.0)
    traj, log = simulation.run(p, exc, 1500.0, dt, SensorModel(heading_sigma_deg=0.1, seed=3))
    truth = np.column_stack([traj.psi, traj.r, traj.r_dot])
    omegas = np.logspace(-1.5, 1.5, 13)
    rms = rms_over_omega0(truth, log.heading, dt, omegas)[:, 2]
    best = int(np.argmin(rms))
    assert 0 < best < len(omegas) - 1, (omegas, rms)
    # Lag bounds the low end (a late copy of the signal errs by at most ~2× its RMS); noise
    # grows without bound at the high end.
    assert rms[0] > 1.2 * rms[best] and rms[-1] > 100 * rms[best]
