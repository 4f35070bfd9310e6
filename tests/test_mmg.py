"""The KVLCC2 3-DOF MMG model against a reference integration and the MARIN free-running tests.

Truths: ``solve_ivp`` (DOP853, rtol 1e-10) of the same equations; the force
balance of a straight run at the self-propulsion point; the measured
zigzags of the same hull (SIMMAN 2008, in ``../shared``), driven by their
own measured rudder.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from workbench.data.metrics import fit_percent
from workbench.errors import InvalidParametersError
from workbench.ship import mmg

SHIP = mmg.KVLCC2_MODEL
MEASURED = Path(__file__).resolve().parents[2] / "shared" / "data" / "measured-zigzags"


def test_rk4_run_matches_a_tight_reference_integration():
    """35° ordered at 15.8°/s (the model-scale SOLAS rate), 60 s: heading to 1e-7 rad, track to 1e-5 m."""
    t = np.arange(0.0, 60.0, 0.05)
    rate = np.deg2rad(65.0 / 28.0) * np.sqrt(45.7)
    delta = np.minimum(rate * t, np.deg2rad(35.0))
    speed = 1.179
    run = mmg.simulate(SHIP, t, delta, speed)
    n = mmg.self_propulsion_revs(SHIP, speed)
    inverse = np.linalg.inv(mmg._mass_matrix(SHIP))

    def rhs(time, x):
        return mmg._state_rate(SHIP, inverse, x, float(np.interp(time, t, delta)), n)

    ref = solve_ivp(rhs, (0.0, t[-1]), [speed, 0, 0, 0, 0, 0], t_eval=t, method="DOP853", rtol=1e-10,
                    atol=1e-12, max_step=0.05)
    assert np.max(np.abs(run.psi - ref.y[3])) < 1e-7
    assert np.max(np.hypot(run.north - ref.y[4], run.east - ref.y[5])) < 1e-5
    assert run.r[-1] > 0 and run.drift_angle[-1] > 0, "starboard rudder: a starboard turn, bow inside the circle"


def test_self_propulsion_holds_the_approach_speed():
    """At the revolutions found for U the surge force is zero: a straight run keeps U to 1e-9 m/s."""
    t = np.arange(0.0, 30.0, 0.1)
    run = mmg.simulate(SHIP, t, np.zeros_like(t), 1.179)
    assert np.max(np.abs(run.speed - 1.179)) < 1e-9 and np.max(np.abs(run.psi)) == 0.0
    with pytest.raises(InvalidParametersError, match="speed"):
        mmg.self_propulsion_revs(SHIP, 0.0)


def test_full_scale_is_the_model_scaled_by_froude():
    """Froude scaling: the full-scale ship at U·√λ turns the same track in ship lengths."""
    lam = 45.7
    t_model = np.arange(0.0, 40.0, 0.05)
    delta = np.minimum(np.deg2rad(15.8) * t_model, np.deg2rad(20.0))
    model_run = mmg.simulate(SHIP, t_model, delta, 1.179)
    full = mmg.KVLCC2.scaled(1.0)  # same record; salt water changes nothing non-dimensional
    full_run = mmg.simulate(full, t_model * np.sqrt(lam), delta, 1.179 * np.sqrt(lam))
    np.testing.assert_allclose(full_run.psi, model_run.psi, atol=1e-9)
    np.testing.assert_allclose(full_run.north / full.L, model_run.north / SHIP.L, atol=1e-9)


ZIGZAGS = {"zz10": 1.179, "zz-10": 1.191, "zz20": 1.200, "zz-20": 1.192}
LOWEST = {"zz10": 1.047, "zz-10": 1.053, "zz20": 0.837, "zz-20": 0.813}


@pytest.mark.parametrize("name", sorted(ZIGZAGS))
def test_mmg_predicts_the_measured_zigzags_from_their_rudder(name):
    """Driven by the measured rudder from the measured initial state, the published coefficients
    give a whole-run heading fit of at least 45 % (a first-order Nomoto fit gets 0–50 %) and the
    speed loss of the run within 6 % of the lowest measured speed."""
    path = MEASURED / f"kvlcc2_marin_{name}.csv"
    if not path.exists():
        pytest.skip(f"the measured zigzags are not beside this checkout ({MEASURED})")
    raw = np.loadtxt(path, delimiter=",", skiprows=3)
    t, psi, delta, r0 = raw[:, 0], np.deg2rad(raw[:, 1]), np.deg2rad(raw[:, 2]), np.deg2rad(raw[0, 3])
    run = mmg.simulate(SHIP, t, delta, ZIGZAGS[name], r0=r0, psi0=psi[0])
    assert fit_percent(psi, run.psi) >= 45.0
    assert run.speed.min() == pytest.approx(LOWEST[name], rel=0.06)


def _measured_overshoots(t, psi, delta, amplitude_deg):
    """Overshoots of a measured zigzag, degrees: the heading's extreme past ±amplitude between executes
    (the rudder's sign changes once the heading has left the start), the last half-cycle left out."""
    changes = np.flatnonzero(np.diff(np.sign(delta)) != 0) + 1
    executes = [k for k in changes if abs(psi[k]) > 0.5 * amplitude_deg]
    out = []
    for start, stop in zip(executes, executes[1:]):
        side = np.sign(psi[start])
        out.append(float(np.max(side * psi[start:stop]) - amplitude_deg))
    return out


#: name → (amplitude °, approach speed m/s, first rudder: +1 starboard, −1 port), from the files
ZIGZAG_RUNS = {"zz10": (10, 1.179, -1), "zz-10": (10, 1.191, 1), "zz20": (20, 1.200, -1), "zz-20": (20, 1.192, 1)}


@pytest.mark.parametrize("name", sorted(ZIGZAG_RUNS))
def test_zigzag_overshoots_are_near_the_free_running_model_tests(name):
    """The MMG zigzag with the model-scale SOLAS gear against the MARIN free-running tests (SIMMAN 2008):
    measured first overshoots 9.4° / 8.0° (10/10 port / starboard first), 15.6° / 12.8° (20/20),
    second 12.8° / 15.8° (20/20). Each predicted overshoot is within 3.5° of the measured one."""
    path = MEASURED / f"kvlcc2_marin_{name}.csv"
    if not path.exists():
        pytest.skip(f"the measured zigzags are not beside this checkout ({MEASURED})")
    from workbench.experiments import hull_manoeuvres

    amplitude, speed, first = ZIGZAG_RUNS[name]
    raw = np.loadtxt(path, delimiter=",", skiprows=3)
    measured = _measured_overshoots(raw[:, 0], raw[:, 1] - raw[0, 1], raw[:, 2], amplitude)
    run = hull_manoeuvres.zigzag(SHIP, amplitude, speed, duration_s=raw[-1, 0], first=first)
    assert measured and len(run.overshoots_deg) >= len(measured)
    np.testing.assert_allclose(run.overshoots_deg[:len(measured)], measured, atol=3.5)


def test_turning_circle_of_the_tanker():
    """35° turn at the MARIN approach speed: a full tanker turns tightly and slows hard. The free-running
    tests of this hull put advance and tactical diameter near 3.1–3.3 L (SIMMAN 2008, as recalled, not
    read here: hence ±20 %); the port turn mirrors the starboard one within the hull's asymmetry
    (γ_R differs by side): 5 %."""
    from workbench.experiments import hull_manoeuvres

    stbd = hull_manoeuvres.turning_circle(SHIP, 35.0, 1.179)
    port = hull_manoeuvres.turning_circle(SHIP, -35.0, 1.179)
    assert 2.5 < stbd.advance_L < 3.7 and 2.5 < stbd.tactical_diameter_L < 3.8
    assert stbd.speed_ratio < 0.6 and stbd.drift_deg > 10
    assert port.tactical_diameter_L == pytest.approx(stbd.tactical_diameter_L, rel=0.05)
