"""A held command that changes within a step: the kink it puts in the rudder, and a zigzag through the
command path identified exactly.

Truths: the closed-form integral of the gear's rudder (constant, then the lag's exponential from the
change at t*), against the trapezoidal integral of the samples the plant model's first-order hold
sees (its error second order in Δt without the kink's share, third order with it); and the patrol boat the noise-free zigzag was simulated with (no active limits), every
parameter to 0.01 %, through the command and through the measured rudder alike.
"""

import math

import numpy as np
import pytest

from workbench.experiments import excitation
from workbench.identification import IdentifyOptions, OutputErrorOptions, identify
from workbench.identification.heading.gear_limits import GearLimits, kink_corrected, limited_lag, switch_kinks
from workbench.identification.models.response import hold_corrected, integral
from workbench.ship.vessels import PATROL
from workbench.simulation import run as simulation

NAMES = ("K", "T1", "T2", "T3")


def _integral_errors(s, h, T_m=1.0):
    """(error of the hold-corrected samples, of the kink-corrected ones, sample indices changed) of the
    trapezoidal integral over 10 s of the gear's rudder, the command from −20° to 20° at t* = 3 s + s·h."""
    n, j = int(round(10.0 / h)), int(round(3.0 / h))
    c0, c1 = math.radians(-20.0), math.radians(20.0)
    cmd = np.where(np.arange(n) >= j, c1, c0)
    none = GearLimits(source="none")
    rudder = limited_lag(cmd, T_m, h, "zoh", none, c0, {j: s})
    t_star, T = (j - 1 + s) * h, (n - 1) * h
    exact = c0 * t_star + c1 * (T - t_star) + (c0 - c1) * T_m * (1.0 - math.exp(-(T - t_star) / T_m))
    kinks = switch_kinks(rudder, cmd, T_m, h, none, {j: s})
    assert kinks[j][1] == pytest.approx((c1 - c0) / T_m, rel=1e-12)  # the jump of δ' at t*
    folded = kink_corrected(rudder, h, kinks)
    changed = np.flatnonzero(np.abs(folded - rudder) > 1e-12) - j
    return (integral(hold_corrected(rudder), h)[-1] - exact, integral(hold_corrected(folded), h)[-1] - exact,
            changed)


@pytest.mark.parametrize("s", [0.1, 0.5, 0.85])
def test_the_kinked_rudder_integrates_as_its_closed_form_to_third_order(s):
    coarse, fine = _integral_errors(s, 0.05), _integral_errors(s, 0.025)
    # the plain hold misses an area J·h²·(…): second order in h; the kink folded in leaves third order
    assert 3.6 < coarse[0] / fine[0] < 4.4, (coarse[0], fine[0])
    assert abs(coarse[1] / fine[1]) > 7.0, (coarse[1], fine[1])
    assert abs(coarse[1]) < 0.1 * abs(coarse[0])
    # the samples change only next to the kink (by 0.07 per sample away from it)
    assert coarse[2].min() >= -8 and coarse[2].max() <= 8


@pytest.mark.parametrize("dt", [0.02, 0.1])
def test_a_noise_free_zigzag_through_the_command_is_exact(dt):
    _, log = simulation.run(PATROL, excitation.from_name("zigzag", PATROL), 300.0, dt)
    via_command = identify(log, "output-error", IdentifyOptions(output_error=OutputErrorOptions(input="command")))
    assert "rudder_cmd through gear" in via_command.settings["input"]
    errors = {k: via_command.params()[k] / getattr(PATROL, k) - 1.0 for k in NAMES}
    assert all(abs(e) < 1e-4 for e in errors.values()), errors
    # the measured rudder, its corners read from its own samples, is as exact
    measured = identify(log, "output-error", IdentifyOptions(output_error=OutputErrorOptions(input="measured")))
    errors = {k: measured.params()[k] / getattr(PATROL, k) - 1.0 for k in NAMES}
    assert all(abs(e) < 1e-4 for e in errors.values()), errors
