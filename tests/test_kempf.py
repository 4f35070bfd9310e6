"""Kempf's zigzag analysis on synthetic first-order ships: K and T recovered exactly (to O(Δt²))."""

import numpy as np
import pytest

from workbench.errors import InvalidParametersError
from workbench.experiments import manoeuvres as mn
from workbench.experiments.kempf import kempf_kt
from workbench.ship.gear import RudderLimits
from workbench.ship.vessels import NomotoParams
from workbench.ship.fleet import vessel_named


def first_order(K, T):
    """T2 = T3 cancels: r/δ = K/(1 + T·s) exactly, the ship Kempf's formulas assume."""
    return NomotoParams(K=K, T1=T, T2=3.0, T3=3.0, T_m=5.0, k_p=0.1)


@pytest.mark.parametrize("K, T", [(0.09, 40.0), (-0.17, 2.1), (0.3, 12.0)])
@pytest.mark.parametrize("gear", [RudderLimits(servo_lag_s=0.5), RudderLimits(), None], ids=["servo", "article", "free"])
def test_kempf_recovers_k_and_t_of_a_first_order_ship(K, T, gear):
    p = first_order(K, T)
    errors = []
    for dt in (0.1 * min(1.0, T / 10), 0.05 * min(1.0, T / 10)):
        duration = max(60.0, 20 * T) * 3
        traj, _ = mn.run_manoeuvre("zigzag10", p, vessel_named("cargo").particulars, gear, dt=dt, duration_s=duration)
        res = kempf_kt(traj.t, traj.psi, traj.delta, traj.r)
        assert len(res.K_values) >= 3 and len(res.T_values) >= 3
        errors.append(max(abs(res.K / K - 1), abs(res.T / T - 1),
                          max(abs(np.array(res.K_values) / K - 1)), max(abs(np.array(res.T_values) / T - 1))))
    assert errors[1] < 5e-5
    assert errors[1] < errors[0] / 2  # the only error is the quadrature's, O(Δt²)


def test_a_run_without_an_overshoot_is_refused():
    t = np.linspace(0.0, 10.0, 101)
    with pytest.raises(InvalidParametersError, match="no heading extreme"):
        kempf_kt(t, 0.01 * t, np.full(t.size, 0.1), np.full(t.size, 0.01))
    with pytest.raises(InvalidParametersError, match="same length"):
        kempf_kt(t, t[:-1], t)


def test_simulate_prints_kempfs_k_and_t_for_a_zigzag(tmp_path, capsys):
    from workbench.cli.commands import main

    assert main(["simulate", "--out", str(tmp_path / "z.csv"), "--vessel", "patrol", "--manoeuvre", "zigzag10",
                 "--duration", "120", "--dt", "0.05"]) == 0
    line = [x for x in capsys.readouterr().err.splitlines() if x.startswith("Kempf's zigzag analysis")][0]
    # The patrol boat is nearly first order (T1 + T2 − T3 = 2.22 s): Kempf's K is close to its K.
    assert float(line.split("K = ")[1].split(" ")[0]) == pytest.approx(-0.1724, rel=0.03)


def test_a_rudder_offset_is_found_beside_k_and_t():
    """Truth: the same first-order ship with a rudder-equivalent bias δ0 = 1° (a hull that needs rudder
    to hold its course): K·δ0·t enters the integrated equation and is solved for with K and T."""
    from workbench.simulation.streaming import StepSimulator

    # δ_e is not differentiated by T3 in Eq. 1, so it meets the T2 lag the rudder does not: a short
    # T2 = T3 keeps the bias's path first order too (its lag moves ψ by K·δ0·T2 = 2e-5 rad).
    p, dt = first_order(0.09, 40.0).with_(T2=0.01, T3=0.01), 0.05
    sim = StepSimulator(p, dt, excitation=mn.excitation_for("zigzag10"), limits=RudderLimits(servo_lag_s=0.5))
    traj = sim.step(int(2400 / dt), delta_bias=np.deg2rad(1.0))
    res = kempf_kt(traj.t, traj.psi, traj.delta, traj.r)
    assert res.K == pytest.approx(0.09, rel=1e-4) and res.T == pytest.approx(40.0, rel=1e-4)
    assert np.rad2deg(res.rudder_offset) == pytest.approx(1.0, rel=1e-3)
