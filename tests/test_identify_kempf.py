"""``--method kempf``: Kempf's zigzag analysis as an identifier, on synthetic first-order ships.

Truth: on a ship that is exactly first order (T2 = T3), Kempf's integrated
equation holds at every instant, so K and T come out exact up to the
trapezoidal quadrature, O(Δt²) (tests/test_kempf.py measures that order); at
Δt = T/400 that is below 1e-4 relative. The identifier must also give exactly
the numbers of :func:`~workbench.experiments.kempf.kempf_kt` on the same training record.
"""

import numpy as np
import pytest

from workbench import identification
from workbench.data.records import Log, split_index
from workbench.errors import NotIdentifiableError
from workbench.experiments import excitation
from workbench.experiments import manoeuvres as mn
from workbench.experiments.kempf import kempf_kt
from workbench.identification import IdentifyOptions
from workbench.ship.gear import RudderLimits
from workbench.ship.vessels import CARGO, NomotoParams
from workbench.simulation import run as simulation
from workbench.ship.fleet import vessel_named


def first_order_zigzag(K, T, dt, duration_s):
    """A 10/10 zigzag of the ship r/δ = K/(1 + T·s) (T2 = T3 cancel), rudder through the servo gear."""
    p = NomotoParams(K=K, T1=T, T2=3.0, T3=3.0, T_m=5.0, k_p=0.1)
    traj, _ = mn.run_manoeuvre("zigzag10", p, vessel_named("cargo").particulars, RudderLimits(servo_lag_s=0.5), dt=dt,
                               duration_s=duration_s)
    return Log(traj.t, traj.psi, traj.delta)


@pytest.mark.parametrize("K, T", [(0.09, 40.0), (-0.17, 2.1)])
def test_kempf_identifies_k_and_t_of_a_first_order_zigzag(K, T):
    dt = T / 400
    log = first_order_zigzag(K, T, dt, 60 * T)
    res = identification.identify(log, "kempf")
    assert res.method == "kempf" and res.structure == "first-order"
    assert (res.T2, res.T3) == (0.0, 0.0)
    assert res.K == pytest.approx(K, rel=1e-4) and res.T1 == pytest.approx(T, rel=1e-4)
    assert np.rad2deg(res.rudder_offset) == pytest.approx(0.0, abs=1e-4)
    # the same numbers as Kempf's analysis of the training record (central-difference yaw rate)
    n = split_index(len(log), 0.6)
    direct = kempf_kt(log.t[:n], log.heading[:n], log.rudder[:n], np.gradient(log.heading[:n], dt))
    assert (res.K, res.T1) == pytest.approx((direct.K, direct.T), rel=1e-12)
    assert res.settings["kempf"]["K_values"] == pytest.approx(direct.K_values, rel=1e-12)
    # validated like any result: a first-order model of a first-order ship predicts the held-out part
    assert res.metrics["heading_fit_percent"] > 99.9
    assert res.stderr is None and res.ci95 is None
    assert not [w for w in res.warnings if "Kempf" in w], res.warnings  # the instants agree: no spread caveat


def test_kempf_refuses_a_log_that_is_not_a_zigzag():
    _, log = simulation.run(CARGO, excitation.default_excitation(CARGO), 1200.0, dt=0.1)
    with pytest.raises(NotIdentifiableError, match="Kempf's method needs a zigzag log"):
        identification.identify(log, "kempf", IdentifyOptions())


def test_kempf_on_the_command_line(tmp_path, capsys):
    from workbench.cli.commands import main

    csv = tmp_path / "zz.csv"
    assert main(["simulate", "--out", str(csv), "--vessel", "patrol", "--manoeuvre", "zigzag10",
                 "--duration", "120", "--dt", "0.05"]) == 0
    capsys.readouterr()
    assert main(["identify", "--method", "kempf", "--json", str(csv)]) == 0
    import json

    out = json.loads(capsys.readouterr().out)
    # the patrol boat is nearly first order (T1 + T2 − T3 = 2.22 s): Kempf's K within 3 % of its K
    assert out["method"] == "kempf" and out["K"] == pytest.approx(-0.1724, rel=0.03)
