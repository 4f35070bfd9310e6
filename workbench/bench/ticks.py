"""Where one streaming tab's server CPU goes: ``python -m workbench.bench.ticks [SECONDS] [TAB]``.

Starts a server in this process (recordings not saved), opens one raw
client tab in a process of its own (:mod:`workbench.bench.rawtabs`: no
rendering, so the server's share is measured alone), tells the session the
page shows chart tab TAB (default Motion, what a browser reports), and
after a settling time measures over SECONDS (default 10) of wall time

* ``ms_per_tick`` and ``cpu_percent``: this process's CPU per loop tick and over wall time;
* ``threads``: each thread's CPU per tick (the session loop; viser's event loop, which
  encodes and sends the messages);
* the loop thread's CPU per tick in each phase of :meth:`~workbench.app.session.Session.tick`
  (``advance`` and its simulator, observers and records; ``frame``; ``push``, the GUI batch,
  and its charts; ``push_scene``, the 3D batch, and its camera check: the untouched default
  view fitted to a new 3D view size; the camera no longer follows the ship).

A phase costs several times more in the loop, where it runs once every 1/15 s after other
work has evicted it from the caches, than called back to back; so compare runs of this tool
(or one process alternating two variants), not a phase timed on its own. The numbers are
per tick, so a machine that ticks less often under load is still compared fairly.
"""

from __future__ import annotations

import contextlib
import json
import os
import sys
import threading
import time
from collections import defaultdict


def _thread_cpu() -> dict:
    """CPU seconds of every live thread of this process, by name."""
    out = {}
    for thread in threading.enumerate():
        if thread.ident is not None:
            with contextlib.suppress(OSError, AttributeError):
                out[thread.name] = time.clock_gettime(time.pthread_getcpuclockid(thread.ident))
    return out


def _timed(phases: dict, thread: threading.Thread, obj, name: str, key: str) -> None:
    """Wrap ``obj.name`` so that its CPU time on ``thread`` adds to ``phases[key]``."""
    original = getattr(obj, name)

    def wrapper(*args, **kwargs):
        if threading.current_thread() is not thread:
            return original(*args, **kwargs)
        start = time.thread_time()
        try:
            return original(*args, **kwargs)
        finally:
            phases[key] += time.thread_time() - start

    setattr(obj, name, wrapper)


def measure(seconds: float = 10.0, tab: str = "Motion", vessel: str = "cargo", settle_s: float = 4.0) -> dict:
    """Server CPU of one raw-client tab streaming ``tab``, per tick, by thread and by phase."""
    from workbench.app.server import serve, shutdown
    from workbench.app.views.layout import CHART_TABS
    from workbench.bench.browser import wait_for

    if tab not in CHART_TABS:
        raise ValueError(f"TAB must be one of {', '.join(CHART_TABS)}, got {tab!r}")
    from workbench.bench.tabs import close_raw_tabs, open_raw_tabs

    with contextlib.redirect_stdout(sys.stderr):  # viser's banner: stdout is for the result
        server = serve(host="127.0.0.1", port=0, vessel=vessel, block=False, recordings=None)
    raw = None
    try:
        raw = open_raw_tabs(server.get_port(), 1)
        wait_for(lambda: len(server.workbench_sessions) == 1, 60)
        session = next(iter(server.workbench_sessions.values()))
        session.page._shown_tabs = frozenset({tab})  # what the page's report would set
        wait_for(lambda: session.page.scene is not None and session.ticks > 5, 60)
        phases: dict = defaultdict(float)
        live, page, loop = session.live, session.page, session._thread
        for obj, name, key in ((live, "advance", "advance"), (live.sim, "step", "advance.simulator"),
                               (live.eso, "run", "advance.eso"), (live.rudder_observer, "run", "advance.rudder_observer"),
                               (live.record, "append", "advance.record"), (live.history, "append", "advance.history"),
                               (session, "_frame", "frame"), (page, "push", "push"), (page.plots, "show", "push.motion_charts"),
                               (page.observer, "show", "push.estimates_charts"), (page, "push_scene", "push_scene"),
                               (page.scene, "_fit_camera", "push_scene.camera"), (session, "tick", "tick")):
            _timed(phases, loop, obj, name, key)
        time.sleep(settle_s)
        phases.clear()
        threads0, cpu0, wall0, ticks0 = _thread_cpu(), time.process_time(), time.perf_counter(), session.ticks
        time.sleep(seconds)
        cpu, wall, ticks = time.process_time() - cpu0, time.perf_counter() - wall0, session.ticks - ticks0
        threads1 = _thread_cpu()
        ticks = max(ticks, 1)
        out = {"tab": tab, "warp": session.settings.warp, "seconds": round(wall, 2),
               "ticks_per_s": round(ticks / wall, 2), "ms_per_tick": round(1000 * cpu / ticks, 3),
               "cpu_percent": round(100 * cpu / wall, 2),
               "threads": {name: round(1000 * (t - threads0.get(name, 0.0)) / ticks, 3)
                           for name, t in threads1.items() if t - threads0.get(name, 0.0) > 1e-4},
               "phases_ms_per_tick": {k: round(1000 * v / ticks, 3) for k, v in sorted(phases.items())}}
        out["loadavg"] = [round(x, 2) for x in os.getloadavg()]
        return out
    finally:
        if raw is not None:
            print(close_raw_tabs(raw), file=sys.stderr)
        with contextlib.redirect_stdout(sys.stderr):
            shutdown(server)


def main(argv: list[str]) -> int:
    try:
        seconds = float(argv[0]) if argv else 10.0
        if not seconds > 0:
            raise ValueError(f"SECONDS must be a positive number, got {argv[0]!r}")
        print(json.dumps(measure(seconds, argv[1] if len(argv) > 1 else "Motion"), indent=1))
    except ValueError as exc:
        print(f"usage: python -m workbench.bench.ticks [SECONDS] [TAB]: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
