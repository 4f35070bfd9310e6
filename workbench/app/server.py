"""The workbench server: one viser server, one :class:`~workbench.app.session.Session` per browser tab.

Each tab gets its own simulation, controls, plots and scene, built in
``on_client_connect`` on the client's own ``gui`` and ``scene``; its loop
stops when the tab disconnects, and its recording is saved as a CSV log.
"""

from __future__ import annotations

import threading
import time
import warnings
from pathlib import Path

import viser

from ..logio import write_log_csv
from ..vessels import preset
from .scene import reset_camera
from .session import Session


#: Where a closed tab's recording is kept unless ``serve(recordings=...)`` says otherwise.
DEFAULT_RECORDINGS = Path.home() / ".nomoto-workbench" / "recordings"


def save_recording(session: Session, directory: Path | None) -> Path | None:
    """Write a stopped session's whole recording as a CSV log; its path, or None if empty.

    A tab that closes (or a browser that disconnects) takes its session with
    it; its recording is kept on disk so nothing the user recorded is lost.
    """
    if directory is None or len(session.record) < 2:
        return None
    log = session.record.to_log(0, {"source": "workbench recording", "vessel": session.params.name})
    directory.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = directory / f"nomoto_{session.vessel}_{stamp}_tab{session.client.client_id}.csv"
    write_log_csv(log, path)
    print(f"Nomoto Workbench: tab {session.client.client_id} closed; its recording "
          f"({len(log)} samples) is in {path}", flush=True)
    return path


def serve(host: str = "127.0.0.1", port: int = 8080, vessel: str = "cargo", block: bool = True,
          recordings: Path | str | None = DEFAULT_RECORDINGS, **session_options) -> viser.ViserServer:
    """Start the workbench.

    Parameters
    ----------
    host : interface to listen on (default loopback only; ``0.0.0.0`` for a class room)
    port : TCP port; 0 picks a free one (read ``server.get_port()``). viser moves
        to the next free port when this one is busy.
    vessel : preset a new tab starts with (``cargo``, ``patrol``, ``mariner``)
    block : serve until Ctrl-C; False returns the running server at once
    recordings : folder where a closed tab's recording is saved as CSV (None: not saved)
    session_options : passed to :class:`Session` (``dt``, ``push_hz``, ``record_hours``)

    Returns
    -------
    The ``viser.ViserServer``; ``server.workbench_sessions`` maps client ids to sessions.
    """
    preset(vessel)  # an unknown name fails here, before a server starts
    recordings = None if recordings is None else Path(recordings)
    # A tab can close between a session's last push and its loop noticing; viser then warns
    # once per undeliverable message. Nothing is lost that anybody could see.
    warnings.filterwarnings("ignore", message="Queued a .* on a closed connection")
    server = viser.ViserServer(host=host, port=port, label="Nomoto Workbench", verbose=False)
    # The panel docked beside the 3D view (not floating over it) also leaves fewer pixels to
    # render, which matters under software WebGL.
    server.gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
    server.gui.main_panel.dock_right()
    sessions: dict[int, Session] = {}
    lock = threading.Lock()

    @server.on_client_connect
    def _connect(client: viser.ClientHandle) -> None:
        client.gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
        client.gui.main_panel.dock_right()
        session = Session(client, vessel, **session_options)
        with lock:
            sessions[client.client_id] = session
        reset_camera(client, vessel)
        session.start()

    @server.on_client_disconnect
    def _disconnect(client: viser.ClientHandle) -> None:
        with lock:
            session = sessions.pop(client.client_id, None)
        if session is not None:
            session.stop()
            save_recording(session, recordings)

    server.workbench_sessions = sessions
    server.workbench_recordings = recordings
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


def shutdown(server: viser.ViserServer) -> None:
    """Stop every session's loop, then the server (stopping the server first would leave
    loops queueing messages on closed connections)."""
    sessions = getattr(server, "workbench_sessions", {})
    for session in list(sessions.values()):
        session.stop()
        save_recording(session, getattr(server, "workbench_recordings", None))
    sessions.clear()
    server.stop()
