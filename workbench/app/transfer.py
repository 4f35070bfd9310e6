"""Logs in and out of a tab: the CSV download, the results download, the guarded upload.

Downloads: the log is formatted by :func:`csv_bytes` (the core writer's
exact text, ``%.12g``, but formatted in C by one ``%`` per block of rows
instead of ``np.savetxt``'s per-row Python loop) and the page says what it
is sending.

Uploads: viser's client announces a file (name, size, part count) before
sending its parts, and viser buffers every part in memory before calling
``on_upload``. :func:`guard_uploads` hooks that announcement (viser 1.1.1's
``FileTransferStartUpload`` handler list, which runs ours after its own):
any new attempt clears the previous upload and status at once, and a file
declared over :data:`MAX_UPLOAD_BYTES` is dropped from viser's buffers
before its first part arrives; parts that overrun the limit (a client that
lies about the size) drop the transfer too. The content is then read by
the core's reader; every failure becomes one escaped line in the page.
"""

from __future__ import annotations

import json

import numpy as np

from workbench.data.logio import read_log_csv
from workbench.app.state.settings import SOURCES
from workbench.app.state.text import escape_markdown

#: Largest upload accepted (a 2 h log at 50 Hz with all five columns is ~20 MB).
MAX_UPLOAD_BYTES = 30 * 1024 * 1024
#: Rows formatted per ``%`` call (bounds the temporary tuple of Python floats).
_ROWS_PER_BLOCK = 20_000


# ------------------------------------------------------------------ out

def csv_columns(log) -> dict:
    """The columns :func:`workbench.data.logio.write_log_csv` writes, in degrees, by header name."""
    columns = {"time_s": log.t, "heading_deg": np.rad2deg(log.heading), "rudder_deg": np.rad2deg(log.rudder)}
    if log.rudder_cmd is not None:
        columns["rudder_cmd_deg"] = np.rad2deg(log.rudder_cmd)
    if log.heading_set is not None and np.all(np.isfinite(log.heading_set)):
        columns["heading_set_deg"] = np.rad2deg(log.heading_set)
    return columns


def csv_bytes(log) -> bytes:
    """The CSV file of ``log``, byte for byte what ``logio.log_to_csv_bytes`` gives, ~2× faster."""
    columns = csv_columns(log)
    table = np.column_stack([np.asarray(c, dtype=float) for c in columns.values()])
    row = ",".join(["%.12g"] * table.shape[1]) + "\n"
    parts = [(",".join(columns) + "\n").encode()]
    for start in range(0, len(table), _ROWS_PER_BLOCK):
        block = table[start:start + _ROWS_PER_BLOCK]
        parts.append(((row * len(block)) % tuple(block.ravel().tolist())).encode())
    return b"".join(parts)


def send_log(session, client) -> None:
    """Send the recording chosen in 'Identify from' (since the last change, or all) as CSV."""
    with session.lock:
        record = session.record
        start = record.segment_start() if session.settings.source == SOURCES[0] else 0
        log = record.to_log(start, {"source": "workbench recording", "vessel": session.params.name})
        vessel = session.vessel
    status = session.controls.upload_status
    if len(log) < 2:
        status.content = "**Nothing recorded yet.**"
        return
    status.content = f"Preparing the log: {len(log):,} samples…"
    content = csv_bytes(log)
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

def guard_uploads(gui, handle, on_start) -> None:
    """Call ``on_start(name, declared bytes) -> bool`` when a file starts arriving at ``handle``;
    False, or parts beyond :data:`MAX_UPLOAD_BYTES`, drop the transfer from viser's buffers."""
    from viser import _messages

    states = gui._current_file_upload_states
    uuid = handle._impl.uuid

    def started(_client_id, message) -> None:
        if message.source_component_uuid != uuid:
            return
        if not on_start(message.filename, int(message.size_bytes)):
            states.pop(message.transfer_uuid, None)

    def part(_client_id, message) -> None:
        state = states.get(message.transfer_uuid)
        if state is not None and message.source_component_uuid == uuid and \
                state["transferred_bytes"] > min(state["total_bytes"], MAX_UPLOAD_BYTES):
            states.pop(message.transfer_uuid, None)
            on_start(state["filename"], MAX_UPLOAD_BYTES + 1)

    gui._websock_interface.register_handler(_messages.FileTransferStartUpload, started)
    gui._websock_interface.register_handler(_messages.FileTransferPart, part)


def too_large(name: str, size: int) -> str:
    return (f"**{escape_markdown(name)} not loaded:** {size / 2**20:.1f} MB is over the "
            f"{MAX_UPLOAD_BYTES / 2**20:.0f} MB limit.")


def upload_started(session, name: str, size: int) -> bool:
    """A new upload attempt: forget the previous file at once; refuse one that is too large."""
    with session.lock:
        session.uploaded = None
    status = session.controls.upload_status
    if size > MAX_UPLOAD_BYTES:
        status.content = too_large(name, size)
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
