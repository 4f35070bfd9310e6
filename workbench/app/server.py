"""The workbench server: one viser server, one :class:`~workbench.app.session.Session` per browser tab.

Each tab gets its own simulation, controls, plots and scene, built in
``on_client_connect`` on the client's own ``gui`` and ``scene``. Who gets a
tab is decided at the WebSocket handshake (:mod:`workbench.app.guard`:
same origin unless ``allow_origins`` says otherwise) and by the session cap
(``max_sessions``; a tab over the cap is told so and gets no session). The
cap holds however many tabs connect at once (:class:`Tabs`: a slot is
reserved under one lock before the slow session is built), and a tab that
leaves while its session is built takes it along.

A blocking ``serve`` stops on SIGINT, SIGTERM or SIGHUP alike
(:func:`serve_until_signal`): every open tab's recording is saved, then the
server stops; a second signal exits at once. A server killed outright
cannot save; its tabs' row files stay in ``<recordings>/unsaved``
(:mod:`workbench.app.state.unsaved`), and the next server started on that
folder saves them as recordings before it serves.

When a tab disconnects its loop stops, its recording is saved as a CSV log,
and its memory is given back: the session drops every buffer and handle
(the closures viser keeps for its callbacks would otherwise hold them in
reference cycles until a full garbage collection), then the cycle
collector runs and, on glibc, ``malloc_trim`` returns freed heap pages to
the operating system.
"""

from __future__ import annotations

import gc
import os
import signal
import threading
import time
import warnings
from pathlib import Path

import viser

from workbench.app.controls.classroom import ClassroomHub
from workbench.app.guard import HandshakeGuard, guarded_server, install_input_filter, stop_guarded
from workbench.app.views.scene import reset_camera
from workbench.app.session import Session
from workbench.app.state import unsaved
from workbench.app.state.classroom import start_lines as classroom_start_lines
from workbench.app.state.recording import recover_unsaved
from workbench.app.state.recording_meta import recording_meta
# (the pin lives beside the identification job's window, which lifts it while a job runs)
from workbench.app.state.process_settings import (freeze_start_objects, pin_mmap_threshold, thaw_start_objects,
                                                 trim_heap)
from workbench.data.logio import write_log_csv
from workbench.ship.fleet import vessel_named

#: Where a closed tab's recording is kept unless ``serve(recordings=...)`` says otherwise.
DEFAULT_RECORDINGS = Path.home() / ".nomoto-workbench" / "recordings"
#: Tabs served at once unless ``serve(max_sessions=...)`` says otherwise.
DEFAULT_MAX_SESSIONS = 32
#: Connections told "full" that may wait at once before further handshakes are refused outright.
REFUSED_TABS_KEPT = 8


#: Every icon the page shows (buttons, their Run/Pause swap). viser reads an icon from its zip of
#: 5000 icons the first time it is used, parsing the zip's whole index each time (about 0.1 s an
#: icon here, 1.5 s for a first tab's fifteen); it keeps the last 32 it read.
PAGE_ICONS = ("ARROW_BACK_UP", "CAMERA", "CHART_DOTS", "CHART_LINE", "CHECK", "DOWNLOAD", "LIST_SEARCH",
              "LOCK_OPEN", "PIN", "PLAYER_PAUSE", "PLAYER_PLAY", "REFRESH", "REFRESH_DOT", "REPEAT", "SEARCH",
              "SEND", "TRASH", "UPLOAD")


def read_page_icons() -> None:
    """Have viser read :data:`PAGE_ICONS` now (in the background at start), not while a tab is built."""
    from viser._icons import svg_from_icon

    for name in PAGE_ICONS:
        svg_from_icon(getattr(viser.Icon, name))


def save_recording(session: Session, directory: Path | None) -> Path | None:
    """Write a stopped session's whole recording as a CSV log; its path, or None if empty.

    A tab that closes (or a browser that disconnects) takes its session with
    it; its recording is kept on disk so nothing the user recorded is lost.
    """
    if directory is None or session.live is None or len(session.live.record) < 2:
        return None
    log = session.live.record.to_log(0, recording_meta(session.live, session.settings), include_spilled=True)
    directory.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    path = directory / f"nomoto_{session.vessel.key}_{stamp}_tab{session.client_id}.csv"
    write_log_csv(log, path)
    session.saved = (path, len(log))
    print(f"Nomoto Workbench: tab {session.client_id} closed; its recording "
          f"({len(log)} samples) is in {path}", flush=True)
    return path


def give_memory_back() -> None:
    """Collect reference cycles now and hand freed heap pages back to the OS (:func:`trim_heap`)."""
    gc.collect()
    trim_heap()


def full_message(max_sessions: int) -> str:
    return (f"**This workbench is full:** {max_sessions} tabs are open, the most this server takes "
            f"(`--max-sessions`). Close one of them and reload this page.")


def serve(host: str = "127.0.0.1", port: int = 8080, vessel: str = "cargo", block: bool = True,
          recordings: Path | str | None = DEFAULT_RECORDINGS, max_sessions: int = DEFAULT_MAX_SESSIONS,
          allow_origins=(), classroom: bool = False, **session_options) -> viser.ViserServer:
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
    classroom : one lecturer token, printed at start (:mod:`workbench.app.controls.classroom`)
    session_options : passed to :class:`Session` (``dt``, ``push_hz``, ``record_samples``)

    Returns
    -------
    The ``viser.ViserServer``; ``server.workbench_sessions`` maps client ids to sessions.
    """
    vessel_named(vessel)  # an unknown name fails here, before a server starts
    pin_mmap_threshold()
    # while the server starts and the first browser loads viser's page
    threading.Thread(target=read_page_icons, daemon=True, name="workbench-icons").start()
    if int(max_sessions) < 1:
        raise ValueError(f"max_sessions must be at least 1, got {max_sessions!r}")
    recordings = None if recordings is None else Path(recordings)
    unsaved.use_folder(None if recordings is None else recordings / unsaved.FOLDER_NAME)
    for path, samples in [] if recordings is None else recover_unsaved(recordings, recordings / unsaved.FOLDER_NAME):
        print(f"Nomoto Workbench: recovered a recording a stopped server had not saved "
              f"({samples} samples): {path}", flush=True)
    # A tab can close between a session's last push and its loop noticing; viser then warns
    # once per undeliverable message. Nothing is lost that anybody could see.
    warnings.filterwarnings("ignore", message="Queued a .* on a closed connection")
    tabs = Tabs(max_sessions, recordings)
    tabs.classroom = ClassroomHub(tabs) if classroom else None
    guard = HandshakeGuard(host, allow_origins, tabs.admit_handshake)
    server = guarded_server(guard, host=host, port=port, label="Nomoto Workbench", verbose=False)
    tabs.server = server
    # The panel docked beside the 3D view (not floating over it) also leaves fewer pixels to
    # render, which matters under software WebGL.
    server.gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
    server.gui.main_panel.dock_right()

    @server.on_client_connect
    def _connect(client: viser.ClientHandle) -> None:
        tabs.connect(client, vessel, session_options)

    @server.on_client_disconnect
    def _disconnect(client: viser.ClientHandle) -> None:
        tabs.disconnect(client.client_id)

    server.workbench_tabs = tabs
    server.workbench_sessions = tabs.sessions
    server.workbench_recordings = recordings
    server.workbench_classroom = tabs.classroom
    freeze_start_objects()  # a closed tab's collection then walks only what tabs made
    if block:
        address = f"http://{'localhost' if host in ('127.0.0.1', 'localhost') else host}:{server.get_port()}"
        serve_until_signal(server, f"Nomoto Workbench: {address}  (Ctrl-C to stop)" if not classroom else
                           classroom_start_lines(address, tabs.classroom.state.token))
    return server


class Tabs:
    """Who has a session: admission under one lock, so the cap holds however many tabs connect at once.

    viser runs connect and disconnect callbacks on a pool of threads, and a
    session takes a while to build. So a slot is *reserved* (``building``)
    under the lock before the session is built, and the session is inserted
    only if its client is still connected; a client that left meanwhile
    (its disconnect callback found nothing to remove) has its session
    closed at once instead of running on as a ghost that holds a slot.
    """

    def __init__(self, max_sessions: int, recordings: Path | None):
        self.max_sessions = int(max_sessions)
        self.recordings = recordings
        self.sessions: dict[int, Session] = {}
        self.building: set[int] = set()
        self.refused: set[int] = set()
        self.lock = threading.Lock()
        self.closing = False
        self.server: viser.ViserServer | None = None
        self.classroom: ClassroomHub | None = None
        self.ghosts_closed = 0  # sessions whose client left while they were being built
        self._connecting = 0  # connect callbacks running now
        self._unpaired: dict[int, int] = {}  # client → connect callbacks seen minus disconnects seen

    def _pair(self, client_id: int, step: int) -> None:
        count = self._unpaired.get(client_id, 0) + step
        if count:
            self._unpaired[client_id] = count
        else:
            self._unpaired.pop(client_id, None)

    def settled(self) -> bool:
        """Every connected client's connect callback has run, and every departed one's both (for tests)."""
        clients = set(self.server.get_clients()) if self.server is not None else set()
        with self.lock:
            return (not self._connecting and not self.building and set(self._unpaired) == clients
                    and all(c == 1 for c in self._unpaired.values()))

    def occupied(self) -> int:
        return len(self.sessions) + len(self.building)

    def admit_handshake(self) -> bool:
        with self.lock:
            return not self.closing and (self.occupied() < self.max_sessions or len(self.refused) < REFUSED_TABS_KEPT)

    def _connected(self, client_id: int) -> bool:
        # viser removes a client from its table before it runs the disconnect callbacks.
        return self.server is None or client_id in self.server.get_clients()

    def connect(self, client: viser.ClientHandle, vessel: str, session_options: dict) -> None:
        install_input_filter(client.gui)
        cid = client.client_id
        with self.lock:
            self._pair(cid, +1)
            self._connecting += 1
        try:
            self._connect(client, cid, vessel, session_options)
        finally:
            with self.lock:
                self._connecting -= 1

    def _connect(self, client: viser.ClientHandle, cid: int, vessel: str, session_options: dict) -> None:
        with self.lock:
            if self.closing or not self._connected(cid):
                return
            full = self.occupied() >= self.max_sessions
            (self.refused if full else self.building).add(cid)
        if full:
            # (a session's page sets its own theme and panels in its first batch; sent here too,
            # they would reach its page as one more change to apply before its controls)
            client.gui.configure_theme(control_width="large", dark_mode=False, show_logo=False)
            client.gui.main_panel.dock_right()
            client.gui.add_markdown(full_message(self.max_sessions))
            with self.lock:
                if not self._connected(cid):
                    self.refused.discard(cid)
            return
        session = None
        try:
            session = Session(client, vessel, **{"staged": True, **session_options})
        finally:
            with self.lock:
                self.building.discard(cid)
                keep = session is not None and not self.closing and self._connected(cid)
                if keep:
                    self.sessions[cid] = session
        if not keep:
            if session is not None:
                self.ghosts_closed += 1
                close_session(session, self.recordings)
            return
        reset_camera(client, session.vessel.look)
        session.start()
        if self.classroom is not None:
            self.classroom.join(session)

    def disconnect(self, client_id: int) -> None:
        with self.lock:
            self._pair(client_id, -1)
            session = self.sessions.pop(client_id, None)
            self.refused.discard(client_id)
        if self.classroom is not None:
            self.classroom.leave(client_id)
        if session is not None:
            close_session(session, self.recordings)

    def close_all(self) -> int:
        """Refuse new tabs, then stop and save every open one; how many were closed."""
        with self.lock:
            self.closing = True
            sessions = list(self.sessions.values())
            self.sessions.clear()
        for session in sessions:
            close_session(session, self.recordings)
        return len(sessions)


#: Signals that stop a blocking ``serve``: Ctrl-C, ``kill`` / systemd / docker, a closed terminal.
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))


class _StopRequested(Exception):
    """Raised in the main thread by the first stop signal."""


def serve_until_signal(server: viser.ViserServer, ready: str | None = None) -> int:
    """Serve until SIGINT, SIGTERM or SIGHUP, then save every open tab's recording and stop.

    The first signal stops gracefully (:func:`shutdown`: no new tabs, each
    open tab's whole recording written, spilled part included); a second
    one while that runs exits at once (status 128 + signal number). ``ready``
    is printed once the handlers are in place (a signal from then on stops
    gracefully). Returns the number of tabs that were still open.
    """
    stopping = threading.Event()

    def on_signal(signum, _frame):
        if stopping.is_set():
            os._exit(128 + signum)  # the user asked twice: nothing more is waited for
        stopping.set()
        raise _StopRequested(signum)

    previous = {}
    try:
        for sig in STOP_SIGNALS:
            previous[sig] = signal.signal(sig, on_signal)
    except ValueError:  # not the main thread: Ctrl-C (KeyboardInterrupt) is all there is
        pass
    try:
        if ready:  # inside the try: a signal that lands while this is printed still stops gracefully
            print(ready, flush=True)
        while True:
            time.sleep(3600)
    except (_StopRequested, KeyboardInterrupt):
        stopping.set()
    finally:
        tabs = getattr(server, "workbench_tabs", None)
        n_open = len(tabs.sessions) if tabs is not None else 0
        print(f"Nomoto Workbench: stopping; saving {n_open} open tab(s) (signal again to quit at once)",
              flush=True)
        try:
            shutdown(server)
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
    return n_open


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
    tabs = getattr(server, "workbench_tabs", None)
    if tabs is not None:
        tabs.close_all()
    stop_guarded(server)
    thaw_start_objects()
