"""The workbench server under hostile clients: many at once, ones that leave at once, odd values, big uploads.

Raw WebSocket clients speaking viser's protocol against a real server
(the same work per tab as a browser, without rendering). Truths: the
server's own session table and threads, the control's own range as the
page was built with it, the process's resident memory (``/proc``), and
the bytes the HTTP server answers with.
"""

from __future__ import annotations

import re
import socket
import threading
from pathlib import Path

import pytest
import viser
from viser import _messages
from websockets.exceptions import InvalidStatus

from support import PrintedLines, RawClient
from workbench.app import transfer
from workbench.app.server import give_memory_back, serve, shutdown
from workbench.bench.browser import wait_for


def rss_bytes() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) * 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


def session_threads() -> list:
    return [t for t in threading.enumerate() if t.name.startswith("workbench-session-") and t.is_alive()]


def connect_at_once(port: int, n: int, leave: bool = False) -> tuple[list, int]:
    """``n`` clients connecting at the same moment (a barrier); (clients, refused at the handshake).
    With ``leave`` each one closes as soon as it has registered."""
    barrier = threading.Barrier(n)
    clients, refused, lock = [], [0], threading.Lock()

    def one():
        barrier.wait()
        try:
            client = RawClient(port)
        except InvalidStatus:
            with lock:
                refused[0] += 1
            return
        if leave:
            client.close()
        with lock:
            clients.append(client)

    threads = [threading.Thread(target=one) for _ in range(n)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(60)
    return clients, refused[0]


@pytest.fixture
def capped(tmp_path):
    srv = serve(host="127.0.0.1", port=0, vessel="patrol", block=False, recordings=tmp_path, max_sessions=3)
    yield srv
    shutdown(srv)


def test_the_cap_holds_for_four_times_as_many_simultaneous_tabs(capped):
    tabs = capped.workbench_tabs
    most = [0]
    watching = threading.Event()

    def watch():  # the largest session table seen while the tabs arrive
        while not watching.is_set():
            most[0] = max(most[0], len(tabs.sessions) + len(tabs.building))

    watcher = threading.Thread(target=watch)
    watcher.start()
    try:
        clients, refused = connect_at_once(capped.get_port(), 12)
        wait_for(lambda: len(capped.get_clients()) == len(clients) and tabs.settled(), 60)
    finally:
        watching.set()
        watcher.join()
    assert len(clients) + refused == 12
    assert len(tabs.sessions) == 3 and most[0] <= 3, (len(tabs.sessions), most[0])
    assert len(session_threads()) == 3
    # Every other connected tab was told the server is full.
    told = [cid for cid, c in capped.get_clients().items() if cid not in tabs.sessions
            and any("workbench is full" in getattr(h, "content", "")
                    for h in c.gui._container_handle_from_uuid["root"]._children.values())]
    assert len(told) == len(capped.get_clients()) - 3
    for client in clients:
        client.close()
    wait_for(lambda: not tabs.sessions and not session_threads(), 30)


def test_tabs_that_leave_at_once_leave_no_session_behind(capped):
    tabs = capped.workbench_tabs
    for _ in range(5):  # 50 connect-and-leave clients, ten at a time
        connect_at_once(capped.get_port(), 10, leave=True)
    wait_for(lambda: tabs.settled() and not capped.get_clients(), 60)
    wait_for(lambda: not session_threads(), 30)
    print(f"50 connect-and-leave clients: {len(tabs.sessions)} sessions left, "
          f"{tabs.ghosts_closed} closed as their client had left while they were built")
    assert tabs.sessions == {} and tabs.building == set() and tabs.refused == set()
    # The slots are free: three new tabs get sessions.
    clients = [RawClient(capped.get_port()) for _ in range(3)]
    wait_for(lambda: len(tabs.sessions) == 3, 30)
    for client in clients:
        client.close()


@pytest.fixture
def tab(capped):
    client = RawClient(capped.get_port())
    wait_for(lambda: len(capped.workbench_sessions) == 1, 30)
    session = next(iter(capped.workbench_sessions.values()))
    wait_for(lambda: session.ticks > 3, 30)
    yield client, session
    client.close()


def test_a_tab_whose_connection_closed_pushes_nothing_before_its_close_is_handled(tab):
    """Between a page's connection closing and the server's close callback (which stops the tab's
    loop) the loop keeps ticking; what it pushed then was never delivered and viser warned of it
    (seen once in the suite, a tab closed mid-identification). Truth: viser's own buffer, marked
    closed as a dropped connection leaves it, and its warning; a tick counts only what it pushed."""
    import time
    import warnings

    _, session = tab
    buffer = session.client._websock_connection.get_message_buffer()
    buffer.set_done()
    # A tick already pushing as the connection closed finishes (and may warn, once per buffer);
    # from then on viser's warning flag says whether anything else was pushed.
    time.sleep(0.3)
    buffer._warned_push_after_done = False
    ticks = session.ticks
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        time.sleep(0.6)  # some nine ticks of the loop thread
    assert session.ticks == ticks
    assert not buffer._warned_push_after_done
    assert not [w for w in seen if "closed connection" in str(w.message)], [str(w.message) for w in seen]


@pytest.mark.parametrize("control", ["preset", "scenario", "excitation", "method", "source", "eso_mode"])
def test_an_unknown_choice_keeps_the_previous_one_and_is_logged_short(tab, control, capfd):
    client, session = tab
    handle = getattr(session.controls, control)
    before, settings = handle.value, session.settings
    ticks = session.ticks
    with PrintedLines() as printed:
        client.set_value(handle, "x" * 100_000)
        client.set_value(handle, "no such " + control)
        wait_for(lambda: printed.text().count("not one of its values") >= 2 and session.ticks > ticks + 10, 30)
    err = capfd.readouterr().err  # read once, when the wait is over (see PrintedLines)
    assert handle.value == before and session.settings == settings and session.vessel.key == "patrol"
    assert "Traceback" not in err and "Error" not in err, err[-2000:]
    assert session.last_error is None


def test_an_unknown_choice_log_line_is_cut_short(tab):
    client, session = tab
    with PrintedLines() as printed:
        client.set_value(session.controls.preset, "y" * 100_000)
        wait_for(lambda: re.search(r"ignored a client's.*\n", printed.text()), 30)
    lines = re.findall(r".*ignored a client's.*", printed.text())
    assert len(lines[0]) <= 200 and "yyyy" in lines[0]


@pytest.mark.parametrize("control, value, bound", [
    ("heading_noise", 5.0, "max"), ("rudder_noise", 5.0, "max"), ("period", 1e9, "max"),
    ("amplitude", 0.5, "min"), ("warp", 1e6, "max"), ("window", -1.0, "min"),
])
def test_a_number_is_clamped_to_the_range_its_slider_shows(tab, control, value, bound):
    client, session = tab
    handle = getattr(session.controls, control)
    # The truth: the range the page was built with (the client cannot change it: see below).
    limit = getattr(handle, bound)
    client.send(_messages.GuiUpdateMessage(uuid=handle._impl.uuid, updates={"min": -1e9, "max": 1e9}))
    client.set_value(handle, value)
    wait_for(lambda: handle.value == limit, 30)
    assert (handle.min, handle.max) != (-1e9, 1e9)
    field = {"heading_noise": "heading_noise_deg", "rudder_noise": "rudder_noise_deg", "period": "period_s",
             "amplitude": "amplitude_deg", "warp": "warp", "window": "window_s"}[control]
    wait_for(lambda: getattr(session.settings, field) == limit, 30)


def test_a_client_cannot_set_a_controls_internals(tab):
    client, session = tab
    handle = session.controls.heading_noise
    client.send(_messages.GuiUpdateMessage(uuid=handle._impl.uuid,
                                           updates={"update_cb": [], "removed": True, "props": None}))
    client.set_value(handle, 0.5)  # the callbacks are still there: the setting follows
    wait_for(lambda: session.settings.heading_noise_deg == 0.5, 30)
    assert not handle._impl.removed and handle._impl.update_cb


def start_upload(client, session, transfer_uuid: str, size: int) -> None:
    client.send(_messages.FileTransferStartUpload(
        source_component_uuid=session.controls.upload._impl.uuid, transfer_uuid=transfer_uuid,
        filename=f"{transfer_uuid}.csv", mime_type="text/csv", part_count=size // 2**20, size_bytes=size))


def send_parts(client, session, transfer_uuid: str, parts: int) -> None:
    for i in range(parts):
        client.send(_messages.FileTransferPart(source_component_uuid=session.controls.upload._impl.uuid,
                                               transfer_uuid=transfer_uuid, part_index=i,
                                               content=b"1" * 2**20))


def test_eight_unfinished_uploads_from_one_tab_cost_about_one(tab):
    client, session = tab
    states = session.gui._current_file_upload_states
    give_memory_back()
    before = rss_bytes()
    for k in range(8):  # each 28 MB, each left one part short of finished
        start_upload(client, session, f"u{k}", 28 * 2**20)
        send_parts(client, session, f"u{k}", 27)
    wait_for(lambda: "u7" in states and states["u7"]["transferred_bytes"] == 27 * 2**20, 60)
    give_memory_back()
    added = rss_bytes() - before
    print(f"8 unfinished 28 MB uploads: RSS +{added / 2**20:.1f} MB")
    assert list(states) == ["u7"]
    assert added < 35 * 2**20, added / 2**20


def test_unfinished_uploads_are_bounded_across_tabs(tmp_path):
    size = 28 * 2**20
    n_fit = transfer.MAX_IN_FLIGHT_BYTES // size  # declared sizes are reserved before any part arrives
    srv = serve(host="127.0.0.1", port=0, vessel="patrol", block=False, recordings=None, max_sessions=n_fit + 2)
    clients = [RawClient(srv.get_port()) for _ in range(n_fit + 2)]
    try:
        wait_for(lambda: len(srv.workbench_sessions) == n_fit + 2, 60)
        by_id = {cid: s for cid, s in srv.workbench_sessions.items()}
        pairs = [(c, by_id[cid]) for c, cid in zip(clients, sorted(by_id))]
        for i, (client, session) in enumerate(pairs):
            status = session.controls.upload_status
            start_upload(client, session, f"t{i}", size)
            wait_for(lambda: "Receiving" in status.content or "not loaded" in status.content, 30)
        said = [s.controls.upload_status.content for _, s in pairs]
        assert sum("Receiving" in t for t in said) == n_fit, said
        assert sum("other tabs' uploads" in t for t in said) == 2, said
        assert transfer.server_in_flight_bytes() <= transfer.MAX_IN_FLIGHT_BYTES
        # A tab that leaves frees its share: a refused tab's next attempt is received.
        clients[0].close()
        wait_for(lambda: transfer.server_in_flight_bytes() == (n_fit - 1) * size, 30)
        client, session = pairs[-1]
        start_upload(client, session, "again", size)
        wait_for(lambda: "Receiving" in session.controls.upload_status.content, 30)
    finally:
        for client in clients:
            client.close()
        shutdown(srv)


def http_get(port: int, raw_path: str) -> tuple[int, bytes]:
    """Status and body for a GET of ``raw_path`` sent byte for byte (no client-side normalisation)."""
    with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
        sock.sendall(f"GET {raw_path} HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nConnection: close\r\n\r\n".encode())
        data = b""
        while chunk := sock.recv(65536):
            data += chunk
    head, _, body = data.partition(b"\r\n\r\n")
    return int(head.split()[1]), body


@pytest.mark.parametrize("path", [
    "/../../../../etc/passwd", "/%2e%2e/%2e%2e/%2e%2e/etc/passwd", "/%2E%2E%2F%2E%2E%2Fetc%2Fpasswd",
    "/..%2f..%2f..%2fetc/passwd", "/..\\..\\..\\etc\\passwd", "/%252e%252e/%252e%252e/etc/passwd",
    "//etc/passwd", "/index.html/../../_viser.py", "/../_viser.py", "/..%5c_viser.py", "/./../__init__.py",
    "/%2e%2e/infra/_infra.py", "/assets/../../__init__.py",
])
def test_nothing_outside_the_client_bundle_is_served(capped, path):
    port = capped.get_port()
    status, index = http_get(port, "/")
    assert status == 200 and b"<html" in index.lower()
    status, body = http_get(port, path)
    bundle = Path(viser.__file__).parent / "client" / "build"
    served = {p.read_bytes() for p in bundle.rglob("*") if p.is_file()}
    assert status == 404 or body in served, (path, status, body[:200])
    assert b"root:" not in body and b"import " not in body
