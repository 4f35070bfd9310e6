"""Prediction-error identification (workbench.identification.heading.output_error) on logs with a known answer."""

import numpy as np
import pytest

from workbench.experiments import excitation
from workbench.simulation import run as simulation
from workbench.errors import InvalidParametersError, NotIdentifiableError
from workbench.identification import IdentifyOptions, OutputErrorOptions, identify
from workbench.identification.quality.noise import noise_pole
from workbench.identification.models.response import hold_corrected, simulate_heading
from workbench.data.records import Log
from workbench.ship.sensors import SensorModel
from workbench.ship.vessels import CARGO, PATROL

NAMES = ("K", "T1", "T2", "T3")


def rel_errors(result, p):
    return {k: abs(getattr(result, k) - getattr(p, k)) / abs(getattr(p, k)) for k in NAMES}


def patrol_log(duration=300.0, noise=0.0, outliers=0.0, seed=0, bias=0.0):
    exc = excitation.from_name("multisine", PATROL, seed=seed)
    sensor = SensorModel(heading_sigma_deg=noise, rudder_sigma_deg=noise, outlier_fraction=outliers, seed=seed)
    return simulation.run(PATROL, exc, duration, 0.02, sensor=sensor, delta_bias=bias)


def test_simulated_heading_matches_the_analytic_sinusoid_response():
    # truth: steady-state ψ = Im(G(jω)·A·e^{jωt}) with G = K(1+T3 s)/(s(1+T1 s)(1+T2 s))
    p, h, w, A = PATROL, 0.02, 2.0, 0.1
    t = np.arange(30000) * h
    delta = A * np.sin(w * t)
    psi = simulate_heading(p.K, p.T1, p.T2, p.T3, delta, h)
    s = 1j * w
    G = p.K * (1 + p.T3 * s) / (s * (1 + p.T1 * s) * (1 + p.T2 * s))
    exact = np.imag(G * A * np.exp(1j * w * t))
    tail = slice(20000, None)  # transients (e^{-t/T1}) gone; only a constant offset remains
    err = (psi[tail] - exact[tail]) - np.mean(psi[tail] - exact[tail])
    assert np.max(np.abs(err)) < 1e-6 * np.max(np.abs(exact))


def test_hold_correction_reduces_the_discretisation_error():
    p, h, w = PATROL, 0.02, 5.0
    t = np.arange(20000) * h
    delta = 0.1 * np.sin(w * t)
    s = 1j * w
    G = p.K * (1 + p.T3 * s) / (s * (1 + p.T1 * s) * (1 + p.T2 * s))
    exact = np.imag(G * 0.1 * np.exp(1j * w * t))
    from workbench.identification.models.response import heading_columns

    tail = slice(15000, None)

    def error(d):
        cols = heading_columns(d, h, p.T1, p.T2)
        psi = cols[:, 0] * p.K + cols[:, 1] * p.K * p.T3
        e = psi[tail] - exact[tail]
        return np.max(np.abs(e - e.mean()))

    assert error(hold_corrected(delta)) < 0.01 * error(delta)


def test_noise_pole_whitens_the_arima_residual():
    # truth: MA(1) lag-1 autocorrelation of Δv = e_k − e_{k−1} + w_k is −λ/(2λ + q) = −c/(1 + c²)
    sig_psi, sig_delta, K, h = 1e-3, 2e-3, 0.2, 0.02
    c = noise_pole(sig_psi, sig_delta, K, h)
    lam, q = sig_psi ** 2, (K * h * sig_delta) ** 2
    assert -c / (1 + c * c) == pytest.approx(-lam / (2 * lam + q), rel=1e-12)
    assert noise_pole(sig_psi, 0.0, K, h) == 1.0 and noise_pole(0.0, sig_delta, K, h) == 0.0


@pytest.mark.parametrize("p, duration", [(PATROL, 300.0), (CARGO, 1500.0)])
def test_noise_free_estimate_is_exact(p, duration):
    _, log = simulation.run(p, excitation.from_name("multisine", p), duration, 0.02)
    result = identify(log, "output-error")
    assert max(rel_errors(result, p).values()) < 1e-4  # 0.01 %
    # the held-out free run starts from the state read from the data (a local cubic fit), not a
    # fitted one, so only that estimate's small error separates it from the log
    assert result.metrics["heading_fit_percent"] > 99.5
    assert result.metrics["heading_fit_whole_percent"] > 99.5


def test_noise_free_heading_with_a_noisy_rudder_indicator_is_fitted_as_output_error():
    """The command drives the model (the indicator's noise never enters it) and the heading is
    exact: the residual is the simulation's own error, so no noise pole is fitted to it
    (that took a hundred full-length iterations for no change of the estimate)."""
    sensor = SensorModel(heading_sigma_deg=0.0, rudder_sigma_deg=0.1, seed=1)
    _, log = simulation.run(CARGO, excitation.from_name("multisine", CARGO), 1500.0, 0.02, sensor=sensor)
    result = identify(log, "output-error")
    assert result.settings["noise_pole_c"] == 1.0
    # the gear's T_m is fitted from the noisy indicator (here 0.6 % off), which moves T2 and T3 a little
    assert abs(result.settings["gear"]["T_m"] / CARGO.T_m - 1) < 0.01
    # T2 (6 s) sits next to the gear's 5 s lag, so a T_m fitted to a noisy indicator moves it most:
    # 0.9 % here with T_m 0.15 % off (it was 0.4 % with the plain-lag fit's T_m 0.8 % off, whose level
    # carried a 0.18° offset the log does not have)
    assert max(rel_errors(result, CARGO).values()) < 1e-2


def test_rudder_offset_and_open_loop_steps_on_wrapped_heading():
    # an "other simulator" log: open-loop rudder steps, 1° offset, heading stored mod 360°
    p, h = PATROL, 0.02
    t = np.arange(15000) * h
    cmd = excitation.RudderSteps(5.0, 8.0, seed=3).rudder_command(t)
    traj = simulation.simulate_nonlinear(p, t, excitation.RudderSteps(5.0, 8.0, seed=3), None, None,
                                         np.deg2rad(1.0), False, None)
    rng = np.random.default_rng(1)
    wrapped = np.mod(traj.psi + np.deg2rad(0.05) * rng.standard_normal(t.size), 2 * np.pi)
    log = Log(t, np.unwrap(wrapped), traj.delta + np.deg2rad(0.1) * rng.standard_normal(t.size), rudder_cmd=cmd)
    result = identify(log, "output-error")
    err = rel_errors(result, p)
    assert err["K"] < 0.01 and err["T1"] < 0.03
    assert result.intercept is None and np.rad2deg(result.rudder_offset) == pytest.approx(1.0, abs=0.02)
    for k in ("K", "T1"):
        lo, hi = result.ci95[k]
        assert lo < getattr(result, k) < hi


def test_outlier_spikes_barely_change_the_estimate():
    # 2 % heading spikes of 5–20°: error at most twice the outlier-free error (plus 0.05 % slack)
    for seed in (0, 1):
        clean = identify(patrol_log(300.0, 0.1, 0.0, seed)[1], "output-error")
        spiky = identify(patrol_log(300.0, 0.1, 0.02, seed)[1], "output-error")
        assert spiky.settings["outliers_replaced"] >= 0.02 * 15000
        for k in ("K", "T1"):
            e_clean = rel_errors(clean, PATROL)[k]
            assert rel_errors(spiky, PATROL)[k] <= 2 * e_clean + 5e-4


def test_error_shrinks_with_four_times_the_data():
    short = [rel_errors(identify(patrol_log(150.0, 0.1, seed=s)[1], "output-error"), PATROL) for s in range(4)]
    long = [rel_errors(identify(patrol_log(600.0, 0.1, seed=s)[1], "output-error"), PATROL) for s in range(4)]
    for k in ("K", "T1"):
        rms_short = np.sqrt(np.mean([e[k] ** 2 for e in short]))
        rms_long = np.sqrt(np.mean([e[k] ** 2 for e in long]))
        assert rms_long < 0.8 * rms_short


def test_rudder_that_never_moves_is_not_identifiable():
    t = np.arange(1000) * 0.02
    log = Log(t, np.zeros_like(t), np.full_like(t, 0.01))
    with pytest.raises(NotIdentifiableError, match="rudder never moves"):
        identify(log, "output-error", IdentifyOptions())


# ----------------------------------------------------------------------------- rudder command input
def rudder_steps_log(limits=None, noise=0.0, seed=3, n=15000):
    p, h = PATROL, 0.02
    t = np.arange(n) * h
    steps = excitation.RudderSteps(5.0, 8.0, seed=seed)
    traj = simulation.simulate_nonlinear(p, t, steps, limits, None, 0.0, False, None)
    rng = np.random.default_rng(seed)
    e = np.deg2rad(noise)
    return traj, Log(t, traj.psi + e * rng.standard_normal(n), traj.delta + e * rng.standard_normal(n),
                     rudder_cmd=traj.delta_cmd)


def test_gear_fit_recovers_t_m_and_the_hold_of_the_command():
    from workbench.identification.heading.gear import fit_gear

    # digital (held) open-loop command, noise-free: the zero-order-hold gear is exact
    traj, log = rudder_steps_log()
    held = fit_gear(log.rudder, log.rudder_cmd, 0.02)
    assert held.hold == "zoh" and held.T_m == pytest.approx(PATROL.T_m, rel=1e-6)
    assert held.rms_residual < 1e-9
    # exact closed loop (continuous autopilot) with 0.1° rudder noise: first-order hold, T_m within 4σ
    traj, log = patrol_log(300.0, 0.1, seed=4)
    fit = fit_gear(log.rudder, log.rudder_cmd, 0.02)
    assert fit.hold == "foh"
    assert abs(fit.T_m - PATROL.T_m) < 4 * fit.sigma_T_m and fit.sigma_T_m < 0.01
    assert fit.rms_residual == pytest.approx(np.deg2rad(0.1), rel=0.05)  # the residual is the sensor noise
    err = fit.rudder(log.rudder_cmd, 0.02) - traj.delta
    assert np.sqrt(np.mean(err ** 2)) < 0.05 * np.deg2rad(0.1)
    assert np.max(np.abs(err[500:])) < 0.05 * np.deg2rad(0.1)  # after the fitted start (10 T_m)


def test_command_input_reaches_the_heading_only_bound():
    # truth for the spread: the Cramér–Rao bound of the heading given the *noise-free* rudder
    from workbench.identification.quality.uncertainty import crb_output_error

    traj, log = patrol_log(300.0, 0.1, seed=2)
    r = identify(log, "output-error")
    assert r.settings["input"].startswith("rudder_cmd through gear")
    assert r.settings["sigma_rudder_in_model"] == 0.0
    n = r.settings["train_samples"]
    crb = crb_output_error(PATROL.K, PATROL.T1, PATROL.T2, PATROL.T3, traj.delta[:n], 0.02, np.deg2rad(0.1), 0.0)
    for k in ("K", "T1"):
        assert r.stderr[k] == pytest.approx(crb[k], rel=0.3)
        assert r.settings["crb_std"][k] == pytest.approx(crb[k], rel=0.3)
    measured = identify(log, "output-error", IdentifyOptions(output_error=OutputErrorOptions(input="measured")))
    assert measured.settings["input"] == "measured rudder" and measured.settings["gear"] is None


def test_rate_limited_gear_falls_back_to_the_measured_rudder():
    from workbench.experiments.excitation import RudderLimits

    _, log = rudder_steps_log(RudderLimits(35.0, 2.3), noise=0.1)
    r = identify(log, "output-error")
    assert r.settings["input"] == "measured rudder"
    assert any("steering-gear model" in w and "measured rudder" in w for w in r.warnings)
    forced = identify(log, "output-error", IdentifyOptions(output_error=OutputErrorOptions(input="command")))
    assert forced.settings["input"].startswith("rudder_cmd through gear")
    assert any("using the command anyway" in w for w in forced.warnings)
    # the fallback still identifies the plant from the measured rudder
    assert rel_errors(r, PATROL)["K"] < 0.01


def test_input_option_is_checked():
    t = np.arange(1000) * 0.02
    log = Log(t, 0.01 * np.sin(t), 0.01 * np.cos(t))
    with pytest.raises(NotIdentifiableError, match="no rudder_cmd"):
        identify(log, "output-error", IdentifyOptions(output_error=OutputErrorOptions(input="command")))
    with pytest.raises(InvalidParametersError, match="'auto', 'measured', 'command'"):
        OutputErrorOptions(input="gear")
    with pytest.raises(TypeError):
        IdentifyOptions(extra={"input": "measured"})  # a misspelt or retired setting is never ignored


# ----------------------------------------------------------------------------- ψ''' validation, numerics
def test_r_ddot_validation_uses_the_article_target():
    from workbench.observers.eso import bandwidth_poles, eso_estimate, eso_gains

    p = CARGO
    _, log = simulation.run(p, excitation.from_name("multisine", p), 1500.0, 0.02)
    r = identify(log, "output-error")
    n = r.settings["train_samples"]
    target = eso_estimate(log.heading, 0.02, eso_gains(bandwidth_poles(45.0))).r_ddot[n:]
    assert np.array_equal(r.overlay.validation_series()["r_ddot_target"], target)
    for key in ("t_val", "heading_val", "heading_sim", "r_ddot_pred"):
        assert r.overlay.validation_series()[key].shape == target.shape
    # noise-free and exact parameters: only the ESO's own lag separates prediction and target
    assert r.metrics["r2_r_ddot"] > 0.999
    assert r.metrics["rmse_r_ddot"] < 0.03 * np.std(target)


def test_extreme_search_points_give_finite_numbers_without_warnings():
    import warnings

    from workbench.identification.heading.output_error import _Problem
    from workbench.identification.models.response import heading_columns

    delta = 0.05 * np.sin(0.3 * np.arange(2000) * 0.02)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for u in ([0.0, -1e308, -1e4], [1e308, 1e308, 1e4], [np.nan, -np.inf, np.inf]):
            T1, T2, c = _Problem.unpack(np.array(u))
            assert np.isfinite([T1, T2, c]).all() and T1 > T2 > 0 and 0.0 <= c <= 1.0
        cols = heading_columns(delta, 0.02, 3.0, 3.0)  # the mirror line T1 = T2
        assert np.isfinite(cols).all()
    # and the guarded columns equal the confluent limit (T1 → T2) to ~1e-6 of their size
    near = heading_columns(delta, 0.02, 3.0 * (1 + 1e-4), 3.0)
    assert np.max(np.abs(cols[:, :2] - near[:, :2])) < 1e-3 * np.max(np.abs(near[:, :2]))
