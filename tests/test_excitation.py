"""Tests of workbench.experiments.excitation against analytic signals and hand-computed poles."""

import numpy as np
import pytest

from workbench.experiments import excitation as ex
from workbench.errors import InvalidParametersError
from workbench.ship.vessels import CARGO, MARINER, PATROL


def characteristic_poles(p):
    """Closed-loop poles from the characteristic polynomial written out by hand.

    s·(T1·T2·s² + (T1+T2)·s + 1)·(T_m·s + 1) + sign(K)·k_p·K·(T3·s + 1) = 0
    """
    plant = np.polymul([p.T1 * p.T2, p.T1 + p.T2, 1.0, 0.0], [p.T_m, 1.0])
    return np.roots(np.polyadd(plant, p.loop_gain * p.K * np.array([p.T3, 1.0])))


def test_sinusoid_is_the_analytic_sine():
    s = ex.Sinusoid(amplitude_deg=12.0, period_s=300.0, phase_rad=0.3)
    t = np.linspace(0, 900, 1001)
    np.testing.assert_allclose(s.setpoint(t), np.deg2rad(12.0) * np.sin(2 * np.pi * t / 300 + 0.3), atol=1e-15)
    assert "12°" in s.describe() and "300 s" in s.describe()


def test_multisine_lies_in_the_span_of_its_sines_and_peaks_at_amplitude():
    m = ex.Multisine(amplitude_deg=8.0, n_sines=4, band_s=(20.0, 400.0), seed=3)
    t = np.arange(0, 8000, 0.5)
    y = m.setpoint(t)
    omega = 2 * np.pi / np.geomspace(20.0, 400.0, 4)
    basis = np.hstack([np.sin(np.outer(t, omega)), np.cos(np.outer(t, omega))])
    coef, *_ = np.linalg.lstsq(basis, y, rcond=None)
    assert np.max(np.abs(basis @ coef - y)) < 1e-12
    # equal sine amplitudes: sqrt(a² + b²) is the same for every frequency
    amps = np.hypot(coef[:4], coef[4:])
    np.testing.assert_allclose(amps, amps[0], rtol=1e-9)
    assert abs(np.rad2deg(np.max(np.abs(y))) - 8.0) < 0.2


def test_multisine_seed_changes_phases_only():
    t = np.linspace(0, 1000, 5001)
    a = ex.Multisine(seed=1).setpoint(t)
    b = ex.Multisine(seed=1).setpoint(t)
    c = ex.Multisine(seed=2).setpoint(t)
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - c)) > 0.01


def test_steps_are_plus_minus_amplitude_constant_over_each_hold():
    s = ex.Steps(amplitude_deg=5.0, hold_s=10.0, seed=4)
    t = np.arange(0, 20_000, 0.5)
    y = s.setpoint(t)
    np.testing.assert_allclose(np.abs(y), np.deg2rad(5.0))
    per_hold = y.reshape(-1, 20)  # 20 samples per 10 s hold
    assert np.all(per_hold == per_hold[:, :1])
    # a fair coin: 2000 holds, mean sign within 4 standard deviations (4/√2000 ≈ 0.09)
    assert abs(np.mean(per_hold[:, 0]) / np.deg2rad(5.0)) < 0.09
    # a pure function of time: evaluating a later chunk alone gives the same values
    np.testing.assert_array_equal(s.setpoint(t[30_000:]), y[30_000:])


def test_rudder_steps_command_and_no_setpoint():
    r = ex.RudderSteps(amplitude_deg=7.0, hold_s=30.0, seed=1)
    t = np.arange(0, 3000, 1.0)
    assert np.all(np.isnan(r.setpoint(t)))
    np.testing.assert_allclose(np.abs(r.rudder_command(t)), np.deg2rad(7.0))
    assert len(np.unique(r.rudder_command(t))) == 2
    assert r.kind == "rudder"


def test_zigzag_has_no_setpoint():
    z = ex.Zigzag(20.0, 20.0)
    assert np.all(np.isnan(z.setpoint(np.arange(5.0))))
    assert z.kind == "zigzag" and "20°/20°" in z.describe()


@pytest.mark.parametrize("p", [CARGO, PATROL, MARINER])
def test_default_band_and_article_period_follow_the_poles(p):
    poles = characteristic_poles(p)
    slow, fast = 2 * np.pi / np.min(np.abs(poles)), 2 * np.pi / np.max(np.abs(poles))
    m = ex.default_excitation(p)
    assert m.band_s[0] == pytest.approx(fast, rel=1e-3)
    assert m.band_s[1] == pytest.approx(slow, rel=1e-3)
    s = ex.article_sinusoid(p)
    assert s.period_s == pytest.approx(slow, rel=1e-3) and s.amplitude_deg == 10.0


def test_from_name_types_and_overrides():
    assert isinstance(ex.from_name("sinusoid", CARGO), ex.Sinusoid)
    s = ex.from_name("sinusoid", CARGO, amplitude_deg=5, period_s=120)
    assert (s.amplitude_deg, s.period_s) == (5.0, 120.0)
    m = ex.from_name("multisine", PATROL, period_s=60.0, seed=2)
    assert m.band_s[1] == 60.0 and m.seed == 2
    assert ex.from_name("steps", CARGO, period_s=100).hold_s == 50.0
    z = ex.from_name("zigzag", CARGO, amplitude_deg=20)
    assert (z.rudder_deg, z.heading_deg) == (20.0, 20.0)
    assert isinstance(ex.from_name("rudder_steps", CARGO), ex.RudderSteps)
    with pytest.raises(InvalidParametersError, match="unknown excitation"):
        ex.from_name("chirp", CARGO)


@pytest.mark.parametrize("make", [
    lambda: ex.Sinusoid(amplitude_deg=-1),
    lambda: ex.Sinusoid(period_s=0),
    lambda: ex.Multisine(band_s=(100.0, 10.0)),
    lambda: ex.Multisine(n_sines=0),
    lambda: ex.Steps(hold_s=np.nan),
    lambda: ex.RudderLimits(max_rate_deg_s=0),
])
def test_bad_values_raise(make):
    with pytest.raises(InvalidParametersError):
        make()


def test_rudder_limits_in_radians():
    lim = ex.RudderLimits(35.0, 2.3)
    assert lim.max_angle == pytest.approx(35 * np.pi / 180)
    assert lim.max_rate == pytest.approx(2.3 * np.pi / 180)
