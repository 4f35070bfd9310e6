"""viser's own page-load floor on this machine, measured beside the workbench's.

Page → GUI ready depends on the machine (software WebGL, other load) far
more than on the workbench, so ``bench --browser`` also loads a bare viser
server whose page holds one button of the same name, alternately with the
workbench in the same Chromium, and reports the workbench's time as a
ratio to that floor.
"""

from __future__ import annotations

import statistics
import time


def gui_ready_s(context, port: int) -> float:
    """``goto`` until the Reset button is on the page, in a tab closed afterwards, s."""
    page = context.new_page()
    try:
        t0 = time.perf_counter()
        page.goto(f"http://127.0.0.1:{port}/")
        page.get_by_role("button", name="Reset simulation").wait_for(timeout=30000)
        return time.perf_counter() - t0
    finally:
        page.close()


def floor_ratio(context, port: int, loads: int) -> dict:
    """Page → GUI ready of the workbench and of a bare viser server with one such button, loaded
    alternately in the same browser (so both see the same machine), medians and ratio."""
    import viser

    bare = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    bare.scene.configure_environment_map(hdri=None)  # as the workbench does under software WebGL
    bare.on_client_connect(lambda client: client.gui.add_button("Reset simulation"))
    ours, floor = [], []
    try:
        for _ in range(loads):
            ours.append(gui_ready_s(context, port))
            floor.append(gui_ready_s(context, bare.get_port()))
    finally:
        bare.stop()
    mine, base = statistics.median(ours), statistics.median(floor)
    return {"gui_ready_median_s": mine, "viser_floor_s": base, "gui_ready_over_floor": mine / base,
            "gui_ready_all_s": [round(x, 3) for x in ours], "viser_floor_all_s": [round(x, 3) for x in floor]}
