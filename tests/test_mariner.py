"""The 3-DOF Mariner (Chislett & Strøm-Tejsen 1965): RK4 against scipy's DOP853, the turning circle
against an independent re-implementation's figures (issue 17), zigzag executes independent of Δt."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from workbench.experiments import manoeuvres as mn
from workbench.ship import mariner as m3
from workbench.simulation import hull
from workbench.ship.gear import RudderLimits
from workbench.ship.fleet import vessel_named


def _reference(duration, command, limits, lag):
    sol = solve_ivp(lambda t, x: m3.derivative(x, command, lag, limits), (0.0, duration), np.zeros(7),
                    method="DOP853", rtol=1e-10, atol=1e-10, dense_output=True)
    return sol.sol


@pytest.mark.parametrize("rudder", [35.0, -20.0])
def test_rk4_matches_dop853_at_tight_tolerance(rudder):
    limits = vessel_named("mariner").gear
    run = hull.simulate(400.0, 0.1, rudder_deg=rudder, limits=limits)
    ref = _reference(400.0, math.radians(rudder), limits, limits.servo_lag_s)(run.t)
    # RK4's O(Δt⁴) is spoilt only where the gear's rate limit starts or stops binding (a kink in δ'):
    # a few parts per million of each state's range, 2e-3° of rudder.
    for row, name in enumerate(("u", "v", "r", "north", "east", "psi")):
        assert np.max(np.abs(getattr(run, name) - ref[row])) < 3e-6 * np.max(np.abs(ref[row])), name
    assert np.max(np.abs(run.delta - ref[6])) < math.radians(2e-3)

def test_turning_circle_has_speed_loss_drift_and_the_published_size():
    """Truth: issue 17's independent re-implementation of the same model (MSS mariner.m) with the
    article's gear (T_m = 5 s, 65°/28 s), hard over to port: r′ 0.28, advance 627 m, tactical
    diameter 1069 m, speed down to 78 %, drift 6.9°."""
    run = hull.simulate(1500.0, 0.1, rudder_deg=-35.0, limits=RudderLimits(), lag_s=5.0)
    m = mn.turning_measures(run.t, run.psi, run.north, run.east, run.r, float(run.speed[-1]), 35.0)
    assert abs(run.r_nondimensional[-1]) == pytest.approx(0.28, abs=0.005)
    assert m.advance_m == pytest.approx(627.0, rel=0.005)
    assert m.tactical_diameter_m == pytest.approx(1069.0, rel=0.005)
    assert run.speed[-1] / m3.SPEED_MPS == pytest.approx(0.78, abs=0.005)
    assert abs(math.degrees(run.drift[-1])) == pytest.approx(6.9, abs=0.1)
    # A steady circle: r′ = 2·L/D_steady, the speed U = |r|·R.
    assert m.steady_radius_m == pytest.approx(m3.LENGTH_M / abs(run.r_nondimensional[-1]), rel=1e-6)
    # The hull is not symmetric (the propeller's Y0, N0): to starboard it turns a little tighter.
    starboard = hull.simulate(1500.0, 0.1, rudder_deg=35.0, limits=RudderLimits(), lag_s=5.0)
    assert 0.28 < starboard.r_nondimensional[-1] < 0.30


def test_zigzag_measures_do_not_depend_on_the_step():
    limits = vessel_named("mariner").gear
    measures = []
    for dt in (0.2, 0.05):
        run = hull.simulate(400.0, dt, zigzag=(10.0, 10.0), limits=limits)
        measures.append(mn.zigzag_measures(run.t, run.psi, 10.0, 10.0))
    for field in ("first_overshoot_deg", "second_overshoot_deg"):
        assert getattr(measures[0], field) == pytest.approx(getattr(measures[1], field), abs=0.01), field
    assert measures[1].time_to_second_execute_s == pytest.approx(measures[0].time_to_second_execute_s, abs=0.01)


def test_bad_arguments_are_refused():
    from workbench.errors import InvalidParametersError

    with pytest.raises(InvalidParametersError, match="either rudder_deg"):
        hull.simulate(100.0, 0.1)
    with pytest.raises(InvalidParametersError, match="dt must be"):
        hull.simulate(100.0, 0.0, rudder_deg=10.0)


def test_simulate_hull_3dof_writes_a_log_with_the_speed_and_prints_the_turn(tmp_path, capsys):
    from workbench.cli.commands import main
    from workbench.data.logio import read_log_csv

    out = tmp_path / "turn.csv"
    assert main(["simulate", "--vessel", "mariner", "--hull", "3dof", "--manoeuvre", "turning", "--dt", "0.2",
                 "--duration", "900", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "3-DOF hull: steady r' = r·L/U 0.29" in err and "78 %" in err and "exceeds IMO ≤ 805 m" in err
    log = read_log_csv(out)
    assert log.speed is not None and log.speed[0] == pytest.approx(m3.SPEED_MPS)
    assert log.speed[-1] / m3.SPEED_MPS == pytest.approx(0.78, abs=0.01)
    assert main(["simulate", "--vessel", "cargo", "--hull", "3dof", "--manoeuvre", "turning",
                 "--out", str(tmp_path / "x.csv")]) == 2
    assert "--vessel mariner" in capsys.readouterr().err


def test_the_mariners_manoeuvres_default_to_its_3dof_hull(tmp_path, capsys):
    """The issue's target for the preset: steady r′ at 35° within 0.25–0.6 and a tactical diameter that
    fails IMO's 5·L, as the Chislett & Strøm-Tejsen model does; the Nomoto hull stays one option away."""
    from workbench.cli.commands import main

    out = str(tmp_path / "t.csv")
    assert main(["simulate", "--vessel", "mariner", "--manoeuvre", "turning", "--dt", "0.2", "--out", out]) == 0
    err = capsys.readouterr().err
    r_prime = float(err.split("steady r' = r·L/U ")[1].split(",")[0])
    assert 0.25 <= r_prime <= 0.6
    assert main(["simulate", "--vessel", "mariner", "--manoeuvre", "turning", "--hull", "nomoto", "--dt", "0.2",
                 "--out", out]) == 0
    assert "3-DOF" not in capsys.readouterr().err
