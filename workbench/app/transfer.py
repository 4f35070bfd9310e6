"""Logs in and out of a tab: the CSV download, the results download, the guarded upload.

Downloads: the log is formatted by the core's one writer,
:func:`workbench.data.logio.log_to_csv_bytes`, and the page says what it is sending.

Uploads: viser's client announces a file (name, size, part count) before
sending its parts, and viser buffers every part in memory before calling
``on_upload``. :func:`guard_uploads` puts a check in front of viser's own
handlers of that announcement and of each part (viser 1.1.1's handler
lists): any new attempt clears the previous upload, status and unfinished
transfer of the tab at once; a file declared over :data:`MAX_UPLOAD_BYTES`,
or one that would take all tabs' unfinished uploads past
:data:`MAX_IN_FLIGHT_BYTES`, is refused before viser keeps a byte of it;
a part that overruns the declared size or the limit (a client that lies
about the size) drops the transfer before it is buffered. The content is then read by
the core's reader; every failure becomes one escaped line in the page.
"""

from __future__ import annotations

import json
import weakref


from workbench.data.logio import UPLOAD_LIMIT_BYTES, log_to_csv_bytes, read_log_csv
from workbench.app.state.recording_meta import recording_meta
from workbench.app.state.settings import SOURCES
from workbench.app.state.text import escape_markdown

#: Largest upload accepted (a 2 h log at 50 Hz with all five columns is ~20 MB): the log reader's.
MAX_UPLOAD_BYTES = UPLOAD_LIMIT_BYTES
#: Unfinished uploads of all tabs together, bytes (declared sizes: reserved before any part arrives).
MAX_IN_FLIGHT_BYTES = 3 * MAX_UPLOAD_BYTES


# ------------------------------------------------------------------ out

def send_log(session, client) -> None:
    """Send the recording chosen in 'Identify from' (since the last change, or all) as CSV."""
    with session.lock:
        record = session.live.record
        start = record.segment_start() if session.settings.source == SOURCES[0] else 0
        log = record.to_log(start, recording_meta(session.live, session.settings, start))
        vessel = session.vessel.key
    status = session.controls.upload_status
    if len(log) < 2:
        status.content = "**Nothing recorded yet.**"
        return
    status.content = f"Preparing the log: {len(log):,} samples…"
    content = log_to_csv_bytes(log)
    name = f"nomoto_{vessel}_{log.t[-1] - log.t[0]:.0f}s.csv"
    client.send_file_download(name, content, save_immediately=True)
    status.content = f"Sent **{name}** ({len(content) / 2**20:.1f} MB, {len(log):,} samples)."


def send_results(session, client) -> None:
    payload = session.result_payload
    if payload is None:
        return
    content = json.dumps(payload, indent=2, default=str).encode()
    client.send_file_download(f"nomoto_{payload['method']}_results.json", content, save_immediately=True)


# ------------------------------------------------------------------ in

#: Every tab's GUI that has a guarded upload button (their transfers count against the server's bound).
_GUARDED = weakref.WeakSet()


def in_flight_bytes(states: dict) -> int:
    """Bytes reserved by unfinished transfers: each one's declared size, or what arrived if more."""
    return sum(max(int(s["total_bytes"]), int(s["transferred_bytes"])) for s in list(states.values()))


def server_in_flight_bytes() -> int:
    """Bytes reserved by every tab's unfinished uploads in this process."""
    return sum(in_flight_bytes(gui._current_file_upload_states) for gui in list(_GUARDED))


def guard_uploads(gui, handle, on_start) -> None:
    """Check each file that starts arriving at ``handle`` before viser buffers any of it.

    Runs in front of viser's own handlers (the interface calls them in list
    order). A tab has at most one transfer in flight: a new one drops the
    others. ``on_start(name, declared bytes) -> bool`` then decides; False,
    or a part that would take the transfer past its declared size or
    :data:`MAX_UPLOAD_BYTES`, drops it. A dropped message is made to name
    no component or transfer, so viser's handler ignores it.
    """
    from viser import _messages

    states = gui._current_file_upload_states
    uuid = handle._impl.uuid
    _GUARDED.add(gui)

    def started(_client_id, message) -> None:
        if message.source_component_uuid != uuid:
            return
        states.clear()  # this tab's earlier, unfinished transfer (one upload button a tab)
        size = int(message.size_bytes)
        if size < 0 or not on_start(message.filename, size):
            message.source_component_uuid = ""

    def part(_client_id, message) -> None:
        state = states.get(message.transfer_uuid)
        if state is None or message.source_component_uuid != uuid:
            return
        if state["transferred_bytes"] + len(message.content) > min(int(state["total_bytes"]), MAX_UPLOAD_BYTES):
            states.pop(message.transfer_uuid, None)
            message.transfer_uuid = ""
            on_start(state["filename"], MAX_UPLOAD_BYTES + 1)

    handlers = gui._websock_interface._incoming_handlers
    handlers.setdefault(_messages.FileTransferStartUpload, []).insert(0, started)
    handlers.setdefault(_messages.FileTransferPart, []).insert(0, part)


def too_large(name: str, size: int) -> str:
    return (f"**{escape_markdown(name)} not loaded:** {size / 2**20:.1f} MB is over the "
            f"{MAX_UPLOAD_BYTES / 2**20:.0f} MB limit.")


def upload_started(session, name: str, size: int) -> bool:
    """A new upload attempt: forget the previous file at once; refuse one that is too large,
    or one that would take the server's unfinished uploads past :data:`MAX_IN_FLIGHT_BYTES`."""
    with session.lock:
        session.uploaded = None
    status = session.controls.upload_status
    if size > MAX_UPLOAD_BYTES:
        status.content = too_large(name, size)
        return False
    if server_in_flight_bytes() + size > MAX_IN_FLIGHT_BYTES:
        status.content = (f"**{escape_markdown(name)} not loaded:** the workbench is receiving other "
                          f"tabs' uploads; try again in a minute.")
        return False
    status.content = f"Receiving **{escape_markdown(name)}** ({size / 2**20:.1f} MB)…"
    return True


def upload_finished(session, file) -> None:
    """Read an uploaded file with the core's reader; the page says what happened, in one line."""
    status = session.controls.upload_status
    with session.lock:
        session.uploaded = None
    if len(file.content) > MAX_UPLOAD_BYTES:
        status.content = too_large(file.name, len(file.content))
        return
    log, message = read_upload(file.name, file.content)
    if log is None:
        status.content = message
        return
    with session.lock:
        session.uploaded = (log, file.name)
    status.content = message
    session.controls.source.value = SOURCES[2]


def read_upload(name: str, content: bytes):
    """(log, Markdown message) for an uploaded file; (None, why not) when it is not a usable log."""
    try:
        # Universal newlines, as the CLI reads a file from disk: CR-only (old Mac) logs load too.
        log = read_log_csv(content.replace(b"\r\n", b"\n").replace(b"\r", b"\n"))
    except Exception as exc:  # noqa: BLE001 - a file must never take the handler down
        reason = str(exc) if exc.args else type(exc).__name__
        return None, f"**{escape_markdown(name)} not loaded:** {escape_markdown(reason)}"
    return log, (f"Loaded **{escape_markdown(name)}**: {len(log)} samples, Δt {log.dt:g} s, "
                 f"{log.t[-1] - log.t[0]:.1f} s. 'Identify from' is set to the upload; "
                 f"press **Identify** in the Identify tab.")
