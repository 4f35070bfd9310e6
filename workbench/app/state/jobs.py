"""One identification at a time, off the simulation loop: its thread, its phase, its outcome.

An :class:`IdentifyJob` owns the worker thread of one session and the
state the page shows about it. The worker never touches the page: it
computes (article §3.3 or the project's methods, then the overlay series,
the metrics of Eq. 32–33 and the results table) and posts an
:class:`Outcome`; then, on the same thread, the evidence drawn below them
(the Bode and pole–zero band, :class:`Later`), so the table and the overlay
never wait for it. The session's loop is the only writer of the status
line, and it reads the job through :meth:`IdentifyJob.poll`, which
returns "working" or the finished outcome (once) from one locked state,
so a late "Working…" can never overwrite "Done". While it computes, the
process's heap and BLAS settings suit one large job
(:func:`~workbench.app.state.process_settings.job_window`).
"""

from __future__ import annotations

import threading
import time
import traceback
from dataclasses import dataclass

from workbench.errors import WorkbenchError
from workbench.identification import identify
from workbench.app.state import results
from workbench.app.state.process_settings import job_window
from workbench.app.state.text import escape_markdown


@dataclass(frozen=True)
class Request:
    """What to identify: a log (copied out of the recording), the method and its options."""

    log: object
    method: str
    options: object
    nominal: object  # NomotoParams the data were simulated with, or None (uploaded file, 3-DOF hull)
    source: str  # what the data are, as the page says it


@dataclass(frozen=True)
class Outcome:
    """A finished job: either a result with everything the page shows, or an error message."""

    elapsed_s: float
    request: Request
    result: object = None
    series: dict | None = None
    metrics: dict | None = None
    markdown: str = ""
    payload: dict | None = None
    error: str | None = None
    later: "Later | None" = None  # computed after the outcome is posted


class Later:
    """Work the page draws after a result's table and overlay: run once, read from any thread."""

    def __init__(self, work):
        self._work = work
        self._done = threading.Event()
        self.value = None
        self.error: str | None = None

    def run(self) -> None:
        try:
            self.value = self._work()
        except Exception as exc:  # the table is up already: say what failed below it
            traceback.print_exc()
            self.error = f"{type(exc).__name__}: {exc}"
        finally:
            self._done.set()

    def ready(self) -> bool:
        return self._done.is_set()

    def wait(self, timeout: float | None = None) -> bool:
        return self._done.wait(timeout)


def run_request(request: Request) -> dict:
    """Identify, then build the overlays, metrics, table and JSON payload (no GUI, no session)."""
    result = identify(request.log, request.method, request.options)
    series = results.overlay_series(result, request.log, request.options)
    mets = results.complete_metrics(results.validation_metrics(result, series), series, request.log,
                                    request.options, result)
    return {"result": result, "series": series, "metrics": mets,
            "markdown": results.results_markdown(result, request.nominal, mets, escape_markdown(request.source),
                                                 len(request.log)),
            "payload": results.results_payload(result, request.nominal, mets, request.source, request.log),
            "later": Later(lambda: results.frequency_pair(result, request.nominal))}


class IdentifyJob:
    """The identification thread of one session and what it has to say."""

    def __init__(self, name: str = "workbench-identify"):
        self._name = name
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None
        self._request: Request | None = None
        self._started = 0.0
        self._outcome: Outcome | None = None
        self._cancelled = False

    def start(self, request: Request, work=run_request) -> bool:
        """Start ``work(request)`` in the background; False (nothing started) while one runs."""
        with self._lock:
            if self._request is not None:
                return False
            self._request = request
            self._outcome = None
            self._started = time.monotonic()
            self._thread = threading.Thread(target=self._run, args=(request, work), daemon=True, name=self._name)
            self._thread.start()
            return True

    def _run(self, request: Request, work) -> None:
        # Heap blocks and one BLAS thread while the job computes: the server's pinned mmap
        # threshold otherwise costs a 2 h job ~2 s of page faults (process_settings).
        with job_window():
            self._compute(request, work)

    def _compute(self, request: Request, work) -> None:
        fields: dict = {}
        try:
            fields = work(request)
        except WorkbenchError as exc:
            fields = {"error": f"**Identification failed:** {escape_markdown(str(exc))}"}
        except Exception as exc:  # an identifier bug must not take the session down
            traceback.print_exc()
            fields = {"error": f"**Identification failed with an internal error:** "
                               f"{escape_markdown(f'{type(exc).__name__}: {exc}')}"}
        with self._lock:
            if not self._cancelled:
                self._outcome = Outcome(time.monotonic() - self._started, request, **fields)
            self._request = None  # running ends in the same step that posts the outcome
            cancelled = self._cancelled
        later = fields.get("later")
        if later is not None and not cancelled:
            later.run()

    @property
    def running(self) -> bool:
        with self._lock:
            return self._request is not None

    def poll(self):
        """("working", request, elapsed s), ("done", outcome) once per finished job, or None."""
        with self._lock:
            if self._outcome is not None:
                outcome, self._outcome = self._outcome, None
                return "done", outcome
            if self._request is not None:
                return "working", self._request, time.monotonic() - self._started
            return None

    def cancel(self) -> None:
        """The tab is gone: a running job finishes on its own and its outcome is dropped."""
        with self._lock:
            self._cancelled = True
            self._outcome = None

    def join(self, timeout: float | None = None) -> None:
        thread = self._thread
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout)


def request_for(live, settings, uploaded) -> Request:
    """The identification request for the data chosen in 'Identify from' (call under the session lock).

    ``live``: the session's :class:`~workbench.app.state.live.LiveLoop`; ``uploaded``:
    (log, file name) of the last good upload, or None. The log is copied out
    of the recording, so the job never reads live buffers.
    """
    from workbench.identification import IdentifyOptions
    from workbench.data.logio import MIN_SAMPLES
    from workbench.app.state.settings import SOURCES
    from workbench.app.state.recording_meta import recording_meta

    # The identification's own ESO bandwidth (the article's 45 rad/s), never the Observer tab's.
    options = IdentifyOptions(eso_discretisation=settings.discretisation)
    if settings.source == SOURCES[2]:
        if uploaded is None:
            raise WorkbenchError("no file uploaded yet: use 'Upload log CSV' in the Identify tab")
        log, name = uploaded
        return Request(log, settings.method, options, None, f"uploaded file {name}")
    record = live.record
    start = record.segment_start() if settings.source == SOURCES[0] else 0
    if len(record) - start < MIN_SAMPLES:
        raise WorkbenchError(f"only {len(record) - start} samples recorded since the last change; "
                             f"need at least {MIN_SAMPLES} ({MIN_SAMPLES * live.dt:g} s): let it run longer")
    params = live.params
    meta = recording_meta(live, settings, start)
    if settings.source == SOURCES[0]:
        what = "the recording since the last change"
    else:
        what = "the whole recording" + (" (several parameter sets!)" if len(record.segments) > 1 else "")
    # (the gear the simulator ran, its lag included, travels in the log's metadata: recording_meta)
    # The 3-DOF hull has no K, T1, T2, T3 of its own: nothing to tick the identified ones against.
    nominal = None if settings.uses_hull(live.vessel.key) else params
    return Request(record.to_log(start, meta), settings.method, options, nominal, what)
