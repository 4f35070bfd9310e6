"""Page → GUI ready, stamped by the page itself, and viser's own floor beside it.

Playwright's ``wait_for`` finds a new element by polling, at intervals that
grow to half a second, and each poll is a round trip to the browser; on this
machine it found the bare page's button 0.01–0.10 s after the frame that drew
it (the workbench's 0.01 s after; medians of eight runs). So the page stamps the
moment itself: :data:`STAMP_GUI_READY`
(an init script) watches the document, and once the Reset button is visible
it waits for the frame that draws it, then records ``performance.now()`` —
time since the navigation began, as a user counts it. (Playwright may find
the button in the document before that frame is drawn, so its time can be
the shorter by up to a frame.)

Page → GUI ready depends on the machine (software WebGL, other load) far
more than on the workbench, so ``bench --browser`` also loads a bare viser
server whose page holds one button of the same name, alternately with the
workbench in the same Chromium, and reports the workbench's time as a
ratio to that floor.
"""

from __future__ import annotations

import contextlib
import statistics
import sys
import time

BUTTON = "Reset simulation"

#: Init script: ``window.__guiReadyMs``, when the Reset button was first on screen (the first task
#: after the frame that draws it), ms since the navigation began.
STAMP_GUI_READY = """
(() => {
  const shown = () => { for (const b of document.querySelectorAll('button')) {
    if (b.textContent.includes(%r) && b.offsetParent !== null) return true; } return false; };
  const watch = () => {
    const seen = new MutationObserver(() => {
      if (!shown()) return;
      seen.disconnect();
      requestAnimationFrame(() => setTimeout(() => { window.__guiReadyMs = performance.now(); }, 0));
    });
    seen.observe(document.documentElement, {childList: true, subtree: true, attributes: true});
  };
  if (document.documentElement) watch(); else document.addEventListener('DOMContentLoaded', watch);
})();
""" % BUTTON


def gui_ready_s(context, port: int) -> tuple[float, float]:
    """One load in a new tab, closed afterwards: (the page's own stamp of the Reset button on
    screen, ``goto`` until Playwright's ``wait_for`` finds it), s."""
    page = context.new_page()
    try:
        return load_and_stamp(page, f"http://127.0.0.1:{port}/")
    finally:
        page.close()


def load_and_stamp(page, url: str) -> tuple[float, float]:
    """Open ``url`` in ``page`` (a new tab: the stamp is its first load's) with
    :data:`STAMP_GUI_READY`; (the page's stamp, Playwright's ``goto`` → ``wait_for``), s."""
    page.add_init_script(STAMP_GUI_READY)
    t0 = time.perf_counter()
    page.goto(url)
    page.get_by_role("button", name=BUTTON).wait_for(timeout=30000)
    polled = time.perf_counter() - t0
    stamp = page.wait_for_function("() => window.__guiReadyMs", timeout=30000).json_value()
    return float(stamp) / 1000, polled


def bare_server(button: bool = True):
    """A bare viser server (its page holds one Reset button unless ``button`` is False), banner on
    stderr. Built through the workbench's handshake guard, letting every origin through, so that
    :func:`stop_bare` can close the browser's spare connection: viser's own ``stop`` waits 6 s for
    it, and its event loop prints on stdout when it ends, 10 s on."""
    from workbench.app.guard import HandshakeGuard, guarded_server

    guard = HandshakeGuard("127.0.0.1", ("*",))
    with contextlib.redirect_stdout(sys.stderr):  # viser's banner: stdout is for the result
        bare = guarded_server(guard, host="127.0.0.1", port=0, verbose=False)
    bare.scene.configure_environment_map(hdri=None)  # as the workbench does under software WebGL
    if button:
        bare.on_client_connect(lambda client: client.gui.add_button(BUTTON))
    return bare


def stop_bare(bare) -> None:
    """Stop a :func:`bare_server` at once, its last words on stderr."""
    from workbench.app.guard import stop_guarded

    with contextlib.redirect_stdout(sys.stderr):
        stop_guarded(bare)


def floor_ratio(context, port: int, loads: int) -> dict:
    """Page → GUI ready of the workbench and of a bare viser server with one such button, loaded
    alternately in the same browser (so both see the same machine), medians and ratio."""
    bare = bare_server()
    ours, floor = [], []
    try:
        for _ in range(loads):
            ours.append(gui_ready_s(context, port))
            floor.append(gui_ready_s(context, bare.get_port()))
    finally:
        stop_bare(bare)
    mine, base = statistics.median(s for s, _ in ours), statistics.median(s for s, _ in floor)
    return {"gui_ready_median_s": mine, "viser_floor_s": base, "gui_ready_over_floor": mine / base,
            "gui_ready_all_s": [round(s, 3) for s, _ in ours], "viser_floor_all_s": [round(s, 3) for s, _ in floor],
            "gui_ready_polled_median_s": statistics.median(p for _, p in ours),
            "viser_floor_polled_s": statistics.median(p for _, p in floor)}
