"""Identify and data in/out for a :class:`~workbench.app.session.Session`.

Identification runs in its own thread (one job at a time per session) so
the simulation loop and the page stay responsive; its result, or the
error that stopped it, is shown in the page. A job whose tab closed
finishes silently. Logs go out as CSV in the ``identify`` schema and come
in through an upload that is size-checked and validated by the core's
reader.
"""

from __future__ import annotations

import json
import threading
import time
import traceback

from ..errors import WorkbenchError
from ..identification import IdentifyOptions, identify
from ..logio import MIN_SAMPLES, log_to_csv_bytes, read_log_csv
from . import results
from .controls import SOURCES

#: Largest upload accepted (a 2 h log at 50 Hz with all five columns is ~20 MB).
MAX_UPLOAD_BYTES = 30 * 1024 * 1024


class IdentifyAndDataMixin:
    """Needs ``controls``, ``lock``, ``record``, ``params``, ``vessel``, ``dt``, ``excitation``,
    ``_sensor()``, ``validation`` and the job fields the session initialises."""

    # ------------------------------------------------------------------ identification

    def identification_input(self):
        """(log, nominal params or None, description) for the data chosen in 'Identify from'."""
        source = self.controls.source.value
        with self.lock:
            if source == SOURCES[2]:
                if self.uploaded is None:
                    raise WorkbenchError("no file uploaded yet: use 'Upload log CSV' in the Data tab")
                log, name = self.uploaded
                return log, None, f"uploaded file {name}"
            start = self.record.segment_start() if source == SOURCES[0] else 0
            if len(self.record) - start < MIN_SAMPLES:
                raise WorkbenchError(f"only {len(self.record) - start} samples recorded since the last change; "
                                     f"need at least {MIN_SAMPLES} ({MIN_SAMPLES * self.dt:g} s): let it run longer")
            meta = {"source": "workbench recording", "vessel": self.params.name, "params": self.params.as_dict(),
                    "excitation": self.excitation.describe(), "sensor": self._sensor(0).describe()}
            mixed = source == SOURCES[1] and len(self.record.segments) > 1
            what = "the whole recording" + (" (several parameter sets!)" if mixed else "")
            return self.record.to_log(start, meta), self.params, what if source == SOURCES[1] else \
                "the recording since the last change"

    def start_identification(self) -> bool:
        """Start an identification job unless one is running; False when none was started."""
        c = self.controls
        with self.lock:
            if self._job is not None:
                return False
            try:
                log, nominal, source = self.identification_input()
            except WorkbenchError as exc:
                c.identify_status.content = f"**Cannot identify:** {exc}"
                return False
            options = IdentifyOptions(eso_omega0=float(c.omega0.value), eso_discretisation=c.discretisation.value,
                                      T_m=nominal.T_m if nominal is not None else None)
            method = c.method.value
            self._job_text = f"Identifying {len(log)} samples of {source} with {method}…"
            self._job_started = time.monotonic()
            self._job = threading.Thread(target=self._identify_job, args=(log, method, options, nominal, source),
                                         daemon=True, name="workbench-identify")
            c.identify.disabled = True
            c.progress.value = 0.0
            c.progress.visible = True
            c.identify_status.content = f"**Working:** {self._job_text}"
            self._job.start()
            return True

    @property
    def identifying(self) -> bool:
        return self._job is not None

    def _identify_job(self, log, method, options, nominal, source) -> None:
        c = self.controls
        outcome = None
        message = None
        try:
            result = identify(log, method, options)
            series = results.overlay_series(result, log, options)
            mets = results.validation_metrics(result, series)
            outcome = (result, series, mets)
        except WorkbenchError as exc:
            message = f"**Identification failed:** {exc}"
        except Exception as exc:  # an identifier bug must not take the session down
            traceback.print_exc()
            message = f"**Identification failed with an internal error:** `{type(exc).__name__}: {exc}`"
        if self._stop.is_set():
            self._job = None
            return  # the tab closed while we worked: nothing to show
        try:
            with self.lock:
                if outcome is not None:
                    result, series, mets = outcome
                    self.result = result
                    self.result_payload = results.results_payload(result, nominal, mets, source, log)
                    c.results.content = results.results_markdown(result, nominal, mets, source, len(log))
                    drawn = self.validation.show(series)
                    c.identify_status.content = (f"**Done** in {time.monotonic() - self._job_started:.2f} s; "
                                                 f"overlays: {', '.join(drawn) or 'none'}")
                    c.download_results.disabled = False
                else:
                    c.identify_status.content = message
                c.progress.visible = False
                c.identify.disabled = False
        except Exception:
            if not self._stop.is_set():
                traceback.print_exc()
        finally:
            self._job = None

    # ------------------------------------------------------------------ data in and out

    def log_for_download(self):
        with self.lock:
            start = self.record.segment_start() if self.controls.source.value == SOURCES[0] else 0
            meta = {"source": "workbench recording", "vessel": self.params.name}
            return self.record.to_log(start, meta)

    def _download_log(self, client) -> None:
        log = self.log_for_download()
        if len(log) < 2:
            self.controls.upload_status.content = "**Nothing recorded yet.**"
            return
        name = f"nomoto_{self.vessel}_{log.t[-1] - log.t[0]:.0f}s.csv"
        client.send_file_download(name, log_to_csv_bytes(log), save_immediately=True)

    def _download_results(self, client) -> None:
        if self.result_payload is None:
            return
        content = json.dumps(self.result_payload, indent=2, default=str).encode()
        client.send_file_download(f"nomoto_{self.result_payload['method']}_results.json", content,
                                  save_immediately=True)

    def _on_upload(self) -> None:
        c = self.controls
        file = c.upload.value
        if len(file.content) > MAX_UPLOAD_BYTES:
            c.upload_status.content = (f"**{file.name} not loaded:** {len(file.content) / 2**20:.1f} MB is over "
                                       f"the {MAX_UPLOAD_BYTES / 2**20:.0f} MB limit.")
            return
        try:
            log = read_log_csv(file.content)
        except WorkbenchError as exc:
            c.upload_status.content = f"**{file.name} not loaded:** {exc}"
            return
        with self.lock:
            self.uploaded = (log, file.name)
        c.upload_status.content = (f"Loaded **{file.name}**: {len(log)} samples, Δt {log.dt:g} s, "
                                   f"{log.t[-1] - log.t[0]:.1f} s. 'Identify from' is set to the upload; "
                                   f"press **Identify** in the Identify tab.")
        c.source.value = SOURCES[2]
