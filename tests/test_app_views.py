"""The session's views and lessons without a browser (viser server's shared GUI, as test_app_session).

Truths: an ESO run from scratch on the recorded measurements (the re-run
must equal it over the whole window, not only new samples); the scenario
table; the preset's own values; the simulated truth for the EKF readout.
"""

from __future__ import annotations

import numpy as np
import pytest

from support import FakeClient, run_ticks
from workbench.ship.fleet import FLEET
from workbench.app.state.scenarios import SCENARIOS
from workbench.app.controls import lessons
from workbench.app.session import Session
from workbench.observers.eso import ExtendedStateObserver
from workbench.ship.vessels import PATROL


@pytest.fixture
def session(server, monkeypatch):
    from workbench.app.views import scene

    monkeypatch.setattr(scene, "reset_camera", lambda *a: None)  # the fake client has no camera
    s = Session(FakeClient(server), "patrol")
    yield s
    s.stop()
    server.gui.reset()
    server.scene.reset()


def test_a_new_omega0_reruns_the_whole_window_at_once(session):
    run_ticks(session, 40)
    h = session.live.history
    before = h.column("z3").copy()
    z0 = [h.column(k)[0] for k in ("z1", "z2", "z3", "z4")]
    session.controls.omega0.value = 0.5  # log10: ω0 = 3.16 rad/s
    assert session.settings.omega0 == pytest.approx(10 ** 0.5)
    reference = ExtendedStateObserver(10 ** 0.5, session.dt)
    reference.reset(z0=np.asarray(z0, dtype=float))
    z = reference.run(h.column("psi_meas").astype(float))
    assert np.allclose(h.column("z3"), z[:, 2], rtol=1e-4, atol=1e-6)  # float32 history
    assert np.mean(np.abs(h.column("z3")[: len(before) // 2] - before[: len(before) // 2])) > 0  # old samples too
    run_ticks(session, 2)
    assert "4/ω0 = 1.26 s" in session.page.observer.readout.content
    assert set(session.page.observer.rms) == {"psi", "r", "r_dot", "r_ddot"}


def test_scenario_sets_every_named_control_and_starts_afresh(session):
    run_ticks(session, 30)
    sc = SCENARIOS["10/10 zigzag"]
    session.apply_scenario(sc.name)
    s = session.settings
    assert session.vessel.key == sc.vessel and s.excitation == "zigzag" and s.amplitude_deg == sc.amplitude_deg
    assert s.heading_noise_deg == sc.heading_noise_deg and s.omega0 == pytest.approx(10 ** sc.log10_omega0)
    assert len(session.live.history) == 0  # no tail of the previous vessel
    run_ticks(session, 5)
    assert session.page.loop_view._shown.name == "cargo"


def test_reset_vessel_restores_the_preset_and_ekf_has_a_readout(session):
    session.controls.vessel["k_p"].value = 1.0
    assert session.params.k_p == pytest.approx(1.0)
    session.set_preset(session.vessel.key)  # what "Reset K … n3 to the preset" does
    assert session.params == PATROL and session.controls.vessel["T1"].value == PATROL.T1  # 2.0875, unrounded
    session.controls.ekf.value = True
    run_ticks(session, 40)
    assert set(session.page.observer.ekf_rms) == {"psi", "r", "r_dot"}
    assert "EKF:" in session.page.observer.readout.content


def test_step_measures_match_the_analytic_second_order_step():
    """Truth: y = 1 − e^(−ζωt)(cos ω_d t + ζ/√(1−ζ²) sin ω_d t): overshoot 100·e^(−ζπ/√(1−ζ²)) at
    t = π/ω_d, and the settling time found by root-finding on its own ±2 % band."""
    from scipy.optimize import brentq

    from workbench.app.views.teaching import step_measures

    zeta, wn = 0.4, 0.05
    wd = wn * np.sqrt(1 - zeta ** 2)

    def y(t):
        return 1 - np.exp(-zeta * wn * t) * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta ** 2) * np.sin(wd * t))

    t = np.linspace(0, 400, 40001)
    overshoot, t_peak, settle = step_measures(t, y(t))
    assert overshoot == pytest.approx(100 * np.exp(-zeta * np.pi / np.sqrt(1 - zeta ** 2)), rel=1e-4)
    assert t_peak == pytest.approx(np.pi / wd, abs=0.02)
    dense = np.abs(y(t) - 1) > 0.02
    last = t[np.flatnonzero(dense)[-1]]
    edge = brentq(lambda s: abs(y(s) - 1) - 0.02, last, last + 0.01)
    assert settle == pytest.approx(edge, abs=1e-3)
    # A first-order step never overshoots; one still outside the band at the end never settles.
    assert step_measures(t, 1 - np.exp(-t / 20))[0] == 0.0
    assert np.isnan(step_measures(t[:1000], y(t[:1000]))[2])


def test_heading_step_lesson_shows_overshoot_and_settling_time(session):
    """Truth: the same measures read independently off python-control's step of the closed loop."""
    import control

    from workbench.app.views.teaching import step_measures
    from workbench.experiments.responses import heading_system
    from workbench.ship.gear import gear_params

    session.apply_scenario("20° heading step")
    run_ticks(session, 2)
    text = session.page.loop_view.step_text.content
    assert "overshoot" in text and "settling time" in text, text
    loop = session.page.loop_view
    t = np.linspace(0, loop._duration, 4001)
    # the loop the simulator runs: the preset's gear (the SOLAS servo's lag in place of T_m)
    plant = gear_params(session.params, session.settings.limits())
    t, psi = control.step_response(heading_system(plant, session.settings.autopilot()), t)
    overshoot, _, settle = step_measures(t, np.squeeze(psi))
    assert f"{overshoot:.3g} %" in text and f"{settle:.3g} s" in text, (text, overshoot, settle)


def _cruise(view, track, steps: int, start: int = 1) -> None:
    """Sail ``view``'s ship north (Track.follow takes north, east), 20 m a step."""
    for step in range(start, start + steps):
        track.follow(np.array([step * 20.0]), np.array([0.0]), 1.0)
        view.update(0.0, 0.0, 0.0, track)


def test_the_ship_stays_where_the_camera_looks_however_far_it_sails(server):
    """Issue #16 defect 12 (the ship lost after long runs), now structural. Truth: geometry — the
    ship at the scene's origin, the world at −its earth position, after 300 updates and 6 km
    (40 ship lengths), and the user's camera (any orbit about the fixed target by the ship)
    neither moved nor re-aimed: the camera sends nothing while the ship sails."""
    from types import SimpleNamespace

    from workbench.app.state.track import Track
    from workbench.app.views.scene import CAMERA_TARGET_OFFSET, VesselScene

    L = 150.0
    target = (CAMERA_TARGET_OFFSET * L, 0.0, 0.0)  # the default view's target, as the server sets it
    user = (target[0] + 100.0, -200.0, 120.0)  # an orbit of the user's
    camera = SimpleNamespace(position=user, look_at=target, fov=np.deg2rad(75.0), image_width=810,
                             image_height=486)
    view = VesselScene(server.scene, FLEET["cargo"], camera)
    track = Track()
    _cruise(view, track, 300)
    np.testing.assert_allclose(view.position, (0.0, 6000.0))  # the earth frame, as the app reads it
    np.testing.assert_array_equal(view.vessel.position, (0.0, 0.0, 0.0))
    np.testing.assert_allclose(view.world.position, (0.0, -6000.0, 0.0))
    assert camera.position == user and camera.look_at == target


def test_a_report_from_before_the_first_reset_is_not_taken_for_the_orbit(server):
    """A new tab's browser may report viser's start-up camera (a short diagonal onto the origin)
    after the server reset its view: taken as the user's orbit, the camera rode 0.6 lengths from
    the ship's centre, at its superstructure. Truth: the default view's orbit, kept."""
    from types import SimpleNamespace

    from workbench.app.state.track import Track
    from workbench.app.views.scene import VesselScene, default_orbit

    L = 150.0
    camera = SimpleNamespace(position=(3.0, 3.0, 3.0), look_at=(0.0, 0.0, 0.0))
    view = VesselScene(server.scene, FLEET["cargo"], camera)
    _cruise(view, Track(), 9)
    np.testing.assert_allclose(np.asarray(camera.position) - np.asarray(camera.look_at), default_orbit(L), atol=1e-6)


def test_the_omega0_sweep_draws_its_curve_names_the_best_and_uses_it(session):
    """Truth: :func:`workbench.observers.tuning.sweep_omega0` run here on the same window."""
    from workbench.observers.tuning import STATES, sweep_omega0

    session.configure(heading_noise_deg=0.1)
    session.advance(int(70 / session.dt))  # more than the patrol boat's 60 s window
    with session.lock:
        n, _ = session.live.window_index(session.settings.window_s, 1)
        tail = {k: np.array(v) for k, v in session.live.history.tail(n).items()}  # the window swept
    lessons.on_sweep(session)
    run_ticks(session, 1)
    view = session.page.tuning
    assert view.chart is not None and view.chart.handle is not None
    truth = np.column_stack([np.asarray(tail[k], dtype=float) for k in STATES])
    expected = sweep_omega0(truth, np.asarray(tail["psi_meas"], dtype=float), session.dt, view.sweep.omegas)
    np.testing.assert_allclose(view.sweep.rms, expected.rms, rtol=1e-9)
    best, share = expected.best("r_dot")
    assert f"ψ'' **{best:.3g} rad/s** ({100 * share:.3g} %)" in view.text.content
    assert "lags" in view.text.content and "noise" in view.text.content
    assert not session.controls.use_best.disabled
    lessons.use_best(session)
    assert session.settings.omega0 == pytest.approx(best, rel=0.012)  # the slider's 0.01 step in log10


def test_root_locus_marks_the_current_and_the_critical_gain():
    """Truths: the closed-loop poles at the current k_p (ap.closed_loop_poles), and stability
    checked on both sides of the marked critical gain (stable at 0.99·k_crit, not at 1.01·k_crit)."""
    from workbench.app.views.locus import locus_caption, locus_svg, root_locus
    from workbench.ship import autopilot as ap
    from workbench.ship.vessels import CARGO

    for autopilot in (ap.P, ap.suggested(CARGO, "pd")):
        locus = root_locus(CARGO, autopilot)
        np.testing.assert_allclose(np.sort_complex(locus.now_poles),
                                   np.sort_complex(ap.closed_loop_poles(CARGO, autopilot)), rtol=1e-9)
        k = locus.k_crit
        assert ap.closed_loop_poles(CARGO.with_(k_p=0.99 * k), autopilot).real.max() < 0
        assert ap.closed_loop_poles(CARGO.with_(k_p=1.01 * k), autopilot).real.max() > 0
        assert abs(locus.crit_poles.real.max()) < 1e-3 * abs(locus.crit_poles).max()  # on the axis
        assert locus.gains[0] == 0.0 and locus.gains[-1] == pytest.approx(2 * k)
        svg = locus_svg(locus)
        assert svg.count('class="locus-current"') >= 2 and svg.count('class="locus-critical"') >= 2
        assert f"k_p = {k:.3g}" in locus_caption(CARGO, locus)


def test_the_untouched_view_is_fitted_to_a_new_size_until_the_user_orbits(server):
    """The camera reports a new size (the narrow layout's strip): the untouched default view backs
    off to fit it, once, not per update. Once the user has orbited, a new size leaves their view;
    Reset camera gives the fitted default view again. Truth: :func:`fitted_orbit` for the size."""
    from types import SimpleNamespace

    from workbench.app.state.track import Track
    from workbench.app.views.scene import CAMERA_TARGET_OFFSET, VesselScene, default_orbit, fitted_orbit

    L, fov = 150.0, np.deg2rad(75.0)
    target = np.array([CAMERA_TARGET_OFFSET * L, 0.0, 0.0])
    camera = SimpleNamespace(position=tuple(target + default_orbit(L)), look_at=tuple(target), fov=fov,
                             image_width=810, image_height=486)
    view = VesselScene(server.scene, FLEET["cargo"], camera)
    track = Track()
    _cruise(view, track, 3)

    def orbit():
        return np.asarray(camera.position) - np.asarray(camera.look_at)

    np.testing.assert_allclose(orbit(), default_orbit(L))  # a wide view: the default view fits
    camera.image_width, camera.image_height = 91, 375  # the browser reports the narrow strip
    _cruise(view, track, 1, start=4)
    narrow = fitted_orbit(L, fov, 91 / 375)
    assert np.linalg.norm(narrow) > 1.5 * np.linalg.norm(default_orbit(L))
    np.testing.assert_allclose(orbit(), narrow)
    np.testing.assert_allclose(camera.look_at, target)
    camera.position = (0.0, 0.0, 0.0)  # (a sentinel: a fit per update would overwrite it)
    _cruise(view, track, 5, start=5)
    assert camera.position == (0.0, 0.0, 0.0)
    user = tuple(target + [0.0, -300.0, 200.0])
    camera.position = user  # the user orbits, then the view is resized
    camera.image_width, camera.image_height = 810, 486
    _cruise(view, track, 2, start=10)
    assert camera.position == user
    view.reset_camera(SimpleNamespace(camera=camera))  # Reset camera: the default view for the size
    np.testing.assert_allclose(orbit(), default_orbit(L))
    camera.image_width, camera.image_height = 91, 375  # and it is fitted again
    _cruise(view, track, 1, start=12)
    np.testing.assert_allclose(orbit(), narrow)


def test_the_default_view_backs_off_to_fit_a_narrow_3d_view():
    """Truth: the pinhole relation — a length L at distance d spans L / (2 d tan(fov/2) aspect)
    of the view's width. In the narrow layout's strip (aspect 0.24) the ship spans 1.2 widths;
    in a wide view the default 1.33-length orbit is kept; never beyond 4 lengths."""
    from workbench.app.views.scene import MAX_VIEW_SHARE, default_orbit, fitted_orbit

    L, fov = 150.0, np.deg2rad(75.0)
    narrow = fitted_orbit(L, fov, 91 / 375)
    np.testing.assert_allclose(L / (2 * np.linalg.norm(narrow) * np.tan(fov / 2) * 91 / 375), MAX_VIEW_SHARE)
    direction = default_orbit(L) / np.linalg.norm(default_orbit(L))
    np.testing.assert_allclose(narrow / np.linalg.norm(narrow), direction)  # the same bearing and elevation
    np.testing.assert_allclose(fitted_orbit(L, fov, 486 / 810), default_orbit(L))
    assert np.linalg.norm(fitted_orbit(L, fov, 0.01)) == pytest.approx(4 * L)
    np.testing.assert_allclose(fitted_orbit(L, np.nan, 0.5), default_orbit(L))  # no report yet
