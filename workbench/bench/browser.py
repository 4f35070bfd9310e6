"""The workbench measured in a real browser: headless Chromium driven by Playwright.

``python -m workbench bench --browser`` calls :func:`run`, which starts a
server on an ephemeral port, opens one tab and measures

* ``page_load_to_gui_ready_s``: from the start of the navigation until the
  controls are on screen, stamped by the page (``page_load_to_gui_ready_polled_s``:
  ``goto`` until Playwright's polling finds them, see :mod:`workbench.bench.floor`),
  and ``page_load_to_first_plot_s`` until the heading chart holds data;
* ``slider_to_plot_ms``: from the keystroke that changes the heading-noise
  σ to the first plotted sample that shows it, in the page's own clock
  (median and all repetitions), and its split: ``server_median`` from the
  server receiving the value to the end of the push that carries it,
  ``browser_median`` the rest (input, transport, drawing);
* ``identify_to_overlay_s``: from the click on Identify (10 min of 50 Hz
  data, the demo's method) until the heading overlay holds data (the ψ'''
  one is drawn only where it is meaningful);
* ``identify_long_to_overlay_s``: the same on a 2 h recording (360 000
  samples; ``identify_job_s`` and ``identify_long_job_s`` are the server's
  share, the identification job's own time), then ``download_log_s`` for that recording's CSV (click to file
  saved, ``download_log_mb``);
* ``server_cpu_percent_one_tab``: CPU time of the server process over wall
  time while one tab streams (the browser runs in its own processes), and
  ``pushes_per_s`` as the page saw them; ``server_cpu_ms_per_tick`` is the
  same CPU per loop tick (a loaded machine ticks less often);
* ``gui_ready_median_s`` over ``viser_floor_s``: page → GUI ready (the page's
  stamp) of fresh tabs, interleaved with the same load of a bare viser server with one button
  in the same Chromium (viser's own floor here), and their ratio
  ``gui_ready_over_floor``; ``load_average`` before and after.

The helpers (launch flags, selectors, test hooks) are shared with the
browser tests in ``tests/``.
"""

from __future__ import annotations

import contextlib
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from workbench.bench.floor import floor_ratio, load_and_stamp

CHROMIUM = "/usr/bin/chromium"
#: Flags under which Chromium renders WebGL through SwiftShader here (viser-notes.md).
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def launch(playwright, profile_dir, viewport=(1280, 800)):
    """A persistent headless Chromium context (``/usr/bin/chromium``; never a downloaded browser)."""
    return playwright.chromium.launch_persistent_context(
        str(profile_dir), executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS,
        viewport={"width": viewport[0], "height": viewport[1]}, accept_downloads=True)


def open_workbench(context, server, timeout_s: float = 20.0):
    """A new tab on ``server``; returns (page, session) once its controls and session exist."""
    before = set(server.workbench_sessions)
    page = context.new_page()
    page.goto(f"http://127.0.0.1:{server.get_port()}")
    page.get_by_role("button", name="Reset simulation").wait_for(timeout=timeout_s * 1000)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        new = set(server.workbench_sessions) - before
        if new:
            session = server.workbench_sessions[new.pop()]
            wait_for(lambda: session.ticks > 2, timeout_s)
            return page, session
        time.sleep(0.05)
    raise TimeoutError("the page loaded but no session was registered")


def wait_for(predicate, timeout_s: float = 10.0, interval_s: float = 0.05):
    """Poll ``predicate`` until true; TimeoutError otherwise."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(interval_s)
    raise TimeoutError(f"condition not met within {timeout_s} s")


def uuid_of(handle) -> str:
    return handle._impl.uuid


def upload_input(page, handle):
    """The file input of an upload button (the page has more than one: single log and batch)."""
    return page.locator(f"[id='file_upload_{uuid_of(handle)}']")


def number_input(page, handle):
    """The text box of a slider or number handle (next to its label)."""
    label = page.locator(f"label[for='{uuid_of(handle)}']")
    row = page.locator("div", has=label).filter(has=page.locator("input[type=text]")).last
    return row.locator("input[type=text]").first


def type_value(page, handle, value) -> None:
    """Replace the value in a handle's text box as a user would, and commit it with Enter."""
    box = number_input(page, handle)
    box.click()
    box.press("Control+a")
    box.type(f"{value}")
    box.press("Enter")


def open_tab(page, name: str) -> None:
    page.get_by_role("tab", name=name).click()


def results_rows(page, timeout_s: float = 120.0) -> dict:
    """The Validation tab's results table as the page shows it: {row label: [cells]} (waits for it)."""
    table = page.locator("table").filter(has_text="K (1/s)")
    table.wait_for(timeout=timeout_s * 1000)
    rows = {}
    for row in table.locator("tr").all()[1:]:
        cells = [c.strip() for c in row.inner_text().split("\t")]
        rows[cells[0]] = cells
    return rows


def chart_data(page, uuid: str):
    """What the browser plots for uPlot ``uuid`` (list of arrays), or None."""
    return page.evaluate(
        "(u) => { const p = window.__viserTestpoints && window.__viserTestpoints.uplots[u];"
        " return p && p.chart ? p.chart.data.map(a => Array.from(a)) : null; }", uuid)


def node_wxyz(page, name: str):
    """The rendered quaternion (w, x, y, z) of scene node ``name``, or None."""
    return page.evaluate(
        "(n) => { const o = window.__viserMutable.nodeRefFromName[n];"
        " return o ? [o.quaternion.w, o.quaternion.x, o.quaternion.y, o.quaternion.z] : null; }", name)


_SLIDER_PROBE = """
([inputSel, uuid, wantNoisy]) => ({promise: new Promise((resolve) => {
  const box = document.querySelector(inputSel);
  let start = null;
  box.addEventListener('input', () => { if (start === null) start = performance.now(); }, {capture: true, once: true});
  window.__benchTyped = () => start !== null;
  const t0 = performance.now();
  const check = () => {
    if (performance.now() - t0 > 20000) { resolve(NaN); return; }  // never hang the benchmark
    const p = window.__viserTestpoints.uplots[uuid];
    if (start !== null && p && p.chart) {
      const d = p.chart.data, n = d[0].length;
      const diff = (i) => Math.abs(d[2][i] - d[1][i]);
      const noisy = diff(n - 1) > 0.05 || diff(n - 2) > 0.05;
      const clean = diff(n - 1) < 1e-9;
      if ((wantNoisy && noisy) || (!wantNoisy && clean)) { resolve(performance.now() - start); return; }
    }
    setTimeout(check, 2);
  };
  check();
})})
"""


class _ServerClock:
    """When the server received the heading-noise value, and when each push after it ended."""

    def __init__(self, session):
        self.received: list[float] = []
        self.pushed: list[float] = []
        session.controls.heading_noise.on_update(lambda _: self.received.append(time.perf_counter()))
        push = session.page.push

        def timed_push(frame):
            try:
                return push(frame)
            finally:
                self.pushed.append(time.perf_counter())
        session.page.push = timed_push

    def share_ms(self, since: int) -> float:
        """The server's share of the change received after ``since`` earlier ones: from receipt
        to the end of the first push after it (the one that carries it), ms."""
        if len(self.received) <= since:
            return float("nan")
        got = self.received[since]
        return 1000 * (min((t for t in self.pushed if t > got), default=float("nan")) - got)


def _slider_latency_ms(page, session, value: float, clock: _ServerClock | None = None):
    """(latency of one heading-noise change measured in the page, the server's share), ms."""
    handle = session.controls.heading_noise
    box = number_input(page, handle)
    box_id = page.evaluate("(e) => { if (!e.id) e.id = 'bench-noise-box'; return e.id; }", box.element_handle())
    chart_uuid = session.page.plots.charts["heading"].uuid
    probe = page.evaluate_handle(_SLIDER_PROBE, [f"[id='{box_id}']", chart_uuid, value > 0])
    before = len(clock.received) if clock else 0
    box.click()
    box.press("Control+a")
    box.type(f"{value:g}")
    box.press("Enter")
    total = float(page.evaluate("(p) => p.promise", probe))
    return total, (clock.share_ms(before) if clock else float("nan"))


def _identify_overlay_s(page, session) -> tuple[float, int]:
    open_tab(page, "Identify")
    # A chart in a hidden tab is never drawn (uPlot waits for its width), so the result's tab is
    # opened first, as a user reading the result would.
    open_tab(page, "Validation")
    button = page.get_by_role("button", name="Identify", exact=True)
    count = page.evaluate("Object.keys(window.__viserTestpoints.uplots).length")
    probe = page.evaluate_handle("""
      ([count]) => ({promise: new Promise((resolve) => {
        let start = null;
        const known = new Set(Object.keys(window.__viserTestpoints.uplots));
        document.addEventListener('click', () => { if (start === null) start = performance.now(); }, {capture: true});
        const t0 = performance.now();
        const check = () => {
          if (performance.now() - t0 > 180000) { resolve(NaN); return; }  // never hang the benchmark
          const ups = window.__viserTestpoints.uplots;
          const fresh = Object.keys(ups).filter(k => !known.has(k) && ups[k].chart && ups[k].chart.data[0].length > 10);
          if (start !== null && fresh.length >= 1) { resolve((performance.now() - start) / 1000); return; }
          setTimeout(check, 16);  // a frame: polling faster would take CPU from the job it times
        };
        check();
      })})""", [count])
    n = len(session.live.record) - session.live.record.segment_start()
    button.click()
    return float(page.evaluate("(p) => p.promise", probe)), n


def _job_s(session) -> float:
    """The server's share of the last Identify: its job's time, as the status line says it."""
    import re

    found = re.search(r"Done\*\* in ([\d.]+) s", session.controls.identify_status.content)
    return float(found.group(1)) if found else float("nan")


def _pushes_per_s(page, session, seconds: float = 4.0) -> float:
    uuid = session.page.plots.charts["heading"].uuid
    return float(page.evaluate("""([u, ms]) => new Promise((resolve) => {
        let last = null, changes = 0; const t0 = performance.now();
        const tick = () => {
          const p = window.__viserTestpoints.uplots[u];
          const d = p && p.chart ? p.chart.data : null;
          if (d !== last) { changes += 1; last = d; }
          if (performance.now() - t0 < ms) setTimeout(tick, 2); else resolve(changes / (ms / 1000));
        };
        tick();
      })""", [uuid, seconds * 1000]))


def run(vessel: str = "cargo", repetitions: int = 9, cpu_seconds: float = 10.0, identify_minutes: float = 10.0,
        identify_long_hours: float = 2.0,
        screenshot: str | Path | None = None, verbose: bool = False, query: str = "",
        viewport=(1280, 800), floor_loads: int = 5) -> dict:
    """Measure the workbench in headless Chromium; returns the numbers as a dict.

    ``screenshot``: also save a picture of the page there (e.g. ``docs/screenshot.png``).
    ``query``: appended to the page URL, e.g. ``"fixedDpr=0.5"`` (viser's render-resolution
    override, for machines without a GPU).
    """
    from playwright.sync_api import sync_playwright

    from workbench.app.server import serve, shutdown

    if not Path(CHROMIUM).exists():
        raise FileNotFoundError(f"{CHROMIUM} not found: apt-get install -y chromium chromium-driver")
    out: dict = {"vessel": vessel, "viewport": list(viewport), "url_query": query,
                 "load_average": [round(x, 2) for x in os.getloadavg()]}

    def say(what):
        if verbose:
            print(f"[bench] {what}: {out}", file=sys.stderr, flush=True)

    # The page a user opens: the default scenario (the identification demo, σψ 0.2°). The slider
    # probe alternates the heading noise between 0 and 1°, starting with 0.
    # A benchmark writes nowhere the user did not ask: closed tabs' recordings are not saved.
    with contextlib.redirect_stdout(sys.stderr):  # viser's banner: stdout is for the result
        server = serve(host="127.0.0.1", port=0, vessel=vessel, block=False, recordings=None)
    try:
        with tempfile.TemporaryDirectory() as profile, sync_playwright() as pw:
            context = launch(pw, profile, viewport)
            if floor_loads:
                out.update(floor_ratio(context, server.get_port(), floor_loads))
                wait_for(lambda: not server.workbench_sessions, 10)  # the closed tabs' sessions are gone
                say("floor")
            page = context.new_page()
            t0 = time.perf_counter()
            stamp, polled = load_and_stamp(page, f"http://127.0.0.1:{server.get_port()}/" + (f"?{query}" if query else ""))
            out["page_load_to_gui_ready_s"], out["page_load_to_gui_ready_polled_s"] = stamp, polled
            say("gui ready")
            wait_for(lambda: len(server.workbench_sessions) == 1, 10)
            session = next(iter(server.workbench_sessions.values()))
            wait_for(lambda: session.page.plots.charts["heading"].uuid is not None, 10)
            page.wait_for_function("(u) => { const p = window.__viserTestpoints.uplots[u];"
                                   " return p && p.chart && p.chart.data[0].length > 1; }",
                                   arg=session.page.plots.charts["heading"].uuid, timeout=30000)
            out["page_load_to_first_plot_s"] = time.perf_counter() - t0
            say("first plot")

            time.sleep(2.0)  # let the page settle before timing the steady state
            out["pushes_per_s"] = _pushes_per_s(page, session)
            cpu0, wall0, ticks0 = time.process_time(), time.perf_counter(), session.ticks
            time.sleep(cpu_seconds)
            cpu = time.process_time() - cpu0
            out["server_cpu_percent_one_tab"] = 100 * cpu / (time.perf_counter() - wall0)
            out["server_cpu_ms_per_tick"] = 1000 * cpu / max(session.ticks - ticks0, 1)
            out["warp_during_cpu"] = session.controls.warp.value
            say("cpu")

            open_tab(page, "Sensors")
            noise = session.settings.heading_noise_deg
            latencies, server_ms = [], []  # (repetitions=0 skips this probe)
            clock = _ServerClock(session)
            for i in range(repetitions):
                total, share = _slider_latency_ms(page, session, 0.0 if i % 2 == 0 else 1.0, clock)
                latencies.append(total)
                server_ms.append(share)
            seen = [x for x in latencies if x == x]  # NaN: the probe gave up after 20 s
            if seen:
                shares = [x for x in server_ms if x == x]
                out["slider_to_plot_ms"] = {"median": statistics.median(seen), "max": max(seen),
                                            "all": [round(x, 1) for x in latencies],
                                            "server_median": statistics.median(shares) if shares else None,
                                            "browser_median": statistics.median(
                                                [t - c for t, c in zip(latencies, server_ms) if t == t and c == c])
                                            if shares else None}
            say("slider")
            type_value(page, session.controls.heading_noise, noise)  # back to the scenario's sensor
            wait_for(lambda: session.settings.heading_noise_deg == noise, 10)

            open_tab(page, "Run")
            type_value(page, session.controls.warp, 200)
            page.get_by_role("button", name="Reset simulation").click()  # a fresh segment
            wait_for(lambda: len(session.live.record.segments) > 1, 10)
            samples = int(identify_minutes * 60 / session.dt)
            wait_for(lambda: len(session.live.record) - session.live.record.segment_start() >= samples, 120)
            # Paused from the server side: a click would land a second later, 200 s of data later.
            session.pause()
            seconds, n = _identify_overlay_s(page, session)
            out["identify_to_overlay_s"] = seconds
            out["identify_job_s"] = _job_s(session)
            out["identify_samples"] = n
            say("identify")
            out["identify_method"] = session.controls.method.value
            if identify_long_hours:
                # A 2 h live recording at 50 Hz (360 000 samples): identify, then download it.
                session._toggle_run()
                samples = int(identify_long_hours * 3600 / session.dt)
                wait_for(lambda: len(session.live.record) - session.live.record.segment_start() >= samples, 600)
                session.pause()
                seconds, n = _identify_overlay_s(page, session)
                out["identify_long_to_overlay_s"], out["identify_long_samples"] = seconds, n
                out["identify_long_job_s"] = _job_s(session)
                say("identify 2 h")
                with tempfile.TemporaryDirectory() as folder:
                    t0 = time.perf_counter()
                    with page.expect_download(timeout=120000) as info:
                        page.get_by_role("button", name="Download log CSV").click()
                    target = Path(folder) / "log.csv"
                    info.value.save_as(target)
                    out["download_log_s"] = time.perf_counter() - t0
                    out["download_log_mb"] = target.stat().st_size / 2**20
                say("download")
            if screenshot is not None:
                open_tab(page, "Run")
                page.get_by_role("button", name="Run", exact=True).click()
                type_value(page, session.controls.warp, 50)
                time.sleep(3.0)
                Path(screenshot).parent.mkdir(parents=True, exist_ok=True)
                page.screenshot(path=str(screenshot))
                out["screenshot"] = str(screenshot)
            context.close()
    finally:
        with contextlib.redirect_stdout(sys.stderr):
            shutdown(server)
    # what a user should wait at most, on a quiet machine with software WebGL
    out["load_average_after"] = [round(x, 2) for x in os.getloadavg()]
    out["targets"] = {"page_load_to_gui_ready_s": 1.2, "slider_to_plot_ms_median": 50.0,
                      "identify_long_to_overlay_s": 1.5, "server_cpu_percent_one_tab": 6.0}
    return out


if __name__ == "__main__":
    import json

    print(json.dumps(run(screenshot=sys.argv[1] if len(sys.argv) > 1 else None, verbose=True), indent=2))
