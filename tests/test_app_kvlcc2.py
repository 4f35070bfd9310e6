"""The KVLCC2 in the page (real viser server, no browser): a vessel of the dropdown whose true ship is
its 3-DOF MMG hull by default, drawn at its own length. Truths: the MMG particulars (Yasukawa &
Yoshimura 2015: L = 7.00 m × 45.7), the hull's own linearisation, and the offline MMG run of the
rudder the page's gear made."""

from __future__ import annotations

import numpy as np
import pytest

from workbench.ship import mmg
from workbench.ship.hulls import KVLCC2_SPEED_MPS, MMGHull
from workbench.ship.linearised import linearise
from workbench.simulation.hull_stream import HullSimulator
from workbench.simulation.streaming import StepSimulator


def test_the_kvlcc2_is_a_preset_that_sails_its_mmg_hull(session):
    assert "kvlcc2" in session.controls.preset.options
    session.set_preset("kvlcc2")
    live = session.live
    assert session.settings.true_ship == "3-DOF hull" and session.controls.true_ship.value == "3-DOF hull"
    assert session.controls.true_ship.visible is True
    assert isinstance(live.sim, HullSimulator) and isinstance(live.sim.hull, MMGHull)
    assert live.sim.u0 == pytest.approx(KVLCC2_SPEED_MPS) and live.vessel.look.length_m == pytest.approx(319.9)
    lin = linearise(MMGHull(mmg.KVLCC2, KVLCC2_SPEED_MPS))
    assert (live.plant.K, live.plant.T1, live.plant.T2, live.plant.T3, live.plant.n1) == pytest.approx(
        (lin.K, lin.T1, lin.T2, lin.T3, lin.n1), rel=1e-9)
    # open loop, 20° of rudder for 200 s: the page's hull is the offline MMG run on the same rudder
    session.configure(excitation="rudder-steps", amplitude_deg=20.0, period_s=5000.0)
    n = int(200.0 / session.dt)
    session.advance(n)
    h = live.history
    t, delta = h.column("t")[-n:], h.column("delta")[-n:].astype(float)
    offline = mmg.simulate(mmg.KVLCC2, t - t[0], delta, KVLCC2_SPEED_MPS)
    heading = live.record.column("heading")[-n:]  # noise-free sensors: the true heading
    # δ from the float32 history (7e-9 rad rounding) drives the offline run
    assert np.max(np.abs(heading - offline.psi)) < 1e-5
    assert abs(heading[-1]) > np.radians(10.0)  # it did turn
    # the article's presets and the Mariner keep the Nomoto model by default
    session.set_preset("mariner")
    assert session.settings.true_ship == "Nomoto model" and isinstance(session.live.sim, StepSimulator)


@pytest.mark.parametrize("name", ["zigzag10", "zigzag20"])
def test_a_zigzag_of_the_nomoto_kvlcc2_fits_its_manoeuvre_duration(name):
    """Its constants are in the n1 = −1 form (the nearly neutral pole: T1 16 182 s): the manoeuvre's
    duration must not follow that pole. Truth: the same zigzag run four times as long has its third
    execute at the same instant, inside the duration."""
    from workbench.experiments import manoeuvres
    from workbench.ship.fleet import vessel_named

    ship = vessel_named("kvlcc2")
    duration = manoeuvres.duration_for(name, ship.params)
    assert duration < 2000.0
    _, m = manoeuvres.run_manoeuvre(name, ship.params, ship.particulars, ship.gear)
    _, long = manoeuvres.run_manoeuvre(name, ship.params, ship.particulars, ship.gear, duration_s=4 * duration)
    assert m.time_to_third_execute_s < duration
    assert m.time_to_third_execute_s == pytest.approx(long.time_to_third_execute_s, abs=1e-9)
    assert m.second_overshoot_deg == pytest.approx(long.second_overshoot_deg, abs=1e-9)
