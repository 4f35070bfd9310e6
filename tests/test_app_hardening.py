"""A hostile client against a real workbench server: raw WebSocket connections speaking viser's protocol.

The clients here are what a foreign web page or a script can do, not what
the page's widgets allow: any Origin header, any number of connections,
any value for any control. Truths: the HTTP status of the handshake, the
server's own session table, the settings the loop uses, and the finite
state of the simulation after hostile values.
"""

from __future__ import annotations

import time

import numpy as np
import pytest
from viser import _messages
from websockets.exceptions import InvalidStatus

from support import RawClient
from workbench.bench.browser import wait_for
from workbench.app.server import serve, shutdown
from workbench.app.state.settings import LIMITS


@pytest.fixture
def capped_patrol(tmp_path):
    srv = serve(host="127.0.0.1", port=0, vessel="patrol", block=False, recordings=tmp_path, max_sessions=2)
    yield srv
    shutdown(srv)


def session_of(capped_patrol, before: set):
    wait_for(lambda: set(capped_patrol.workbench_sessions) - before, 10)
    return capped_patrol.workbench_sessions[(set(capped_patrol.workbench_sessions) - before).pop()]


def test_foreign_origins_are_refused_at_the_handshake(capped_patrol):
    port = capped_patrol.get_port()
    for origin in ("http://evil.example", f"http://evil.example:{port}", "null", "file://",
                   f"http://127.0.0.1:{port + 1}"):
        with pytest.raises(InvalidStatus) as refused:
            RawClient(port, origin=origin)
        assert refused.value.response.status_code == 403, origin
    assert capped_patrol.workbench_guard.refused_origins == 5
    # A DNS-rebound name: same netloc as the Host header, but not a loopback name.
    with pytest.raises(InvalidStatus):
        RawClient(port, origin="http://rebound.example", host="127.0.0.1")
    assert capped_patrol.workbench_sessions == {}
    ok = RawClient(port)  # the page's own origin
    session_of(capped_patrol, set())
    ok.close()


def test_allow_origin_option_admits_a_listed_origin(tmp_path):
    srv = serve(host="127.0.0.1", port=0, block=False, recordings=None, allow_origins=("http://lab.example:9000",))
    try:
        client = RawClient(srv.get_port(), origin="http://lab.example:9000")
        session_of(srv, set())
        client.close()
        with pytest.raises(InvalidStatus):
            RawClient(srv.get_port(), origin="http://other.example:9000")
    finally:
        shutdown(srv)


def test_sessions_are_capped_and_the_refused_tab_is_told(capped_patrol):
    a, b = RawClient(capped_patrol.get_port()), RawClient(capped_patrol.get_port())
    wait_for(lambda: len(capped_patrol.workbench_sessions) == 2, 10)
    c = RawClient(capped_patrol.get_port())
    wait_for(lambda: len(capped_patrol.get_clients()) == 3, 10)

    def refused_texts():
        refused = [cl for cid, cl in capped_patrol.get_clients().items() if cid not in capped_patrol.workbench_sessions]
        return [[h.content for h in cl.gui._container_handle_from_uuid["root"]._children.values()
                 if hasattr(h, "content")] for cl in refused]

    # The third tab has been handled once it is told it was refused.
    wait_for(lambda: any(any("workbench is full" in t for t in texts) for texts in refused_texts()), 10)
    assert len(capped_patrol.workbench_sessions) == 2
    texts = refused_texts()
    assert len(texts) == 1
    assert any("workbench is full" in t and "2 tabs" in t for t in texts[0]), texts
    a.close()
    wait_for(lambda: len(capped_patrol.workbench_sessions) == 1, 10)
    d = RawClient(capped_patrol.get_port())  # a slot is free again
    wait_for(lambda: len(capped_patrol.workbench_sessions) == 2, 10)
    for client in (b, c, d):
        client.close()


@pytest.mark.parametrize("field, value, expected", [
    ("scene_hz", 0, LIMITS["scene_hz"][0]),
    ("warp", 1e6, LIMITS["warp"][1]),
    ("warp", -5, LIMITS["warp"][0]),
    ("window_s", float("inf"), None),
    ("omega0", float("nan"), None),
    ("omega0", 1e6, LIMITS["omega0"][1]),
    ("amplitude_deg", 1e300, LIMITS["amplitude_deg"][1]),
    ("heading_noise_deg", -1.0, 0.0),
    ("excitation", "<script>", None),
    ("source", "nonexistent", None),
])
def test_hostile_control_values_are_cleaned_and_the_loop_keeps_running(capped_patrol, field, value, expected):
    client = RawClient(capped_patrol.get_port())
    session = session_of(capped_patrol, set())
    before = getattr(session.settings, field)
    handle = {"scene_hz": session.controls.scene_rate, "warp": session.controls.warp,
              "window_s": session.controls.window, "omega0": session.controls.omega0,
              "amplitude_deg": session.controls.amplitude, "heading_noise_deg": session.controls.heading_noise,
              "excitation": session.controls.excitation, "source": session.controls.source}[field]
    ticks = session.ticks
    client.set_value(handle, value)
    want = before if expected is None else expected
    shown = (lambda: np.log10(want)) if field == "omega0" else (lambda: want)  # that slider is log10(ω0)
    wait_for(lambda: getattr(session.settings, field) == want and handle.value == pytest.approx(shown()), 10)
    wait_for(lambda: session.ticks > ticks + 10, 10)  # the loop keeps ticking
    assert session.last_error is None
    assert np.all(np.isfinite(session.live.history.column("psi")))
    if field == "warp":  # a clamped warp costs what the limit costs, no more
        t0, wall0 = session.live.sim.t, time.monotonic()
        wait_for(lambda: session.live.sim.t - t0 >= want, 10)  # about a second of wall time at that warp
        assert (session.live.sim.t - t0) / (time.monotonic() - wall0) <= 1.2 * want
    client.close()


def test_oversized_upload_is_refused_before_its_parts_are_buffered(capped_patrol):
    client = RawClient(capped_patrol.get_port())
    session = session_of(capped_patrol, set())
    gui = session.gui
    upload = session.controls.upload
    client.send(_messages.FileTransferStartUpload(
        source_component_uuid=upload._impl.uuid, transfer_uuid="t1", filename="<b>huge</b>.csv",
        mime_type="text/csv", part_count=200, size_bytes=200 * 2**20))
    wait_for(lambda: "not loaded" in session.controls.upload_status.content, 10)
    assert "t1" not in gui._current_file_upload_states
    assert "<b>" not in session.controls.upload_status.content
    # A client that declares a small file and sends more than the limit is cut off too.
    client.send(_messages.FileTransferStartUpload(
        source_component_uuid=upload._impl.uuid, transfer_uuid="t2", filename="liar.csv",
        mime_type="text/csv", part_count=3, size_bytes=10))
    wait_for(lambda: "t2" in gui._current_file_upload_states, 10)
    for i in range(2):
        client.send(_messages.FileTransferPart(source_component_uuid=upload._impl.uuid, transfer_uuid="t2",
                                               part_index=i, content=b"x" * (20 * 2**20)))
    wait_for(lambda: "t2" not in gui._current_file_upload_states, 10)
    assert session.uploaded is None
    client.close()
