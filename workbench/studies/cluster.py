"""Where independent tasks run: in this process, or as Dask tasks on a local or remote cluster.

The batch identification (:mod:`workbench.studies.batch`) and the Monte Carlo
grid (:mod:`workbench.studies.compare`) are lists of independent calls of
one module-level function. :func:`runner` gives the object that runs them:

* ``runner()`` — in this process, one after the other (no extra dependency);
* ``runner(workers=N)`` — a Dask ``LocalCluster`` of N worker processes, one
  thread each, on 127.0.0.1, stopped when the ``with`` block ends;
* ``runner(scheduler="tcp://HOST:PORT")`` — an existing Dask scheduler
  (``dask scheduler`` / ``dask worker``, Kubernetes, SLURM through
  dask-jobqueue); its workers must have the same ``workbench`` importable.

Dask (the optional extra ``distributed``) is imported only by the last two.
A task whose worker dies is re-run elsewhere by the scheduler, and one that
raises is retried ``retries`` times, so a lost worker costs a retry, not the
whole run. Results come back in the order of the items, whatever order the
workers finish in, so a cluster run gives the numbers an in-process run gives.
"""

from __future__ import annotations

import contextlib
import re
import sys
import time

from workbench.errors import InvalidParametersError, WorkbenchError, one_line

#: What a user without the extra is told, in one line.
MISSING_EXTRA = ("--workers and --scheduler need Dask, the optional extra 'distributed': "
                 "pip install -e '.[distributed]' (or pip install dask distributed)")
#: Times a task that raised is run again before its error is reported.
RETRIES = 2
#: How long connecting to a scheduler may take, s.
CONNECT_TIMEOUT_S = 20
#: Dask settings for the workers of ``--workers`` (workers started elsewhere take theirs from
#: their own configuration, e.g. ``DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED=False``).
LOCAL_WORKER_CONFIG = {"distributed.worker.profile.enabled": False}
_ADDRESS = re.compile(r"^(tcp|tls|ws|wss|inproc|ucx)://[^\s/]+(:\d{1,5})?/?$")


def check_scheduler_address(text: str) -> str:
    """``tcp://HOST:PORT`` (or another Dask protocol), else a one-line :class:`WorkbenchError`."""
    if not _ADDRESS.match(text or ""):
        raise InvalidParametersError(f"a Dask scheduler address looks like tcp://HOST:PORT, got {text!r:.80}")
    return text


class InProcess:
    """Runs every task here, in order."""

    description = "in process"
    ships_files = False

    def map(self, fn, items, *, progress=None, on_error=None) -> list:
        """``[fn(*item) for item in items]``; ``progress(done, total)`` after each;
        ``on_error(item, exc)`` replaces the result of a task that raised (default: raise)."""
        items = list(items)
        out = []
        for item in items:
            try:
                out.append(fn(*item))
            except Exception as exc:  # noqa: BLE001 - handed to on_error, or raised again
                if on_error is None:
                    raise
                out.append(on_error(item, exc))
            if progress is not None:
                progress(len(out), len(items))
        return out


class DaskRunner:
    """Runs tasks on a ``distributed.Client``; results in item order.

    ``ships_files``: the workers may not see this machine's files (a remote scheduler), so
    tasks that read a file are given its bytes instead of its path.
    """

    def __init__(self, client, description: str, retries: int = RETRIES, ships_files: bool = True):
        self.client = client
        self.description = description
        self.retries = retries
        self.ships_files = ships_files

    def map(self, fn, items, *, progress=None, on_error=None) -> list:
        from distributed import as_completed

        items = list(items)
        if not items:
            return []
        # pure=False: equal arguments are still separate tasks (each is timed and counted).
        futures = [self.client.submit(fn, *item, retries=self.retries, pure=False) for item in items]
        index = {future.key: i for i, future in enumerate(futures)}
        out = [None] * len(items)
        done = 0
        try:
            for future in as_completed(futures):
                i = index[future.key]
                try:
                    out[i] = future.result()
                except Exception as exc:  # noqa: BLE001 - the task's error, or the cluster's
                    if on_error is None:
                        raise
                    out[i] = on_error(items[i], exc)
                future.release()  # its arguments and result need not stay on the cluster
                done += 1
                if progress is not None:
                    progress(done, len(items))
        finally:
            for future in futures:
                future.release()
        return out


def _import_distributed():
    try:
        import distributed
    except ImportError:
        raise WorkbenchError(MISSING_EXTRA) from None
    return distributed


@contextlib.contextmanager
def runner(workers: int | None = None, scheduler: str | None = None, retries: int = RETRIES):
    """The runner for ``--workers`` / ``--scheduler`` (neither: in process), as a context manager."""
    if workers is not None and scheduler is not None:
        raise WorkbenchError("give --workers (a local cluster) or --scheduler (an existing one), not both")
    if workers is None and scheduler is None:
        yield InProcess()
        return
    if workers is not None and workers < 1:
        raise WorkbenchError(f"--workers must be at least 1, got {workers}")
    if scheduler is not None:
        check_scheduler_address(scheduler)
    distributed = _import_distributed()
    import logging

    if scheduler is not None:
        try:
            client = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as exc:
            raise WorkbenchError(f"cannot reach the Dask scheduler at {scheduler}: {one_line(exc, 120)}") from None
        with client:
            n = len(client.nthreads())  # every worker (scheduler_info lists only the first few)
            yield DaskRunner(client, f"the Dask scheduler at {scheduler} ({n} workers)", retries, ships_files=True)
        return
    import dask

    # One thread per worker process: the numerics hold the GIL, so threads would not run at once.
    # The workers' sampling profiler (every 10 ms) costs a large share of their CPU: measured here,
    # 4.2–4.9 s per 20-min log with it, 2.7–3.0 s without. Off.
    with dask.config.set(LOCAL_WORKER_CONFIG):
        cluster = distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                           host="127.0.0.1", dashboard_address=None,
                                           silence_logs=logging.ERROR)
    with cluster, distributed.Client(cluster) as client:
        yield DaskRunner(client, f"a local Dask cluster of {workers} worker processes", retries,
                         ships_files=False)


def _duration(seconds: float) -> str:
    seconds = max(0.0, seconds)
    if seconds < 60:
        return f"{seconds:.0f} s"
    if seconds < 3600:
        return f"{int(seconds // 60)} min {int(seconds % 60):02d} s"
    return f"{int(seconds // 3600)} h {int(seconds % 3600 // 60):02d} min"


class ProgressLine:
    """``label: done/total, elapsed, about … left`` on a stream (stderr): rewritten in place on a
    terminal; elsewhere (a log file, a pipe) one line at most every ``every_s`` seconds and the last."""

    def __init__(self, label: str, stream=None, every_s: float = 10.0, clock=time.monotonic):
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.every_s = every_s
        self.clock = clock
        self.started = clock()
        self.shown_at = None
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())

    def text(self, done: int, total: int) -> str:
        elapsed = self.clock() - self.started
        left = "" if done == 0 or done == total else \
            f", about {_duration(elapsed * (total - done) / done)} left"
        return f"{self.label}: {done}/{total} done, {_duration(elapsed)} elapsed{left}"

    def __call__(self, done: int, total: int) -> None:
        now = self.clock()
        last = done >= total
        if not (self.tty or last or self.shown_at is None or now - self.shown_at >= self.every_s):
            return
        self.shown_at = now
        line = self.text(done, total)
        self.stream.write(("\r\x1b[K" + line + ("\n" if last else "")) if self.tty else line + "\n")
        self.stream.flush()
