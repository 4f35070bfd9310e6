"""Stopping the workbench: SIGTERM, SIGHUP and SIGINT save every open tab's whole recording, then exit.

``python -m workbench serve`` runs as a subprocess (as systemd, docker or
``kill`` would stop it) with raw viser clients as its tabs. Truths: the
simulated time each tab's own status line showed before the signal (the
saved log must reach it, from t = Δt on, sample after sample), the files
on disk, and the exit status. The spilled part of a recording is checked
in process against the samples the loop made.
"""

from __future__ import annotations

import os
import queue
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from support import RawClient, lines_of, payload, reap, wait_line
from workbench.app.server import serve, shutdown
from workbench.bench.browser import wait_for
from workbench.data.logio import read_log_csv

ROOT = Path(__file__).resolve().parents[1]
DT = 0.02


def start_server(recordings: Path) -> tuple[subprocess.Popen, int, "queue.Queue[str]"]:
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-m", "workbench", "serve", "--port", "0", "--vessel", "patrol",
                             "--recordings", str(recordings), "--max-sessions", "8"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, env=env, cwd=ROOT, text=True)
    lines = lines_of(proc)
    try:
        return proc, int(wait_line(lines, r"Nomoto Workbench: http://\S+:(\d+)").group(1)), lines
    except AssertionError:
        proc.kill()
        raise


def shown_time(client: RawClient, at_least_s: float, timeout_s: float = 60.0) -> float:
    """Read the tab's messages until its status line shows t ≥ ``at_least_s``; that t, s."""
    deadline = time.monotonic() + timeout_s
    shown = -1.0
    while time.monotonic() < deadline:
        message = payload(client.ws.recv(timeout=deadline - time.monotonic()))
        for text in re.findall(rb"\*\*t ([\d,]+) s\*\*", message):
            shown = max(shown, float(text.replace(b",", b"")))
        if shown >= at_least_s:
            return shown
    raise TimeoutError(f"the tab showed t = {shown} s, not {at_least_s} s")


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT])
def test_a_stop_signal_saves_every_open_tab_completely(tmp_path, signum):
    n_tabs = 5 if signum == signal.SIGTERM else 2
    proc, port, lines = start_server(tmp_path)
    try:
        clients = [RawClient(port) for _ in range(n_tabs)]
        shown = [shown_time(c, 20.0) for c in clients]  # 20 s of ship time: 1000 samples a tab
        proc.send_signal(signum)
        proc.wait(timeout=60)
        said = []
        while (line := lines.get(timeout=10)) != "":
            said.append(line)
        out = "".join(said)
    finally:
        reap(proc)
    assert proc.returncode == 0, out[-3000:]
    assert "Traceback" not in out, out[-3000:]
    saved = sorted(tmp_path.glob("nomoto_patrol_*.csv"))
    assert len(saved) == n_tabs, (saved, out[-2000:])
    logs = [read_log_csv(path.read_bytes()) for path in saved]
    for log in logs:
        assert log.t[0] == pytest.approx(DT, abs=1e-9) or log.t[0] == pytest.approx(0.0, abs=1e-9)
        assert np.allclose(np.diff(log.t), DT, atol=1e-6)  # no sample missing anywhere
        assert np.all(np.isfinite(log.heading)) and np.all(np.isfinite(log.rudder))
    # Each tab's saved log reaches at least the time its status line showed before the signal.
    assert sorted(log.t[-1] for log in logs)[0] >= min(shown) - 1.0


def test_stop_saves_the_spilled_part_too(tmp_path):
    srv = serve(host="127.0.0.1", port=0, vessel="patrol", block=False, recordings=tmp_path, record_samples=2000)
    try:
        client = RawClient(srv.get_port())
        wait_for(lambda: len(srv.workbench_sessions) == 1, 30)
        session = next(iter(srv.workbench_sessions.values()))
        session.configure(warp=50)  # the patrol boat's 5× would take 20 s to spill this much
        wait_for(lambda: session.live.record.spilled > 3000, 60)  # more on disk than in memory
    finally:
        with session.lock:
            session.pause()
        made = round(session.live.sim.t / DT)
        shutdown(srv)
    client.close()
    (path,) = tmp_path.glob("*.csv")
    log = read_log_csv(path.read_bytes())
    assert abs(len(log) - made) <= 2, (len(log), made)
    assert np.allclose(np.diff(log.t), DT, atol=1e-6)


SLOW_STOP = """
import time
from workbench.app import server as workbench
srv = workbench.serve(host="127.0.0.1", port=0, block=False, recordings=None)
def slow_close_all():
    print("closing every tab", flush=True)
    time.sleep(600)  # a stop that would take ten minutes
srv.workbench_tabs.close_all = slow_close_all
workbench.serve_until_signal(srv, "ready")
"""


def test_a_second_signal_exits_at_once():
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONUNBUFFERED="1")
    proc = subprocess.Popen([sys.executable, "-c", SLOW_STOP], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            env=env, cwd=ROOT, text=True)
    lines = lines_of(proc)
    try:
        wait_line(lines, "^ready$")
        proc.send_signal(signal.SIGTERM)
        wait_line(lines, "^closing every tab$")
        proc.send_signal(signal.SIGTERM)
        proc.wait(timeout=30)  # not the ten minutes the stop would take
        assert proc.returncode == 128 + signal.SIGTERM
    finally:
        reap(proc)


def test_stop_ends_the_servers_loop_despite_a_silent_connection_and_a_client_that_stopped_reading(tmp_path):
    """A browser keeps a spare connection open to the page's server and may never use it; a client
    that stopped reading never answers the closing handshake. websockets waits 10 s for either and
    viser's ``stop`` gave up after 6 s with its event loop still running. Now the silent connection is
    closed at once (its client reads the end of the stream) and viser's loop has ended when
    ``shutdown`` returns; the tab was closed (and saved) before, as always."""
    import socket

    server = serve(host="127.0.0.1", port=0, vessel="patrol", block=False, recordings=tmp_path)
    tab = RawClient(server.get_port())  # reads nothing: after 16 pushes its socket is not read
    wait_for(lambda: len(server.workbench_sessions) == 1, 30)
    session = next(iter(server.workbench_sessions.values()))
    spare = socket.create_connection(("127.0.0.1", server.get_port()), timeout=15)
    try:
        wait_for(lambda: session.ticks > 40, 30)  # accepted, and waiting for a request that never comes
        loop_thread = server._websock_server._server_thread
        shutdown(server)
        assert not loop_thread.is_alive()
        try:
            assert spare.recv(1) == b""
        except ConnectionResetError:
            pass  # aborted: the same end, said harder
    finally:
        spare.close()
        tab.close()
    assert not server.workbench_sessions
    assert len(list(tmp_path.glob("*.csv"))) == 1
