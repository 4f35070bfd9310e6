"""The evidence checks wired into a session: buttons start jobs, the loop thread draws them.

:class:`Evidence` keeps the last successful identification (its result and
request), starts :class:`~workbench.app.state.evidence.EvidenceJob` work from
the Validation tab's buttons (callbacks only take copies under the session
lock, start the job and poke the loop), and draws the job's state from the
loop thread (:meth:`Evidence.push`), the only writer of the page.
"""

from __future__ import annotations

from workbench.errors import WorkbenchError
from workbench.app.state.evidence import EvidenceJob, coverage_work, quality_work
from workbench.app.state.text import escape_markdown


class Evidence:
    """Coverage check and model quality of one session."""

    def __init__(self, session):
        self.session = session
        self.view = session.page.validation.evidence
        self.job = EvidenceJob(f"workbench-evidence-{session.client_id}")
        self.last = None  # (result, request) of the last successful identification
        self._message = None  # a refusal to show, drawn by the loop thread
        self.view.coverage.on_click(lambda _: self.start_coverage())
        self.view.quality.on_click(lambda _: self.start_quality())

    def start_coverage(self, n: int | None = None) -> bool:
        """Start "repeat N times" on the last identification; False when it could not start."""
        s = self.session
        with s.lock:
            if self.last is None or self.job.running:
                return False
            try:
                runs = _whole_number(self.view.runs.value if n is None else n)
                work = coverage_work(self.last[1], s.settings, s.live.excitation, runs)
            except WorkbenchError as exc:
                return self._refuse(exc)
            return self._start("coverage", work)

    def start_quality(self) -> bool:
        """Start the model-quality views of the last result; False when they could not start."""
        s = self.session
        with s.lock:
            if self.last is None or self.job.running:
                return False
            result, request = self.last
            try:
                work = quality_work(result, request.log, request.options)
            except WorkbenchError as exc:
                return self._refuse(exc)
            return self._start("quality", work)

    def _start(self, kind: str, work) -> bool:
        self.view.coverage.disabled = self.view.quality.disabled = True
        started = self.job.start(kind, work)
        self.session.poke()
        return started

    def _refuse(self, exc) -> bool:
        self._message = f"**Cannot check:** {escape_markdown(str(exc))}"
        self.session.poke()
        return False

    def push(self, outcome) -> None:
        """Loop thread, after the page's push: note a new result, draw the job's state."""
        if outcome is not None and outcome.error is None:
            self.last = (outcome.result, outcome.request)
            self.view.ready()
        message, self._message = self._message, None
        if message is not None:
            self.view.status.content = message
        state = self.job.poll()
        if state is not None:
            self.view.show_job(state)

    def cancel(self) -> None:
        self.job.cancel()


def _whole_number(value) -> int:
    """The number of runs the box holds, or a WorkbenchError saying what it holds instead."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = float("nan")
    if not number.is_integer():
        raise WorkbenchError(f"the number of runs must be a whole number, got {value!r}")
    return int(number)
