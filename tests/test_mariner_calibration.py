"""The mariner preset's cubic term n3 against the 3-DOF Chislett & Strøm-Tejsen hull it was fitted to.

Truth: the 3-DOF model (:mod:`workbench.ship.mariner`) run with the same gear through the same
turning-circle measures (:func:`workbench.experiments.manoeuvres.turning_measures`). Targets: the
35° turning circle's advance and tactical diameter within 25 % of the 3-DOF model's, the steady
r′ at 35° within 0.25–0.6.
"""

import math

import pytest
from scipy.optimize import brentq

from workbench.experiments import manoeuvres as mn
from workbench.ship import mariner as m3
from workbench.ship.gear import RudderLimits
from workbench.ship.vessels import MARINER, PARTICULARS
from workbench.simulation import hull
from workbench.ship.fleet import vessel_named

GEARS = {"servo": (vessel_named("mariner").gear, None), "article": (RudderLimits(35.0, 65.0 / 28.0), MARINER.T_m)}


def _hull_turn(limits, lag):
    run = hull.simulate(1500.0, 0.1, rudder_deg=35.0, limits=limits, lag_s=lag)
    return mn.turning_measures(run.t, run.psi, run.north, run.east, run.r, float(run.speed[-1]), 35.0)


@pytest.mark.parametrize("gear", GEARS)
def test_the_presets_hard_over_turn_is_the_3dof_hulls(gear):
    limits, lag = GEARS[gear]
    truth = _hull_turn(limits, lag)
    part = PARTICULARS["mariner"]
    _, nomoto = mn.run_manoeuvre("turning", MARINER, part, limits, dt=0.1)
    for field in ("advance_m", "tactical_diameter_m"):
        assert getattr(nomoto, field) == pytest.approx(getattr(truth, field), rel=0.25), field
        # the fit itself (least squares on the log ratios with the servo gear) is closer still
        assert getattr(nomoto, field) == pytest.approx(getattr(truth, field), rel=0.02), field
    steady_r_prime = part.length_m / nomoto.steady_radius_m  # r·L/U at the preset's constant speed
    assert 0.25 <= steady_r_prime <= 0.6
    # so the IMO verdicts are the hull's: advance meets 4.5·L, the tactical diameter fails 5·L
    assert [c.passed for c in nomoto.criteria] == [c.passed for c in mn.turning_criteria(truth, part)]


def test_without_the_cubic_term_the_preset_turns_far_too_tightly():
    limits, lag = GEARS["servo"]
    truth = _hull_turn(limits, lag)
    _, linear = mn.run_manoeuvre("turning", MARINER.with_(n3=0.0), PARTICULARS["mariner"], limits, dt=0.1)
    assert linear.tactical_diameter_m < 0.4 * truth.tactical_diameter_m
    assert PARTICULARS["mariner"].length_m / linear.steady_radius_m > 2.0


@pytest.mark.parametrize("rudder_deg", [5.0, 10.0, 20.0])
def test_smaller_steady_turns_follow_the_hull_too(rudder_deg):
    """Steady yaw rate of H(r) = r + n3·r³ = K·δ (solved exactly) against the 3-DOF hull's settled turn."""
    run = hull.simulate(2500.0, 0.2, rudder_deg=rudder_deg, limits=vessel_named("mariner").gear)
    steady = brentq(lambda r: r + MARINER.n3 * r ** 3 - MARINER.K * math.radians(rudder_deg), 0.0, 1.0)
    assert steady == pytest.approx(float(run.r[-1]), rel=0.20)
    # the linear model misses it by a factor of two or more
    assert MARINER.K * math.radians(rudder_deg) > 2.0 * float(run.r[-1])
    assert m3.LENGTH_M == PARTICULARS["mariner"].length_m
