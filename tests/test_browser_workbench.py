"""End-to-end: the workbench in headless Chromium against a real server on an ephemeral port.

What the browser shows is read through viser's test hooks: the rendered
quaternion of ``/vessel`` (``__viserMutable.nodeRefFromName``) and the data a
uPlot chart holds (``__viserTestpoints.uplots``). Truths: the session's own
simulated state, the compass convention (yaw = π/2 − ψ), the cargo preset's
parameters, and the CLI's ``identify`` on the downloaded file.
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from workbench.bench.browser import (chart_data, node_wxyz, open_tab, results_rows, type_value, upload_input,
                                     uuid_of, wait_for)
from workbench.data.logio import read_log_csv
from workbench.ship.vessels import CARGO

pytestmark = pytest.mark.browser


@pytest.fixture(scope="module")
def workbench_server(tmp_path_factory):
    """As conftest's, but tabs start noise-free (``scenario=None``): these tests compare with exact truths."""
    from workbench.app import serve
    from workbench.app.server import shutdown

    server = serve(host="127.0.0.1", port=0, vessel="cargo", block=False, scenario=None,
                   recordings=tmp_path_factory.mktemp("recordings"))
    yield server
    shutdown(server)


def _yaw(wxyz) -> float:
    w, x, y, z = wxyz
    return 2 * np.arctan2(z, w)


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def test_page_loads_and_vessel_follows_simulated_heading(workbench_page):
    page, session, server = workbench_page
    assert server.get_port() != 8080 and len(server.get_clients()) >= 1
    wait_for(lambda: abs(session.live.history.last("psi")) > np.deg2rad(0.5), 20)
    page.get_by_role("button", name="Pause").click()
    wait_for(lambda: not session.running, 10)
    psi, delta = session.live.history.last("psi"), session.live.history.last("delta")
    expected_yaw = np.pi / 2 - psi  # compass heading, clockwise from north; bow along +x

    def rendered_matches():
        wxyz = node_wxyz(page, "/vessel")
        return wxyz is not None and abs(_wrap(_yaw(wxyz) - expected_yaw)) < 1e-4

    wait_for(rendered_matches, 10)
    assert abs(_wrap(_yaw(node_wxyz(page, "/vessel/rudder")) - delta)) < 1e-4
    page.get_by_role("button", name="Run", exact=True).click()
    wait_for(lambda: abs(session.live.history.last("psi") - psi) > np.deg2rad(0.05), 20)
    wait_for(lambda: abs(_wrap(_yaw(node_wxyz(page, "/vessel")) - expected_yaw)) > 1e-4, 10)


def test_moving_a_slider_changes_the_simulation(workbench_page):
    page, session, _ = workbench_page
    open_tab(page, "Sensors")
    handle = session.controls.heading_noise
    thumb = page.locator(f"[id='{uuid_of(handle)}'] [role=slider]")
    thumb.focus()
    for _ in range(20):  # 20 steps of 0.01°
        thumb.press("ArrowRight")
    wait_for(lambda: handle.value == pytest.approx(0.2), 15)
    uuid = session.page.plots.charts["heading"].uuid

    def plotted_noise():
        data = chart_data(page, uuid)
        true, measured = np.array(data[1][-30:]), np.array(data[2][-30:])
        return np.std(measured - true) > 0.05  # degrees, as plotted

    wait_for(plotted_noise, 15)


def test_unstable_setting_shows_warning_and_runs_on_within_the_rudder_limits(workbench_page):
    page, session, _ = workbench_page
    open_tab(page, "Vessel")
    type_value(page, session.controls.vessel["k_p"], 9)
    page.get_by_text("Unstable closed loop").first.wait_for(timeout=15000)
    t_unstable = session.live.sim.t
    wait_for(lambda: session.live.sim.t > t_unstable + 10.0, 15)  # it runs on
    assert np.all(np.isfinite(session.live.history.column("psi")))
    assert np.max(np.abs(session.live.history.column("delta"))) <= np.deg2rad(35.0) + 1e-6
    type_value(page, session.controls.vessel["k_p"], 0.12)
    open_tab(page, "Run")
    page.get_by_role("button", name="Reset simulation").click()
    try:
        wait_for(lambda: not session.live.sim.unstable and not session.controls.warning.visible, 15)
    except TimeoutError:
        raise AssertionError((session.live.sim.unstable, session.controls.warning.content, session.params.k_p,
                              session.controls.vessel["k_p"].value, session.held))


def test_uploaded_markup_is_shown_as_text_never_run(workbench_page):
    page, session, _ = workbench_page
    open_tab(page, "Identify")
    cell = '<iframe srcdoc="<script>parent.__pwned = 1</script>"></iframe><img src=x onerror="window.__pwned=2">'
    upload_input(page, session.controls.upload).set_input_files(files=[{
        "name": "<b>x</b>.csv", "mimeType": "text/csv", "buffer": f"time_s,{cell}\n0,1\n".encode()}])
    page.get_by_text("<b>x</b>.csv not loaded").first.wait_for(timeout=15000)  # the markup, as text
    # ... and in the red toast, which comes after the panel's line: both have been rendered.
    wait_for(lambda: page.get_by_text("<b>x</b>.csv not loaded").count() >= 2, 15)
    assert page.evaluate("window.__pwned === undefined")
    assert page.locator("iframe").count() == 0 and page.locator("img[src=x]").count() == 0


def test_bad_csv_upload_shows_a_message(workbench_page):
    page, session, _ = workbench_page
    open_tab(page, "Identify")
    upload_input(page, session.controls.upload).set_input_files(
        files=[{"name": "broken.csv", "mimeType": "text/csv", "buffer": b"time_s,heading_deg\n0,1\n0.02,2\n"}])
    page.get_by_text("broken.csv not loaded").first.wait_for(timeout=15000)
    # ... said twice: in the panel and in a red toast beside the browser's "uploaded" (transfer) one.
    wait_for(lambda: page.get_by_text("broken.csv not loaded").count() >= 2, 15)
    assert "rudder" in session.controls.upload_status.content


def test_identify_overlay_table_and_download_through_cli(workbench_page, tmp_path):
    page, session, _ = workbench_page
    type_value(page, session.controls.warp, 200)
    samples = int(600 / session.dt)  # ten minutes of noise-free data at 50 Hz
    wait_for(lambda: len(session.live.record) - session.live.record.segment_start() >= samples, 60)
    # Pause first, as a user saving a run would: at 200× the recording (and the file) grows by
    # 10 000 samples a second, and the simulation and its streaming compete with the fit, the page
    # and the download. Paused here, the page identifies the very recording that is downloaded.
    page.get_by_role("button", name="Pause").click()
    wait_for(lambda: not session.running, 10)
    open_tab(page, "Identify")
    # The second-order fit at full rate, which also draws the jerk comparison
    # (the default auto decimates a log this long and leaves that comparison out).
    session.configure(method="output-error")
    page.get_by_role("button", name="Identify", exact=True).click()
    open_tab(page, "Validation")  # the result is in the chart panel
    rows = results_rows(page, 30.0)
    for label, name in (("K (1/s)", "K"), ("T1 (s)", "T1"), ("T2 (s)", "T2"), ("T3 (s)", "T3")):
        identified = float(rows[label][2])
        assert identified == pytest.approx(getattr(CARGO, name), rel=1e-2), rows[label]

    for name in ("r_ddot", "heading"):
        chart = session.page.validation.charts[name]
        wait_for(lambda: chart_data(page, chart.uuid) is not None, 15)
        x, target, predicted = (np.array(a) for a in chart_data(page, chart.uuid))
        assert len(x) > 100 and x[-1] == 0.0
        scale = np.max(np.abs(target))
        assert np.max(np.abs(predicted - target)) < 0.05 * scale

    open_tab(page, "Identify")
    with page.expect_download(timeout=60000) as info:
        page.get_by_role("button", name="Download log CSV").click()
    path = tmp_path / "downloaded.csv"
    info.value.save_as(path)
    out = subprocess.run([sys.executable, "-m", "workbench", "identify", str(path), "--json"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout)
    for name in ("K", "T1", "T2", "T3"):
        assert result[name] == pytest.approx(getattr(CARGO, name), rel=1e-2)


def test_tabs_are_independent_and_closing_one_mid_identification_is_harmless(chromium_context,
                                                                          workbench_server):
    from workbench.bench.browser import open_workbench

    page_a, session_a = open_workbench(chromium_context, workbench_server)
    page_b, session_b = open_workbench(chromium_context, workbench_server)
    assert session_a is not session_b
    # A slider in tab A changes A's plant only.
    open_tab(page_a, "Vessel")
    type_value(page_a, session_a.controls.vessel["K"], 0.2)
    wait_for(lambda: session_a.params.K == pytest.approx(0.2), 15)
    assert session_b.params.K == pytest.approx(CARGO.K)

    # Tab A starts an identification and closes while it runs.
    open_tab(page_a, "Run")
    type_value(page_a, session_a.controls.warp, 200)
    wait_for(lambda: len(session_a.live.record) - session_a.live.record.segment_start() > 20_000, 60)
    # Held at what it has (from the server: this check is not about the Pause button): at 200× each
    # second of clicks would add 10 000 samples for the job and the save to wait on.
    session_a.pause()
    open_tab(page_a, "Identify")
    page_a.get_by_role("button", name="Identify", exact=True).click()
    wait_for(lambda: session_a.job.running, 10)
    page_a.close()
    wait_for(lambda: session_a not in workbench_server.workbench_sessions.values(), 20)
    wait_for(lambda: not session_a.job.running, 60)  # the job ends; nothing waits on the closed tab
    # ... and what tab A recorded is on disk, readable as a log (the save follows the tab's removal,
    # and a short job can end before it).
    wait_for(lambda: session_a.saved is not None, 30)
    saved = list(workbench_server.workbench_recordings.glob(f"*_tab{session_a.client_id}.csv"))
    assert len(saved) == 1 and session_a.saved[0] == saved[0]
    assert len(read_log_csv(saved[0])) == session_a.saved[1] >= 20_000

    # Tab B keeps streaming, and a new tab still gets a working session.
    t_b = session_b.live.sim.t
    wait_for(lambda: session_b.live.sim.t > t_b + 1.0, 15)
    page_c, session_c = open_workbench(chromium_context, workbench_server)
    wait_for(lambda: chart_data(page_c, session_c.page.plots.charts["heading"].uuid) is not None, 20)
    page_b.close()
    page_c.close()
