"""Session logic against a real viser server, without a browser.

A session is built on the server's shared ``gui`` and ``scene`` (what a
client's own APIs also are) and driven by calling ``tick()`` directly, so
the tests are deterministic. Truths: the core's own simulation of the same
closed loop (``simulation.run``), the closed-loop poles of ``model``, and
the nominal parameters of the presets.
"""

from __future__ import annotations

import threading
import re
import time
import types

import numpy as np
import pytest
import viser

from workbench.experiments import excitation
from workbench.simulation import run as simulation
from workbench.app.state import jobs
from workbench.app.state.settings import SOURCES
from workbench.app.controls.panel import slider_range
from workbench.app.session import Session
from workbench.app.state.settings import LIMITS
from workbench.app.state.text import plain_text
from workbench.data.logio import log_to_csv_bytes, read_log_csv
from workbench.ship.fleet import vessel_named
from workbench.ship.vessels import CARGO, PATROL

from support import FakeClient, finish_job, run_ticks


@pytest.mark.parametrize("gear_limits", [True, False])
def test_stream_equals_one_long_core_run(session, gear_limits):
    """Chunked live stepping reproduces the core's single run of the same loop (noise-free):
    with the preset's gear limits (the default) and, switched off, the exact linear path."""
    session.configure(gear_limits=gear_limits)
    run_ticks(session, 40)
    n = len(session.live.record)
    warp = session.controls.warp.value
    assert n == pytest.approx(40 * warp * session.tick_s / session.dt, abs=2)
    exc = excitation.from_name("multisine", PATROL, amplitude_deg=10.0,
                               period_s=session.controls.period.value, seed=0)
    limits = vessel_named("patrol").gear if gear_limits else None
    _, log = simulation.run(PATROL, exc, n * session.dt, dt=session.dt, limits=limits)
    np.testing.assert_allclose(session.live.record.column("heading"), log.heading[:n], atol=1e-9)
    np.testing.assert_allclose(session.live.record.column("t"), log.t[:n], atol=1e-9)
    assert np.all(np.isfinite(session.live.history.column("z4")))


def test_slider_changes_running_plant_immediately(session):
    run_ticks(session, 5)
    session.controls.vessel["K"].value = -0.2
    assert session.live.sim.params.K == pytest.approx(-0.2)
    assert session.params.K == pytest.approx(-0.2)
    before = len(session.live.record)
    run_ticks(session, 2)
    assert session.live.record.segment_start() == before  # a new segment starts at the change
    session.controls.heading_noise.value = 1.0
    run_ticks(session, 3)
    recent = session.live.history.tail(50)
    assert np.std(recent["psi_meas"] - recent["psi"]) == pytest.approx(np.deg2rad(1.0), rel=0.4)


def test_unstable_setting_runs_on_within_the_rudder_limits_with_a_warning(session):
    """Issue #8: an unstable gain is not refused; the loop runs on, bounded by the gear, and says why."""
    run_ticks(session, 5)
    session.controls.vessel["k_p"].value = 50.0
    assert session.live.sim.params.k_p == pytest.approx(50.0) and session.live.sim.unstable
    t_before = session.live.sim.t
    run_ticks(session, 60)
    assert session.live.sim.t > t_before  # not held
    assert session.controls.warning.visible and "Unstable closed loop" in session.controls.warning.content
    assert "rudder limits (±35°, ±10°/s)" in session.controls.warning.content  # the patrol boat's gear
    delta = session.live.history.column("delta")
    assert np.all(np.isfinite(session.live.history.column("psi")))
    assert np.max(np.abs(delta)) <= np.deg2rad(35.0) + 1e-9
    assert np.max(np.abs(np.diff(delta))) <= np.deg2rad(10.0) * session.dt * (1 + 1e-5)  # float32 history
    session.controls.vessel["k_p"].value = 1.0
    session.reset()
    run_ticks(session, 2)
    assert not session.controls.warning.visible and not session.live.sim.unstable


def test_identify_noise_free_recovers_truth_and_refuses_a_second_job(session):
    session.controls.warp.value = 200
    run_ticks(session, 40)  # 40 × 8 s = 320 s of patrol data
    assert session.start_identification()
    assert not session.start_identification()  # one job at a time
    finish_job(session)
    result = session.result
    assert result is not None, session.controls.identify_status.content
    for name in ("K", "T1", "T2", "T3"):
        assert getattr(result, name) == pytest.approx(getattr(PATROL, name), rel=1e-2)
    assert "| K (1/s) |" in session.page.validation.table.content  # the Validation tab
    assert {"r_ddot", "heading"} <= set(session.page.validation.charts)  # (the evidence charts beside them)
    x, target, pred = session.page.validation.charts["heading"].handle.data
    assert x[-1] == 0.0 and np.max(np.abs(pred - target)) < 0.05  # degrees
    assert session.result_payload["relative_error_percent"]["K"] == pytest.approx(0.0, abs=1.0)


def test_download_round_trip_and_bad_upload(session):
    run_ticks(session, 20)
    session._download_log(session.client)
    name, content = session.client.downloads[-1]
    assert name.endswith(".csv")
    log = read_log_csv(content)
    assert len(log) == len(session.live.record)
    np.testing.assert_allclose(log.heading, session.live.record.column("heading"), atol=1e-6)

    bad = b"time_s,heading_deg\n0,1\n0.02,2\n"
    session.controls.upload._impl.value = viser.UploadedFile("bad.csv", bad)
    session._on_upload()
    assert "bad.csv not loaded" in plain_text(session.controls.upload_status.content)
    assert "rudder" in session.controls.upload_status.content
    assert session.uploaded is None

    session.controls.upload._impl.value = viser.UploadedFile("good.csv", log_to_csv_bytes(log))
    session._on_upload()
    assert session.uploaded is not None and session.controls.source.value == SOURCES[2]


def test_stop_mid_identification_leaves_no_thread_behind(server):
    s = Session(FakeClient(server), "cargo", scenario=None)
    try:
        s.controls.warp.value = 200
        run_ticks(s, 60)
        s.start()
        assert s.start_identification()
        s.stop()  # the tab closes while the job runs
        deadline = time.monotonic() + 30
        while s.job.running and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not s.job.running and not s._thread.is_alive()
        alive = [t.name for t in threading.enumerate() if t.name.startswith("workbench-")]
        assert alive == []
    finally:
        s.stop()
        server.gui.reset()
        server.scene.reset()


def test_preset_switch_rescales_sliders_and_restarts_at_rest(session):
    run_ticks(session, 5)
    session.controls.preset.value = "cargo"
    assert session.params == CARGO
    assert session.controls.vessel["T1"].value == pytest.approx(45.0)
    assert session.controls.vessel["T1"].max >= 45.0 >= session.controls.vessel["T1"].min
    assert session.live.sim.t == 0.0
    assert "stable" in session.controls.poles.content


def test_ekf_toggle_adds_a_kalman_series_close_to_the_truth(session):
    run_ticks(session, 30)
    assert "ekf_psi" not in session.page.observer.charts["psi"].keys
    session.controls.ekf.value = True
    run_ticks(session, 2)
    chart = session.page.observer.charts["psi"]  # the Kalman overlay is in the Observer tab
    assert "ekf_psi" in chart.keys
    data = dict(zip(("x",) + chart.keys, chart.handle.data))
    ekf, psi = data["ekf_psi"], data["psi"]
    shown = np.isfinite(ekf)
    # The filter reruns a few times a second; samples after its last run are not drawn yet.
    first_gap = len(shown) if shown.all() else int(np.argmin(shown))
    assert shown[0] and not shown[first_gap:].any()  # NaN only at the end, never at index 0
    settled = np.arange(len(ekf)) > len(ekf) // 2
    assert np.max(np.abs(ekf - psi)[settled & shown]) < 0.05  # degrees, noise-free


def test_a_job_that_ends_while_a_tick_pushes_working_still_ends_on_done(session):
    """The old race: a tick read "job running", the job then wrote "Done", the tick wrote "Working…"."""
    session.controls.warp.value = 200
    run_ticks(session, 40)
    release, finished = threading.Event(), threading.Event()

    def slow_work(request):
        release.wait(10)
        finished.set()
        return {"error": "**Identification failed:** forced end"}

    session.job.start(jobs.request_for(session.live, session.settings, None), work=slow_work)
    real_push = session.page.push

    def push_after_the_job_ends(frame):  # the job ends between this tick's poll and its push
        release.set()
        finished.wait(10)
        while session.job.running:
            time.sleep(0.001)
        return real_push(frame)

    session.page.push = push_after_the_job_ends
    run_ticks(session, 1)
    assert "Working" in session.controls.identify_status.content  # the stale frame was pushed...
    session.page.push = real_push
    run_ticks(session, 1)
    assert session.controls.identify_status.content == "**Identification failed:** forced end"  # ...not kept
    run_ticks(session, 5)
    assert "Working" not in session.controls.identify_status.content
    assert not session.controls.identify.disabled and not session.controls.progress.visible


def test_the_working_line_changes_twice_a_second_not_on_every_tick(session):
    """Each new "Working" line is a markdown render in the browser, on the cores the job needs: over
    1.6 s of a job the line and the bar change at most at each half second (0, 0.5, 1, 1.5 s)."""
    run_ticks(session, 20)
    release = threading.Event()
    session.job.start(jobs.request_for(session.live, session.settings, None),
                      work=lambda request: release.wait(10) and {"error": "**Identification failed:** forced end"})
    shown, values = [], []
    try:
        end = time.monotonic() + 1.6
        while time.monotonic() < end:
            run_ticks(session, 1)
            for seen, now in ((shown, session.controls.identify_status.content), (values, session.controls.progress.value)):
                if not seen or seen[-1] != now:
                    seen.append(now)
            time.sleep(1 / 30)
    finally:
        release.set()
    assert 2 <= len(shown) <= 4 and len(values) == len(shown), shown
    assert [re.search(r"([\d.]+) s$", line).group(1) for line in shown] == ["0.0", "0.5", "1.0", "1.5"][:len(shown)]


def test_the_loop_reads_settings_not_handles(session):
    run_ticks(session, 2)
    session.controls.warp._impl.value = 1e6  # a handle changed behind the callbacks' back
    session.controls.scene_rate._impl.value = 0
    t0 = session.live.sim.t
    run_ticks(session, 5)  # would raise ZeroDivisionError or take 1e6 × tick seconds if it read handles
    assert session.live.sim.t - t0 == pytest.approx(5 * session.settings.warp * session.tick_s, abs=2 * session.dt)


def client_sends(handle, value) -> None:
    """What viser does with a client's update (no range check): set the value, call the callbacks."""
    handle._impl.value = value
    for callback in handle._impl.update_cb:
        callback(types.SimpleNamespace(client=None, client_id=0, target=handle))


def test_client_values_are_clamped_or_refused_and_written_back(session):
    client_sends(session.controls.scene_rate, 0)
    assert session.settings.scene_hz == 1.0 and session.controls.scene_rate.value == 1.0
    client_sends(session.controls.warp, 1e6)
    assert session.settings.warp == 200.0 and session.controls.warp.value == 200.0
    for hostile in (float("nan"), 1e6):  # the slider is log10(ω0): 10**1e6 overflows
        client_sends(session.controls.omega0, hostile)
        assert np.isfinite(session.controls.omega0.value)
    assert session.settings.omega0 == pytest.approx(LIMITS["omega0"][1])
    client_sends(session.controls.vessel["K"], float("inf"))
    assert np.isfinite(session.params.K) and session.controls.vessel["K"].value == session.params.K
    client_sends(session.controls.vessel["T1"], 1e9)  # clamped to the preset's slider range
    assert session.params.T1 == pytest.approx(slider_range("T1", PATROL.T1, PATROL.K)[1])
    assert 5 * PATROL.T1 <= session.params.T1 <= 5.5 * PATROL.T1  # five times the preset, rounded up
    run_ticks(session, 3)
    assert np.all(np.isfinite(session.live.history.column("psi")))


def test_upload_failures_are_one_escaped_line_and_forget_the_previous_file(session):
    good = log_to_csv_bytes(simulation.run(PATROL, excitation.from_name("multisine", PATROL), 20.0)[1])
    upload = session.controls.upload
    upload._impl.value = viser.UploadedFile("good.csv", good)
    session._on_upload()
    assert session.uploaded is not None
    # Any new attempt forgets the previous file at once, so Identify cannot silently use it.
    assert session._on_upload_start("next.csv", 1000)
    assert session.uploaded is None and "Receiving" in plain_text(session.controls.upload_status.content)
    for name, content in (
            ('<iframe srcdoc="<script>parent.x=1</script>">.csv', b'time_s,<iframe srcdoc="<script>x</script>">\n'),
            ("long.csv", b"time_s,heading_deg,rudder_deg\n0,1,\"" + b"9" * 200_000 + b"\n"),  # csv.Error
            ("binary.csv", bytes(range(256)) * 10)):
        upload._impl.value = viser.UploadedFile(name, content)
        session._on_upload()
        shown = session.controls.upload_status.content
        assert session.uploaded is None, name
        assert "not loaded" in plain_text(shown) and "\n" not in shown and "<" not in shown, shown
        assert len(plain_text(shown)) < 700
    upload._impl.value = viser.UploadedFile("cr.csv", good.replace(b"\n", b"\r"))  # old Mac line ends
    session._on_upload()
    assert session.uploaded is not None, session.controls.upload_status.content
    assert not session._on_upload_start("big.csv", 31 * 2**20)
    assert "over the 30 MB limit" in session.controls.upload_status.content


def test_release_frees_the_buffers_without_a_garbage_collection(server):
    import gc
    import weakref

    s = Session(FakeClient(server), "patrol")
    try:
        run_ticks(s, 20)
        buffers = [weakref.ref(s.live.record), weakref.ref(s.live.history), weakref.ref(s.live)]
        gc.disable()
        s.release()
        assert [ref() for ref in buffers] == [None, None, None]
    finally:
        gc.enable()
        s.stop()
        server.gui.reset()
        server.scene.reset()


def test_controller_environment_and_position_reach_the_simulator(session):
    from workbench.ship import autopilot
    from workbench.ship.model import format_poles
    from workbench.ship.vessels import PARTICULARS

    session.configure(controller="pd")
    expected = autopilot.suggested(PATROL, "pd")  # shown to three significant digits
    assert session.live.sim.autopilot.kind == "pd" and session.settings.k_d == pytest.approx(expected.k_d, rel=5e-3)
    shown = session.settings.autopilot()
    assert format_poles(autopilot.closed_loop_poles(PATROL, shown)) in session.controls.poles.content
    session.configure(disturbance_deg=5.0, wave_std_deg=0.5, k_i=1e9)  # k_i clamped to its range
    assert session.settings.k_i == 10.0 and session.live.sim.environment.offset_deg == 5.0
    run_ticks(session, 30)
    h = session.live.history
    np.testing.assert_allclose(h.column("delta_env"), np.deg2rad(5.0), rtol=1e-6)
    true = (PATROL.K * h.column("delta_env")) / (PATROL.T1 * PATROL.T2)  # + (r − H(r)) = 0 for the linear model
    np.testing.assert_allclose(h.column("disturbance"), true, rtol=1e-5)
    assert np.std(h.column("wave_psi")) > 0  # the compass sees the waves...
    np.testing.assert_allclose(h.column("psi_meas") - h.column("psi"), h.column("wave_psi"), atol=1e-6)
    travelled = np.hypot(h.column("north")[-1], h.column("east")[-1])
    assert travelled <= PARTICULARS["patrol"].speed_mps * session.live.sim.t * (1 + 1e-9)
    assert travelled > 0.9 * PARTICULARS["patrol"].speed_mps * session.live.sim.t  # a ship that sails


def test_unstable_without_gear_limits_stops_when_a_state_leaves_its_range_and_reset_recovers(session):
    session.configure(gear_limits=False, warp=200.0)
    session.controls.vessel["k_p"].value = 50.0
    for _ in range(100):
        run_ticks(session, 5)
        if session.live.sim.diverged:
            break
    assert session.live.sim.diverged, "an unstable loop without limits must grow out of its range"
    run_ticks(session, 1)
    warning = session.controls.warning.content
    # One sentence, the word said once, naming the state in its unit (degrees for the angles).
    assert warning.lower().count("stopped") == 1 and "Simulation stopped" in warning, warning
    assert re.search(r"the (heading ψ|yaw rate r|yaw acceleration r'|rudder angle δ) reached [-+]?[\d.]+°", warning)
    assert "rad" not in warning
    assert "**stopped**" in session.controls.status.content
    t_stopped, recorded = session.live.sim.t, len(session.live.record)
    run_ticks(session, 3)
    # Stopped: no more (frozen) samples, the clock stands still.
    assert session.live.sim.t == t_stopped and len(session.live.record) == recorded
    assert np.all(np.isfinite(session.live.history.column("psi")))  # nothing became NaN
    session.controls.vessel["k_p"].value = 1.0
    session.reset()
    run_ticks(session, 3)
    assert not session.live.sim.diverged and not session.controls.warning.visible
    assert len(session.live.record) > recorded and "stopped" not in session.controls.status.content
