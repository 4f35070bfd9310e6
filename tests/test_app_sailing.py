"""The ship that sails and the ESO's disturbance state, in a session on a real viser server.

Truths: the simulation's own position (``north``/``east`` of the history,
from :mod:`workbench.ship.kinematics`) and path length U·t; for the disturbance,
the ESO's step response (all four poles at −ω0: ẑ4 is ψ''' through
ω0⁴/(s + ω0)⁴, so a step reaches half its size after the median of an
Erlang(4, ω0) delay, 3.672/ω0 s, as tests/test_environment.py checks on the
core, and a continuous-time run of the same observer by scipy); for the recording, the sensor model's own fields.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from support import FakeClient, run_ticks
from workbench.app.state.frames import scene_hold_ticks
from workbench.app.state import jobs
from workbench.app.state.settings import SOURCES
from workbench.app.views.observer import disturbance_estimate
from workbench.app.session import Session
from workbench.identification.heading.prepare import prepare



@pytest.fixture
def session(server, monkeypatch):
    from workbench.app.views import scene

    monkeypatch.setattr(scene, "reset_camera", lambda *a: None)  # the fake client has no camera
    s = Session(FakeClient(server), "cargo", scenario=None)
    yield s
    s.stop()
    server.gui.reset()
    server.scene.reset()


def _settle_scene(s: Session) -> None:
    """Pause, then tick until a scene update has drawn the newest sample (after the pause a
    control change imposes on the 3D view)."""
    s.running = False
    run_ticks(s, scene_hold_ticks(s.push_hz) + int(round(s.push_hz / s.settings.scene_hz)) + 1)


def test_the_vessel_sails_at_the_simulated_position_with_its_track(session):
    session.configure(warp=100.0, excitation="multisine", amplitude_deg=30.0)
    run_ticks(session, 150)
    _settle_scene(session)
    h = session.live.history
    north, east = h.column("north").astype(float), h.column("east").astype(float)
    t = h.column("t") - h.column("t")[0]
    scene = session.page.scene
    # The world moves, not the ship: the ship at the origin, the earth-fixed world at −its position
    # (so the ship sits at the simulated position on the water), the app's position in the earth frame.
    np.testing.assert_array_equal(scene.vessel.position, (0.0, 0.0, 0.0))
    np.testing.assert_allclose(scene.world.position, (-east[-1], -north[-1], 0.0), atol=1e-6)
    np.testing.assert_allclose(scene.position, (east[-1], north[-1]), atol=1e-6)
    # the compass and the set-point course sit about the ship, at the origin, and never turn with it
    np.testing.assert_array_equal(scene.compass.position, (0.0, 0.0, 0.0))
    np.testing.assert_allclose(scene.compass.wxyz, (1.0, 0.0, 0.0, 0.0), atol=0.0)
    np.testing.assert_allclose(scene.setpoint.position, (0.0, 0.0, 0.0), atol=0.0)
    travelled = np.hypot(east[-1] - east[0], north[-1] - north[0])
    speed = session.vessel.particulars.speed_mps
    # A multisine weaves about a mean course: the displacement is at most the path U·t, and most of it.
    assert 0.7 * speed * t[-1] < travelled <= speed * t[-1] * (1 + 1e-6)
    trail = scene.trail.points  # segments (n, 2, 3), float32, in the earth frame (inside /world)
    head = scene.trail_head.points  # one segment from the trail's end to the ship
    np.testing.assert_allclose(head[0, 0], trail[-1, 1], atol=1e-3)
    np.testing.assert_allclose(head[0, 1, :2], (east[-1], north[-1]), rtol=1e-6, atol=1e-2)
    # Every trail point lies on the simulated path (within float32 and one step of travel).
    path = np.column_stack([east, north])
    gaps = np.min(np.linalg.norm(trail[:, 0, None, :2] - path[None, ::5], axis=2), axis=1)
    assert np.max(gaps) < 5 * speed * session.dt
    # The water grid (inside /world) stays under the ship, within half a jump on each axis, placed
    # on whole cells.
    from workbench.app.views.scene import WATER_JUMP_CELLS

    water = np.asarray(scene.water.position[:2])
    assert np.max(np.abs(water - (east[-1], north[-1]))) <= WATER_JUMP_CELLS * scene.grid_section / 2 + 1e-9
    np.testing.assert_allclose(water / scene.grid_section, np.round(water / scene.grid_section), atol=1e-9)


def test_reset_brings_the_ship_back_to_the_origin(session):
    session.configure(warp=100.0)
    run_ticks(session, 60)
    session.reset()
    run_ticks(session, 3)
    _settle_scene(session)
    speed = session.vessel.particulars.speed_mps
    scene = session.page.scene
    assert np.hypot(*scene.position) <= speed * (len(session.live.history) + 1) * session.dt
    np.testing.assert_allclose(scene.world.position[:2], -scene.position, atol=1e-9)


def test_the_eso_disturbance_estimate_follows_a_step_disturbance(session):
    omega0 = 2.0
    session.configure(warp=20.0, heading_noise_deg=0.0, rudder_noise_deg=0.0, outliers_percent=0.0,
                      excitation="steps", amplitude_deg=10.0, period_s=400.0)
    session.controls.omega0.value = float(np.log10(omega0))
    assert session.settings.omega0 == pytest.approx(omega0)
    run_ticks(session, 150)  # 60 s of simulated time
    t_step = session.live.history.last("t") + session.dt
    session.configure(disturbance_deg=5.0)
    run_ticks(session, 100)  # 40 s more
    h = {k: session.live.history.column(k).astype(float) for k in
         ("t", "psi_meas", "disturbance", "z1", "z2", "z3", "z4", "delta_hat", "delta_dot_hat")}
    estimate = disturbance_estimate(session.params, h)
    truth = h["disturbance"]
    after = h["t"] >= t_step
    size = truth[-1]
    assert size > 0 and np.allclose(truth[after], size, rtol=0.05)
    # Independent truth: the continuous-time ESO (ż = A·z + L·(ψ − z1), poles at −ω0) run by
    # scipy on the same measurements, read through the same linear rudder model.
    gains = np.array([4 * omega0, 6 * omega0 ** 2, 4 * omega0 ** 3, omega0 ** 4])
    A = np.diag(np.ones(3), 1) - np.outer(gains, [1, 0, 0, 0])
    eso = signal.StateSpace(A, gains[:, None], np.eye(4), np.zeros((4, 1)))
    t0 = h["t"] - h["t"][0]
    z0 = [h[k][0] for k in ("z1", "z2", "z3", "z4")]
    z = signal.lsim(eso, h["psi_meas"], t0, X0=z0)[1]
    predicted = disturbance_estimate(session.params, dict(h, z2=z[:, 1], z3=z[:, 2], z4=z[:, 3]))
    assert np.max(np.abs(estimate[after] - predicted[after])) < 0.03 * size
    # The lag: half the step after about 1.5 s (ẑ4 alone: the Erlang(4, ω0) median 3.672/ω0 = 1.84 s;
    # ẑ3's own lag, read through θ1, brings the estimate forward).
    half = h["t"][np.argmax(after & (estimate > 0.5 * size))] - t_step
    half_predicted = h["t"][np.argmax(after & (predicted > 0.5 * size))] - t_step
    assert half == pytest.approx(half_predicted, abs=2 * session.dt)
    assert 0.5 * 3.672 / omega0 < half < 3.672 / omega0
    settled = after & (h["t"] > t_step + 10 * 4 / omega0)
    assert np.max(np.abs(estimate[settled] - size)) < 0.03 * size
    run_ticks(session, 2)
    view = session.page.observer
    assert view.disturbance_rms is not None and "disturbance" in view.readout.content


def test_the_recording_carries_the_sensor_fields_and_passes_its_own_gear_check(session):
    session.configure(warp=200.0, heading_noise_deg=0.5, rudder_noise_deg=0.1, excitation="multisine",
                      amplitude_deg=30.0, source=SOURCES[0], method="output-error")
    run_ticks(session, 250)  # 2000 s
    with session.lock:
        request = jobs.request_for(session.live, session.settings, None)
    sensor = request.log.meta["sensor"]
    assert sensor["heading_sigma_deg"] == 0.5 and sensor["rudder_sigma_deg"] == 0.1
    data = prepare(request.log, request.options)
    assert data.input_label.startswith("rudder_cmd through gear"), data.warnings
    assert not any("steering-gear" in w for w in data.warnings)


def test_a_reset_draws_the_new_track_at_once(session):
    """The whole trail is resent at most once a second, but a reset's new track is drawn at
    once: no old trail, and no head segment from the old trail's end across the sea."""
    session.configure(warp=100.0, excitation="multisine", amplitude_deg=30.0)
    run_ticks(session, 60)
    _settle_scene(session)
    session.reset()
    session.running = True
    run_ticks(session, 4)
    _settle_scene(session)
    scene = session.page.scene
    trail, head = scene.trail.points, scene.trail_head.points
    np.testing.assert_allclose(trail[0, 0, :2], (0.0, 0.0), atol=1e-6)  # the new track starts at rest, at 0
    # 4 ticks of 100×: ~27 s of ship time, one trail point per 2 s (the old track had ~200)
    assert len(trail) < 20
    np.testing.assert_allclose(head[0, 0], trail[-1, 1], atol=1e-3)
    h = session.live.history
    np.testing.assert_allclose(head[0, 1, :2], (h.last("east"), h.last("north")), atol=1e-2)


def test_the_3d_view_waits_while_a_control_moves_and_the_charts_do_not(session):
    """A control change holds the scene for scene_hold_ticks (each scene batch makes a software
    renderer draw continuously for a while, which delays the charts that show the change)."""
    session.configure(warp=100.0)
    run_ticks(session, 20)
    scene, chart = session.page.scene, session.page.plots.charts["heading"]
    session.configure(heading_noise_deg=0.3)  # a control change
    held = np.array(scene.world.position)
    data = chart.handle.data
    run_ticks(session, scene_hold_ticks(session.push_hz) - 1)
    np.testing.assert_array_equal(scene.world.position, held)  # the ship (the world under it) waits ...
    assert chart.handle.data is not data  # ... the charts move
    session.running = False  # (pausing is no control change: the hold is not renewed)
    run_ticks(session, int(round(session.push_hz / session.settings.scene_hz)) + 2)
    h = session.live.history
    np.testing.assert_allclose(scene.world.position[:2], (-h.last("east"), -h.last("north")), atol=1e-6)


def test_a_paused_tab_pushes_only_what_changed(session):
    run_ticks(session, 10)
    session.pause()  # (a control change: every view is drawn once more)
    run_ticks(session, 20)
    chart, scene = session.page.plots.charts["heading"], session.page.scene
    data, pose = chart.handle.data, np.array(scene.world.position)
    run_ticks(session, 30)
    assert chart.handle.data is data  # nothing new to plot: nothing pushed
    session.configure(heading_noise_deg=0.4)  # a control change draws the charts again
    run_ticks(session, 1)
    assert chart.handle.data is not data
    np.testing.assert_array_equal(scene.world.position, pose)


def test_a_new_preset_is_drawn_at_once_despite_the_wait(session):
    """The wait after a control change holds poses, not a new preset's ship."""
    run_ticks(session, 5)
    session.set_preset("patrol")
    run_ticks(session, int(round(session.push_hz / session.settings.scene_hz)) + 1)
    assert session.page.vessel_shown.key == "patrol" and session.page.scene.look.length_m == 30.0
