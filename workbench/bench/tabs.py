"""Many tabs at once: ``python -m workbench bench --browser --tabs N [--minutes M]``.

:func:`run_tabs` starts a server in this process (recordings not saved:
a benchmark writes nowhere), opens one headless-Chromium tab (the one that
identifies) and N streaming tabs as raw viser WebSocket clients in a
process of their own (:mod:`workbench.bench.rawtabs`: each a full session
reading every push, without the cost of rendering it, which on two cores
would measure the browsers instead of the server), and measures

* ``rss_idle_mb``: the server process before any tab, then its RSS while
  the tabs stream (``rss_streaming_max_mb``; ``per_tab_mb`` is the
  difference over the tabs);
* ``server_cpu_percent``: CPU time of this process over wall time while
  the tabs stream (the clients run in their own processes; ``loadavg``
  says how busy the machine was);
* ``slowest_tab_warp_ratio`` and ``median_tab_warp_ratio``: the streaming
  tabs' simulated seconds per wall second over their time warp (1.0: the
  tab keeps up; the target is 0.95 for every tab), ``lost_s_max`` the
  most wall time a tab did not simulate because a tick came more than the
  catch-up bound late (:mod:`workbench.app.state.pacing`), and
  ``every_sample_recorded`` whether each tab's log holds every step its
  simulator took;
* ``tick_stretch`` and ``ticks_per_s_per_tab``: how much less often the
  loaded server pushed than its nominal rate;
* ``identify_idle_s`` and ``identify_loaded_s``: the same identification
  (the Chromium tab, paused, 10 min of 50 Hz data) with only that tab
  open and with all N streaming, and their ratio;
* ``rss_after_close_mb`` over 30 s after the last tab closed, and
  ``seconds_to_idle_plus_50mb`` (None if it never got there).
"""

from __future__ import annotations

import contextlib
import os
import subprocess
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


def open_raw_tabs(port: int, n: int) -> subprocess.Popen:
    """N raw-client tabs in a process of their own, connected (close its stdin to close them)."""
    proc = subprocess.Popen([sys.executable, "-m", "workbench.bench.rawtabs", str(port), str(n)],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    if not line.startswith("connected"):
        proc.kill()
        raise RuntimeError(f"the raw tabs did not connect: {line!r}")
    return proc


def close_raw_tabs(proc: subprocess.Popen) -> str:
    """Close the raw tabs; what they said they received."""
    try:
        out, _ = proc.communicate("", timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out.strip()


def run_tabs(n_tabs: int, minutes: float = 3.0, vessel: str = "cargo", identify_minutes: float = 10.0,
             verbose: bool = True) -> dict:
    """Measure ``n_tabs`` raw-client tabs streaming for ``minutes`` beside one Chromium tab;
    returns the numbers as a dict."""
    from playwright.sync_api import sync_playwright

    from workbench.bench.browser import CHROMIUM, launch, open_workbench, wait_for
    from workbench.app.state.pacing import PROCESS_LOAD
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
    raw = None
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
            raw = open_raw_tabs(server.get_port(), n_tabs)
            wait_for(lambda: len(server.workbench_sessions) == n_tabs + 1, 300)
            streaming = [s for s in server.workbench_sessions.values() if s is not first]
            say(f"{n_tabs} raw tabs open, RSS {rss_mb():.0f} MB")
            time.sleep(5.0)
            t_start = {id(s): s.live.sim.t for s in streaming}
            lost_start = {id(s): s.pacing.lost_s for s in streaming}
            ticks_start = sum(s.ticks for s in streaming)
            wall0, cpu0 = time.monotonic(), time.process_time()
            rss_samples, stretches = [], []
            identified = False
            while time.monotonic() - wall0 < minutes * 60:
                time.sleep(5.0)
                rss_samples.append(rss_mb())
                stretches.append(PROCESS_LOAD.stretch)
                if not identified and time.monotonic() - wall0 > minutes * 30:
                    out["identify_loaded_s"] = _identify_seconds(first, 300)
                    identified = True
                    say(f"identify under load {out['identify_loaded_s']:.2f} s")
            wall = time.monotonic() - wall0
            out["server_cpu_percent"] = 100 * (time.process_time() - cpu0) / wall
            out["loadavg"] = os.getloadavg()
            rates = sorted((s.live.sim.t - t_start[id(s)]) / wall / s.settings.warp for s in streaming)
            out["slowest_tab_warp_ratio"] = rates[0]
            out["median_tab_warp_ratio"] = rates[len(rates) // 2]
            out["lost_s_max"] = max(s.pacing.lost_s - lost_start[id(s)] for s in streaming)
            out["every_sample_recorded"] = all(_recorded_every_step(s) for s in streaming)
            out["tick_stretch"] = sorted(stretches)[len(stretches) // 2]
            out["ticks_per_s_per_tab"] = (sum(s.ticks for s in streaming) - ticks_start) / wall / n_tabs
            out["rss_streaming_max_mb"] = max(rss_samples)
            out["per_tab_mb"] = (max(rss_samples) - out["rss_idle_mb"]) / (n_tabs + 1)
            if "identify_loaded_s" in out:
                out["identify_loaded_over_idle"] = out["identify_loaded_s"] / out["identify_idle_s"]
            say(f"streamed {wall:.0f} s: {out}")
            del streaming, first
            t_closed = time.monotonic()
            say(close_raw_tabs(raw))
            raw = None
            context.close()  # the browser quits
            say("every tab closed")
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
        if raw is not None:
            raw.kill()
        with contextlib.redirect_stdout(sys.stderr):
            shutdown(server)
    out["targets"] = {"identify_loaded_over_idle": 3.0, "seconds_to_idle_plus_50mb": 30.0,
                      "per_tab_mb": 50.0, "slowest_tab_warp_ratio": 0.95, "lost_s_max": 0.0,
                      "every_sample_recorded": True}
    return out


def _recorded_every_step(session) -> bool:
    """The tab's log holds one sample per step its simulator took (memory and row file together)."""
    with session.lock:
        if session.live is None:
            return False
        return session.live.record.dropped + len(session.live.record) == round(session.live.sim.t / session.dt)
