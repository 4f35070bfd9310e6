"""The Identify tab's batch: collect uploaded logs, identify them all, show and send the table.

The folder's controls are laid out by :func:`build_batch_controls` (inside
the Identify tab); :class:`BatchIdentify` wires them to a session. Uploads
are guarded like the single upload (:func:`workbench.app.transfer.guard_uploads`:
size declared and checked before viser keeps a byte). "Identify all" runs
:func:`workbench.app.state.batch_uploads.identify_batch` in a job thread of
its own, one at a time, with the method and discretisation the Identify tab
has chosen; the thread writes its progress and then the table.
"""

from __future__ import annotations

import threading
import time
import traceback
from dataclasses import dataclass

import viser

from workbench.errors import one_line
from workbench.app import transfer
from workbench.app.state import batch_uploads
from workbench.app.state.text import escape_markdown

#: Progress line updates per second at most.
PROGRESS_HZ = 4.0


@dataclass
class BatchControls:
    upload: object
    status: object
    run: object
    clear: object
    progress: object
    table: object
    download: object


def build_batch_controls(gui: viser.GuiApi) -> BatchControls:
    with gui.add_folder("Batch: many logs, one table", expand_by_default=False):
        upload = gui.add_upload_button("Add a log CSV (or a zip of CSVs)", icon=viser.Icon.UPLOAD,
                                       mime_type="text/csv,.csv,.zip,application/zip")
        status = gui.add_markdown("Add logs one at a time, or a zip of them; then **Identify all** "
                                  "(the method chosen above, each log on its own).")
        run = gui.add_button("Identify all", icon=viser.Icon.LIST_SEARCH, disabled=True)
        clear = gui.add_button("Clear the batch", icon=viser.Icon.TRASH, disabled=True)
        progress = gui.add_progress_bar(0.0, visible=False, animated=True)
        table = gui.add_markdown("")
        download = gui.add_button("Download table CSV", icon=viser.Icon.DOWNLOAD, disabled=True)
    return BatchControls(upload, status, run, clear, progress, table, download)


class BatchIdentify:
    """A session's batch of uploads and its identification job."""

    def __init__(self, session, controls: BatchControls):
        self.session = session
        self.c = controls
        self.files = batch_uploads.BatchFiles()
        self.results: list[dict] | None = None
        self.rows: list[dict] | None = None
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._cancelled = False
        transfer.guard_uploads(session.gui, controls.upload, self._on_start)
        controls.upload.on_upload(lambda _: self._on_upload())
        controls.run.on_click(lambda _: self.start())
        controls.clear.on_click(lambda _: self.clear())
        controls.download.on_click(lambda e: self._send(e.client or session.client))

    @property
    def running(self) -> bool:
        with self._lock:
            return self._thread is not None

    def _on_start(self, name: str, size: int) -> bool:
        if size > transfer.MAX_UPLOAD_BYTES:
            self.c.status.content = transfer.too_large(name, size)
            return False
        if transfer.server_in_flight_bytes() + size > transfer.MAX_IN_FLIGHT_BYTES:
            self.c.status.content = (f"**{escape_markdown(name)} not added:** the workbench is receiving other "
                                     f"tabs' uploads; try again in a minute.")
            return False
        self.c.status.content = f"Receiving **{escape_markdown(name)}** ({size / 2**20:.1f} MB)…"
        return True

    def _on_upload(self) -> None:
        file = self.c.upload.value
        if len(file.content) > transfer.MAX_UPLOAD_BYTES:
            self.c.status.content = transfer.too_large(file.name, len(file.content))
            return
        self.add(file.name, file.content)

    def add(self, name: str, content: bytes) -> str:
        """Add an upload to the batch (what the upload button does); the line shown."""
        message = self.files.add(name, content)
        self.c.status.content = message
        self._show_count()
        return message

    def _show_count(self) -> None:
        n = len(self.files)
        self.c.run.label = f"Identify all ({n} logs)" if n else "Identify all"
        self.c.run.disabled = self.c.clear.disabled = n == 0 or self.running

    def clear(self) -> None:
        if self.running:
            return
        self.files.clear()
        self.c.status.content = "The batch is empty."
        self._show_count()

    def start(self) -> bool:
        """Identify every log of the batch in the background; False when none started."""
        items = self.files.items()
        with self._lock:
            if self._thread is not None or not items:
                return False
            from workbench.identification import IdentifyOptions

            settings = self.session.settings
            method, options = settings.method, IdentifyOptions(eso_discretisation=settings.discretisation)
            self._thread = threading.Thread(target=self._run, args=(items, method, options), daemon=True,
                                            name=f"workbench-batch-{self.session.client_id}")
            self._cancelled = False
        self.c.run.disabled = self.c.clear.disabled = self.c.download.disabled = True
        self.c.progress.value, self.c.progress.visible = 0.0, True
        self._thread.start()
        return True

    def _run(self, items, method, options) -> None:
        started = time.monotonic()
        last = [0.0]

        def progress(done, total, name):
            now = time.monotonic()
            if now - last[0] >= 1.0 / PROGRESS_HZ or done == 0:
                last[0] = now
                self.c.progress.value = 100.0 * done / total
                self.c.status.content = (f"Identifying **{escape_markdown(name)}** ({done + 1} of {total}, "
                                         f"{now - started:.0f} s)…")

        try:
            results = batch_uploads.identify_batch(items, method, options, progress, lambda: self._cancelled)
            table, error = batch_uploads.table_markdown(results), None
        except Exception as exc:  # noqa: BLE001 - a bug must not leave the batch stuck "running"
            traceback.print_exc()
            results, table, error = None, "", one_line(f"{type(exc).__name__}: {exc}")
        with self._lock:
            self._thread = None
            cancelled = self._cancelled
        if cancelled:
            return
        if results is not None:
            from workbench.studies import batch

            self.results, self.rows = results, batch.table_rows(results)
        self.c.table.content = table
        self.c.progress.visible = False
        self.c.status.content = (f"**Batch failed with an internal error:** {escape_markdown(error)}" if error else
                                 f"Done: {len(results)} logs in {time.monotonic() - started:.1f} s "
                                 f"(method {escape_markdown(method)}).")
        self.c.download.disabled = results is None
        self._show_count()

    def join(self, timeout: float | None = None) -> None:
        thread = self._thread
        if thread is not None:
            thread.join(timeout)

    def _send(self, client) -> None:
        if self.results is not None:
            client.send_file_download("nomoto_batch.csv", batch_uploads.table_csv(self.results),
                                      save_immediately=True)

    def cancel(self) -> None:
        """The tab is gone: a running batch stops after its current log, silently; its logs are dropped."""
        with self._lock:
            self._cancelled = True
        self.files.clear()
        self.results = self.rows = None
