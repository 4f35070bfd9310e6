"""The page's true-ship choice (real viser server, no browser): with the 3-DOF hull chosen for the
mariner the recorded log, the plots and the 3D view's track come from the hull. Truth: the offline
run of :func:`workbench.simulation.hull.simulate` on the same gear and the same held rudder."""

from __future__ import annotations

import math

import numpy as np

from workbench.ship import mariner as m3
from workbench.ship.gear import gear_params
from workbench.simulation import hull
from workbench.simulation.hull_stream import HullSimulator
from workbench.simulation.streaming import StepSimulator

SECONDS = 300.0


def _hard_over(session, true_ship):
    session.set_preset("mariner")
    session.configure(true_ship=true_ship, excitation="rudder-steps", amplitude_deg=35.0, period_s=5000.0)
    n = int(round(SECONDS / session.dt))
    session.advance(n)
    return n


def _track_speed(session, n=500):
    h = session.live.history
    north, east = h.column("north")[-n:], h.column("east")[-n:]
    return float(np.mean(np.hypot(np.diff(north), np.diff(east)))) / session.dt


def test_the_hull_chosen_for_the_mariner_is_what_the_page_records(session):
    n = _hard_over(session, "3-DOF hull")
    live = session.live
    assert isinstance(live.sim, HullSimulator)
    drawn = float(live.history.column("delta_cmd")[0])  # the held ±35° the steps drew (float32)
    assert abs(abs(drawn) - math.radians(35.0)) < 1e-6
    command = math.copysign(math.radians(35.0), drawn)
    limits = session.settings.limits()
    offline = hull.simulate(SECONDS, session.dt, rudder_deg=math.degrees(command), limits=limits,
                            lag_s=gear_params(live.params, limits).T_m)
    heading = live.record.column("heading")[-n:]  # noise-free sensors: the true heading
    assert np.max(np.abs(heading - offline.psi)) < 1e-9
    assert np.max(np.abs(live.history.column("psi")[-n:] - offline.psi)) < 1e-6  # the plots (float32)
    # the 3D view: the ship's position is the hull's own, from u, v and ψ
    east, north = live.track.position
    assert math.hypot(north - offline.north[-1], east - offline.east[-1]) < 1.0  # one sample of travel: 0.15 m
    # and the hull slows in the turn, where the Nomoto ship sails on at its 15 kn
    assert live.sim.speed < 0.8 * m3.SPEED_MPS
    assert _track_speed(session) < 0.8 * m3.SPEED_MPS


def test_the_nomoto_model_stays_the_default_and_sails_at_constant_speed(session):
    assert session.settings.true_ship == "Nomoto model"
    _hard_over(session, "Nomoto model")
    assert isinstance(session.live.sim, StepSimulator)
    assert abs(_track_speed(session) - m3.SPEED_MPS) < 1e-3 * m3.SPEED_MPS


def test_other_presets_stay_nomoto_and_hide_the_choice(session):
    session.configure(true_ship="3-DOF hull")
    assert isinstance(session.live.sim, StepSimulator)  # the patrol boat has no 3-DOF hull
    assert session.controls.true_ship.visible is False
    session.set_preset("mariner")
    assert isinstance(session.live.sim, HullSimulator) and session.controls.true_ship.visible is True
    session.advance(500)
    assert session.live.sim.t > 0 and session.live.sim.diverged is None
    session.set_preset("cargo")
    assert isinstance(session.live.sim, StepSimulator) and session.controls.true_ship.visible is False


def test_a_mariner_tab_ticks_with_the_hull_and_sails_on_at_a_new_speed(server):
    from support import FakeClient, run_ticks
    from workbench.app.session import Session

    s = Session(FakeClient(server), "mariner", scenario=None)
    try:
        s.configure(true_ship="3-DOF hull", excitation="rudder-steps", amplitude_deg=35.0, period_s=5000.0)
        run_ticks(s, 20)  # the frames (status, poles, gear, 3D view) read the hull's stream
        assert isinstance(s.live.sim, HullSimulator) and s.live.sim.t > 0 and s.live.sim.diverged is None
        assert s.live.record.segments[-1].label.endswith("true ship: the 3-DOF hull")
        before = s.live.sim.speed
        s.configure(speed_kn=10.0)  # a new approach speed: the hull's velocity carries on
        assert s.live.sim.speed == before and s.live.sim.u0 == 10.0 * 1852.0 / 3600.0
        s.advance(200)
        assert s.live.sim.diverged is None
    finally:
        s.stop()
        server.gui.reset()
        server.scene.reset()


def test_identify_on_the_hull_claims_no_nomoto_truth(session):
    """The hull has no K, T1, T2, T3: Identify's request carries no nominal ship to tick against,
    and the coverage check says why it cannot run; on the Nomoto mariner the preset is the truth."""
    import pytest

    from workbench.app.state import evidence, jobs
    from workbench.errors import WorkbenchError

    _hard_over(session, "3-DOF hull")
    request = jobs.request_for(session.live, session.settings, None)
    assert request.nominal is None
    with pytest.raises(WorkbenchError, match="3-DOF hull"):
        evidence.coverage_plan(request, session.settings, session.live.excitation)
    _hard_over(session, "Nomoto model")
    assert jobs.request_for(session.live, session.settings, None).nominal == session.live.params
