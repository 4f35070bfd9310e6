"""The steering-physics controls in headless Chromium at 1280×720: on screen, and they move the ship.

A user opens the Vessel tab, finds the "Steering gear" and "Autopilot"
folders, types a 5° rudder limit and sees the rudder stay within it (truth:
the limit itself, on the simulated rudder the session holds); then in the
Sensors tab's "Sea and wind" folder types a 2° wave σ and sees the
measured heading leave the true one by exactly the wave heading. A
screenshot of the controls, ``steering-controls.png``, goes to the ``shots`` folder (conftest).
"""

from __future__ import annotations


import numpy as np
import pytest

from workbench.bench.browser import open_tab, type_value, uuid_of, wait_for

pytestmark = pytest.mark.browser



def test_steering_controls_are_on_screen_and_move_the_ship(page_720, shots):
    page, session = page_720
    open_tab(page, "Vessel")
    page.get_by_text("Steering gear").first.wait_for(timeout=15000)
    page.get_by_text("Autopilot").first.wait_for(timeout=15000)
    page.get_by_text("K' = K·L/U").first.wait_for(timeout=15000)
    limit = page.locator(f"[id='{uuid_of(session.controls.rudder_limit_deg)}']").first
    limit.scroll_into_view_if_needed()
    assert limit.is_visible()
    session.configure(excitation="steps", amplitude_deg=35.0, warp=200)
    type_value(page, session.controls.rudder_limit_deg, 5)
    wait_for(lambda: session.live.sim.limits is not None and session.live.sim.limits.max_angle_deg == 5.0, 15)
    start = len(session.live.history)
    wait_for(lambda: len(session.live.history) > start + 3000, 60)
    with session.lock:
        delta = np.rad2deg(session.live.history.tail(3000)["delta"])
    assert np.max(np.abs(delta)) <= 5.0 + 1e-3
    page.get_by_text("Rudder saturated").first.wait_for(timeout=20000)  # the readout beside the sliders
    session.configure(controller="pd")  # the derivative gains a course starts from
    wait_for(lambda: session.settings.k_d > 0 and session.controls.k_d.value == session.settings.k_d, 15)
    open_tab(page, "Loop")
    page.get_by_text("PD autopilot").first.wait_for(timeout=15000)  # the Loop tab follows the controller
    page.locator(f"[id='{uuid_of(session.controls.T_f)}']").first.scroll_into_view_if_needed()
    page.screenshot(path=str(shots / "steering-controls.png"))

    open_tab(page, "Sensors")
    page.get_by_text("Sea and wind").first.wait_for(timeout=15000)
    type_value(page, session.controls.wave_std_deg, 2)
    wait_for(lambda: session.live.sim.environment.wave_std_deg == 2.0, 15)
    start = len(session.live.history)
    wait_for(lambda: len(session.live.history) > start + 3000, 60)
    with session.lock:
        tail = session.live.history.tail(3000)
        seen = np.rad2deg(tail["psi_meas"] - tail["psi"])
        wave = np.rad2deg(tail["wave_psi"])
    # The compass sees ψ + ψ_w + the default scenario's 0.2° noise: what is left is that noise.
    assert np.std(seen) > 0.5
    assert np.std(seen - wave) == pytest.approx(session.settings.heading_noise_deg, rel=0.3)


def test_zigzag_scenario_shows_its_measures_in_the_ship_tab(page_720, shots):
    page, session = page_720
    session.controls.scenario.value = "10/10 zigzag"  # the dropdown, set as the page would
    open_tab(page, "Run")
    page.get_by_role("button", name="Set up / reset to scenario").click()
    wait_for(lambda: session.manoeuvre is not None and session.manoeuvre[0] == "zigzag10", 15)
    type_value(page, session.controls.warp, 200)
    open_tab(page, "Ship")
    wait_for(lambda: session.page.manoeuvre_view.report is not None and session.page.manoeuvre_view.report.done, 90)
    m = session.page.manoeuvre_view.report.measures
    page.get_by_text("10/10 first overshoot").first.wait_for(timeout=15000)
    page.get_by_text(f"{m.first_overshoot_deg:.3g} °").first.wait_for(timeout=15000)
    page.screenshot(path=str(shots / "manoeuvre-measures.png"))
    # The measures stay until the next set-up, at any window and after their start has left the
    # plot history (36 min of ship time: 11 s at 200×).
    type_value(page, session.controls.window, 10)
    wait_for(lambda: session.live.history.column("t")[0] > 60.0, 90)
    wait_for(lambda: session.ticks > 0 and session.live.history.column("t")[0] > 120.0, 30)
    assert session.page.manoeuvre_view.report is not None and session.page.manoeuvre_view.report.measures == m
    page.get_by_text(f"{m.first_overshoot_deg:.3g} °").first.wait_for(timeout=15000)
    assert "not measured" not in session.page.manoeuvre_view.text.content
    # The next set-up without a manoeuvre takes them away.
    session.controls.scenario.value = "20° heading step"
    page.get_by_role("button", name="Set up / reset to scenario").click()
    wait_for(lambda: not session.page.manoeuvre_view.text.visible, 15)
