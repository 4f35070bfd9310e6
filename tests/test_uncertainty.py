"""Standard errors, 95 % intervals and Cramér–Rao bounds (workbench.identification.quality.uncertainty)."""

import numpy as np
import pytest

from workbench.experiments import excitation
from workbench.simulation import run as simulation
from workbench.identification import IdentifyOptions, OutputErrorOptions, identify
from workbench.identification.quality.uncertainty import crb_closed_loop, crb_output_error, intervals
from workbench.ship.sensors import SensorModel
from workbench.ship.vessels import PATROL

NAMES = ("K", "T1", "T2", "T3")


def test_first_order_time_constant_interval_by_the_delta_method():
    # truth: Var(T1 + T2 − T3) = gᵀ Σ g with g = [0, 1, 1, −1]
    values = {"K": 0.1, "T1": 40.0, "T2": 5.0, "T3": 8.0}
    cov = np.diag([1e-6, 4.0, 1.0, 2.25])
    cov[2, 3] = cov[3, 2] = 1.2
    stderr, ci = intervals(values, cov)
    assert stderr["T"] == pytest.approx(np.sqrt(4.0 + 1.0 + 2.25 - 2 * 1.2))
    assert ci["T1"] == pytest.approx([40.0 - 1.96 * 2.0, 40.0 + 1.96 * 2.0], rel=1e-3)


def test_interval_coverage_near_95_percent_over_seeds():
    # 40 independent short patrol runs: the 95 % intervals must cover the truth 85–100 % of the time
    hits = {k: 0 for k in NAMES}
    for seed in range(40):
        exc = excitation.from_name("multisine", PATROL, seed=seed)
        _, log = simulation.run(PATROL, exc, 120.0, 0.02, sensor=SensorModel(0.1, 0.1, seed=500 + seed))
        r = identify(log, "output-error", IdentifyOptions(output_error=OutputErrorOptions(starts=2)))
        for k in NAMES:
            lo, hi = r.ci95[k]
            hits[k] += lo <= getattr(PATROL, k) <= hi
    print("coverage", hits)
    for k in ("K", "T1"):
        assert 0.85 <= hits[k] / 40 <= 1.0, hits


def test_single_steady_sinusoid_warns_that_t2_t3_are_not_identifiable():
    exc = excitation.from_name("sinusoid", PATROL)
    _, log = simulation.run(PATROL, exc, 400.0, 0.02, sensor=SensorModel(0.1, 0.1, seed=3))
    steady = log.slice(5000, len(log))  # after 100 s the start-up transient has died out
    r = identify(steady, "output-error")
    text = " ".join(r.warnings)
    assert "T2 is not identifiable" in text or "T3 is not identifiable" in text


def test_multisine_log_gives_no_identifiability_warning():
    exc = excitation.from_name("multisine", PATROL, seed=1)
    _, log = simulation.run(PATROL, exc, 900.0, 0.02, sensor=SensorModel(0.05, 0.05, seed=1))
    assert not identify(log, "output-error").warnings


def test_cramer_rao_bound_shrinks_as_one_over_root_n():
    # truth: Fisher information grows linearly with the number of periods of a periodic experiment
    exc = excitation.Multisine(10.0, 4, (2.0, 20.0), seed=0)
    t_short = np.arange(int(400 / 0.02)) * 0.02
    t_long = np.arange(int(1600 / 0.02)) * 0.02
    short = crb_closed_loop(PATROL, t_short, exc.setpoint(t_short), np.deg2rad(0.1), np.deg2rad(0.1))
    long = crb_closed_loop(PATROL, t_long, exc.setpoint(t_long), np.deg2rad(0.1), np.deg2rad(0.1))
    for k in NAMES:
        assert long[k] / short[k] == pytest.approx(0.5, rel=0.15)


def test_output_error_bound_matches_the_fitted_standard_errors():
    # a second route to the same number: CRB at the truth vs s²(JᵀJ)⁻¹ at the estimate
    exc = excitation.from_name("multisine", PATROL, seed=2)
    traj, log = simulation.run(PATROL, exc, 300.0, 0.02, sensor=SensorModel(0.1, 0.1, seed=2))
    r = identify(log, "output-error")
    n = r.settings["train_samples"]
    crb = crb_output_error(PATROL.K, PATROL.T1, PATROL.T2, PATROL.T3, traj.delta[:n], 0.02,
                           np.deg2rad(0.1), np.deg2rad(0.1))
    for k in ("K", "T1"):
        assert r.stderr[k] == pytest.approx(crb[k], rel=0.3)
        assert r.settings["crb_std"][k] == pytest.approx(crb[k], rel=0.3)


def test_excitation_rank_counts_frequencies():
    # truth: lagged copies of one sinusoid span 2 directions, of two sinusoids 4
    from workbench.identification.quality.uncertainty import excitation_rank

    t = np.arange(20000) * 0.02
    one = 0.1 * np.sin(0.5 * t) + 0.02
    two = one + 0.05 * np.sin(1.7 * t + 1.0)
    assert excitation_rank(one, 0.02)[0] == 2
    assert excitation_rank(two, 0.02)[0] == 4
    noisy = one + np.deg2rad(0.1) * np.random.default_rng(0).standard_normal(t.size)
    assert excitation_rank(noisy, 0.02, np.deg2rad(0.1))[0] == 2  # the noise floor is removed
    assert excitation_rank(one, 0.02)[1] == pytest.approx(0.5 / (2 * np.pi), rel=0.01)


def test_fitted_gear_time_constant_term_matches_refits():
    # second route: refit with T_m given at T̂m ± σ_Tm; the estimate's shift is the attached term
    exc = excitation.from_name("multisine", PATROL, seed=3)
    _, log = simulation.run(PATROL, exc, 300.0, 0.02, sensor=SensorModel(0.1, 0.1, seed=3))
    del log.meta["T_m_s"]  # a ship's log that does not state its gear's lag: the fit finds it
    fitted = identify(log, "output-error")
    gear = fitted.settings["gear"]
    assert gear["T_m_source"] == "fitted" and gear["T_m"] == pytest.approx(PATROL.T_m, abs=4 * gear["sigma_T_m"])
    T_m, s = gear["T_m"], gear["sigma_T_m"]
    known, up, down = (identify(log, "output-error", IdentifyOptions(T_m=T_m + d)) for d in (0.0, s, -s))
    assert known.settings["gear"]["sigma_T_m"] == 0.0
    for k in ("T2", "T3"):
        shift = abs(getattr(up, k) - getattr(down, k)) / 2
        attached = np.sqrt(fitted.stderr[k] ** 2 - known.stderr[k] ** 2)
        assert attached == pytest.approx(shift, rel=0.2)
