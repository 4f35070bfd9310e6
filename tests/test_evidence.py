"""Evidence views' core functions (workbench.identification.quality.evidence) against independent truths.

Truths: white noise is white (about 1 % of the lags outside a 99 % band), a
delayed copy of the input peaks at its delay, numpy's direct correlation, and
a first-order ship simulated by python-control whose intervals must cover
its K and T at the nominal rate, within the binomial band.
"""

import control
import numpy as np
import pytest

from workbench.data.records import Log
from workbench.identification import identify
from workbench.identification.quality.evidence import (binomial_band, correlation, coverage_check, innovations,
                                                       residual_correlation)


def test_correlation_matches_the_direct_sum():
    rng = np.random.default_rng(0)
    x, y = rng.standard_normal(500), rng.standard_normal(500)
    lags, r = correlation(x, y, 5)
    xc, yc = x - x.mean(), y - y.mean()
    den = np.sqrt((xc @ xc) * (yc @ yc))
    for lag, value in zip(lags, r):
        direct = (xc[lag:] @ yc[:yc.size - lag] if lag >= 0 else xc[:lag] @ yc[-lag:]) / den
        assert value == pytest.approx(direct, abs=1e-12)


def test_white_residual_stays_in_its_band_and_a_coloured_one_does_not():
    rng = np.random.default_rng(1)
    e, u = rng.standard_normal(20_000), rng.standard_normal(20_000)
    white = residual_correlation(e, u, max_lag=50, confidence=0.99)
    assert white["band"] == pytest.approx(2.5758 / np.sqrt(20_000), rel=1e-4)
    assert white["auto_outside"] <= 4 and white["cross_outside"] <= 5  # 1 % of 50 and of 101 lags, with room
    coloured = np.convolve(e, np.ones(5) / 5, mode="same")  # a moving average: correlated over 4 lags
    assert residual_correlation(coloured, max_lag=50)["auto_outside"] >= 8  # lags ±1…±4 at least


def test_input_left_in_the_residual_shows_at_its_delay():
    rng = np.random.default_rng(2)
    u = rng.standard_normal(5000)
    e = 0.3 * np.roll(u, 3) + rng.standard_normal(5000)
    out = residual_correlation(e, u, max_lag=10)
    assert out["lags"][np.argmax(np.abs(out["cross"]))] == 3
    with pytest.raises(ValueError, match="input has"):
        residual_correlation(e, u[:-1])


def _first_order_log(seed, g=0.004, a=0.05):
    h = 0.1
    t = np.arange(3000) * h
    # a smooth rudder: python-control's linear interpolation and the identifier's hold then agree
    delta = np.deg2rad(10.0) * (np.sin(2 * np.pi * t / 40.0) + 0.5 * np.sin(2 * np.pi * t / 13.0 + 1.0))
    psi = control.forced_response(control.tf([g], [1.0, a, 0.0]), t, delta).outputs
    rng = np.random.default_rng(seed)
    return Log(t, psi + np.deg2rad(0.05) * rng.standard_normal(t.size), delta)


def test_coverage_check_counts_intervals_and_output_error_is_within_the_binomial_band():
    """20 short patrol runs (the set-up of test_uncertainty's coverage test): the second-order
    intervals of K and T1 cover the truth at the nominal 95 %, within the binomial band."""
    from workbench.experiments import excitation
    from workbench.identification import IdentifyOptions, OutputErrorOptions
    from workbench.ship.sensors import SensorModel
    from workbench.ship.vessels import PATROL
    from workbench.simulation import run as simulation

    def make_log(seed):
        exc = excitation.from_name("multisine", PATROL, seed=seed)
        return simulation.run(PATROL, exc, 120.0, 0.02, sensor=SensorModel(0.1, 0.1, seed=500 + seed))[1]

    n = 20
    assert binomial_band(n) == (17, 20)
    options = IdentifyOptions(output_error=OutputErrorOptions(starts=2))
    truth = {k: getattr(PATROL, k) for k in ("K", "T1", "T2", "T3")}
    out = coverage_check(make_log, truth, n, lambda log: identify(log, "output-error", options))
    assert out["n"] == n and out["structures"] == {"second-order": n}
    assert out["calibrated"]["K"] and out["calibrated"]["T1"], out["covered"]
    for k in truth:  # the count is the runs' own verdicts
        assert sum(run[k]["covered"] for run in out["runs"]) == out["covered"][k]
    with pytest.raises(ValueError, match="at least one run"):
        coverage_check(make_log, truth, 0, identify)


def test_innovations_of_a_result_are_white_for_the_right_model():
    r = identify(_first_order_log(5), "first-order")
    e = innovations(r)
    assert e.size == len(r.overlay.t) - r.overlay.validation_start
    assert residual_correlation(e, max_lag=20)["auto_outside"] <= 3
