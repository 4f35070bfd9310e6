"""The page's speed setting (real viser server, no browser): the simulated hull is the preset taken
to U through K′, T′ and the ship's track runs at U. Truths: ``ship.speed.at_speed`` (the scaling
laws, tested against the steady turn in tests/test_speed.py), K·L/U and T·U/L of the preset, and the
distance the track covers per sample."""

from __future__ import annotations

import numpy as np
import pytest

from support import run_ticks
from workbench.ship.gear import gear_params
from workbench.ship.speed import at_speed
from workbench.ship.vessels import CARGO, PATROL, PARTICULARS
from workbench.app.state.speed import KNOT_MPS, sailing


def _track_speed(session, n):
    """Mean speed over ground of the last ``n`` samples, m/s (chords of arcs: |r|·Δt ≪ 1 here)."""
    h = session.live.history
    north, east = h.column("north")[-n:], h.column("east")[-n:]
    return float(np.mean(np.hypot(np.diff(north), np.diff(east)))) / session.dt


@pytest.mark.parametrize("knots", [6.0, 22.5])
def test_at_speed_u_the_plant_is_the_rescaled_preset_and_the_track_runs_at_u(session, knots):
    session.set_preset("cargo")
    session.configure(excitation="sinusoid")
    session.advance(500)
    before = session.live.sim.position
    session.configure(speed_kn=knots)
    u = knots * KNOT_MPS
    truth = at_speed(CARGO, u).params
    assert session.live.params == truth and session.live.sim.params == truth
    assert session.live.sim.plant == gear_params(truth, session.settings.limits())
    part = PARTICULARS["cargo"]
    # K′ = K·L/U and T′ = T·U/L are the preset's; K and T themselves are not
    assert truth.K * part.length_m / u == pytest.approx(CARGO.K * part.length_m / part.speed_mps, rel=1e-12)
    assert truth.T_first_order * u / part.length_m == pytest.approx(
        CARGO.T_first_order * part.speed_mps / part.length_m, rel=1e-12)
    assert truth.K != pytest.approx(CARGO.K, rel=0.05)
    session.advance(3000)
    assert _track_speed(session, 3000) == pytest.approx(u, rel=1e-6)
    # the track continues from where the ship was: one sample's run from the position before the change
    h = session.live.history
    i = int(np.searchsorted(h.column("t"), h.column("t")[-1] - 3000 * session.dt, side="left"))
    first = (h.column("north")[i], h.column("east")[i])
    assert np.hypot(first[0] - before[0], first[1] - before[1]) == pytest.approx(u * session.dt, rel=1e-3)


def test_the_loop_tab_and_the_readout_follow_the_speed(session):
    session.set_preset("cargo")
    session.configure(speed_kn=10.0, gear_law="SOLAS servo")
    run_ticks(session, 1)
    truth = at_speed(CARGO, 10.0 * KNOT_MPS).params
    assert session.page.loop_view._shown == gear_params(truth, session.settings.limits())
    text = session.controls.speed_text.content
    k_prime = CARGO.K * 150.0 / PARTICULARS["cargo"].speed_mps
    assert f"K′ = K·L/U = **{k_prime:.3g}**" in text and f"K = K′·U/L = **{truth.K:.4g}** 1/s" in text
    assert f"T = T′·L/U = **{truth.T_first_order:.4g}** s" in text and "L = 150 m" in text
    # the poles' line gives K′ and T′ at the speed sailed: the preset's
    assert f"K' = K·L/U = **{k_prime:.3g}**" in session.controls.poles.content
    # a slider change keeps the speed: the new hull is rescaled too
    session.controls.vessel["T1"].value = 60.0
    assert session.live.params == sailing(session.params, session.vessel, 10.0)
    assert session.live.params.T1 == pytest.approx(60.0 * PARTICULARS["cargo"].speed_mps / (10.0 * KNOT_MPS))


def test_a_preset_switch_sails_at_the_new_presets_service_speed(session):
    session.set_preset("cargo")
    session.configure(speed_kn=8.0)
    session.set_preset("patrol")
    assert session.settings.speed_kn == session.controls.speed_kn.value == pytest.approx(25.0)
    assert session.live.params == PATROL and session.live.sim.speed == PARTICULARS["patrol"].speed_mps
    session.configure(speed_kn="fast")  # not a number: the speed is kept
    assert session.live.params == PATROL
    session.configure(speed_kn=400.0)  # clamped to the slider's range
    assert session.settings.speed_kn == 40.0 and session.live.sim.speed == pytest.approx(40.0 * KNOT_MPS)


def test_a_zigzag_at_another_speed_is_measured_against_that_speeds_criteria(session):
    """Truth: the same manoeuvre run offline on ``at_speed(CARGO, U)`` with the particulars at U
    (MSC.137(76)'s 10/10 first-overshoot limit 5° + ½·L/U between L/U of 10 and 30 s)."""
    from workbench.app.state.manoeuvre import live_measures
    from workbench.experiments import manoeuvres
    from workbench.ship.vessels import Particulars

    session.apply_scenario("10/10 zigzag")
    session.configure(speed_kn=10.0)
    u = 10.0 * KNOT_MPS
    scaled = at_speed(CARGO, u).params
    duration = manoeuvres.duration_for("zigzag10", scaled)
    session.advance(int(duration / session.dt) + 2)
    with session.lock:
        report = live_measures(session)
    assert report.done
    part = PARTICULARS["cargo"]
    at_u = Particulars(part.length_m, u, part.rudder_limit, part.rudder_rate_limit)
    _, offline = manoeuvres.run_manoeuvre("zigzag10", scaled, at_u, session.settings.limits(), dt=session.dt,
                                          duration_s=duration)
    live = report.measures
    assert live.first_overshoot_deg == pytest.approx(offline.first_overshoot_deg, abs=0.05)
    assert live.distance_to_second_execute_m == pytest.approx(offline.distance_to_second_execute_m, rel=2e-3)
    assert live.criteria[0].limit == pytest.approx(5.0 + 0.5 * part.length_m / u, rel=1e-12)
