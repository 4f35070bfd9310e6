"""Defects a first-time user met in the page, each checked in headless Chromium at 1280×720.

Truths: the numbers typed (ω0 = 10^−0.5 = 0.316 rad/s), the simulator's own
state (a stopped loop takes no steps: its clock and recording stand still),
the pole-placement gains of :func:`workbench.ship.autopilot.suggested`, and
the geometry of the page (a tooltip must not cover the status line).
"""

from __future__ import annotations

import numpy as np
import pytest

from workbench.bench.browser import number_input, open_tab, type_value, uuid_of, wait_for
from workbench.ship import autopilot as ap

pytestmark = pytest.mark.browser


def _overlap(a, b) -> bool:
    return (a is not None and b is not None and a["x"] < b["x"] + b["width"] and b["x"] < a["x"] + a["width"]
            and a["y"] < b["y"] + b["height"] and b["y"] < a["y"] + a["height"])


def test_number_boxes_keep_the_minus_sign_of_a_negative_decimal(page_720):
    page, session = page_720
    open_tab(page, "Observer")
    type_value(page, session.controls.omega0, -0.5)
    wait_for(lambda: session.settings.omega0 == pytest.approx(10 ** -0.5), 15)
    page.get_by_text("ω0 = 0.316 rad/s").first.wait_for(timeout=15000)
    assert number_input(page, session.controls.omega0).input_value() == "-0.5"
    # ... and no tooltip lies over the status line after typing there.
    status = page.get_by_text("rec ").first.bounding_box()
    tips = page.locator("[role=tooltip]")
    assert not any(_overlap(status, tips.nth(i).bounding_box()) for i in range(tips.count()) if tips.nth(i).is_visible())
    open_tab(page, "Sensors")
    type_value(page, session.controls.disturbance_deg, -0.5)  # a slider's box, on a range across 0
    wait_for(lambda: session.settings.disturbance_deg == -0.5, 15)
    type_value(page, session.controls.disturbance_deg, 0)


def test_a_stopped_simulation_says_so_once_and_records_nothing(page_720):
    page, session = page_720
    open_tab(page, "Vessel")
    session.configure(warp=200)
    page.locator(f"[id='{uuid_of(session.controls.gear_limits)}']").first.click()
    wait_for(lambda: session.settings.gear_limits is False, 15)
    type_value(page, session.controls.vessel["k_p"], 9)
    page.get_by_text("Simulation stopped").first.wait_for(timeout=60000)
    wait_for(lambda: "**stopped**" in session.controls.status.content, 15)
    t, recorded, ticks = session.live.sim.t, len(session.live.record), session.ticks
    wait_for(lambda: session.ticks > ticks + 30, 30)  # two seconds of the loop: 400 s at 200×
    assert session.live.sim.t == t and len(session.live.record) == recorded
    warning = page.locator("p", has_text="Simulation stopped").first.inner_text()
    assert warning.lower().count("stopped") == 1 and "°" in warning and "rad" not in warning, warning
    assert page.get_by_text("Simulation stopped").count() == 1
    page.get_by_text("stopped").first.wait_for(timeout=15000)
    type_value(page, session.controls.vessel["k_p"], session.params.k_p if session.params.k_p < 1 else 0.12)
    page.locator(f"[id='{uuid_of(session.controls.gear_limits)}']").first.click()
    open_tab(page, "Run")
    page.get_by_role("button", name="Reset simulation").click()
    wait_for(lambda: session.live.sim.diverged is None and len(session.live.record) > recorded, 15)


def test_switching_pd_to_pid_fills_k_i_in_the_page(page_720):
    page, session = page_720
    open_tab(page, "Vessel")
    session.controls.controller.value = "pd"  # the dropdown, set as the page would
    wait_for(lambda: session.settings.controller == "pd" and session.settings.k_d > 0, 15)
    session.controls.controller.value = "pid"
    wait_for(lambda: session.settings.controller == "pid" and session.settings.k_i > 0, 15)
    expected = ap.suggested(session.params, "pid")
    assert session.settings.k_i == pytest.approx(expected.k_i, rel=5e-3)
    box = page.locator(f"[id='{uuid_of(session.controls.k_i)}']").first
    wait_for(lambda: box.is_visible() and float(box.input_value()) == session.settings.k_i, 15)
    assert len(box.input_value().replace("0.", "").lstrip("0")) <= 3  # three significant digits
    open_tab(page, "Loop")
    page.get_by_text("PID autopilot").first.wait_for(timeout=15000)
    assert "unstable" not in session.page.loop_view.modes.content
    assert np.all(ap.closed_loop_poles(session.params, session.settings.autopilot()).real < 0)
    session.controls.controller.value = "p"
    wait_for(lambda: session.settings.controller == "p", 15)


def test_no_update_reaches_a_removed_chart(chromium_context, workbench_server):
    """Console truth: "Tried to update non-existent component" never appears while a tab loads and
    its chart tabs are visited (before the fix, about one page load in five showed it)."""
    from workbench.bench.browser import open_workbench

    errors = []
    chromium_context.on("console", lambda m: errors.append(m.text) if "non-existent component" in m.text else None)
    page, session = open_workbench(chromium_context, workbench_server)
    for tab in ("Estimates", "Loop", "Ship", "Validation", "Motion"):
        open_tab(page, tab)
        ticks = session.ticks
        wait_for(lambda: session.ticks > ticks + 8, 20)  # half a second of pushes on each
    page.close()
    assert not errors, errors
