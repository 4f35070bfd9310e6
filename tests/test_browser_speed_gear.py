"""The speed slider and the gear-law selector in headless Chromium: a user types a speed and picks
the SOLAS servo in the Vessel tab, and the ship the session simulates follows. Truths:
``ship.speed.at_speed`` for the hull at that speed, ``gear.vessel_limits``' servo lag for the gear."""

from __future__ import annotations

import pytest

from workbench.bench.browser import open_tab, type_value, uuid_of, wait_for
from workbench.ship.gear import SERVO_LAG_S
from workbench.ship.speed import at_speed
from workbench.ship.vessels import CARGO
from workbench.app.state.speed import KNOT_MPS

pytestmark = pytest.mark.browser


def test_speed_and_gear_law_from_the_page(page_720, shots):
    page, session = page_720
    open_tab(page, "Vessel")
    page.get_by_text("Held: K′ = K·L/U").first.wait_for(timeout=15000)
    type_value(page, session.controls.speed_kn, 10)
    truth = at_speed(CARGO, 10 * KNOT_MPS).params
    wait_for(lambda: session.live.params == truth, 15)
    assert session.live.sim.speed == pytest.approx(10 * KNOT_MPS)
    page.get_by_text(f"{truth.K:.4g}").first.wait_for(timeout=15000)  # the readout gives the K sailed
    box = page.locator(f"[id='{uuid_of(session.controls.gear_law)}']").first
    box.scroll_into_view_if_needed()
    box.click()
    page.get_by_role("option", name="SOLAS servo").click()
    wait_for(lambda: session.live.sim.limits is not None and session.live.sim.limits.servo_lag_s == SERVO_LAG_S, 15)
    assert session.live.sim.plant.T_m == SERVO_LAG_S and session.live.sim.params == truth
    page.get_by_text(f"SOLAS servo gear, lag {SERVO_LAG_S:g} s").first.wait_for(timeout=15000)
    page.screenshot(path=str(shots / "speed-and-gear.png"))
