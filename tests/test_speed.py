"""The speed setting: K′ = K·L/U and T′ = T·U/L held, against the scaling laws they imply."""

import numpy as np
import pytest

from workbench.cli.commands import main
from workbench.errors import InvalidParametersError
from workbench.experiments import manoeuvres as mn
from workbench.ship.fleet import vessel_named
from workbench.ship.speed import at_speed
from workbench.ship.vessels import CARGO, MARINER, PARTICULARS, Particulars


@pytest.mark.parametrize("p", [CARGO, MARINER], ids=lambda p: p.name)
@pytest.mark.parametrize("speed", [3.0, 7.7175, 12.0])
def test_the_nondimensional_constants_are_held(p, speed):
    part = PARTICULARS[p.name]
    scaled = at_speed(p.with_(n3=300.0), speed).params
    before = part.nondimensional(p)
    after = Particulars(part.length_m, speed, 1.0, 1.0).nondimensional(scaled)
    for key in before:
        assert after[key] == pytest.approx(before[key], rel=1e-12), key
    # n3′ = n3·(U/L)² held too; the gear and the autopilot are machinery, not hull: unchanged.
    assert scaled.n3 * (speed / part.length_m) ** 2 == pytest.approx(300.0 * (part.speed_mps / part.length_m) ** 2)
    assert (scaled.T_m, scaled.k_p, scaled.n1) == (p.T_m, p.k_p, p.n1)


def test_at_the_presets_speed_nothing_changes_and_a_stopped_ship_is_refused():
    assert at_speed(CARGO, PARTICULARS["cargo"].speed_mps).params is CARGO
    with pytest.raises(InvalidParametersError, match="at least 0.5 m/s"):
        at_speed(CARGO, 0.0)


def test_the_steady_turning_radius_does_not_depend_on_the_speed():
    """Truth: R = U/(K·δ) = L/(K′·δ) with K′ held; the turn's time scales as L/U."""
    part = PARTICULARS["cargo"]
    results = {}
    for speed in (4.0, 10.0):
        scaling = at_speed(CARGO, speed)
        run_part = Particulars(part.length_m, speed, part.rudder_limit, part.rudder_rate_limit)
        _, m = mn.run_manoeuvre("turning", scaling.params, run_part, vessel_named("cargo").gear, dt=0.1)
        results[speed] = m
    radius = part.length_m / (part.nondimensional(CARGO)["K'"] * np.deg2rad(35.0))
    for m in results.values():
        assert m.steady_radius_m == pytest.approx(radius, rel=1e-4)


def test_simulate_speed_rescales_and_prints_the_scaling(tmp_path, capsys):
    out = tmp_path / "log.csv"
    assert main(["simulate", "--out", str(out), "--manoeuvre", "turning", "--speed", "5", "--dt", "0.1"]) == 0
    err = capsys.readouterr().err
    assert "cargo (at 5 m/s)" in err and "K 0.09 → 0.05832 1/s" in err and "K' = 1.75" in err
    radius = float(err.split("steady turning radius ")[1].split(" m")[0])
    assert radius == pytest.approx(150.0 / (0.09 * 150 / (15 * 0.5144) * np.deg2rad(35.0)), rel=1e-3)
