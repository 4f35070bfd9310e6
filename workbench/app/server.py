"""The workbench server: one viser server, one :class:`~workbench.app.session.Session` per browser tab.

Each tab gets its own simulation, controls, plots and scene, built in
``on_client_connect`` on the client's own ``gui`` and ``scene``. Who gets a
tab is decided at the WebSocket handshake (:mod:`workbench.app.guard`:
same origin unless ``allow_origins`` says otherwise) and by the session cap
(``max_sessions``; a tab over the cap is told so and gets no session).

When a tab disconnects its loop stops, its recording is saved as a CSV log,
and its memory is given back: the session drops every buffer and handle
(the closures viser keeps for its callbacks would otherwise hold them in
reference cycles until a full garbage collection), then the cycle
collector runs and, on glibc, ``malloc_trim`` returns freed heap pages to
the operating system.
"""

from __future__ import annotations

import ctypes
import gc
import threading
import time
import warnings
from pathlib import Path

import viser

from workbench.data.logio import write_log_csv
from workbench.ship.vessels import preset
from workbench.app.guard import HandshakeGuard, guarded_server
from workbench.app.views.scene import reset_camera
from workbench.app.session import Session

#: Where a closed tab's recording is kept unless ``serve(recordings=...)`` says otherwise.
DEFAULT_RECORDINGS = Path.home() / ".nomoto-workbench" / "recordings"
#: Tabs served at once unless ``serve(max_sessions=...)`` says otherwise.
DEFAULT_MAX_SESSIONS = 32
#: Connections told "full" that may wait at once before further handshakes are refused outright.
REFUSED_TABS_KEPT = 8


def save_recording(session: Session, directory: Path | None) -> Path | None:
    """Write a stopped session's whole recording as a CSV log; its path, or None if empty.

    A tab that closes (or a browser that disconnects) takes its session with
    it; its recording is kept on disk so nothing the user recorded is lost.
    """
    if directory is None or session.live is None or len(session.record) < 2:
        return None
    log = session.record.to_log(0, {"source": "workbench recording", "vessel": session.params.name},
                                include_spilled=True)
    directory.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = directory / f"nomoto_{session.vessel}_{stamp}_tab{session.client_id}.csv"
    write_log_csv(log, path)
    session.saved = (path, len(log))
    print(f"Nomoto Workbench: tab {session.client_id} closed; its recording "
          f"({len(log)} samples) is in {path}", flush=True)
    return path


def give_memory_back() -> None:
    """Collect reference cycles now and hand freed heap pages back to the OS (glibc only)."""
    gc.collect()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        pass  # not glibc: the pages are reused by the process instead


def full_message(max_sessions: int) -> str:
    return (f"**This workbench is full:** {max_sessions} tabs are open, the most this server takes "
            f"(`--max-sessions`). Close one of them and reload this page.")


def serve(host: str = "127.0.0.1", port: int = 8080, vessel: str = "cargo", block: bool = True,
          recordings: Path | str | None = DEFAULT_RECORDINGS, max_sessions: int = DEFAULT_MAX_SESSIONS,
          allow_origins=(), **session_options) -> viser.ViserServer:
    """Start the workbench.

    Parameters
    ----------
    host : interface to listen on (default loopback only; ``0.0.0.0`` for a class room)
    port : TCP port; 0 picks a free one (read ``server.get_port()``). viser moves
        to the next free port when this one is busy.
    vessel : preset a new tab starts with (``cargo``, ``patrol``, ``mariner``)
    block : serve until Ctrl-C; False returns the running server at once
    recordings : folder where a closed tab's recording is saved as CSV (None: not saved)
    max_sessions : tabs served at once; one more is told the server is full
    allow_origins : page origins allowed besides the server's own (``"*"``: any)
    session_options : passed to :class:`Session` (``dt``, ``push_hz``, ``record_samples``)

    Returns
    -------
    The ``viser.ViserServer``; ``server.workbench_sessions`` maps client ids to sessions.
    """
    preset(vessel)  # an unknown name fails here, before a server starts
    if int(max_sessions) < 1:
        raise ValueError(f"max_sessions must be at least 1, got {max_sessions!r}")
    recordings = None if recordings is None else Path(recordings)
    # A tab can close between a session's last push and its loop noticing; viser then warns
    # once per undeliverable message. Nothing is lost that anybody could see.
    warnings.filterwarnings("ignore", message="Queued a .* on a closed connection")
    sessions: dict[int, Session] = {}
    refused: set[int] = set()
    lock = threading.Lock()

    def admit() -> bool:
        with lock:
            return len(sessions) < max_sessions or len(refused) < REFUSED_TABS_KEPT

    guard = HandshakeGuard(host, allow_origins, admit)
    server = guarded_server(guard, host=host, port=port, label="Nomoto Workbench", verbose=False)
    # The panel docked beside the 3D view (not floating over it) also leaves fewer pixels to
    # render, which matters under software WebGL.
    server.gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
    server.gui.main_panel.dock_right()

    @server.on_client_connect
    def _connect(client: viser.ClientHandle) -> None:
        client.gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
        client.gui.main_panel.dock_right()
        with lock:
            full = len(sessions) >= max_sessions
            if full:
                refused.add(client.client_id)
        if full:
            client.gui.add_markdown(full_message(max_sessions))
            return
        session = Session(client, vessel, **session_options)
        with lock:
            sessions[client.client_id] = session
        reset_camera(client, vessel)
        session.start()

    @server.on_client_disconnect
    def _disconnect(client: viser.ClientHandle) -> None:
        with lock:
            session = sessions.pop(client.client_id, None)
            refused.discard(client.client_id)
        if session is not None:
            close_session(session, recordings)

    server.workbench_sessions = sessions
    server.workbench_recordings = recordings
    server.workbench_guard = guard
    if block:
        print(f"Nomoto Workbench: http://{'localhost' if host in ('127.0.0.1', 'localhost') else host}:"
              f"{server.get_port()}  (Ctrl-C to stop)", flush=True)
        try:
            while True:
                time.sleep(3600)
        except KeyboardInterrupt:
            pass
        finally:
            shutdown(server)
    return server


def close_session(session: Session, recordings: Path | None) -> Path | None:
    """Stop a session, save its recording, drop its memory; the saved path, if any."""
    session.stop()
    try:
        path = save_recording(session, recordings)
    finally:
        session.release()
        give_memory_back()
    return path


def shutdown(server: viser.ViserServer) -> None:
    """Stop every session's loop, then the server (stopping the server first would leave
    loops queueing messages on closed connections)."""
    sessions = getattr(server, "workbench_sessions", {})
    for session in list(sessions.values()):
        close_session(session, getattr(server, "workbench_recordings", None))
    sessions.clear()
    server.stop()
