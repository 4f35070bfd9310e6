"""What the residual's colour means for the intervals on a log fitted decimated.

Truths: white noise passed through the decimation's own low-pass (workbench.identification.heading.decimate)
and sampled — the null a model that explains the data leaves — whose autocorrelation is the
filter's (:func:`white_noise_acf`, within 3 standard errors of the sample's) and which the
Ljung–Box test rejects while the in-band test (:func:`band_whiteness`) keeps it at its nominal
rate (binomial band); white noise plus a slow misfit, which the in-band test rejects; and the
workbench's cargo ship with its rate-limited servo gear (demo case, 0.2°/0.1° noise, 20 min),
whose decimated second-order fit is coloured but white at the log's own rate, and whose
first-order fit is not.
"""

import numpy as np
import pytest
from scipy import stats
from scipy.signal import butter, sosfiltfilt

from workbench.experiments import excitation
from workbench.identification import IdentifyOptions, identify
from workbench.identification.heading.decimate import CUTOFF_SHARE, white_noise_acf
from workbench.identification.quality.noise import band_whiteness, ljung_box, sample_acf
from workbench.ship.gear import RudderLimits
from workbench.ship.sensors import SensorModel
from workbench.ship.vessels import CARGO
from workbench.simulation import run as simulation

Q, N = 4, 1800


def _decimated_white(rng):
    x = rng.standard_normal(N * Q + 800)
    return sosfiltfilt(butter(8, CUTOFF_SHARE / Q, output="sos"), x)[400:-400:Q][:N]


def test_the_decimated_white_noise_has_the_filters_autocorrelation():
    rng = np.random.default_rng(3)
    acf = np.mean([sample_acf(_decimated_white(rng), 6) for _ in range(40)], axis=0)
    # the mean of 40 sample ACFs: standard error ≈ 1/√(40·N) per lag
    np.testing.assert_allclose(acf, white_noise_acf(Q, 6)[1:], atol=3.0 / np.sqrt(40 * N))
    assert white_noise_acf(Q, 1)[1] == pytest.approx(0.28, abs=0.01)


def test_the_in_band_test_keeps_decimated_white_noise_and_rejects_a_slow_misfit():
    rng = np.random.default_rng(4)
    seeds = 60
    rejected_band = rejected_lb = rejected_misfit = 0
    t = np.arange(N)
    for _ in range(seeds):
        e = _decimated_white(rng)
        rejected_band += band_whiteness(e) < 0.01
        rejected_lb += ljung_box(e)[1] < 0.01
        slow = 0.4 * np.std(e) * np.sin(2 * np.pi * t / 150.0) * np.sqrt(2)  # 0.4 σ RMS at a dynamics period
        rejected_misfit += band_whiteness(e + slow) < 0.01
    assert rejected_lb == seeds  # the Ljung–Box test calls every one of them not white
    assert rejected_band <= stats.binom.ppf(0.995, seeds, 0.01)
    assert rejected_misfit >= 0.9 * seeds


@pytest.fixture(scope="module")
def servo_cargo_log():
    servo = RudderLimits(35.0, 65.0 / 28.0, servo_lag_s=0.5)
    exc = excitation.from_name("multisine", CARGO, amplitude_deg=30.0, seed=0)
    return simulation.run(CARGO, exc, 1200.0, 0.1, sensor=SensorModel(0.2, 0.1, seed=3), limits=servo)[1]


def test_a_decimated_servo_gear_fit_is_coloured_by_the_filter_not_the_model(servo_cargo_log):
    result = identify(servo_cargo_log, "auto")
    m = result.metrics
    assert result.structure == "second-order" and result.settings["decimation"]["factor"] > 1
    assert m["residual_whiteness_p"] < 1e-10  # what worried: the decimated residual is not white
    assert m["residual_full_rate_whiteness_p"] >= 0.01  # at the log's own rate it is
    assert "HAC" in result.settings["covariance"]
    line = result.selection["verdict"]
    assert "the 95 % intervals can be trusted" in line and "anti-alias low-pass, not by the model" in line
    assert "cannot be taken at face value" not in line
    covered = sum(result.ci95[k][0] <= getattr(CARGO, k) <= result.ci95[k][1] for k in ("K", "T1", "T2", "T3"))
    assert covered >= 3


def test_a_decimated_fit_that_misses_the_dynamics_keeps_its_caveat(servo_cargo_log):
    result = identify(servo_cargo_log, "auto", IdentifyOptions(structures=("first-order",)))
    assert result.structure == "first-order"
    assert result.metrics["residual_full_rate_whiteness_p"] < 0.01
    line = result.selection["verdict"]
    assert "the residual is not white" in line and "misses part of the dynamics" in line
