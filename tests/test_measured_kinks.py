"""The measured rudder's corners within a step, read from its samples, and the default identify on
noise-free logs of the command line's own ships.

Truths: the gear's rudder whose command changes at a known instant t* (its corner's fraction s and
rate jump J from :func:`switch_kinks`, and the closed-form integral of the piecewise lag), against
what is read from the samples alone; and the cargo ship's and patrol boat's constants the
noise-free zigzags and multisines were simulated with, every parameter to 0.01 %.
"""

import math

import numpy as np
import pytest

from tests.support import run_main
from workbench.data.logio import read_log_csv
from workbench.identification import identify
from workbench.identification.heading.gear_limits import GearLimits, limited_lag, switch_kinks
from workbench.identification.heading.rudder_kinks import kink_folded, measured_kinks, rudder_spikes
from workbench.identification.models.response import hold_corrected, integral
from workbench.ship.vessels import PRESETS

NAMES = ("K", "T1", "T2", "T3")
C0, C1 = math.radians(-20.0), math.radians(20.0)


def _rudder(s, h, T_m=1.0, limits=None):
    """(rudder samples over 10 s, the command, the step j of the change at t* = 3 s + s·h, limits)."""
    n, j = int(round(10.0 / h)), int(round(3.0 / h))
    cmd = np.where(np.arange(n) >= j, C1, C0)
    limits = limits or GearLimits(source="none")
    return limited_lag(cmd, T_m, h, "zoh", limits, C0, {j: s}), cmd, j, limits


@pytest.mark.parametrize("s", [0.2, 0.5, 0.8])
@pytest.mark.parametrize("rate", [None, 10.0])
def test_the_corner_is_read_from_the_samples(s, rate):
    limits = GearLimits(max_rate=math.radians(rate), source="x") if rate else None
    rudder, cmd, j, limits = _rudder(s, 0.02, limits=limits)
    s_true, J_true = switch_kinks(rudder, cmd, 1.0, 0.02, limits, {j: s})[j]
    found = measured_kinks(rudder, 0.02)
    assert j in found, found
    assert found[j][0] == pytest.approx(s_true, abs=0.02)
    assert found[j][1] == pytest.approx(J_true, rel=0.03)
    # noise that hides the corner leaves the samples alone
    assert measured_kinks(rudder, 0.02, sigma=math.radians(0.1)) == {}


@pytest.mark.parametrize("s", [0.1, 0.5, 0.85])
def test_the_folded_samples_integrate_as_the_closed_form_to_third_order(s):
    def errors(h, T_m=1.0):
        rudder, _, j, _ = _rudder(s, h, T_m)
        t_star, T = (j - 1 + s) * h, (rudder.size - 1) * h
        exact = C0 * t_star + C1 * (T - t_star) + (C0 - C1) * T_m * (1.0 - math.exp(-(T - t_star) / T_m))
        folded, count = kink_folded(rudder, h)
        assert count == 1
        return integral(hold_corrected(rudder), h)[-1] - exact, integral(hold_corrected(folded), h)[-1] - exact
    coarse, fine = errors(0.025), errors(0.0125)
    assert 3.6 < coarse[0] / fine[0] < 4.4, (coarse, fine)  # the plain hold: second order
    # folded: third order (the ratio tends to 8; the corner read from the samples is off by O(h))
    assert abs(coarse[1] / fine[1]) > 6.5, (coarse, fine)
    assert abs(coarse[1]) < 0.1 * abs(coarse[0])


def test_corners_are_no_spikes_but_a_spike_is():
    rudder, _, j, _ = _rudder(0.4, 0.02, limits=GearLimits(max_rate=math.radians(10.0), source="x"))
    assert not rudder_spikes(rudder)[1].any()
    spiked = rudder.copy()
    spiked[400] += math.radians(1.0)
    cleaned, bad = rudder_spikes(spiked)
    assert np.flatnonzero(bad).tolist() == [400]
    assert cleaned[400] == pytest.approx(rudder[400], abs=math.radians(0.05))


def test_a_quantised_rudder_is_left_alone():
    """A 0.001° indicator: its steps are corners too; they are no information on the gear's."""
    from types import SimpleNamespace

    from workbench.identification.heading.rudder_kinks import measured_model_rudder
    from workbench.identification.quality.noise import sensor_sigma

    rudder, *_ = _rudder(0.4, 0.02)
    exact = SimpleNamespace(meta={})
    assert not np.array_equal(measured_model_rudder(exact, rudder, 0.02, sensor_sigma(rudder)), rudder)
    step = math.radians(0.001)
    quantised = np.round(rudder / step) * step
    assert np.array_equal(measured_model_rudder(exact, quantised, 0.02, sensor_sigma(quantised)), quantised)


@pytest.mark.parametrize("vessel", ["cargo", "patrol"])
@pytest.mark.parametrize("excitation", ["zigzag", "multisine"])
def test_default_identify_on_noise_free_logs_is_exact(tmp_path, vessel, excitation):
    path = tmp_path / f"{vessel}-{excitation}.csv"
    status, _, err = run_main("simulate", "--vessel", vessel, "--excitation", excitation, "--noise", "0",
                              "--rudder-noise", "0", "--out", str(path))
    assert status == 0, err
    result = identify(read_log_csv(path))
    assert result.settings["input"].startswith("measured rudder")
    truth = PRESETS[vessel]
    errors = {k: result.params()[k] / getattr(truth, k) - 1.0 for k in NAMES}
    assert all(abs(e) < 1e-4 for e in errors.values()), errors
