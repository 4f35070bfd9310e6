"""Many tabs at once: ``python -m workbench bench --browser --tabs N [--minutes M]``.

:func:`run_tabs` starts a server in this process (recordings not saved:
a benchmark writes nowhere), opens N headless-Chromium tabs and measures

* ``rss_idle_mb``: the server process before any tab, then its RSS while
  the tabs stream (``rss_streaming_max_mb``; ``per_tab_mb`` is the
  difference over N);
* ``server_cpu_percent``: CPU time of this process over wall time while
  the tabs stream (the browser runs in its own processes; ``loadavg``
  says how busy the machine was);
* ``slowest_tab_warp_ratio``: the slowest tab's simulated seconds per wall
  second over its time warp (1.0: every tab keeps up; "every tab advancing"
  means > 0 for all);
* ``identify_idle_s`` and ``identify_loaded_s``: the same identification
  (tab 1, paused, 10 min of 50 Hz data) with only that tab open and with
  all N streaming, and their ratio;
* ``rss_after_close_mb`` over 30 s after the last tab closed, and
  ``seconds_to_idle_plus_50mb`` (None if it never got there).
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
import time


def rss_mb() -> float:
    """Resident set size of this process, MB (Linux /proc)."""
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def _identify_seconds(session, timeout_s: float = 120.0) -> float:
    """Start an identification in ``session`` and wait until the page shows its outcome."""
    from workbench.bench.browser import wait_for

    before = session.result
    t0 = time.perf_counter()
    if not session.start_identification():
        raise RuntimeError(f"identification did not start: {session.controls.identify_status.content}")
    wait_for(lambda: not session.job.running and session.result is not before, timeout_s, 0.01)
    return time.perf_counter() - t0


def run_tabs(n_tabs: int, minutes: float = 3.0, vessel: str = "cargo", identify_minutes: float = 10.0,
             verbose: bool = True) -> dict:
    """Measure ``n_tabs`` tabs streaming for ``minutes``; returns the numbers as a dict."""
    from playwright.sync_api import sync_playwright

    from workbench.bench.browser import CHROMIUM, launch, open_workbench, wait_for
    from workbench.app.state.settings import SOURCES
    from workbench.app.server import shutdown, serve

    if n_tabs < 1:
        raise ValueError(f"--tabs must be at least 1, got {n_tabs}")
    out: dict = {"tabs": n_tabs, "minutes": minutes, "vessel": vessel, "cpu_count": os.cpu_count()}

    def say(what):
        if verbose:
            print(f"[bench --tabs] {what}", file=sys.stderr, flush=True)

    with contextlib.redirect_stdout(sys.stderr):  # viser's banner: stdout is for the result
        server = serve(host="127.0.0.1", port=0, vessel=vessel, block=False, recordings=None,
                       max_sessions=n_tabs + 2)
    try:
        time.sleep(2.0)
        out["rss_idle_mb"] = rss_mb()
        with tempfile.TemporaryDirectory() as profile, sync_playwright() as pw:
            if not os.path.exists(CHROMIUM):
                raise FileNotFoundError(f"{CHROMIUM} not found: apt-get install -y chromium")
            context = launch(pw, profile)
            first_page, first = open_workbench(context, server, 60)
            first.configure(warp=200.0, source=SOURCES[0])
            first.reset()
            samples = int(identify_minutes * 60 / first.dt)
            wait_for(lambda: len(first.live.record) - first.live.record.segment_start() >= samples, 120)
            first.pause()
            out["identify_samples"] = len(first.live.record) - first.live.record.segment_start()
            out["identify_idle_s"] = _identify_seconds(first)
            say(f"identify alone {out['identify_idle_s']:.2f} s")
            pages = [first_page]
            sessions = [first]
            for k in range(n_tabs - 1):
                page, session = open_workbench(context, server, 120)
                pages.append(page)
                sessions.append(session)
                say(f"tab {k + 2} open, RSS {rss_mb():.0f} MB")
            streaming = sessions[1:] or sessions
            if len(sessions) == 1:
                first._toggle_run()  # resume it: a single tab streams for the CPU figure
            time.sleep(5.0)
            t_start = {id(s): s.live.sim.t for s in streaming}
            wall0, cpu0 = time.monotonic(), time.process_time()
            rss_samples = []
            identified = False
            while time.monotonic() - wall0 < minutes * 60:
                time.sleep(5.0)
                rss_samples.append(rss_mb())
                if not identified and time.monotonic() - wall0 > minutes * 30 and len(sessions) > 1:
                    out["identify_loaded_s"] = _identify_seconds(first, 300)
                    identified = True
                    say(f"identify under load {out['identify_loaded_s']:.2f} s")
            wall = time.monotonic() - wall0
            out["server_cpu_percent"] = 100 * (time.process_time() - cpu0) / wall
            out["loadavg"] = os.getloadavg()
            rates = [(s.live.sim.t - t_start[id(s)]) / wall / s.settings.warp for s in streaming]
            out["slowest_tab_warp_ratio"] = min(rates)
            out["median_tab_warp_ratio"] = sorted(rates)[len(rates) // 2]
            out["every_tab_advancing"] = all(r > 0 for r in rates)
            out["rss_streaming_max_mb"] = max(rss_samples)
            out["per_tab_mb"] = (max(rss_samples) - out["rss_idle_mb"]) / n_tabs
            if "identify_loaded_s" in out:
                out["identify_loaded_over_idle"] = out["identify_loaded_s"] / out["identify_idle_s"]
            say(f"streamed {wall:.0f} s: {out}")
            del sessions, streaming, first
            context.close()  # every tab at once, as a browser that quits
            t_closed = time.monotonic()
            say("browser closed")
            wait_for(lambda: not server.workbench_sessions, 120)
            say(f"all sessions closed after {time.monotonic() - t_closed:.1f} s")
            after = []
            reached = None
            while time.monotonic() - t_closed < 30.0:
                rss = rss_mb()
                after.append(round(rss, 1))
                if reached is None and rss <= out["rss_idle_mb"] + 50.0:
                    reached = time.monotonic() - t_closed
                time.sleep(1.0)
            out["rss_after_close_mb"] = after
            out["seconds_to_idle_plus_50mb"] = reached
    finally:
        with contextlib.redirect_stdout(sys.stderr):
            shutdown(server)
    out["targets"] = {"identify_loaded_over_idle": 3.0, "seconds_to_idle_plus_50mb": 30.0,
                      "per_tab_mb": 50.0, "slowest_tab_warp_ratio": "> 0 (every tab advancing)"}
    return out
