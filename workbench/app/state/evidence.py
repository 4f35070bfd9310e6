"""Evidence checks of one session, off the simulation loop: a coverage check and the model quality.

Two kinds of work, one at a time, each on its own thread like
:class:`~workbench.app.state.jobs.IdentifyJob`, computed by the core's
:mod:`workbench.identification.quality.evidence`:

* **coverage** — "repeat N times": the true ship the last identification's data were
  simulated with is simulated again with the tab's excitation, gear, autopilot,
  environment and sensors, over as many samples, with N new noise seeds
  (:func:`coverage_plan`); each log is identified with the same method and options, and
  the table counts how often each 95 % interval held the truth, beside the binomial band;
* **quality** — the last result's held-out innovations: their autocorrelation and their
  cross-correlation with the rudder, with the confidence band, and the free run of every
  structure fitted alone to the same log with its fit %.

The worker posts an :class:`EvidenceOutcome`; :meth:`EvidenceJob.poll` says how far it
is (runs done of N) or hands the outcome over once. Nothing here touches the page.
"""

from __future__ import annotations

import threading
import time
import traceback
from dataclasses import dataclass

import numpy as np

from workbench.errors import WorkbenchError
from workbench.app.state.text import escape_markdown
from workbench.app.state.process_settings import job_window

#: Sensor seeds of the coverage runs start here (the live recording draws block 0 upwards).
COVERAGE_SEED = 10_000
#: Most runs one coverage check may have.
MAX_RUNS = 200
#: The structures the model-quality view always compares.
COMPARED = ("first-order", "nonlinear", "second-order")


@dataclass(frozen=True)
class EvidenceOutcome:
    kind: str  # "coverage" or "quality"
    elapsed_s: float
    data: dict | None = None
    markdown: str = ""
    error: str | None = None


class _Cancelled(Exception):
    pass


class EvidenceJob:
    """The evidence thread of one session: what runs, how far it is, what it found."""

    def __init__(self, name: str = "workbench-evidence"):
        self._name = name
        self._lock = threading.Lock()
        self._kind: str | None = None
        self._done = (0, 0)
        self._started = 0.0
        self._outcome: EvidenceOutcome | None = None
        self._cancelled = False
        self._thread: threading.Thread | None = None

    @property
    def running(self) -> bool:
        with self._lock:
            return self._kind is not None

    def start(self, kind: str, work) -> bool:
        """Run ``work(progress)`` (returns (data, markdown)) in the background; False while one runs."""
        with self._lock:
            if self._kind is not None:
                return False
            self._kind, self._done, self._outcome = kind, (0, 0), None
            self._started = time.monotonic()
            self._thread = threading.Thread(target=self._run, args=(kind, work), daemon=True, name=self._name)
            self._thread.start()
            return True

    def _progress(self, done: int, total: int) -> None:
        with self._lock:
            if self._cancelled:
                raise _Cancelled()
            self._done = (int(done), int(total))

    def _run(self, kind: str, work) -> None:
        fields: dict = {}
        try:
            with job_window():  # the Identify job's heap and BLAS settings: these are identifications too
                data, markdown = work(self._progress)
            fields = {"data": data, "markdown": markdown}
        except _Cancelled:
            pass
        except WorkbenchError as exc:
            fields = {"error": f"**{kind.capitalize()} check failed:** {escape_markdown(str(exc))}"}
        except Exception as exc:  # a bug must not take the session down
            traceback.print_exc()
            fields = {"error": f"**{kind.capitalize()} check failed with an internal error:** "
                               f"{escape_markdown(f'{type(exc).__name__}: {exc}')}"}
        with self._lock:
            if not self._cancelled:
                self._outcome = EvidenceOutcome(kind, time.monotonic() - self._started, **fields)
            self._kind = None

    def poll(self):
        """("working", kind, done, total, elapsed s), ("done", outcome) once per finished job, or None."""
        with self._lock:
            if self._outcome is not None:
                outcome, self._outcome = self._outcome, None
                return "done", outcome
            if self._kind is not None:
                return ("working", self._kind, *self._done, time.monotonic() - self._started)
            return None

    def cancel(self) -> None:
        """The tab is gone: a running check stops at its next run and posts nothing."""
        with self._lock:
            self._cancelled = True
            self._outcome = None


# --------------------------------------------------------------------------- coverage

def coverage_plan(request, settings, excitation):
    """(make_log(seed), truth, identify_log(log)) of a coverage check of ``request``'s identification.

    ``request``: the :class:`~workbench.app.state.jobs.Request` identified last (its nominal
    ship, its log's length and Δt, its method and options); ``settings`` and ``excitation``:
    the tab's. Run ``i`` draws sensor seed ``COVERAGE_SEED + i``.
    """
    from workbench.identification import identify
    from workbench.simulation import run as simulation

    if request.nominal is None:
        raise WorkbenchError("the coverage check needs a recording of a simulated Nomoto ship (an uploaded log, or "
                            "the 3-DOF hull, has no true K, T1, T2, T3 to cover)")
    params, n, dt = request.nominal, len(request.log), float(request.log.dt)
    duration = n * dt
    limits, autopilot, environment = settings.limits(), settings.autopilot(), settings.environment()

    def make_log(seed: int):
        return simulation.run(params, excitation, duration, dt, sensor=settings.sensor(COVERAGE_SEED + seed),
                              limits=limits, autopilot=autopilot, environment=environment, allow_unstable=True)[1]

    truth = {k: float(getattr(params, k)) for k in ("K", "T1", "T2", "T3")}
    return make_log, truth, lambda log: identify(log, request.method, request.options)


def coverage_work(request, settings, excitation, n: int):
    """The job's work: :func:`~workbench.identification.quality.evidence.coverage_check` of ``n`` runs."""
    from workbench.identification.quality.evidence import coverage_check

    if not 1 <= int(n) <= MAX_RUNS:
        raise WorkbenchError(f"the coverage check takes 1 to {MAX_RUNS} runs, got {n}")
    make_log, truth, identify_log = coverage_plan(request, settings, excitation)

    log = request.log
    setup = (f"{len(log)} samples at Δt = {log.dt:g} s of {excitation.describe()}; heading noise σ "
             f"{settings.heading_noise_deg:g}°, rudder noise σ {settings.rudder_noise_deg:g}°, outliers "
             f"{settings.outliers_percent:g} %, sensor seeds {COVERAGE_SEED}–{COVERAGE_SEED + int(n) - 1}")

    def work(progress):
        out = coverage_check(make_log, truth, int(n), identify_log, progress=progress)
        return out, coverage_markdown(out, truth, request.method) + f"  \nEach run: {escape_markdown(setup)}"
    return work


def coverage_markdown(out: dict, truth: dict, method: str) -> str:
    """The coverage table: per parameter, how many of N intervals held the truth, and the verdict."""
    n, (lo, hi) = out["n"], out["band"]
    structures = ", ".join(f"{name} {count}" for name, count in out["structures"].items())
    lines = [f"**Coverage check:** {n} re-simulations of the true ship, each identified with **{method}**; "
             f"a calibrated 95 % interval holds the truth in {lo}–{hi} of {n} runs (95 % binomial band).", "",
             "| parameter | true | covered | share | calibrated |", "|---|---|---|---|---|"]
    for name, count in out["covered"].items():
        ok = "yes" if out["calibrated"][name] else ("**no: too wide**" if count > hi else "**no**")
        lines.append(f"| {name} | {truth[name]:.5g} | {count} / {n} | {100.0 * count / n:.0f} % | {ok} |")
    lines += ["", f"Structures chosen: {structures}"]
    return "\n".join(lines)


# --------------------------------------------------------------------------- model quality

def quality_work(result, log, options):
    """The job's work: residual correlations of ``result`` and every structure's free run on ``log``."""
    from workbench.identification.quality.evidence import STRUCTURE_METHODS, compare_structures, model_quality

    if result.overlay is None:
        raise WorkbenchError("the result has no free run to take residuals from")

    def work(progress):
        quality = model_quality(result, log)
        names = list(COMPARED)
        if result.structure not in names and result.structure in STRUCTURE_METHODS:
            names.append(result.structure)  # the identified one, when it is none of the three
        rows = compare_structures(log, options, tuple(names), known=result, progress=progress)
        data = {"quality": quality, "structures": [{k: v for k, v in r.items() if k != "result"} for r in rows]}
        return data, quality_markdown(quality, rows, result)
    return work


def quality_markdown(quality: dict, rows: list, result) -> str:
    """Residual-test summary and the table of structures (fit % on the validation window)."""
    conf = 100.0 * quality["confidence"]
    lags = quality["lags"]
    cross = quality["cross_outside"]
    lines = [f"**Model quality** of the {escape_markdown(result.structure)} model on the held-out "
             f"{quality['samples']} samples: {conf:g} % band ±{quality['band']:.3g}; residual autocorrelation "
             f"outside it at **{quality['auto_outside']}** of {int(np.sum(lags != 0))} lags ≠ 0, input–residual "
             f"cross-correlation at **{cross}** of {lags.size} lags (a model that leaves nothing in the data: "
             f"about {100 - conf:g} % of them).", "",
             "| structure | validation fit | held-out free run (selection) | BIC (selection) |", "|---|---|---|---|"]
    chosen = {r["structure"]: r for r in (result.selection or {}).get("rows") or []}
    for row in rows:
        name = row["structure"]
        mark = " (identified)" if name == result.structure else ""
        if "error" in row:
            lines.append(f"| {name} | not fitted: {escape_markdown(row['error'])} | — | — |")
            continue
        sel = chosen.get(name, {})
        held = sel.get("heading_fit_held_out_anchored_percent")
        bic = sel.get("bic")
        lines.append(f"| {name}{mark} | {_percent(row['fit_percent'])} | {_percent(held)} | "
                     f"{'—' if bic is None else f'{bic:.1f}'} |")
    q = max((row.get("decimated_by", 1) for row in rows if "error" not in row), default=1)
    if q > 1:
        lines += ["", f"A long log: the structures not identified were fitted on every {q}th sample of the low-passed "
                      f"log, as **auto** fits it; every validation fit is scored on all the samples."]
    return "\n".join(lines)


def _percent(value) -> str:
    return "—" if value is None or not np.isfinite(value) else f"{value:.2f} %"
